//! `brooks run SPEC [--arbiter NAME | --policy FILE]`: a battery of an experiment on all
//! cores, flown and labelled by the experiment's task.

use brooks::battery::TraceMode;
use brooks_tasks::{ArbiterRequest, BankRequest, BatteryRequest, RunLabel, TaskRegistry, TaskReport};
use brooks_worlds::experiment::ExperimentSpec;
use std::error::Error;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
pub struct RunArgs {
    /// Experiment spec (e.g. specs/experiments/box-maze.toml, docking/specs/meadow.toml).
    spec: PathBuf,
    /// The arbiter, by its name in the task's registry (`brooks tasks` lists them; default:
    /// the spec's `agent.arbiter`, else the task's default).
    #[arg(long)]
    arbiter: Option<String>,
    /// Fly the SEN of this policy file (default for `--arbiter sen`: the task's committed policy).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Episodes (default: the spec's).
    #[arg(long)]
    episodes: Option<u64>,
    /// Seed of the battery; episode k runs with the seed tree's child "episode"/k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Echo bank: procedural (embedded), measured:DIR or layout:DIR.
    #[arg(long, default_value = "procedural")]
    bank: String,
    /// Seed of the procedural bank.
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// Write every episode's JSON Lines trace here.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Also record each step's percept (the task's channels: both ears' envelopes, a
    /// spectrum) in the trace, for `brooks view`; traces grow about fourfold.
    #[arg(long, requires = "trace")]
    trace_percepts: bool,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

/// The experiment at `path`, with its TOML (which run labels carry).
pub fn load_spec(path: &Path) -> Result<(ExperimentSpec, String), Box<dyn Error>> {
    let spec = ExperimentSpec::load(path)?;
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    Ok((spec, text))
}

/// The run label of a battery of `spec` (the task fills in its name, arbiter and policy).
pub fn run_label(spec: &ExperimentSpec, text: &str, bank: &BankRequest) -> RunLabel {
    RunLabel {
        experiment: spec.name.clone(),
        task: None,
        spec: text.to_string(),
        dir: RunLabel::dir_of(spec),
        arbiter: String::new(),
        policy: None,
        policy_hash: None,
        bank: bank.bank.clone(),
        bank_seed: bank.seed,
    }
}

/// `--episodes`, refusing 0, or the spec's.
pub fn episodes(given: Option<u64>, spec: &ExperimentSpec) -> Result<u64, Box<dyn Error>> {
    match given {
        Some(0) => Err("--episodes 0: a battery needs at least one episode".into()),
        Some(n) => Ok(n),
        None => Ok(spec.run.episodes),
    }
}

pub fn run(args: &RunArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    let (spec, text) = load_spec(&args.spec)?;
    let task = tasks.of_spec(&spec)?;
    let bank = BankRequest {
        bank: args.bank.clone(),
        seed: args.bank_seed,
    };
    let arbiter = ArbiterRequest {
        name: args.arbiter.clone(),
        policy: args.policy.as_ref().map(|p| p.display().to_string()),
    };
    let mut request = BatteryRequest::new(arbiter, episodes(args.episodes, &spec)?, args.seed);
    request.label = Some(run_label(&spec, &text, &bank));
    request.bank = bank;
    if args.trace.is_some() {
        request.trace = TraceMode::All;
        request.trace_percepts = args.trace_percepts;
    }
    let started = Instant::now();
    let report = task.battery(&spec, &request)?;
    let seconds = started.elapsed().as_secs_f64();
    if let Some(path) = &args.trace {
        std::fs::write(path, &report.report.traces).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    println!(
        "{}: {} episodes ({} attempts) of task {} with arbiter {}, bank {} — {:.1} s",
        spec.name,
        report.report.episodes.len(),
        report.report.attempts,
        task.name(),
        report.arbiter,
        args.bank,
        seconds
    );
    print_rates(&report);
    if args.json {
        println!("{}", report.summary);
    }
    Ok(())
}

/// The task's rates, one a line, and the share of steps each loop drove.
fn print_rates(report: &TaskReport) {
    for rate in &report.rates {
        let note = if rate.note.is_empty() {
            String::new()
        } else {
            format!("   ({})", rate.note)
        };
        match rate.value {
            Some(v) => println!("  {:<22} {:6.1} %{note}", rate.key, 100.0 * v),
            None => println!("  {:<22}    n/a{note}", rate.key),
        }
    }
    let shares: Vec<String> = report
        .report
        .loop_shares()
        .iter()
        .map(|(name, v)| format!("{name} {:.1} %", 100.0 * v))
        .collect();
    println!("  {:<22} {}", "loops driving", shares.join(", "));
}
