//! `brooks compare SPEC --arbiters sen,rule,…`: the same episodes (same seeds) under each
//! arbiter, one table — the first question of a researcher swapping arbiters.

use crate::bat::{self, ArbiterSpec, BankSpec, Choice};
use crate::reproduce::rate_map;
use brooks_worlds::battery::{run_battery, BatteryConfig};
use serde_json::json;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Experiment spec.
    spec: PathBuf,
    /// Arbiters: sen (needs a policy), rule, oracle, priority, fixed:avoid, fixed:approach, random.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "sen,rule,oracle,priority,fixed:avoid,random"
    )]
    arbiters: Vec<String>,
    /// Episodes (default: the spec's).
    #[arg(long)]
    episodes: Option<u64>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Policy of `sen` (default: models/sen-default.safetensors).
    #[arg(long)]
    policy: Option<PathBuf>,
    #[arg(long, default_value = "procedural")]
    bank: BankSpec,
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// Also write the table (Markdown) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: &CompareArgs) -> Result<(), Box<dyn Error>> {
    let spec = bat::load_experiment(&args.spec)?;
    let bank = args.bank.open(args.bank_seed)?;
    let config = BatteryConfig::new(args.episodes.unwrap_or(spec.run.episodes), args.seed);
    let columns = ["success", "relaxed_success", "collision", "miss", "bail", "wrong_way"];
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{}: {} episodes per arbiter, seed {} (the same episodes for every arbiter)\n",
        spec.name, config.episodes, args.seed
    );
    let _ = writeln!(table, "| arbiter | {} | s |", columns.join(" | "));
    let _ = writeln!(table, "| --- |{} ---: |", " ---: |".repeat(columns.len()));
    let mut all = serde_json::Map::new();
    for name in &args.arbiters {
        let choice = if name == "sen" {
            Choice::Policy(bat::load_sen(&args.policy.clone().unwrap_or_else(bat::default_policy))?)
        } else {
            Choice::Rule(name.parse::<ArbiterSpec>()?)
        };
        let t0 = Instant::now();
        let report = run_battery(&spec, bank.clone(), || bat::agent(choice.build()), &config)?;
        let rates = rate_map(&report);
        let cells: Vec<String> = columns.iter().map(|c| format!("{:.1}", 100.0 * rates[*c])).collect();
        let _ = writeln!(
            table,
            "| {name} | {} | {:.1} |",
            cells.join(" | "),
            t0.elapsed().as_secs_f64()
        );
        all.insert(name.clone(), json!(rates));
    }
    print!("{table}");
    if let Some(path) = &args.out {
        std::fs::write(path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            json!({ "experiment": spec.name, "episodes": config.episodes, "arbiters": all })
        );
    }
    Ok(())
}
