//! `brooks compare SPEC --arbiters sen,rule,…`: the same episodes (same seeds) under each
//! arbiter, one table — the first question of a researcher swapping arbiters.

use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, PolicySource};
use brooks_worlds::outcome::{ForagingRates, Rates};
use serde_json::json;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Experiment spec.
    spec: PathBuf,
    /// Arbiters by registered name: sen, rule, oracle, priority, fixed:LOOP, random.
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
    /// Policy of `sen` (default: the committed policy).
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
    let spec = experiments::load(&args.spec)?;
    let bat = Bat::reference()?;
    let bank = args.bank.open(&bat.catalog.classes, args.bank_seed)?;
    let registry = &bat.arbiters;
    let policy = args.policy.clone().map(PolicySource::File);
    // Resolve every name first, so that a typo fails before the first battery runs.
    let choices = args
        .arbiters
        .iter()
        .map(|name| {
            let policy = policy.as_ref().filter(|_| ArbiterChoice::takes_policy(name));
            ArbiterChoice::new(registry, Some(name), policy)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let config = bat.battery_config(&spec, args.episodes.unwrap_or(spec.run.episodes), args.seed);
    let columns = ["success", "relaxed_success", "collision", "miss", "bail", "wrong_way"];
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{}: {} episodes per arbiter, seed {} (the same episodes for every arbiter)\n",
        spec.name, config.episodes, args.seed
    );
    let _ = writeln!(table, "| arbiter | {} | loops driving (%) | s |", columns.join(" | "));
    let _ = writeln!(table, "| --- |{} --- | ---: |", " ---: |".repeat(columns.len()));
    let mut all = serde_json::Map::new();
    let mut shares_by_arbiter = serde_json::Map::new();
    for choice in &choices {
        let t0 = Instant::now();
        let report = bat.battery(&spec, bank.clone(), choice, &config)?;
        let rates: Rates = report.rates();
        let cells: Vec<String> = columns
            .iter()
            .map(|c| format!("{:.1}", 100.0 * rates.get(c).unwrap_or(0.0)))
            .collect();
        // Every loop of the agent, in its order, with the share of steps it drove.
        let shares = report.loop_shares();
        let driving: Vec<String> = shares
            .iter()
            .map(|(name, share)| format!("{name} {:.1}", 100.0 * share))
            .collect();
        let _ = writeln!(
            table,
            "| {} | {} | {} | {:.1} |",
            choice.name(),
            cells.join(" | "),
            driving.join(", "),
            t0.elapsed().as_secs_f64()
        );
        all.insert(choice.name().to_string(), json!(rates));
        let shares: serde_json::Map<String, serde_json::Value> =
            shares.into_iter().map(|(name, share)| (name, json!(share))).collect();
        shares_by_arbiter.insert(choice.name().to_string(), shares.into());
    }
    print!("{table}");
    if let Some(path) = &args.out {
        std::fs::write(path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            json!({
                "experiment": spec.name,
                "episodes": config.episodes,
                "arbiters": all,
                "loop_shares": shares_by_arbiter,
            })
        );
    }
    Ok(())
}
