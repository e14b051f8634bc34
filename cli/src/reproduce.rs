//! `brooks reproduce`: the paper's Results section from one command (REFERENCE_MODEL §5.8,
//! §7) — every battery with the SEN, on all cores, deterministically; results with the
//! paper's numbers beside ours; figures; traces. `--shard K/N` runs a part, `brooks merge`
//! combines parts into what a single run writes.

use crate::bat::{self, BankSpec, Choice, RunLabel};
use crate::figures::{self, EpisodeFigure, HeatMap, LearningCurve, OutcomeBars};
use crate::paper;
use brooks::trace::TraceLine;
use brooks_worlds::arena::ArenaKind;
use brooks_worlds::battery::{run_battery_with_progress, BatteryConfig, BatteryReport, EpisodeResult, TraceMode};
use brooks_worlds::outcome::{self, Label};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

/// `K/N`: shard K (0-based) of N.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

impl FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (k, n) = s
            .split_once('/')
            .ok_or_else(|| format!("shard '{s}': expected K/N, e.g. 0/4"))?;
        let (index, count): (u64, u64) = (
            k.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': K is not a number"))?,
            n.trim()
                .parse()
                .map_err(|_| format!("shard '{s}': N is not a number"))?,
        );
        if count == 0 || index >= count {
            return Err(format!("shard '{s}': need 0 ≤ K < N"));
        }
        Ok(Self { index, count })
    }
}

#[derive(clap::Args)]
pub struct ReproduceArgs {
    /// Output folder: results.md, results.json, figures/, traces/.
    #[arg(long, default_value = "reproduce")]
    out: PathBuf,
    /// Seed of the whole reproduction; battery b, episode k runs with seed child b/"episode"/k.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Scale every battery's episode count (0.1 for a quick run).
    #[arg(long, default_value_t = 1.0)]
    episodes_scale: f64,
    /// Policy file of the SEN (default: models/sen-default.safetensors).
    #[arg(long)]
    policy: Option<PathBuf>,
    /// Fly a non-learned arbiter instead of the SEN (rule, oracle, priority, fixed:…, random).
    #[arg(long, conflicts_with = "policy")]
    arbiter: Option<crate::bat::ArbiterSpec>,
    /// Echo bank: procedural (embedded), measured:DIR or layout:DIR.
    #[arg(long, default_value = "procedural")]
    bank: BankSpec,
    #[arg(long, default_value_t = 1)]
    bank_seed: u64,
    /// Run only shard K of N and write a partial result (combine with `brooks merge`).
    #[arg(long)]
    shard: Option<Shard>,
    /// Only these batteries (comma-separated names).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// Trace every episode (default: the first few of each battery).
    #[arg(long)]
    trace_all: bool,
    /// Episodes traced per battery without --trace-all.
    #[arg(long, default_value_t = 3)]
    trace_episodes: u64,
    /// A training log (metrics.jsonl) for the learning-curve figure.
    #[arg(long)]
    training_log: Option<PathBuf>,
    /// Print one JSON object as the last line of stdout.
    #[arg(long)]
    json: bool,
    /// No progress bars.
    #[arg(long)]
    quiet: bool,
}

/// What a run (or a shard of it) records, before any summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Partial {
    pub seed: u64,
    pub episodes_scale: f64,
    pub policy: String,
    pub policy_hash: Option<String>,
    pub bank: String,
    pub shard: Shard,
    pub batteries: Vec<BatteryRun>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BatteryRun {
    pub name: String,
    pub report: BatteryReport,
    /// JSON Lines of the traced episodes.
    pub traces: String,
    pub seconds: f64,
}

fn battery_seed(seed: u64, name: &str) -> u64 {
    brooks::SeedTree::new(seed).child("reproduce").child(name).value()
}

pub fn run(args: &ReproduceArgs) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    let policy_path = args.policy.clone().unwrap_or_else(bat::default_policy);
    let (choice, policy, policy_hash) = match &args.arbiter {
        Some(a) => (Choice::Rule(a.clone()), format!("(arbiter {a})"), None),
        None => (
            Choice::Policy(bat::load_sen(&policy_path)?),
            policy_path.display().to_string(),
            bat::policy_hash(&policy_path),
        ),
    };
    let bank = args.bank.open(args.bank_seed)?;
    let shard = args.shard.unwrap_or(Shard { index: 0, count: 1 });
    let multi = MultiProgress::new();
    let mut batteries = Vec::new();
    for (name, text) in bat::EXPERIMENTS {
        if !args.only.is_empty() && !args.only.iter().any(|o| o == name) {
            continue;
        }
        let spec = bat::parse_experiment(text, &format!("specs/experiments/{name}.toml"))?;
        let episodes = ((spec.run.episodes as f64 * args.episodes_scale).round() as u64).max(1);
        let mut config = BatteryConfig::new(episodes, battery_seed(args.seed, name));
        config.shard = (shard.index, shard.count);
        config.trace = if args.trace_all {
            TraceMode::All
        } else {
            TraceMode::First(args.trace_episodes)
        };
        config.trace_percepts = name == "box-maze";
        config.label = RunLabel {
            experiment: name.to_string(),
            spec: text.to_string(),
            arbiter: choice.to_string(),
            policy: args.arbiter.is_none().then(|| policy_path.display().to_string()),
            policy_hash: policy_hash.clone(),
            bank: args.bank.to_string(),
            bank_seed: args.bank_seed,
        }
        .to_label();
        let bar = if args.quiet {
            ProgressBar::hidden()
        } else {
            let bar = multi.add(ProgressBar::new(episodes.div_ceil(shard.count)));
            bar.set_style(
                ProgressStyle::with_template("{prefix:>15} [{bar:30}] {pos}/{len} episodes · {per_sec} · {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_prefix(name);
            bar
        };
        let t0 = Instant::now();
        let report = run_battery_with_progress(&spec, bank.clone(), || bat::agent(choice.build()), &config, &|n| {
            bar.set_position(n)
        })?;
        bar.finish();
        let traces = String::from_utf8_lossy(&report.traces).into_owned();
        batteries.push(BatteryRun {
            name: name.to_string(),
            report,
            traces,
            seconds: t0.elapsed().as_secs_f64(),
        });
    }
    let partial = Partial {
        seed: args.seed,
        episodes_scale: args.episodes_scale,
        policy,
        policy_hash,
        bank: args.bank.to_string(),
        shard,
        batteries,
    };
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    if shard.count > 1 {
        let path = args
            .out
            .join(format!("partial-{}-of-{}.json", shard.index, shard.count));
        std::fs::write(&path, serde_json::to_vec(&partial)?).map_err(|e| format!("{}: {e}", path.display()))?;
        println!(
            "shard {}/{} written to {}; combine all shards with `brooks merge DIR… --out DIR`",
            shard.index,
            shard.count,
            path.display()
        );
        return Ok(());
    }
    let summary = write_results(
        &partial,
        &args.out,
        args.training_log.as_deref(),
        started.elapsed().as_secs_f64(),
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct MergeArgs {
    /// Folders holding partial-K-of-N.json files.
    #[arg(required = true)]
    dirs: Vec<PathBuf>,
    #[arg(long)]
    out: PathBuf,
    #[arg(long)]
    training_log: Option<PathBuf>,
    #[arg(long)]
    json: bool,
}

/// `brooks merge DIR… --out DIR`.
pub fn merge(args: &MergeArgs) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    let mut parts: Vec<Partial> = Vec::new();
    for dir in &args.dirs {
        let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        let mut paths: Vec<PathBuf> = entries.filter_map(|e| e.ok()).map(|e| e.path()).collect();
        paths.sort();
        for path in paths.into_iter().filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("partial-"))
        }) {
            let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
            parts.push(serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", path.display()))?);
        }
    }
    let merged = merge_partials(parts)?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let summary = write_results(
        &merged,
        &args.out,
        args.training_log.as_deref(),
        started.elapsed().as_secs_f64(),
    )?;
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    }
    Ok(())
}

/// Combine the shards of one reproduction.
pub fn merge_partials(mut parts: Vec<Partial>) -> Result<Partial, String> {
    parts.sort_by_key(|p| p.shard.index);
    let first = parts.first().cloned().ok_or("no partial-K-of-N.json found")?;
    for p in &parts {
        if p.seed != first.seed
            || p.episodes_scale != first.episodes_scale
            || p.policy_hash != first.policy_hash
            || p.bank != first.bank
        {
            return Err(format!(
                "shard {}/{} was run with other settings (seed, scale, policy or bank) than shard {}/{}",
                p.shard.index, p.shard.count, first.shard.index, first.shard.count
            ));
        }
    }
    let mut batteries = Vec::new();
    for b in &first.batteries {
        let runs: Vec<&BatteryRun> = parts
            .iter()
            .filter_map(|p| p.batteries.iter().find(|x| x.name == b.name))
            .collect();
        if runs.len() != parts.len() {
            return Err(format!("battery {} is missing from some shards", b.name));
        }
        let report = BatteryReport::merge(runs.iter().map(|r| r.report.clone()).collect())?;
        let traces = runs.iter().map(|r| r.traces.as_str()).collect::<String>();
        let seconds = runs.iter().map(|r| r.seconds).fold(0.0, f64::max);
        batteries.push(BatteryRun {
            name: b.name.clone(),
            report,
            traces,
            seconds,
        });
    }
    Ok(Partial {
        shard: Shard { index: 0, count: 1 },
        batteries,
        ..first
    })
}

/// Fraction of steps the approach loop (index 1) drove in the first 100 and the last 20 steps
/// of successful episodes.
fn approach_fractions(episodes: &[EpisodeResult]) -> (f64, f64) {
    let (mut first, mut first_n, mut last, mut last_n) = (0usize, 0usize, 0usize, 0usize);
    for e in episodes.iter().filter(|e| e.outcome.label == Label::Success) {
        let s = &e.selections;
        first += s.iter().take(100).filter(|x| **x == 1).count();
        first_n += s.len().min(100);
        last += s.iter().rev().take(20).filter(|x| **x == 1).count();
        last_n += s.len().min(20);
    }
    (first as f64 / first_n.max(1) as f64, last as f64 / last_n.max(1) as f64)
}

const RATE_KEYS: [&str; 8] = [
    "success",
    "relaxed_success",
    "collision",
    "collision_accidental",
    "collision_intentional",
    "miss",
    "bail",
    "wrong_way",
];

/// Write results.json, results.md, figures and traces; return the `--json` summary.
fn write_results(
    partial: &Partial,
    out: &Path,
    training_log: Option<&Path>,
    seconds: f64,
) -> Result<Value, Box<dyn Error>> {
    let figures_dir = out.join("figures");
    let traces_dir = out.join("traces");
    std::fs::create_dir_all(&figures_dir)?;
    std::fs::create_dir_all(&traces_dir)?;
    let mut batteries = serde_json::Map::new();
    let mut summary = serde_json::Map::new();
    let mut md = String::new();
    let _ = writeln!(md, "# Reproduction of Nguyen & Vanderelst (SSCI 2022)\n");
    let _ = writeln!(
        md,
        "Seed {}, episode scale {}, policy `{}` ({}), bank `{}`.\n",
        partial.seed,
        partial.episodes_scale,
        partial.policy,
        partial.policy_hash.as_deref().unwrap_or("no hash"),
        partial.bank
    );
    let _ = writeln!(md, "Rates in percent. `strict` counts as the test script does (success = food contact within 45°). `as reported` counts as, by our reading, the paper's notebook does: its result files were amended by hand, setting to success a list of \"unregistered successes\" (26 of the box maze's 1000 episodes, 48 of the donut's), which we read as the episodes the environment had rewarded (a food contact within its capture cone: 80° in the training env, 45° in the Monte Carlo one) but the script had not counted; `relaxed_success` is that count (README, \"How success is counted\"). `paper` is the paper's figure (REFERENCE_MODEL §7), and `Δ` is as reported − paper.\n");
    let (mut box_first, mut box_last) = (0.0, 0.0);
    for run in &partial.batteries {
        let r = &run.report;
        let rates = r.rates();
        let reported = outcome::reported_rates(&r.outcomes());
        let paper_rates = paper::rates(&run.name);
        let (first, last) = approach_fractions(&r.episodes);
        if run.name == "box-maze" {
            (box_first, box_last) = (first, last);
        }
        let mut rates_json = serde_json::Map::new();
        let mut reported_json = serde_json::Map::new();
        let mut paper_json = serde_json::Map::new();
        let mut diff_json = serde_json::Map::new();
        let _ = writeln!(
            md,
            "## {}\n\n{} episodes ({} attempts), {:.1} s ({:.1} episodes/s).\n",
            run.name,
            r.episodes.len(),
            r.attempts,
            run.seconds,
            r.episodes.len() as f64 / run.seconds.max(1e-9)
        );
        let _ = writeln!(
            md,
            "| outcome | Brooks, strict | Brooks, as reported | paper | Δ |\n| --- | ---: | ---: | ---: | ---: |"
        );
        let cell = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{:.1}", 100.0 * v));
        for key in RATE_KEYS {
            let ours = rates.get(key).copied().unwrap_or(0.0);
            rates_json.insert(key.into(), json!(ours));
            let as_reported = reported.get(key).copied();
            if let Some(v) = as_reported {
                reported_json.insert(key.into(), json!(v));
            }
            let theirs = paper_rates.as_ref().and_then(|p| p.get(key).copied());
            let diff = theirs.zip(as_reported).map(|(t, v)| v - t);
            if let (Some(t), Some(d)) = (theirs, diff) {
                paper_json.insert(key.into(), json!(t));
                diff_json.insert(key.into(), json!(d));
            }
            let _ = writeln!(
                md,
                "| {key} | {:.1} | {} | {} | {} |",
                100.0 * ours,
                cell(as_reported),
                cell(theirs),
                diff.map_or("–".into(), |d| format!("{:+.1}", 100.0 * d))
            );
        }
        let _ = writeln!(md, "\nApproach loop driving: {:.1} % of the first 100 steps, {:.1} % of the last 20 steps of successful episodes.\n", 100.0 * first, 100.0 * last);
        batteries.insert(
            run.name.clone(),
            json!({
                "episodes": r.episodes.len(),
                "attempts": r.attempts,
                "rates": rates_json,
                "as_reported": reported_json,
                "paper": paper_json,
                "difference": diff_json,
                "approach_first_100": first,
                "approach_last_20": last,
                "seconds": run.seconds,
                "episodes_per_s": r.episodes.len() as f64 / run.seconds.max(1e-9),
            }),
        );
        summary.insert(
            run.name.clone(),
            json!({
                "rates": batteries[&run.name]["rates"],
                "as_reported": batteries[&run.name]["as_reported"],
                "paper": batteries[&run.name]["paper"],
            }),
        );
        std::fs::write(traces_dir.join(format!("{}.jsonl", run.name)), &run.traces)?;
        // Outcome bars (Figs. 7, 9, 10): counted as the paper counts, beside the paper's; the
        // strict success alone, for which the paper gives no figure.
        let categories = ["success", "collision", "miss", "bail", "wrong_way"];
        let bars = OutcomeBars {
            title: format!("{}: outcomes of {} episodes, as reported", run.name, r.episodes.len()),
            categories: std::iter::once("strict success".to_string())
                .chain(categories.iter().map(|c| c.replace('_', " ")))
                .collect(),
            ours: std::iter::once(rates.get("success").copied().unwrap_or(0.0))
                .chain(categories.iter().map(|c| reported.get(c).copied().unwrap_or(0.0)))
                .collect(),
            paper: std::iter::once(None)
                .chain(
                    categories
                        .iter()
                        .map(|c| paper_rates.as_ref().and_then(|p| p.get(c).copied())),
                )
                .collect(),
        };
        figures::outcome_bars(&figures_dir.join(format!("outcomes-{}", run.name)), &bars)?;
        if run.name == "heat-map" {
            heat_maps(&figures_dir, &r.episodes)?;
        }
        if run.name == "box-maze" {
            example_episode(&figures_dir, &run.traces, &r.episodes)?;
        }
    }
    let _ = writeln!(md, "## Approach-loop activation (box maze)\n\n| window | Brooks | paper |\n| --- | ---: | ---: |\n| first 100 steps | {:.1} % | {:.0} % |\n| last 20 steps of successes | {:.1} % | {:.0} % |\n", 100.0 * box_first, 100.0 * paper::APPROACH_FIRST_100, 100.0 * box_last, 100.0 * paper::APPROACH_LAST_20);
    if let Some(log) = training_log {
        learning_curve(&figures_dir, log)?;
        let _ = writeln!(
            md,
            "Learning curve from `{}`: `figures/learning-curve.png`.\n",
            log.display()
        );
    }
    let results = json!({
        "seed": partial.seed,
        "episodes_scale": partial.episodes_scale,
        "policy": partial.policy,
        "policy_hash": partial.policy_hash,
        "bank": partial.bank,
        "batteries": batteries,
        "approach_first_100": box_first,
        "approach_last_20": box_last,
        "paper": { "approach_first_100": paper::APPROACH_FIRST_100, "approach_last_20": paper::APPROACH_LAST_20 },
        "seconds": seconds,
    });
    std::fs::write(out.join("results.json"), serde_json::to_vec_pretty(&results)?)?;
    std::fs::write(out.join("results.md"), md)?;
    println!(
        "results written to {} (results.md, results.json, figures/, traces/) in {:.1} s",
        out.display(),
        seconds
    );
    Ok(
        json!({ "batteries": summary, "approach_first_100": box_first, "approach_last_20": box_last, "seconds": seconds }),
    )
}

/// Fig. 8: where each loop drove, and where the SEN was confident (|Q_ap − Q_av| > 0.5).
fn heat_maps(dir: &Path, episodes: &[EpisodeResult]) -> Result<(), Box<dyn Error>> {
    let (lo, hi, cell) = (-7.5f64, 7.5f64, 0.25f64);
    let n = ((hi - lo) / cell).round() as usize;
    let mut steps = vec![vec![0u32; n]; n];
    let mut approach = vec![vec![0u32; n]; n];
    let mut confident = vec![vec![0u32; n]; n];
    for e in episodes {
        for (t, sample) in e.track.iter().enumerate() {
            let (ix, iy) = (
                ((sample.pose.x_m - lo) / cell).floor(),
                ((sample.pose.y_m - lo) / cell).floor(),
            );
            if ix < 0.0 || iy < 0.0 || ix >= n as f64 || iy >= n as f64 {
                continue;
            }
            let (ix, iy) = (ix as usize, iy as usize);
            steps[iy][ix] += 1;
            if e.selections.get(t) == Some(&1) {
                approach[iy][ix] += 1;
            }
            if e.scores.get(t).is_some_and(|q| (q[1] - q[0]).abs() > 0.5) {
                confident[iy][ix] += 1;
            }
        }
    }
    let fraction = |counts: &Vec<Vec<u32>>| -> Vec<Vec<Option<f64>>> {
        counts
            .iter()
            .zip(&steps)
            .map(|(row, total)| {
                row.iter()
                    .zip(total)
                    .map(|(c, t)| (*t > 0).then(|| *c as f64 / *t as f64))
                    .collect()
            })
            .collect()
    };
    let plants: Vec<(f64, f64)> = ArenaKind::Box.plants().iter().map(|p| (p.x_m, p.y_m)).collect();
    let marks = vec![(0.0, -5.5, "start".to_string()), (6.0, 1.0, "food".to_string())];
    for (stem, title, values, label) in [
        (
            "heat-map-approach",
            "Where the approach loop drove (fraction of steps)",
            fraction(&approach),
            "approach",
        ),
        (
            "heat-map-confident",
            "Where |Q_approach − Q_avoid| > 0.5 (fraction of steps)",
            fraction(&confident),
            "confident",
        ),
    ] {
        figures::heat_map(
            &dir.join(stem),
            &HeatMap {
                title: format!("{title}, {} successful episodes", episodes.len()),
                x_range_m: (lo, hi),
                y_range_m: (lo, hi),
                cell_m: cell,
                values,
                value_range: (0.0, 1.0),
                colour_label: label.to_string(),
                plants: plants.clone(),
                marks: marks.clone(),
            },
        )?;
    }
    Ok(())
}

/// Fig. 5: the echoes and Q_ap − Q_av of a successful box-maze episode, from its trace.
fn example_episode(dir: &Path, traces: &str, episodes: &[EpisodeResult]) -> Result<(), Box<dyn Error>> {
    let successes: Vec<u64> = episodes
        .iter()
        .filter(|e| e.outcome.label == Label::Success)
        .map(|e| e.index)
        .collect();
    let mut current: Option<u64> = None;
    let mut chosen: Option<u64> = None;
    let mut figure = EpisodeFigure {
        title: String::new(),
        left: Vec::new(),
        right: Vec::new(),
        q_difference: Vec::new(),
        approach: Vec::new(),
    };
    for line in traces.lines() {
        let Ok(parsed) = serde_json::from_str::<TraceLine>(line) else {
            continue;
        };
        match parsed {
            TraceLine::Episode(h) => {
                current = Some(h.episode);
                if chosen.is_none() && (successes.contains(&h.episode) || successes.is_empty()) {
                    chosen = Some(h.episode);
                }
            }
            TraceLine::Step(step) if current.is_some() && current == chosen => {
                let bins = |ear: &str| -> Vec<f64> {
                    step.get("percept")
                        .and_then(|p| p.get(ear))
                        .and_then(Value::as_array)
                        .map(|a| a.iter().filter_map(Value::as_f64).collect())
                        .unwrap_or_default()
                };
                figure.left.push(bins("left"));
                figure.right.push(bins("right"));
                let scores: Vec<f64> = step["decision"]["reasons"]["scores"]
                    .as_array()
                    .map(|a| a.iter().filter_map(Value::as_f64).collect())
                    .unwrap_or_default();
                figure
                    .q_difference
                    .push((scores.len() == 2).then(|| scores[1] - scores[0]));
                figure
                    .approach
                    .push(step["decision"]["choice"]["select"].as_u64() == Some(1));
            }
            TraceLine::End(_) if current.is_some() && current == chosen && !figure.left.is_empty() => break,
            _ => {}
        }
    }
    if let Some(k) = chosen {
        figure.title = format!("box maze, episode {k}: echoes and Q_approach − Q_avoid");
        figures::episode(&dir.join("episode-box-maze"), &figure)?;
    }
    Ok(())
}

/// The learning curve of a training log beside the paper's anchors.
fn learning_curve(dir: &Path, log: &Path) -> Result<(), Box<dyn Error>> {
    let text = std::fs::read_to_string(log).map_err(|e| format!("{}: {e}", log.display()))?;
    let mut curve = LearningCurve {
        title: "Greedy average return over 10 episodes".into(),
        iterations: Vec::new(),
        average_return: Vec::new(),
        phase_starts: Vec::new(),
        paper: paper::LEARNING_CURVE.to_vec(),
    };
    let mut phase = String::new();
    for line in text.lines() {
        let Ok(v) = serde_json::from_str::<Value>(line) else {
            continue;
        };
        let (Some(i), Some(r)) = (v["iteration"].as_u64(), v["average_return"].as_f64()) else {
            continue;
        };
        let p = v["phase"].as_str().unwrap_or_default().to_string();
        if p != phase {
            curve.phase_starts.push((i.saturating_sub(10_000), p.clone()));
            phase = p;
        }
        curve.iterations.push(i);
        curve.average_return.push(r);
    }
    figures::learning_curve(&dir.join("learning-curve"), &curve)?;
    Ok(())
}

/// Rates of a report keyed as the `--json` lines key them (shared with `brooks compare`).
pub fn rate_map(report: &BatteryReport) -> BTreeMap<String, f64> {
    let rates = outcome::rates(&report.outcomes());
    RATE_KEYS
        .iter()
        .map(|k| (k.to_string(), rates.get(k).copied().unwrap_or(0.0)))
        .collect()
}
