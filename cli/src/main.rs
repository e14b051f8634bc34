//! `brooks`: the command line of the Brooks behavior-based robotics library.
//!
//! Thin by design: each subcommand parses its flags, calls the libraries and prints. Errors
//! become one line on stderr and exit code 1 (2 for bad usage, from clap).

use brooks_cli::{bench, compare, demo, echo, policy, replay, reproduce, run, train, view};
use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "brooks",
    version,
    about = "Behavior-based robotics: run, train and reproduce the echolocating-bat model"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a battery of an experiment (specs/experiments/*.toml) with an arbiter chosen by name.
    Run(run::RunArgs),
    /// The paper's experiments: every battery with the SEN, results beside the paper's, figures.
    Reproduce(reproduce::ReproduceArgs),
    /// Combine the partial results of `brooks reproduce --shard K/N` runs.
    Merge(reproduce::MergeArgs),
    /// The same episodes under several arbiters, one table.
    Compare(compare::CompareArgs),
    /// Re-run one episode of a trace and check that it reproduces exactly.
    Replay(replay::ReplayArgs),
    /// Train the SEN (the DQN strategy-selection network) on the EchoVR training task.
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
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_env("BROOKS_LOG").unwrap_or_else(|_| "warn".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(args) => run::run(&args),
        Command::Reproduce(args) => reproduce::run(&args),
        Command::Merge(args) => reproduce::merge(&args),
        Command::Compare(args) => compare::run(&args),
        Command::Replay(args) => replay::run(&args),
        Command::Train(args) => train::run(&args),
        Command::Policy(args) => policy::run(&args),
        Command::Echo(args) => echo::run(&args),
        Command::Bench(args) => bench::run(&args),
        Command::View(args) => view::run(&args),
        Command::Demo(args) => demo::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("brooks: {e}");
            ExitCode::FAILURE
        }
    }
}
