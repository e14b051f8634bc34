//! `brooks run SPEC [--arbiter NAME | --policy FILE]`: a battery of an experiment on all
//! cores, labelled by the experiment's protocol (docs/reference-model.md §5.8).

use brooks::battery::TraceMode;
use brooks_bat::experiments::{self, RunLabel};
use brooks_bat::{ArbiterChoice, BankSpec, Bat, PolicySource};
use brooks_worlds::outcome::{ForagingRates, Label};
use std::error::Error;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct RunArgs {
    /// Experiment spec (e.g. specs/experiments/box-maze.toml).
    spec: PathBuf,
    /// The arbiter, by registered name: sen, rule, oracle, priority, fixed:LOOP, random
    /// (default: the spec's `agent.arbiter`, else rule).
    #[arg(long)]
    arbiter: Option<String>,
    /// Fly the SEN of this policy file (default for `--arbiter sen`: the committed policy).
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
    /// Also record each step's percept (both ears' envelopes) in the trace, for `brooks view`'s
    /// ears and echo waterfall; traces grow about fourfold.
    #[arg(long, requires = "trace")]
    trace_percepts: bool,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &RunArgs) -> Result<(), Box<dyn Error>> {
    let spec = experiments::load(&args.spec)?;
    let spec_text = std::fs::read_to_string(&args.spec).map_err(|e| format!("{}: {e}", args.spec.display()))?;
    let bat = Bat::reference()?;
    let policy = args.policy.clone().map(PolicySource::File);
    let name = args.arbiter.as_deref().or(spec.agent.arbiter.as_deref());
    let choice = ArbiterChoice::new(&bat.arbiters, name, policy.as_ref())?;
    let bank = args.bank.open(&bat.catalog.classes, args.bank_seed)?;
    let mut config = bat.battery_config(&spec, args.episodes.unwrap_or(spec.run.episodes), args.seed);
    config.label = RunLabel {
        experiment: spec.name.clone(),
        spec: spec_text,
        dir: RunLabel::dir_of(&spec),
        arbiter: choice.name().to_string(),
        policy: choice.policy().map(|p| p.source.to_string()),
        policy_hash: choice.policy().map(|p| p.hash.clone()),
        bank: args.bank.to_string(),
        bank_seed: args.bank_seed,
    }
    .to_label();
    if args.trace.is_some() {
        config.trace = TraceMode::All;
        config.trace_percepts = args.trace_percepts;
    }
    let started = Instant::now();
    let report = bat.battery(&spec, bank, &choice, &config)?;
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
        choice.name(),
        args.bank,
        seconds
    );
    for label in Label::ALL {
        println!("  {:<22} {:6.1} %", label.name(), 100.0 * rates.of(label));
    }
    println!("  {:<22} {:6.1} %", "collision (all)", 100.0 * rates.collision);
    let shares: Vec<String> = report
        .loop_shares()
        .iter()
        .map(|(name, v)| format!("{name} {:.1} %", 100.0 * v))
        .collect();
    println!("  {:<22} {}", "loops driving", shares.join(", "));
    // By our reading of its notebook, the paper's reported success counts this way
    // (worlds/src/outcome.rs); a trap has no success to relax.
    let Some(labels) = &spec.protocol.labels else {
        return Err(format!("{}: the foraging protocol needs `protocol.labels`", spec.origin).into());
    };
    if labels.trap {
        println!("  {:<22}    n/a   (trap: no success)", "relaxed success");
    } else {
        println!(
            "  {:<22} {:6.1} %   (food contact within {}°, as the paper counts by our reading)",
            "relaxed success",
            100.0 * rates.relaxed_success,
            labels.relaxed_cone_deg
        );
    }
    if args.json {
        println!("{}", brooks_bat::battery::summary(&spec, &report));
    }
    Ok(())
}
