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
    /// Arbiters by registered name. Foraging: sen, rule, oracle, priority, fixed:LOOP, random
    /// (default: all of them, fixed:avoid); docking: utility, subsumption, sen, fixed:LOOP,
    /// random (default: utility, subsumption, sen, random).
    #[arg(long, value_delimiter = ',')]
    arbiters: Option<Vec<String>>,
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
    /// Docking experiments: draw each arbiter's first episodes (paths coloured by the loop
    /// that drove, speed against range to the flower, the outcome rates) into this folder.
    #[arg(long)]
    figures: Option<PathBuf>,
}

/// Episodes of each arbiter drawn by `--figures`.
const DRAWN_EPISODES: u64 = 12;

pub fn run(args: &CompareArgs) -> Result<(), Box<dyn Error>> {
    let spec = experiments::load(&args.spec)?;
    // The nectar bat (`brooks-docking`) flies the experiments that name its cues.
    if spec.agent.cues == brooks_docking::assembly::CUES {
        return docking(args, &spec);
    }
    if args.figures.is_some() {
        return Err("--figures draws docking comparisons (experiments with `cues = \"spectral\"`)".into());
    }
    let bat = Bat::reference()?;
    let bank = args.bank.open(&bat.catalog.classes, args.bank_seed)?;
    let registry = &bat.arbiters;
    let policy = args.policy.clone().map(PolicySource::File);
    // Resolve every name first, so that a typo fails before the first battery runs.
    let names: Vec<String> = args
        .arbiters
        .clone()
        .unwrap_or_else(|| FORAGING_DEFAULT.map(String::from).into());
    let choices = names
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
    emit(args, &table, || {
        json!({
            "experiment": spec.name,
            "episodes": config.episodes,
            "arbiters": all,
            "loop_shares": shares_by_arbiter,
        })
    })?;
    Ok(())
}

/// The arbiters compared on a foraging experiment when `--arbiters` is not given.
const FORAGING_DEFAULT: [&str; 6] = ["sen", "rule", "oracle", "priority", "fixed:avoid", "random"];
/// The arbiters compared on a docking experiment when `--arbiters` is not given.
const DOCKING_DEFAULT: [&str; 4] = ["utility", "subsumption", "sen", "random"];

/// `brooks compare` on a docking experiment: the docking labels, and how often each other
/// arbiter would have chosen otherwise on the steps each one flew.
fn docking(args: &CompareArgs, spec: &brooks_worlds::experiment::ExperimentSpec) -> Result<(), Box<dyn Error>> {
    use brooks_docking::labeller::LABELS;
    let nectar = brooks_docking::NectarBat::new()?;
    nectar.check(spec)?;
    let bank = args.bank.open(&nectar.catalog.classes, args.bank_seed)?;
    let names: Vec<String> = args
        .arbiters
        .clone()
        .unwrap_or_else(|| DOCKING_DEFAULT.map(String::from).into());
    let policy = args.policy.clone().map(PolicySource::File);
    let choices = names
        .iter()
        .map(|name| {
            nectar
                .choose(name, policy.as_ref().filter(|_| name == "sen"))
                .map_err(Box::new)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut config = nectar.battery_config(spec, args.episodes.unwrap_or(spec.run.episodes), args.seed);
    if args.figures.is_some() {
        config.trace = brooks::battery::TraceMode::First(DRAWN_EPISODES);
    }
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{}: {} episodes per arbiter, seed {} (the same episodes for every arbiter)\n",
        spec.name, config.episodes, args.seed
    );
    let others: Vec<String> = names.iter().map(|n| format!("≠ {n}")).collect();
    let _ = writeln!(
        table,
        "| arbiter | {} | loops driving (%) | {} | s |",
        LABELS.join(" | "),
        others.join(" | ")
    );
    let _ = writeln!(
        table,
        "| --- |{} --- |{} ---: |",
        " ---: |".repeat(LABELS.len()),
        " ---: |".repeat(names.len())
    );
    let mut all = serde_json::Map::new();
    for (i, choice) in choices.iter().enumerate() {
        let t0 = Instant::now();
        let shadows: Vec<_> = choices
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, c)| c.clone())
            .collect();
        let (report, counts) = nectar.battery_shadowed(spec, bank.clone(), choice, &shadows, &config)?;
        let labels: Vec<String> = LABELS.map(String::from).into();
        let rates = report.label_rates(&labels);
        let cells: Vec<String> = rates.iter().map(|(_, r)| format!("{:.1}", 100.0 * r)).collect();
        let shares = report.loop_shares();
        let driving: Vec<String> = shares.iter().map(|(n, s)| format!("{n} {:.1}", 100.0 * s)).collect();
        let mut differ = Vec::new();
        let mut differ_json = serde_json::Map::new();
        let mut k = 0;
        for (j, other) in choices.iter().enumerate() {
            if j == i {
                differ.push("—".to_string());
                continue;
            }
            let share = counts.share(k);
            k += 1;
            differ.push(format!("{:.1}", 100.0 * share));
            differ_json.insert(other.name().to_string(), json!(share));
        }
        if let Some(dir) = &args.figures {
            docking_figures(dir, spec, &nectar, choice.name(), &report)?;
        }
        let _ = writeln!(
            table,
            "| {} | {} | {} | {} | {:.1} |",
            choice.name(),
            cells.join(" | "),
            driving.join(", "),
            differ.join(" | "),
            t0.elapsed().as_secs_f64()
        );
        let rates: serde_json::Map<String, serde_json::Value> = rates.into_iter().map(|(l, r)| (l, json!(r))).collect();
        let shares: serde_json::Map<String, serde_json::Value> =
            shares.into_iter().map(|(n, s)| (n, json!(s))).collect();
        all.insert(
            choice.name().to_string(),
            json!({ "rates": rates, "loop_shares": shares, "decisions_differ": differ_json,
                    "steps": report.episodes.iter().map(|e| e.steps).sum::<u64>() }),
        );
    }
    let _ = writeln!(
        table,
        "\n`≠ B`: the share of the steps this arbiter flew on which B would have chosen another loop (%)."
    );
    emit(
        args,
        &table,
        || json!({ "experiment": spec.name, "episodes": config.episodes, "arbiters": all }),
    )?;
    Ok(())
}

/// The figures of one arbiter's docking battery in `dir`: `<arbiter>-paths`, `<arbiter>-speed`
/// and `<arbiter>-outcomes` (PNG and SVG), from the traces of its first episodes.
fn docking_figures(
    dir: &std::path::Path,
    spec: &brooks_worlds::experiment::ExperimentSpec,
    nectar: &brooks_docking::NectarBat,
    arbiter: &str,
    report: &brooks_docking::assembly::DockingReport,
) -> Result<(), Box<dyn Error>> {
    use crate::figures::{self, OutcomeBars, Scatter, Trajectories};
    use brooks_docking::labeller::LABELS;
    let world = nectar.world_of(spec)?;
    let flower = nectar.flower_class();
    let mut plants = Vec::new();
    let mut flowers = Vec::new();
    for o in &world.arena.objects {
        if Some(o.class) == flower {
            flowers.push((o.position.x, o.position.y, o.orientation_deg));
        } else {
            plants.push((o.position.x, o.position.y));
        }
    }
    let facing = world.task.target.as_ref().and_then(|t| t.orientation_deg);
    let mut paths: Vec<Vec<(f64, f64, Option<usize>)>> = Vec::new();
    let mut speed = Vec::new();
    let mut episode = None;
    let mut targets = Vec::new();
    for line in String::from_utf8_lossy(&report.traces).lines() {
        let Ok(v) = serde_json::from_str::<serde_json::Value>(line) else {
            continue;
        };
        if v["type"] != "step" {
            continue;
        }
        let e = v["episode"].as_u64();
        if e != episode {
            episode = e;
            paths.push(Vec::new());
            if let (Some(x), Some(y)) = (v["info"]["target_x_m"].as_f64(), v["info"]["target_y_m"].as_f64()) {
                targets.push((x, y, facing));
            }
        }
        let (Some(x), Some(y)) = (v["info"]["pose"]["x_m"].as_f64(), v["info"]["pose"]["y_m"].as_f64()) else {
            continue;
        };
        let driver = v["decision"]["choice"]["select"]
            .as_u64()
            .and_then(|i| usize::try_from(i).ok());
        if let Some(path) = paths.last_mut() {
            path.push((x, y, driver));
        }
        // The range to the nearest flower (the placed one, or the arena's), m.
        let here = targets.last().into_iter().chain(&flowers);
        let range = here
            .map(|f| ((f.0 - x).powi(2) + (f.1 - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        if let Some(v) = v["command"]["linear_m_s"].as_f64().filter(|_| range < 3.0) {
            speed.push((range, v, driver));
        }
    }
    flowers.extend(targets);
    let loops = report.loops.clone();
    let stem = |what: &str| dir.join(format!("{}-{arbiter}-{what}", spec.name).replace(':', "_"));
    figures::trajectories(
        &stem("paths"),
        &Trajectories {
            title: format!("{}, {arbiter}: the first {} episodes", spec.name, paths.len()),
            loops: loops.clone(),
            paths,
            plants,
            flowers,
        },
    )?;
    figures::scatter(
        &stem("speed"),
        &Scatter {
            title: format!("{}, {arbiter}: speed against range to the flower", spec.name),
            x_desc: "range to the nearest flower (m)".into(),
            y_desc: "commanded speed (m/s)".into(),
            loops,
            points: speed,
        },
    )?;
    let labels: Vec<String> = LABELS.map(String::from).into();
    figures::outcome_bars(
        &stem("outcomes"),
        &OutcomeBars {
            title: format!(
                "{}, {arbiter}: outcomes of {} episodes",
                spec.name,
                report.episodes.len()
            ),
            categories: labels.clone(),
            ours: report.label_rates(&labels).into_iter().map(|(_, r)| r).collect(),
            paper: Vec::new(),
        },
    )?;
    Ok(())
}

/// Print the table, write it to `--out`, and print the JSON line of `--json`.
fn emit(args: &CompareArgs, table: &str, json: impl FnOnce() -> serde_json::Value) -> Result<(), Box<dyn Error>> {
    print!("{table}");
    if let Some(path) = &args.out {
        std::fs::write(path, table).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!("{}", json());
    }
    Ok(())
}
