//! Batteries: many episodes of one experiment, on all cores, deterministically, labelled by
//! the experiment's protocol (docs/reference-model.md §5.8).
//!
//! Episode `k` of a battery runs with seed node `root.child("episode").index(k)`, whatever
//! the thread that runs it, so results do not depend on the number of threads. Protocols that
//! discard episodes (the Monte Carlo re-draws time-outs; the heat map keeps successes) keep
//! the first `episodes` acceptable attempts in index order.

use crate::cochlea::Cochlea;
use crate::echo_vr::{EchoInfo, EchoVr};
use crate::experiment::ExperimentSpec;
use crate::outcome::{self, Ending, Outcome, Rates, TrackSample};
use brooks::trace::{EpisodeEnd, StepRecord, TraceError};
use brooks::{
    run_episode, Agent, Arbiter, AssemblyError, BinauralEnvelope, Choice, CueExtractor, EpisodeError, Event,
    JsonlTrace, SeedTree, TraceSink,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BatteryError {
    #[error("cannot assemble the agent: {0}")]
    Assembly(#[from] AssemblyError),
    #[error("episode {index}: {source}")]
    Episode { index: u64, source: EpisodeError },
    #[error("only {kept} of {wanted} acceptable episodes after {attempts} attempts")]
    TooFewAcceptable { kept: u64, wanted: u64, attempts: u64 },
}

/// Which episodes keep their full JSON Lines trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TraceMode {
    None,
    /// The first `n` kept episodes.
    First(u64),
    All,
}

#[derive(Clone, Debug)]
pub struct BatteryConfig {
    pub episodes: u64,
    pub seed: u64,
    pub trace: TraceMode,
    /// Percepts in the traces (for echo figures).
    pub trace_percepts: bool,
    /// Give up when fewer than `episodes` are acceptable after this many attempts per episode.
    pub max_attempts_per_episode: u64,
    /// Run only the attempts `k` with `k % shards == shard` (cluster sharding; 0/1 = all).
    pub shard: (u64, u64),
    /// The label written into each traced episode's header (default: the experiment's
    /// name); tools that replay traces put there what they need to rebuild the run.
    pub label: String,
}

impl BatteryConfig {
    pub fn new(episodes: u64, seed: u64) -> Self {
        Self {
            episodes,
            seed,
            trace: TraceMode::None,
            trace_percepts: false,
            max_attempts_per_episode: 20,
            shard: (0, 1),
            label: String::new(),
        }
    }
}

/// One labelled episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Attempt index (its seed is `root.child("episode").index(index)`).
    pub index: u64,
    pub seed: u64,
    pub outcome: Outcome,
    pub ending: Ending,
    pub steps: u64,
    pub timed_out: bool,
    pub captures: u32,
    /// The loop that drove at each step (`u8::MAX` for a fused command).
    pub selections: Vec<u8>,
    /// Recorded track (pose before each action and the target from it).
    pub track: Vec<TrackSample>,
    /// Arbiter scores per step (Q-values of a learned arbiter), when the arbiter gives them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scores: Vec<[f32; 2]>,
}

/// A battery's results, in attempt order.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BatteryReport {
    pub experiment: String,
    /// Attempts needed: the index of the last kept episode + 1 (for a shard: how far its
    /// attempts reach).
    pub attempts: u64,
    /// How far the attempts were run (ahead of `attempts` by up to a parallel chunk); only
    /// merging reads it, to check that a shard covered every attempt before the cut.
    #[serde(default)]
    pub reached: u64,
    /// (k, n): this report holds shard k of n (0/1 for a whole battery).
    pub shard: (u64, u64),
    /// Episodes the battery keeps in all.
    pub wanted: u64,
    /// The agent's loop names: what the indices of [`EpisodeResult::selections`] name.
    #[serde(default)]
    pub loops: Vec<String>,
    pub episodes: Vec<EpisodeResult>,
    /// JSON Lines of the traced episodes, in order.
    #[serde(skip)]
    pub traces: Vec<u8>,
}

impl BatteryReport {
    pub fn outcomes(&self) -> Vec<Outcome> {
        self.episodes.iter().map(|e| e.outcome).collect()
    }

    /// The rates, labels counted strictly.
    pub fn rates(&self) -> Rates {
        outcome::rates(&self.outcomes())
    }

    /// The rates counted as the paper reports them ([`outcome::reported_rates`]).
    pub fn reported_rates(&self) -> Rates {
        outcome::reported_rates(&self.outcomes())
    }
}

/// A kept episode and its JSON Lines trace (empty when not traced).
type Kept = (EpisodeResult, Vec<u8>);

/// Collects what labelling needs while an episode runs.
#[derive(Default)]
struct Collector {
    track: Vec<TrackSample>,
    selections: Vec<u8>,
    scores: Vec<[f32; 2]>,
    last: Option<EchoInfo>,
}

impl Collector {
    fn sample(info: &EchoInfo) -> TrackSample {
        TrackSample {
            pose: info.pose,
            target_distance_m: info.target_distance_m,
            target_azimuth_deg: info.target_azimuth_deg,
        }
    }
}

impl<F> TraceSink<BinauralEnvelope, F, EchoInfo> for Collector {
    fn reset(&mut self, _episode: u64, info: &EchoInfo) -> Result<(), TraceError> {
        self.track.clear();
        self.selections.clear();
        self.scores.clear();
        self.last = None;
        self.track.push(Self::sample(info));
        Ok(())
    }

    fn record(&mut self, r: &StepRecord<'_, BinauralEnvelope, F, EchoInfo>) -> Result<(), TraceError> {
        self.selections.push(match r.decision.choice {
            Choice::Select(i) => i.min(254) as u8,
            Choice::Fuse(_) => u8::MAX,
        });
        if let [a, b, ..] = r.decision.reasons.scores.as_slice() {
            self.scores.push([*a as f32, *b as f32]);
        }
        // The track holds the state before each action: every step's info but the last.
        if let Some(prev) = self.last.take() {
            self.track.push(Self::sample(&prev));
        }
        self.last = Some(r.info.clone());
        Ok(())
    }

    fn end_episode(&mut self, _end: &EpisodeEnd) -> Result<(), TraceError> {
        Ok(())
    }
}

/// Run a battery. `make_world` and `make_agent` build one world and one agent per worker;
/// each episode resets them.
pub fn run_battery<X, A, W, M>(
    spec: &ExperimentSpec,
    make_world: W,
    make_agent: M,
    config: &BatteryConfig,
) -> Result<BatteryReport, BatteryError>
where
    X: CueExtractor<BinauralEnvelope> + Send,
    X::Frame: Serialize + Send,
    A: Arbiter<BinauralEnvelope, X::Frame> + Send,
    W: Fn() -> EchoVr + Sync,
    M: Fn() -> Result<Agent<Cochlea, X, A>, AssemblyError> + Sync,
{
    run_battery_with_progress(spec, make_world, make_agent, config, &|_| {})
}

/// Episodes this shard must keep so that, merged with the others, the first `wanted`
/// acceptable attempts in index order are all present: its share plus a margin of three
/// standard deviations for protocols that discard attempts; everything for one shard.
fn shard_target(wanted: u64, shards: u64, discards: bool) -> u64 {
    if shards <= 1 || !discards {
        return wanted.div_ceil(shards.max(1));
    }
    let share = wanted.div_ceil(shards);
    share + 3 * (share as f64).sqrt().ceil() as u64 + 5
}

/// [`run_battery`], calling `progress` with the number of kept episodes as they accrue.
pub fn run_battery_with_progress<X, A, W, M>(
    spec: &ExperimentSpec,
    make_world: W,
    make_agent: M,
    config: &BatteryConfig,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<BatteryReport, BatteryError>
where
    X: CueExtractor<BinauralEnvelope> + Send,
    X::Frame: Serialize + Send,
    A: Arbiter<BinauralEnvelope, X::Frame> + Send,
    W: Fn() -> EchoVr + Sync,
    M: Fn() -> Result<Agent<Cochlea, X, A>, AssemblyError> + Sync,
{
    // Fail early on an assembly error; the first agent names the loops.
    let loops = brooks::trace::loop_names(make_agent()?.loop_names());
    let root = SeedTree::new(config.seed).child("episode");
    let (shard, shards) = (config.shard.0, config.shard.1.max(1));
    let wanted = config.episodes;
    let discards = spec.protocol.redraw_timeouts || spec.protocol.successes_only;
    // Without discards the attempts are exactly 0..wanted; with them, as many as it takes.
    let max_attempts = if discards {
        wanted
            .saturating_mul(config.max_attempts_per_episode.max(1))
            .max(wanted)
    } else {
        wanted
    };
    let target = shard_target(wanted, shards, discards);
    let trace_limit = match config.trace {
        TraceMode::None => 0,
        TraceMode::First(n) => n,
        TraceMode::All => u64::MAX,
    };
    let label = if config.label.is_empty() {
        spec.name.clone()
    } else {
        config.label.clone()
    };
    let mut kept: Vec<Kept> = Vec::new();
    let mut next = 0u64;
    let chunk = (64 * rayon::current_num_threads() as u64 * shards).max(1);
    while (kept.len() as u64) < target && next < max_attempts {
        let end = if discards {
            // Enough attempts to finish if most are acceptable.
            let missing = (target - kept.len() as u64) * shards;
            (next + missing.max(rayon::current_num_threads() as u64 * shards).min(chunk)).min(max_attempts)
        } else {
            (next + chunk).min(max_attempts)
        };
        let indices: Vec<u64> = (next..end).filter(|k| k % shards == shard).collect();
        next = end;
        // Trace every attempt of a chunk while fewer than the limit are kept.
        let trace = (kept.len() as u64) < trace_limit;
        let results: Vec<Result<Option<Kept>, BatteryError>> = indices
            .par_iter()
            .map_init(
                || (make_agent(), make_world()),
                |(agent, world), &k| {
                    let agent = agent.as_mut().map_err(|e| BatteryError::Assembly(e.clone()))?;
                    run_one(
                        spec,
                        &label,
                        agent,
                        world,
                        k,
                        root.index(k),
                        trace,
                        config.trace_percepts,
                    )
                },
            )
            .collect();
        for r in results {
            if let Some(done) = r? {
                if (kept.len() as u64) < target {
                    kept.push(done);
                }
            }
        }
        progress(kept.len() as u64);
    }
    if (kept.len() as u64) < target && discards {
        return Err(BatteryError::TooFewAcceptable {
            kept: kept.len() as u64,
            wanted: target,
            attempts: next,
        });
    }
    // Report the attempts needed (up to the last kept one), not how many ran ahead in the
    // last parallel chunk: the former does not depend on the number of threads.
    let needed = kept
        .last()
        .map_or(next, |(e, _)| if discards { e.index + 1 } else { next });
    let mut traces = Vec::new();
    let mut episodes = Vec::with_capacity(kept.len());
    for (i, (result, trace)) in kept.into_iter().enumerate() {
        if (i as u64) < trace_limit {
            traces.extend_from_slice(&trace);
        }
        episodes.push(result);
    }
    Ok(BatteryReport {
        experiment: spec.name.clone(),
        attempts: needed,
        reached: next,
        shard: (shard, shards),
        wanted,
        loops,
        episodes,
        traces,
    })
}

impl BatteryReport {
    /// Combine shard reports of one battery into the report a single run gives: every kept
    /// episode in index order, cut to the first `wanted`. Refuses shards that stopped before
    /// the cut (they must have run every attempt of theirs up to it).
    pub fn merge(mut parts: Vec<BatteryReport>) -> Result<BatteryReport, String> {
        parts.sort_by_key(|p| p.shard.0);
        let Some(first) = parts.first() else {
            return Err("no shard to merge".into());
        };
        let (experiment, shards, wanted) = (first.experiment.clone(), first.shard.1, first.wanted);
        let loops = first.loops.clone();
        for (k, p) in parts.iter().enumerate() {
            if p.experiment != experiment || p.shard.1 != shards || p.wanted != wanted || p.loops != loops {
                return Err(format!(
                    "shard {}/{} of {} does not belong with shard 0/{shards} of {experiment}",
                    p.shard.0, p.shard.1, p.experiment
                ));
            }
            if p.shard.0 != k as u64 {
                return Err(format!("{experiment}: shard {k}/{shards} is missing"));
            }
        }
        if parts.len() as u64 != shards {
            return Err(format!("{experiment}: {} of {shards} shards", parts.len()));
        }
        let mut episodes: Vec<EpisodeResult> = parts.iter().flat_map(|p| p.episodes.iter().cloned()).collect();
        episodes.sort_by_key(|e| e.index);
        episodes.truncate(wanted as usize);
        if (episodes.len() as u64) < wanted {
            return Err(format!(
                "{experiment}: the shards kept {} episodes, {wanted} wanted",
                episodes.len()
            ));
        }
        let cut = episodes.last().map_or(0, |e| e.index);
        for p in &parts {
            let covered = p.reached > cut || p.episodes.len() as u64 >= wanted;
            if !covered {
                return Err(format!("{experiment}: shard {}/{shards} stopped at attempt {} before the cut at {cut}; run it with more episodes", p.shard.0, p.reached));
            }
        }
        let attempts = cut + 1;
        let traces = parts.iter().flat_map(|p| p.traces.iter().copied()).collect();
        Ok(BatteryReport {
            experiment,
            attempts,
            reached: attempts,
            shard: (0, 1),
            wanted,
            loops,
            episodes,
            traces,
        })
    }
}

#[allow(clippy::too_many_arguments)]
fn run_one<X, A>(
    spec: &ExperimentSpec,
    label: &str,
    agent: &mut Agent<Cochlea, X, A>,
    world: &mut EchoVr,
    index: u64,
    seed: SeedTree,
    trace: bool,
    percepts: bool,
) -> Result<Option<Kept>, BatteryError>
where
    X: CueExtractor<BinauralEnvelope>,
    X::Frame: Serialize,
    A: Arbiter<BinauralEnvelope, X::Frame>,
{
    let mut collector = Collector::default();
    let mut jsonl = JsonlTrace::new(Vec::new()).with_percepts(percepts);
    let max_steps = spec.run.max_steps;
    let err = |source| BatteryError::Episode { index, source };
    let summary = if trace {
        let mut sink = (&mut collector, &mut jsonl);
        run_episode(agent, world, index, seed, max_steps, label, &mut sink).map_err(err)?
    } else {
        run_episode(agent, world, index, seed, max_steps, label, &mut collector).map_err(err)?
    };
    let info = &summary.last_info;
    let ending = match (&info.event, info.contact_azimuth_deg) {
        (_, Some(azimuth_deg)) => Ending::FoodContact { azimuth_deg },
        (Event::Collision { .. }, _) => Ending::Collision,
        _ => Ending::Other,
    };
    let timed_out = summary.end.truncated;
    if (timed_out && spec.protocol.redraw_timeouts)
        || (spec.protocol.successes_only && !outcome::is_success(&spec.protocol.labels, ending))
    {
        return Ok(None);
    }
    let outcome = outcome::label(&spec.protocol.labels, &collector.track, ending);
    let result = EpisodeResult {
        index,
        seed: seed.value(),
        outcome,
        ending,
        steps: summary.end.steps,
        timed_out,
        captures: info.level,
        selections: std::mem::take(&mut collector.selections),
        track: std::mem::take(&mut collector.track),
        scores: std::mem::take(&mut collector.scores),
    };
    Ok(Some((result, if trace { jsonl.into_inner() } else { Vec::new() })))
}
