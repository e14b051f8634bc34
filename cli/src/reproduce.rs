//! `brooks reproduce`: the paper's Results section from one command (docs/reference-model.md §5.8,
//! §7) — every battery with the SEN, on all cores, deterministically; results with the
//! paper's numbers beside ours; figures; traces. `--shard K/N` runs a part, `brooks merge`
//! combines parts into what a single run writes.

use crate::figures::{self, EpisodeFigure, HeatMap, LearningCurve, OutcomeBars};
use brooks::battery::{EpisodeResult, TraceMode};
use brooks::trace::TraceLine;
use brooks_bat::battery::ForagingReport;
use brooks_bat::reproduce::{self, BatteryResults, Partial, Reproduction, Shard};
use brooks_bat::{experiments, ArbiterChoice, BankSpec, Bat, PolicySource};
use brooks_worlds::outcome::{ForagingEpisode, Label};
use brooks_worlds::task::Placement;
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use serde_json::{json, Value};
use std::error::Error;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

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
    /// Fly another arbiter instead of the SEN, by registered name (rule, oracle, priority,
    /// fixed:LOOP, random).
    #[arg(long, conflicts_with = "policy")]
    arbiter: Option<String>,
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

pub fn run(args: &ReproduceArgs) -> Result<(), Box<dyn Error>> {
    let started = Instant::now();
    let bat = Bat::reference()?;
    let policy = args.policy.clone().map(PolicySource::File);
    let choice = ArbiterChoice::new(
        &bat.arbiters,
        Some(args.arbiter.as_deref().unwrap_or("sen")),
        policy.as_ref(),
    )?;
    let bank = args.bank.open(&bat.catalog.classes, args.bank_seed)?;
    let shard = args.shard.unwrap_or(Shard::WHOLE);
    let reproduction = Reproduction {
        seed: args.seed,
        episodes_scale: args.episodes_scale,
        bank: args.bank.clone(),
        bank_seed: args.bank_seed,
        shard,
        only: args.only.clone(),
        trace: if args.trace_all {
            TraceMode::All
        } else {
            TraceMode::First(args.trace_episodes)
        },
    };
    let multi = MultiProgress::new();
    let quiet = args.quiet;
    let mut bars = Vec::new();
    let partial = reproduction.run(&bat, bank, &choice, &mut |name, episodes| {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            let bar = multi.add(ProgressBar::new(episodes));
            bar.set_style(
                ProgressStyle::with_template("{prefix:>15} [{bar:30}] {pos}/{len} episodes · {per_sec} · {elapsed}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_prefix(name.to_string());
            bar
        };
        bars.push(bar.clone());
        Box::new(move |n| bar.set_position(n))
    })?;
    bars.iter().for_each(ProgressBar::finish);
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    if shard.count > 1 {
        let path = args
            .out
            .join(format!("partial-{}-of-{}.json", shard.index, shard.count));
        std::fs::write(&path, serde_json::to_vec(&partial)?).map_err(|e| format!("{}: {e}", path.display()))?;
        println!(
            "shard {shard} written to {}; combine all shards with `brooks merge DIR… --out DIR`",
            path.display()
        );
        return Ok(());
    }
    let summary = write_results(
        &bat,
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
    let merged = reproduce::merge(parts)?;
    std::fs::create_dir_all(&args.out).map_err(|e| format!("{}: {e}", args.out.display()))?;
    let summary = write_results(
        &Bat::reference()?,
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

/// Percent, or a dash where there is no figure.
fn percent(v: Option<f64>) -> String {
    v.map_or("–".to_string(), |v| format!("{:.1}", 100.0 * v))
}

/// A loop-share table as "name x %, …".
fn shares(shares: &std::collections::BTreeMap<String, f64>) -> String {
    let parts: Vec<String> = shares
        .iter()
        .map(|(name, v)| format!("{name} {:.1} %", 100.0 * v))
        .collect();
    parts.join(", ")
}

/// Write results.json, results.md, figures and traces; return the `--json` summary.
fn write_results(
    bat: &Bat,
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
    let _ = writeln!(md, "Rates in percent. `strict` counts as the test script does (success = food contact within 45°). `as reported` counts as, by our reading, the paper's notebook does: its result files were amended by hand, setting to success a list of \"unregistered successes\" (26 of the box maze's 1000 episodes, 48 of the donut's), which we read as the episodes the environment had rewarded (a food contact within its capture cone: 80° in the training env, 45° in the Monte Carlo one) but the script had not counted; `relaxed_success` is that count (docs/outcomes.md). `paper` is the paper's figure (the `[paper]` table of each experiment's spec), and `Δ` is as reported − paper.\n");
    let mut box_maze: Option<BatteryResults> = None;
    for run in &partial.batteries {
        let r = &run.report;
        let results = run.results();
        let _ = writeln!(
            md,
            "## {}\n\n{} episodes ({} attempts), {:.1} s ({:.1} episodes/s).\n",
            run.name, results.episodes, results.attempts, results.seconds, results.episodes_per_s
        );
        let _ = writeln!(
            md,
            "| outcome | Brooks, strict | Brooks, as reported | paper | Δ |\n| --- | ---: | ---: | ---: | ---: |"
        );
        for (key, ours) in results.rates.entries() {
            let _ = writeln!(
                md,
                "| {key} | {:.1} | {} | {} | {} |",
                100.0 * ours,
                percent(results.as_reported.get(key)),
                percent(results.paper.get(key).copied()),
                results
                    .difference
                    .get(key)
                    .map_or("–".into(), |d| format!("{:+.1}", 100.0 * d))
            );
        }
        let _ = writeln!(
            md,
            "\nLoops driving in the first 100 steps of successful episodes: {}; in the last 20: {}.\n",
            shares(&results.loop_share_first_100),
            shares(&results.loop_share_last_20)
        );
        let value = serde_json::to_value(&results)?;
        summary.insert(
            run.name.clone(),
            json!({ "rates": value["rates"], "as_reported": value["as_reported"], "paper": value["paper"] }),
        );
        batteries.insert(run.name.clone(), value);
        std::fs::write(traces_dir.join(format!("{}.jsonl", run.name)), &run.traces)?;
        // Outcome bars (Figs. 7, 9, 10): counted as the paper counts, beside the paper's; the
        // strict success alone, for which the paper gives no figure.
        let categories = ["success", "collision", "miss", "bail", "wrong_way"];
        let bars = OutcomeBars {
            title: format!("{}: outcomes of {} episodes, as reported", run.name, r.episodes.len()),
            categories: std::iter::once("strict success".to_string())
                .chain(categories.iter().map(|c| c.replace('_', " ")))
                .collect(),
            ours: std::iter::once(results.rates.success)
                .chain(categories.iter().map(|c| results.as_reported.get(c).unwrap_or(0.0)))
                .collect(),
            paper: std::iter::once(None)
                .chain(categories.iter().map(|c| results.paper.get(*c).copied()))
                .collect(),
        };
        figures::outcome_bars(&figures_dir.join(format!("outcomes-{}", run.name)), &bars)?;
        if run.name == "heat-map" {
            heat_maps(&figures_dir, r, bat)?;
        }
        if run.name == "box-maze" {
            example_episode(&figures_dir, &run.traces, &r.episodes)?;
            box_maze = Some(results);
        }
    }
    if let Some(b) = &box_maze {
        let _ = writeln!(md, "## Loop activation (box maze)\n\n| window | Brooks | paper |\n| --- | --- | --- |\n| first 100 steps | {} | {} |\n| last 20 steps of successes | {} | {} |\n", shares(&b.loop_share_first_100), shares(&b.paper_loop_share_first_100), shares(&b.loop_share_last_20), shares(&b.paper_loop_share_last_20));
    }
    if let Some(log) = training_log {
        learning_curve(&figures_dir, log)?;
        let _ = writeln!(
            md,
            "Learning curve from `{}`: `figures/learning-curve.png`.\n",
            log.display()
        );
    }
    let (first, last) = box_maze
        .map(|b| (b.loop_share_first_100, b.loop_share_last_20))
        .unwrap_or_default();
    let results = json!({
        "seed": partial.seed,
        "episodes_scale": partial.episodes_scale,
        "policy": partial.policy,
        "policy_hash": partial.policy_hash,
        "bank": partial.bank,
        "batteries": batteries,
        "loop_share_first_100": first,
        "loop_share_last_20": last,
        "seconds": seconds,
    });
    std::fs::write(out.join("results.json"), serde_json::to_vec_pretty(&results)?)?;
    std::fs::write(out.join("results.md"), md)?;
    println!(
        "results written to {} (results.md, results.json, figures/, traces/) in {:.1} s",
        out.display(),
        seconds
    );
    Ok(json!({ "batteries": summary, "loop_share_first_100": first, "loop_share_last_20": last, "seconds": seconds }))
}

/// The index of the approach loop among a run's loops (the paper's figures are about it).
fn approach_index(loops: &[String]) -> Option<usize> {
    loops.iter().position(|l| l == "approach")
}

/// A heat map's cells: a fraction per cell, `None` where the bat never was.
type Fractions = Vec<Vec<Option<f64>>>;

/// Fig. 8: where each loop drove (the paper shows the approach loop), and where the SEN was
/// confident (|Q_approach − Q_avoid| > 0.5).
fn heat_maps(dir: &Path, report: &ForagingReport, bat: &Bat) -> Result<(), Box<dyn Error>> {
    let episodes = &report.episodes;
    let approach_loop = approach_index(&report.loops);
    let avoid_loop = report.loops.iter().position(|l| l == "avoid");
    let (lo, hi, cell) = (-7.5f64, 7.5f64, 0.25f64);
    let n = ((hi - lo) / cell).round() as usize;
    let grid = || vec![vec![0u32; n]; n];
    let mut steps = grid();
    let mut drove: Vec<Vec<Vec<u32>>> = report.loops.iter().map(|_| grid()).collect();
    let mut confident = grid();
    for e in episodes {
        for (t, sample) in e.outcome.track.iter().enumerate() {
            let (ix, iy) = (
                ((sample.pose.x_m() - lo) / cell).floor(),
                ((sample.pose.y_m() - lo) / cell).floor(),
            );
            if ix < 0.0 || iy < 0.0 || ix >= n as f64 || iy >= n as f64 {
                continue;
            }
            let (ix, iy) = (ix as usize, iy as usize);
            steps[iy][ix] += 1;
            if let Some(counts) = e.selections.get(t).and_then(|&l| drove.get_mut(usize::from(l))) {
                counts[iy][ix] += 1;
            }
            let confident_here = e.scores_at(t).zip(approach_loop.zip(avoid_loop)).is_some_and(
                |(q, (ap, av))| matches!((q.get(ap), q.get(av)), (Some(a), Some(b)) if (a - b).abs() > 0.5),
            );
            if confident_here {
                confident[iy][ix] += 1;
            }
        }
    }
    let fraction = |counts: &Vec<Vec<u32>>| -> Fractions {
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
    let spec = experiments::embedded("heat-map")?;
    let world = bat.world_of(&spec)?;
    let plants: Vec<(f64, f64)> = world
        .arena
        .objects
        .iter()
        .map(|p| (p.position.x, p.position.y))
        .collect();
    // The start and the food where the heat-map experiment puts them.
    let start = spec.run.start.nominal();
    let mut marks = vec![(start.position.x, start.position.y, "start".to_string())];
    if let Some(Placement::Fixed([x, y])) = spec.task.target.as_ref().map(|t| &t.placement) {
        marks.push((*x, *y, "food".to_string()));
    }
    // (file stem, title, fractions, colour-bar label)
    let mut maps: Vec<(String, String, Fractions, String)> = report
        .loops
        .iter()
        .zip(&drove)
        .map(|(name, counts)| {
            (
                format!("heat-map-{name}"),
                format!("Where the {name} loop drove (fraction of steps)"),
                fraction(counts),
                name.clone(),
            )
        })
        .collect();
    if approach_loop.is_some() && avoid_loop.is_some() {
        maps.push((
            "heat-map-confident".into(),
            "Where |Q_approach − Q_avoid| > 0.5 (fraction of steps)".into(),
            fraction(&confident),
            "confident".into(),
        ));
    }
    for (stem, title, values, label) in maps {
        figures::heat_map(
            &dir.join(stem),
            &HeatMap {
                title: format!("{title}, {} successful episodes", episodes.len()),
                x_range_m: (lo, hi),
                y_range_m: (lo, hi),
                cell_m: cell,
                values,
                value_range: (0.0, 1.0),
                colour_label: label,
                plants: plants.clone(),
                marks: marks.clone(),
            },
        )?;
    }
    Ok(())
}

/// Fig. 5: the echoes and Q_ap − Q_av of a successful box-maze episode, from its trace.
fn example_episode(
    dir: &Path,
    traces: &str,
    episodes: &[EpisodeResult<ForagingEpisode>],
) -> Result<(), Box<dyn Error>> {
    let successes: Vec<u64> = episodes
        .iter()
        .filter(|e| e.outcome.outcome.label == Label::Success)
        .map(|e| e.index)
        .collect();
    let mut current: Option<u64> = None;
    let mut chosen: Option<u64> = None;
    let mut approach_loop = None;
    let mut avoid_loop = None;
    let mut figure = EpisodeFigure {
        title: String::new(),
        left: Vec::new(),
        right: Vec::new(),
        q_difference: Vec::new(),
        loops: Vec::new(),
        driver: Vec::new(),
    };
    for line in traces.lines() {
        let Ok(parsed) = serde_json::from_str::<TraceLine>(line) else {
            continue;
        };
        match parsed {
            TraceLine::Episode(h) => {
                current = Some(h.episode);
                approach_loop = approach_index(&h.loops);
                avoid_loop = h.loops.iter().position(|l| l == "avoid");
                if chosen.is_none() && (successes.contains(&h.episode) || successes.is_empty()) {
                    chosen = Some(h.episode);
                    figure.loops = h.loops.clone();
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
                let q = |i: Option<usize>| i.and_then(|i| scores.get(i).copied());
                figure
                    .q_difference
                    .push(q(approach_loop).zip(q(avoid_loop)).map(|(a, b)| a - b));
                figure.driver.push(
                    step["decision"]["choice"]["select"]
                        .as_u64()
                        .and_then(|l| usize::try_from(l).ok()),
                );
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
        paper: brooks_bat::experiments::training_schedule()?
            .paper
            .map(|p| p.learning_curve)
            .unwrap_or_default(),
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
