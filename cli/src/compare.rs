//! `brooks compare SPEC --arbiters A,B,…`: the same episodes (same seeds) under each arbiter
//! of the experiment's task, one table — the first question of a researcher swapping
//! arbiters — with how often each other arbiter would have chosen otherwise on the steps each
//! one flew.

use crate::run::{episodes, load_spec};
use brooks::battery::TraceMode;
use brooks_tasks::{ArbiterRequest, BankRequest, BatteryRequest, Task, TaskRegistry, TaskReport};
use brooks_worlds::experiment::ExperimentSpec;
use brooks_worlds::task::ContactRole;
use serde_json::json;
use std::error::Error;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Experiment spec.
    spec: PathBuf,
    /// Arbiters by their names in the task's registry (`brooks tasks` lists them; default:
    /// the task's comparison set, e.g. sen, rule, oracle, priority, fixed:avoid, random for
    /// foraging and utility, subsumption, sen, random for docking).
    #[arg(long, value_delimiter = ',')]
    arbiters: Option<Vec<String>>,
    /// Episodes (default: the spec's).
    #[arg(long)]
    episodes: Option<u64>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Policy of the learned arbiter (default: the task's committed policy).
    #[arg(long)]
    policy: Option<PathBuf>,
    #[arg(long, default_value = "procedural")]
    bank: String,
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// Also write the table (Markdown) here.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
    /// Draw each arbiter's first episodes (paths coloured by the loop that drove, speed against
    /// range to the nearest goal, the outcome rates) into this folder.
    #[arg(long)]
    figures: Option<PathBuf>,
}

/// Episodes of each arbiter drawn by `--figures`.
const DRAWN_EPISODES: u64 = 12;

pub fn run(args: &CompareArgs, tasks: &TaskRegistry) -> Result<(), Box<dyn Error>> {
    let (spec, _) = load_spec(&args.spec)?;
    let task = tasks.of_spec(&spec)?;
    let names: Vec<String> = args.arbiters.clone().unwrap_or_else(|| task.compared_arbiters());
    let policy = args.policy.as_ref().map(|p| p.display().to_string());
    let arbiters: Vec<ArbiterRequest> = names
        .iter()
        .map(|name| ArbiterRequest {
            name: Some(name.clone()),
            policy: policy.clone().filter(|_| task.takes_policy(name)),
        })
        .collect();
    let episodes = episodes(args.episodes, &spec)?;
    let bank = BankRequest {
        bank: args.bank.clone(),
        seed: args.bank_seed,
    };
    let columns = task.table_columns();
    let mut table = String::new();
    let _ = writeln!(
        table,
        "{}: {} episodes per arbiter, seed {} (the same episodes for every arbiter)\n",
        spec.name, episodes, args.seed
    );
    let others: Vec<String> = names.iter().map(|n| format!("≠ {n}")).collect();
    let _ = writeln!(
        table,
        "| arbiter | {} | loops driving (%) | {} | s |",
        columns.join(" | "),
        others.join(" | ")
    );
    let _ = writeln!(
        table,
        "| --- |{} --- |{} ---: |",
        " ---: |".repeat(columns.len()),
        " ---: |".repeat(names.len())
    );
    let mut all = serde_json::Map::new();
    for (i, arbiter) in arbiters.iter().enumerate() {
        let t0 = Instant::now();
        let mut request = BatteryRequest::new(arbiter.clone(), episodes, args.seed);
        request.bank = bank.clone();
        request.shadows = arbiters
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .map(|(_, a)| a.clone())
            .collect();
        if args.figures.is_some() {
            request.trace = TraceMode::First(DRAWN_EPISODES);
        }
        let report = task.battery(&spec, &request)?;
        let cells: Vec<String> = columns
            .iter()
            .map(|c| format!("{:.1}", 100.0 * report.rate(c).unwrap_or(0.0)))
            .collect();
        let shares = report.report.loop_shares();
        let driving: Vec<String> = shares.iter().map(|(n, s)| format!("{n} {:.1}", 100.0 * s)).collect();
        let mut differ = Vec::new();
        let mut differ_json = serde_json::Map::new();
        let mut shadow = report.disagreements.iter();
        for (j, other) in names.iter().enumerate() {
            if j == i {
                differ.push("—".to_string());
                continue;
            }
            let share = shadow.next().copied().unwrap_or(0.0);
            differ.push(format!("{:.1}", 100.0 * share));
            differ_json.insert(other.clone(), json!(share));
        }
        if let Some(dir) = &args.figures {
            figures(dir, &spec, task, &report)?;
        }
        let _ = writeln!(
            table,
            "| {} | {} | {} | {} | {:.1} |",
            report.arbiter,
            cells.join(" | "),
            driving.join(", "),
            differ.join(" | "),
            t0.elapsed().as_secs_f64()
        );
        let rates: serde_json::Map<String, serde_json::Value> =
            report.rates.iter().map(|r| (r.key.clone(), json!(r.value))).collect();
        let shares: serde_json::Map<String, serde_json::Value> =
            shares.into_iter().map(|(n, s)| (n, json!(s))).collect();
        all.insert(
            report.arbiter.clone(),
            json!({ "rates": rates, "loop_shares": shares, "decisions_differ": differ_json,
                    "steps": report.report.episodes.iter().map(|e| e.steps).sum::<u64>() }),
        );
    }
    let _ = writeln!(
        table,
        "\n`≠ B`: the share of the steps this arbiter flew on which B would have chosen another loop (%)."
    );
    print!("{table}");
    if let Some(path) = &args.out {
        std::fs::write(path, &table).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if args.json {
        println!(
            "{}",
            json!({ "experiment": spec.name, "task": task.name(), "episodes": episodes, "arbiters": all })
        );
    }
    Ok(())
}

/// The figures of one arbiter's battery in `dir`: `<experiment>-<arbiter>-paths`, `-speed`
/// and `-outcomes` (PNG and SVG), from the traces of its first episodes. Objects whose class
/// the task does not treat as an obstacle (a flower, food) and the placed target are drawn
/// as goals; speed is drawn against the range to the nearest goal.
fn figures(
    dir: &std::path::Path,
    spec: &ExperimentSpec,
    task: &dyn Task,
    report: &TaskReport,
) -> Result<(), Box<dyn Error>> {
    use crate::figures::{self, OutcomeBars, Scatter, Trajectories};
    let world = task.world(spec)?;
    let target_class = world.task.target.as_ref().map(|t| t.class);
    let mut obstacles = Vec::new();
    let mut goals = Vec::new();
    for o in &world.arena.objects {
        let role = world.task.roles.get(o.class.index()).copied().unwrap_or_default();
        if Some(o.class) == target_class || role != ContactRole::Obstacle {
            goals.push((o.position.x, o.position.y, o.orientation_deg));
        } else {
            obstacles.push((o.position.x, o.position.y));
        }
    }
    let facing = world.task.target.as_ref().and_then(|t| t.orientation_deg);
    let mut paths: Vec<Vec<(f64, f64, Option<usize>)>> = Vec::new();
    let mut speed = Vec::new();
    let mut episode = None;
    let mut targets = Vec::new();
    for line in String::from_utf8_lossy(&report.report.traces).lines() {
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
        // The range to the nearest goal (the placed target, or the arena's), m.
        let here = targets.last().into_iter().chain(&goals);
        let range = here
            .map(|f| ((f.0 - x).powi(2) + (f.1 - y).powi(2)).sqrt())
            .fold(f64::INFINITY, f64::min);
        if let Some(v) = v["command"]["linear_m_s"].as_f64().filter(|_| range < 3.0) {
            speed.push((range, v, driver));
        }
    }
    goals.extend(targets);
    let loops = report.report.loops.clone();
    let arbiter = &report.arbiter;
    let stem = |what: &str| dir.join(format!("{}-{arbiter}-{what}", spec.name).replace(':', "_"));
    figures::trajectories(
        &stem("paths"),
        &Trajectories {
            title: format!("{}, {arbiter}: the first {} episodes", spec.name, paths.len()),
            loops: loops.clone(),
            paths,
            plants: obstacles,
            flowers: goals,
        },
    )?;
    figures::scatter(
        &stem("speed"),
        &Scatter {
            title: format!("{}, {arbiter}: speed against range to the nearest goal", spec.name),
            x_desc: "range to the nearest goal (m)".into(),
            y_desc: "commanded speed (m/s)".into(),
            loops,
            points: speed,
        },
    )?;
    let labels: Vec<String> = task.outcomes().into_iter().map(|o| o.name).collect();
    figures::outcome_bars(
        &stem("outcomes"),
        &OutcomeBars {
            title: format!(
                "{}, {arbiter}: outcomes of {} episodes",
                spec.name,
                report.report.episodes.len()
            ),
            ours: labels.iter().map(|l| report.rate(l).unwrap_or(0.0)).collect(),
            categories: labels,
            paper: Vec::new(),
        },
    )?;
    Ok(())
}
