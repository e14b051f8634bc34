//! The `brooks` command as a value: the tasks it serves and the subcommands that serve them.
//! A user's crate gets the whole command for its own task with a `main` of one line:
//!
//! ```no_run
//! # use brooks_cli::App;
//! # fn my_task() -> brooks_docking::DockingTask { brooks_docking::DockingTask::new() }
//! fn main() -> std::process::ExitCode {
//!     App::empty().task(my_task()).run()
//! }
//! ```

use crate::{bench, compare, demo, echo, policy, replay, reproduce, run, train, view};
use brooks_tasks::{Task, TaskError, TaskRegistry};
use clap::{Parser, Subcommand};
use std::ffi::OsString;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "brooks",
    version,
    about = "Behavior-based robotics: run, compare, train, replay and view the tasks of this program"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a battery of an experiment with an arbiter chosen by name.
    Run(run::RunArgs),
    /// The paper's experiments: every battery with the SEN, results beside the paper's, figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Combine the partial results of `brooks reproduce --shard K/N` runs.
    Merge(reproduce::MergeArgs),
    /// The same episodes under several arbiters, one table.
    Compare(compare::CompareArgs),
    /// Re-run one episode of a trace and check that it reproduces exactly.
    Replay(replay::ReplayArgs),
    /// Train a task's SEN (the DQN strategy-selection network) on its training schedule.
    Train(train::TrainArgs),
    /// Check and describe a policy file.
    Policy(policy::PolicyArgs),
    /// Inspect EchoVR's echoes: synthesise raw recordings, run the cochlea over them, export banks.
    Echo(echo::EchoArgs),
    /// Time the hot paths in this process.
    Bench(bench::BenchArgs),
    /// See an episode of a trace in the browser: one self-contained HTML page, or served.
    View(view::ViewArgs),
    /// Run the bat's loops on the toy corridor world under several arbiters and print outcome rates.
    Demo(demo::DemoArgs),
    /// The tasks this program serves: their loops, arbiters and outcome labels.
    Tasks,
}

/// The `brooks` command and the tasks it serves.
pub struct App {
    tasks: TaskRegistry,
    /// Registrations refused (a name taken twice), reported when the command runs.
    refused: Vec<TaskError>,
}

impl Default for App {
    fn default() -> Self {
        Self::new()
    }
}

impl App {
    /// The command with the built-in tasks: the reference bat's `foraging` (the default, the
    /// task of an experiment that names none) and nectar `docking`.
    pub fn new() -> Self {
        Self::empty()
            .task(brooks_bat::ForagingTask::new())
            .task(brooks_docking::DockingTask::new())
    }

    /// The command with no task yet: the first one registered is the default.
    pub fn empty() -> Self {
        Self {
            tasks: TaskRegistry::new(),
            refused: Vec::new(),
        }
    }

    /// Serve `task` too, under its name.
    pub fn task(mut self, task: impl Task + 'static) -> Self {
        if let Err(e) = self.tasks.register(task) {
            self.refused.push(e);
        }
        self
    }

    /// The tasks served.
    pub fn tasks(&self) -> &TaskRegistry {
        &self.tasks
    }

    /// Parse the process's arguments and run the subcommand: errors become one line on
    /// stderr and exit code 1 (2 for bad usage, from clap).
    pub fn run(self) -> ExitCode {
        self.run_with(std::env::args_os())
    }

    /// [`App::run`] on `args` (the first is the program's name).
    pub fn run_with<I, T>(self, args: I) -> ExitCode
    where
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        let cli = Cli::parse_from(args);
        match self.execute(cli.command) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("brooks: {e}");
                ExitCode::FAILURE
            }
        }
    }

    /// [`App::run_with`] giving the error instead of printing it and exiting, bad usage
    /// included: for a user's tests of their own command.
    pub fn try_run_with<I, T>(self, args: I) -> Result<(), AppError>
    where
        I: IntoIterator<Item = T>,
        T: Into<OsString> + Clone,
    {
        let cli = Cli::try_parse_from(args).map_err(|e| AppError(e.to_string()))?;
        self.execute(cli.command)
    }

    /// Run `command` with logs on stderr (`BROOKS_LOG`, default `warn`).
    fn execute(&self, command: Command) -> Result<(), AppError> {
        let _ = tracing_subscriber::fmt()
            .with_env_filter(
                tracing_subscriber::EnvFilter::try_from_env("BROOKS_LOG").unwrap_or_else(|_| "warn".into()),
            )
            .with_writer(std::io::stderr)
            .try_init();
        if let Some(e) = self.refused.first() {
            return Err(AppError(e.to_string()));
        }
        self.dispatch(command).map_err(|e| AppError(e.to_string()))
    }

    fn dispatch(&self, command: Command) -> Result<(), Box<dyn std::error::Error>> {
        let tasks = &self.tasks;
        match command {
            Command::Run(args) => run::run(&args, tasks),
            Command::Reproduce(args) => reproduce::run(&args),
            Command::Merge(args) => reproduce::merge(&args),
            Command::Compare(args) => compare::run(&args, tasks),
            Command::Replay(args) => replay::run(&args, tasks),
            Command::Train(args) => train::run(&args, tasks),
            Command::Policy(args) => policy::run(&args),
            Command::Echo(args) => echo::run(&args, tasks),
            Command::Bench(args) => bench::run(&args, tasks),
            Command::View(args) => view::run(&args, tasks),
            Command::Demo(args) => demo::run(&args),
            Command::Tasks => list(tasks),
        }
    }
}

/// Why a command failed: the one line `brooks` prints after `brooks: `.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct AppError(pub String);

/// `brooks tasks`: every task with its loops, arbiters and outcome labels.
fn list(tasks: &TaskRegistry) -> Result<(), Box<dyn std::error::Error>> {
    for (i, task) in tasks.iter().enumerate() {
        let default = if i == 0 { " (default)" } else { "" };
        println!("{}{default}: {}", task.name(), task.description());
        let names = |parts: Vec<brooks_tasks::Part>| parts.into_iter().map(|p| p.name).collect::<Vec<_>>().join(", ");
        println!("  loops     {}", names(task.loops()));
        println!("  arbiters  {}", names(task.arbiters()));
        println!("  cues      {}", names(task.cues()));
        println!("  arenas    {}", task.arenas().join(", "));
        println!("  labellers {}", task.labellers().join(", "));
        let outcomes: Vec<String> = task
            .outcomes()
            .into_iter()
            .map(|o| {
                if o.failure {
                    o.name
                } else {
                    format!("{} (success)", o.name)
                }
            })
            .collect();
        println!("  outcomes  {}", outcomes.join(", "));
    }
    Ok(())
}
