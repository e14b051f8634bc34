//! Batteries: many episodes of one experiment, on all cores, deterministically, labelled by
//! the experiment's protocol (REFERENCE_MODEL §5.8).
//!
//! Episode `k` of a battery runs with seed node `root.child("episode").index(k)`, whatever
//! the thread that runs it, so results do not depend on the number of threads. Protocols that
//! discard episodes (the Monte Carlo re-draws time-outs; the heat map keeps successes) keep
//! the first `episodes` acceptable attempts in index order.

use crate::cochlea::Cochlea;
use crate::echo_bank::EchoBank;
use crate::echo_vr::{EchoInfo, EchoVr};
use crate::experiment::ExperimentSpec;
use crate::outcome::{self, Ending, Outcome, TrackSample};
use brooks::trace::{EpisodeEnd, StepRecord, TraceError};
use brooks::{
    run_episode, Agent, Arbiter, AssemblyError, BinauralEnvelope, Choice, CueExtractor, EpisodeError, Event,
    JsonlTrace, SeedTree, TraceSink,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;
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
    pub attempts: u64,
    pub episodes: Vec<EpisodeResult>,
    /// JSON Lines of the traced episodes, in order.
    #[serde(skip)]
    pub traces: Vec<u8>,
}

impl BatteryReport {
    pub fn outcomes(&self) -> Vec<Outcome> {
        self.episodes.iter().map(|e| e.outcome).collect()
    }

    pub fn rates(&self) -> BTreeMap<&'static str, f64> {
        outcome::rates(&self.outcomes())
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

/// Run a battery. `make_agent` builds one agent per worker; each episode resets it.
pub fn run_battery<X, A, M>(
    spec: &ExperimentSpec,
    bank: Arc<EchoBank>,
    make_agent: M,
    config: &BatteryConfig,
) -> Result<BatteryReport, BatteryError>
where
    X: CueExtractor<BinauralEnvelope> + Send,
    X::Frame: Serialize + Send,
    A: Arbiter<BinauralEnvelope, X::Frame> + Send,
    M: Fn() -> Result<Agent<Cochlea, X, A>, AssemblyError> + Sync,
{
    make_agent()?; // fail early on an assembly error
    let root = SeedTree::new(config.seed).child("episode");
    let (shard, shards) = (config.shard.0, config.shard.1.max(1));
    let wanted = config.episodes;
    let max_attempts = wanted
        .saturating_mul(config.max_attempts_per_episode.max(1))
        .max(wanted);
    let mut kept: Vec<Kept> = Vec::new();
    let mut next = 0u64;
    while (kept.len() as u64) < wanted && next < max_attempts {
        // Enough attempts to finish if most are acceptable, at least one per thread.
        let missing = wanted - kept.len() as u64;
        let batch = missing
            .max(rayon::current_num_threads() as u64)
            .min(max_attempts - next);
        let indices: Vec<u64> = (next..next + batch).collect();
        next += batch;
        let trace_budget = match config.trace {
            TraceMode::None => 0,
            TraceMode::First(n) => n.saturating_sub(kept.len() as u64),
            TraceMode::All => u64::MAX,
        };
        let results: Vec<Result<Option<Kept>, BatteryError>> = indices
            .par_iter()
            .filter(|k| **k % shards == shard)
            .map_init(
                || (make_agent(), EchoVr::new(spec, bank.clone())),
                |(agent, world), &k| {
                    let agent = agent.as_mut().map_err(|e| BatteryError::Assembly(e.clone()))?;
                    let seed = root.index(k);
                    // Trace attempts whose position could be among the first traced ones.
                    let trace = (k - indices[0]) < trace_budget;
                    run_one(spec, agent, world, k, seed, trace, config.trace_percepts)
                },
            )
            .collect();
        for r in results {
            if let Some(done) = r? {
                if (kept.len() as u64) < wanted {
                    kept.push(done);
                }
            }
        }
    }
    if (kept.len() as u64) < wanted && shards == 1 {
        return Err(BatteryError::TooFewAcceptable {
            kept: kept.len() as u64,
            wanted,
            attempts: next,
        });
    }
    let mut traces = Vec::new();
    let mut traced = 0u64;
    let limit = match config.trace {
        TraceMode::None => 0,
        TraceMode::First(n) => n,
        TraceMode::All => u64::MAX,
    };
    let mut episodes = Vec::with_capacity(kept.len());
    for (result, trace) in kept {
        if traced < limit && !trace.is_empty() {
            traces.extend_from_slice(&trace);
            traced += 1;
        }
        episodes.push(result);
    }
    Ok(BatteryReport {
        experiment: spec.name.clone(),
        attempts: next,
        episodes,
        traces,
    })
}

fn run_one<X, A>(
    spec: &ExperimentSpec,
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
        run_episode(agent, world, index, seed, max_steps, &spec.name, &mut sink).map_err(err)?
    } else {
        run_episode(agent, world, index, seed, max_steps, &spec.name, &mut collector).map_err(err)?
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
