//! `brooks run SPEC --arbiter …`: a battery of an experiment with a non-learned arbiter, on
//! all cores, labelled by the experiment's protocol (REFERENCE_MODEL §5.8).

use crate::bat::{self, ArbiterSpec, BankSpec};
use brooks_worlds::battery::{run_battery, BatteryConfig, BatteryReport, TraceMode};
use brooks_worlds::outcome::Label;
use serde_json::json;
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct RunArgs {
    /// Experiment spec (e.g. specs/experiments/box-maze.toml).
    spec: PathBuf,
    /// rule, oracle, priority, fixed:avoid, fixed:approach or random.
    #[arg(long, default_value = "rule", conflicts_with = "policy")]
    arbiter: ArbiterSpec,
    /// Fly the SEN of this policy file instead (the learned arbiter).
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
    bank: BankSpec,
    /// Seed of the procedural bank.
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// Write every episode's JSON Lines trace here.
    #[arg(long)]
    trace: Option<PathBuf>,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

/// The rates of a report as the `--json` line keys them.
pub fn rates_json(report: &BatteryReport) -> serde_json::Value {
    let rates = report.rates();
    let mut out = serde_json::Map::new();
    for key in [
        "success",
        "relaxed_success",
        "collision",
        "collision_accidental",
        "collision_intentional",
        "miss",
        "bail",
        "wrong_way",
    ] {
        out.insert(key.to_string(), json!(rates.get(key).copied().unwrap_or(0.0)));
    }
    serde_json::Value::Object(out)
}

pub fn run(args: &RunArgs) -> Result<(), Box<dyn Error>> {
    let spec = bat::load_experiment(&args.spec)?;
    let spec_text = std::fs::read_to_string(&args.spec).map_err(|e| format!("{}: {e}", args.spec.display()))?;
    let bank = args.bank.open(args.bank_seed)?;
    let mut config = BatteryConfig::new(args.episodes.unwrap_or(spec.run.episodes), args.seed);
    config.label = bat::RunLabel {
        experiment: spec.name.clone(),
        spec: spec_text,
        arbiter: if args.policy.is_some() {
            "sen".into()
        } else {
            args.arbiter.to_string()
        },
        policy: args.policy.as_ref().map(|p| p.display().to_string()),
        policy_hash: args.policy.as_deref().and_then(bat::policy_hash),
        bank: args.bank.to_string(),
        bank_seed: args.bank_seed,
    }
    .to_label();
    if args.trace.is_some() {
        config.trace = TraceMode::All;
    }
    let started = Instant::now();
    let choice = match &args.policy {
        Some(path) => bat::Choice::Policy(bat::load_sen(path)?),
        None => bat::Choice::Rule(args.arbiter.clone()),
    };
    let report = run_battery(&spec, bank, || bat::agent(choice.build()), &config)?;
    let seconds = started.elapsed().as_secs_f64();
    if let Some(path) = &args.trace {
        std::fs::write(path, &report.traces).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let rates = report.rates();
    println!(
        "{}: {} episodes ({} attempts) with arbiter {}, bank {} — {:.1} s",
        spec.name,
        report.episodes.len(),
        report.attempts,
        choice,
        args.bank,
        seconds
    );
    for label in Label::ALL {
        println!("  {:<22} {:6.1} %", label.name(), 100.0 * rates[label.name()]);
    }
    println!("  {:<22} {:6.1} %", "collision (all)", 100.0 * rates["collision"]);
    // By our reading of its notebook, the paper's reported success counts this way
    // (worlds/src/outcome.rs); a trap has no success to relax.
    let labels = &spec.protocol.labels;
    if labels.trap {
        println!("  {:<22}    n/a   (trap: no success)", "relaxed success");
    } else {
        println!(
            "  {:<22} {:6.1} %   (food contact within {}°, as the paper counts by our reading)",
            "relaxed success",
            100.0 * rates["relaxed_success"],
            labels.relaxed_cone_deg
        );
    }
    if args.json {
        println!(
            "{}",
            json!({ "experiment": spec.name, "episodes": report.episodes.len(), "rates": rates_json(&report) })
        );
    }
    Ok(())
}
