//! Batteries: many episodes of one agent in one world, on all cores, deterministically, each
//! labelled by a [`Labeller`] the caller chooses. Any world that implements [`Environment`]
//! runs here.
//!
//! Episode `k` runs with seed node `root.child("episode").index(k)`, whatever the thread that
//! runs it, so results do not depend on the number of threads. A labeller may discard an
//! episode (a protocol that re-draws time-outs, or keeps successes only); the battery keeps
//! the first `episodes` acceptable attempts in index order. Shards split the attempts by
//! index, so that the shards of a battery, merged, give what one run gives.

use crate::agent::{Agent, AssemblyError};
use crate::arbiter::{Arbiter, Choice};
use crate::cue::CueExtractor;
use crate::env::{EnvInfo, Environment};
use crate::episode::{run_episode, EpisodeError, EpisodeRules, EpisodeSummary};
use crate::motor::MotorCommand;
use crate::seed::SeedTree;
use crate::sensor::Sensor;
use crate::trace::{EpisodeHeader, JsonlTrace, StepRecord, TraceError, TraceSink};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Debug;
use thiserror::Error;

mod lockstep;
pub use lockstep::run_battery_batched;

#[derive(Debug, Error)]
pub enum BatteryError {
    #[error("cannot assemble the agent: {0}")]
    Assembly(#[from] AssemblyError),
    #[error("episode {index}: {source}")]
    Episode { index: u64, source: EpisodeError },
    #[error("only {kept} of {wanted} acceptable episodes after {attempts} attempts")]
    TooFewAcceptable { kept: u64, wanted: u64, attempts: u64 },
    #[error("{0}")]
    Merge(String),
    #[error("a battery records at most {MAX_LOOPS} loops; the agent has {0}")]
    TooManyLoops(usize),
    #[error("the battery was cancelled")]
    Cancelled,
}

/// The most loops a battery records (selections are kept as one byte per step).
pub const MAX_LOOPS: usize = 255;

/// Which episodes keep their full JSON Lines trace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TraceMode {
    None,
    /// The first `n` kept episodes.
    First(u64),
    All,
}

/// How a battery runs.
#[derive(Clone, Debug)]
pub struct BatteryConfig {
    /// The battery's name in its report (the experiment's).
    pub name: String,
    pub episodes: u64,
    pub seed: u64,
    /// Step cap and the loop endings that end an episode.
    pub rules: EpisodeRules,
    pub trace: TraceMode,
    /// Percepts in the traces (for echo figures).
    pub trace_percepts: bool,
    /// Whether the labeller may discard episodes (then attempts are drawn until enough are
    /// kept, up to `max_attempts_per_episode` per wanted episode).
    pub discards: bool,
    pub max_attempts_per_episode: u64,
    /// Run only the attempts `k` with `k % shards == shard` (cluster sharding; 0/1 = all).
    pub shard: (u64, u64),
    /// The label written into each traced episode's header (default: the name); tools that
    /// replay traces put there what they need to rebuild the run.
    pub label: String,
    /// Set from another thread to stop the battery before its next episodes (an interrupt,
    /// an arbiter that failed): it then returns [`BatteryError::Cancelled`].
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    /// Episodes each thread flies side by side in [`run_battery_batched`] (0: the sensor's
    /// [`crate::BatchSensor::batch_width`]). The report does not depend on it.
    pub lanes: usize,
}

impl BatteryConfig {
    pub fn new(episodes: u64, seed: u64) -> Self {
        Self {
            name: String::new(),
            episodes,
            seed,
            rules: EpisodeRules::default(),
            trace: TraceMode::None,
            trace_percepts: false,
            discards: false,
            max_attempts_per_episode: 20,
            shard: (0, 1),
            label: String::new(),
            cancel: None,
            lanes: 0,
        }
    }

    fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Whether a labelled episode counts.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict<O> {
    Keep(O),
    /// Not an acceptable episode for this protocol; the battery draws another.
    Discard,
}

/// What every outcome says: its label, one of the names the task declares.
///
/// A docking task's outcome; a battery's report counts episodes by its label:
///
/// ```
/// use brooks::battery::{BatteryReport, EpisodeOutcome, EpisodeResult};
///
/// enum Docking {
///     /// Docked, touching the flower at this speed, m/s.
///     Docked { speed_m_s: f64 },
///     Crashed,
/// }
///
/// impl EpisodeOutcome for Docking {
///     fn label(&self) -> &str {
///         match self {
///             Docking::Docked { .. } => "docked",
///             Docking::Crashed => "crashed",
///         }
///     }
/// }
///
/// # fn report(outcomes: Vec<Docking>) -> BatteryReport<Docking> {
/// #     let n = outcomes.len() as u64;
/// #     let episodes = (0..n).zip(outcomes).map(|(index, outcome)| EpisodeResult {
/// #         index, seed: index, steps: 1, truncated: false, selections: vec![0],
/// #         scores: Vec::new(), scores_per_step: 0, outcome,
/// #     });
/// #     BatteryReport {
/// #         name: "dock".into(), attempts: n, reached: n, shard: (0, 1), wanted: n,
/// #         loops: vec!["dock".into()], episodes: episodes.collect(), traces: Vec::new(),
/// #     }
/// # }
/// let outcomes = vec![
///     Docking::Docked { speed_m_s: 0.2 },
///     Docking::Crashed,
///     Docking::Docked { speed_m_s: 0.4 },
///     Docking::Docked { speed_m_s: 0.3 },
/// ];
/// let labels = ["docked", "crashed", "timed_out"].map(String::from); // the task's declared labels
/// let rates = report(outcomes).label_rates(&labels);
/// assert_eq!(rates[0], ("docked".to_string(), 0.75));
/// assert_eq!(rates[2], ("timed_out".to_string(), 0.0));
/// ```
pub trait EpisodeOutcome {
    fn label(&self) -> &str;
}

/// Labels episodes while they run. A labeller is a [`TraceSink`]: it sees every step
/// (commands, decisions, the world's info with its contacts) and keeps what it needs; at the
/// end it gives the episode's outcome. One labeller per worker, reused across episodes (the
/// `reset` of the sink starts each one).
///
/// A labeller that keeps the top speed it saw and has the battery re-draw time-outs:
///
/// ```
/// use brooks::battery::{EpisodeOutcome, Labeller, Verdict};
/// use brooks::trace::{StepRecord, TraceError};
/// use brooks::{EpisodeSummary, Event, MotorCommand, TraceSink};
/// use serde::{Deserialize, Serialize};
/// # use brooks::trace::EpisodeEnd;
/// # use brooks::{Decision, Reasons};
///
/// #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
/// struct Run {
///     label: String,
///     top_speed_m_s: f64,
/// }
///
/// impl EpisodeOutcome for Run {
///     fn label(&self) -> &str {
///         &self.label
///     }
/// }
///
/// #[derive(Default)]
/// struct TopSpeed {
///     top_speed_m_s: f64,
/// }
///
/// // This world's step info is its `Event`; the labeller reads no percept nor cue.
/// impl TraceSink<(), (), Event> for TopSpeed {
///     fn reset(&mut self, _episode: u64, _info: &Event) -> Result<(), TraceError> {
///         self.top_speed_m_s = 0.0;
///         Ok(())
///     }
///     fn record(&mut self, r: &StepRecord<'_, (), (), Event>) -> Result<(), TraceError> {
///         self.top_speed_m_s = self.top_speed_m_s.max(r.command.linear_m_s);
///         Ok(())
///     }
/// }
///
/// impl Labeller<(), (), Event> for TopSpeed {
///     type Outcome = Run;
///     fn outcome(&mut self, summary: &EpisodeSummary<Event>) -> Verdict<Run> {
///         let label = match summary.last_info {
///             Event::Capture { .. } => "fed",
///             Event::Collision { .. } => "crashed",
///             _ if summary.end.truncated => return Verdict::Discard,
///             _ => "lost",
///         };
///         Verdict::Keep(Run { label: label.into(), top_speed_m_s: self.top_speed_m_s })
///     }
/// }
///
/// # type Record<'a> = StepRecord<'a, (), (), Event>;
/// # fn record<'a>(decision: &'a Decision, command: MotorCommand, info: &'a Event) -> Record<'a> {
/// #     let (episode, step, percept, cues, proposals, lifecycle) = (0, 0, None, &(), &[][..], &[][..]);
/// #     let (reward, terminated, truncated) = (0.0, false, false);
/// #     StepRecord {
/// #         episode, step, percept, cues, proposals, decision, command, lifecycle,
/// #         reward, terminated, truncated, info,
/// #     }
/// # }
/// # fn summary(truncated: bool, last_info: Event) -> EpisodeSummary<Event> {
/// #     let (episode, steps, total_reward, terminated, lifecycle) = (0, 2, 0.0, !truncated, vec![]);
/// #     let end = EpisodeEnd { episode, steps, total_reward, terminated, truncated, lifecycle, loop_ending: None };
/// #     EpisodeSummary { end, last_info }
/// # }
/// # fn main() -> Result<(), TraceError> {
/// # let decision = Decision::select(0, Reasons::default());
/// let mut labeller = TopSpeed::default();
/// labeller.reset(0, &Event::Nothing)?;
/// labeller.record(&record(&decision, MotorCommand::new(2.5, 0.0), &Event::Nothing))?;
/// labeller.record(&record(&decision, MotorCommand::new(1.0, 0.5), &Event::Capture { object: 0 }))?;
/// let fed = Run { label: "fed".into(), top_speed_m_s: 2.5 };
/// assert_eq!(labeller.outcome(&summary(false, Event::Capture { object: 0 })), Verdict::Keep(fed));
/// assert_eq!(labeller.outcome(&summary(true, Event::TimeLimit)), Verdict::Discard);
/// # Ok(())
/// # }
/// ```
pub trait Labeller<P, F, I>: TraceSink<P, F, I> {
    type Outcome: EpisodeOutcome + Clone + Debug + Send + Serialize + DeserializeOwned;
    fn outcome(&mut self, summary: &EpisodeSummary<I>) -> Verdict<Self::Outcome>;
}

/// One kept episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult<O> {
    /// Attempt index (its seed is `root.child("episode").index(index)`).
    pub index: u64,
    pub seed: u64,
    pub steps: u64,
    pub truncated: bool,
    /// The loop that drove at each step (`u8::MAX` for a fused command).
    pub selections: Vec<u8>,
    /// The arbiter's scores (Q-values, utilities), `scores_per_step` per step, when it gives
    /// them.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub scores: Vec<f32>,
    #[serde(default)]
    pub scores_per_step: usize,
    pub outcome: O,
}

impl<O> EpisodeResult<O> {
    /// The arbiter's scores at step `t`.
    pub fn scores_at(&self, t: usize) -> Option<&[f32]> {
        let w = self.scores_per_step;
        (w > 0).then(|| self.scores.get(t * w..(t + 1) * w)).flatten()
    }
}

/// A battery's results, in attempt order.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BatteryReport<O> {
    pub name: String,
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
    pub loops: Vec<String>,
    pub episodes: Vec<EpisodeResult<O>>,
    /// JSON Lines of the traced episodes, in order.
    #[serde(skip)]
    pub traces: Vec<u8>,
}

impl<O> BatteryReport<O> {
    /// The same report with each episode's outcome mapped by `f` (a task's outcome reduced to
    /// its label, say); everything else as it was.
    pub fn map_outcomes<Q>(self, mut f: impl FnMut(O) -> Q) -> BatteryReport<Q> {
        BatteryReport {
            name: self.name,
            attempts: self.attempts,
            reached: self.reached,
            shard: self.shard,
            wanted: self.wanted,
            loops: self.loops,
            episodes: self
                .episodes
                .into_iter()
                .map(|e| EpisodeResult {
                    index: e.index,
                    seed: e.seed,
                    steps: e.steps,
                    truncated: e.truncated,
                    selections: e.selections,
                    scores: e.scores,
                    scores_per_step: e.scores_per_step,
                    outcome: f(e.outcome),
                })
                .collect(),
            traces: self.traces,
        }
    }
}

impl<O: EpisodeOutcome> BatteryReport<O> {
    /// The fraction of episodes with each of `labels` (the task's declared outcomes).
    pub fn label_rates(&self, labels: &[String]) -> Vec<(String, f64)> {
        let n = self.episodes.len().max(1) as f64;
        labels
            .iter()
            .map(|l| {
                let count = self.episodes.iter().filter(|e| e.outcome.label() == l).count();
                (l.clone(), count as f64 / n)
            })
            .collect()
    }

    /// The fraction of steps each loop drove, over all episodes.
    pub fn loop_shares(&self) -> Vec<(String, f64)> {
        let mut counts = vec![0usize; self.loops.len()];
        let mut total = 0usize;
        for s in self.episodes.iter().flat_map(|e| &e.selections) {
            total += 1;
            if let Some(c) = counts.get_mut(*s as usize) {
                *c += 1;
            }
        }
        self.loops
            .iter()
            .zip(counts)
            .map(|(l, c)| (l.clone(), c as f64 / total.max(1) as f64))
            .collect()
    }
}

impl<O: Clone> BatteryReport<O> {
    /// Combine shard reports of one battery into the report a single run gives: every kept
    /// episode in index order, cut to the first `wanted`. Refuses shards that stopped before
    /// the cut (they must have run every attempt of theirs up to it).
    pub fn merge(mut parts: Vec<BatteryReport<O>>) -> Result<BatteryReport<O>, BatteryError> {
        parts.sort_by_key(|p| p.shard.0);
        let Some(first) = parts.first() else {
            return Err(BatteryError::Merge("no shard to merge".into()));
        };
        let (name, shards, wanted, loops) = (first.name.clone(), first.shard.1, first.wanted, first.loops.clone());
        for (k, p) in parts.iter().enumerate() {
            if p.name != name || p.shard.1 != shards || p.wanted != wanted || p.loops != loops {
                return Err(BatteryError::Merge(format!(
                    "shard {}/{} of {} does not belong with shard 0/{shards} of {name}",
                    p.shard.0, p.shard.1, p.name
                )));
            }
            if p.shard.0 != k as u64 {
                return Err(BatteryError::Merge(format!("{name}: shard {k}/{shards} is missing")));
            }
        }
        if parts.len() as u64 != shards {
            return Err(BatteryError::Merge(format!(
                "{name}: {} of {shards} shards",
                parts.len()
            )));
        }
        let mut episodes: Vec<EpisodeResult<O>> = parts.iter().flat_map(|p| p.episodes.iter().cloned()).collect();
        episodes.sort_by_key(|e| e.index);
        episodes.truncate(wanted as usize);
        if (episodes.len() as u64) < wanted {
            return Err(BatteryError::Merge(format!(
                "{name}: the shards kept {} episodes, {wanted} wanted",
                episodes.len()
            )));
        }
        let cut = episodes.last().map_or(0, |e| e.index);
        for p in &parts {
            let covered = p.reached > cut || p.episodes.len() as u64 >= wanted;
            if !covered {
                return Err(BatteryError::Merge(format!(
                    "{name}: shard {}/{shards} stopped at attempt {} before the cut at {cut}; run it with more episodes",
                    p.shard.0, p.reached
                )));
            }
        }
        let attempts = cut + 1;
        let traces = parts.iter().flat_map(|p| p.traces.iter().copied()).collect();
        Ok(BatteryReport {
            name,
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

/// Records, for every step, the loop that drove and the arbiter's scores.
#[derive(Default)]
struct Decisions {
    selections: Vec<u8>,
    scores: Vec<f32>,
    scores_per_step: Option<usize>,
}

impl<P, F, I> TraceSink<P, F, I> for Decisions {
    fn begin_episode(&mut self, _header: &EpisodeHeader) -> Result<(), TraceError> {
        self.selections.clear();
        self.scores.clear();
        self.scores_per_step = None;
        Ok(())
    }

    fn record(&mut self, r: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        self.selections.push(match r.decision.choice {
            // Below MAX_LOOPS, checked before the battery runs.
            Choice::Select(i) => u8::try_from(i).unwrap_or(u8::MAX - 1),
            Choice::Fuse(_) => u8::MAX,
        });
        // Every step gets as many scores as the first step had (arbiters give a fixed count).
        let scores = &r.decision.reasons.scores;
        let width = *self.scores_per_step.get_or_insert(scores.len());
        self.scores
            .extend((0..width).map(|i| scores.get(i).map_or(f32::NAN, |v| *v as f32)));
        Ok(())
    }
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

/// A kept episode and its JSON Lines trace (empty when not traced).
type Kept<O> = (EpisodeResult<O>, Vec<u8>);

/// Run a battery: `make_world`, `make_agent` and `make_labeller` build one of each per
/// worker, reused across its episodes; `progress` gets the number of kept episodes as they
/// accrue.
pub fn run_battery<E, S, X, A, L>(
    make_world: impl Fn() -> E + Sync,
    make_agent: impl Fn() -> Result<Agent<S, X, A>, AssemblyError> + Sync,
    make_labeller: impl Fn() -> L + Sync,
    config: &BatteryConfig,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<BatteryReport<L::Outcome>, BatteryError>
where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo + Serialize,
    S: Sensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept> + Send,
    X::Frame: Serialize,
    A: Arbiter<S::Percept, X::Frame> + Send,
    Agent<S, X, A>: Send,
    L: Labeller<S::Percept, X::Frame, E::Info>,
{
    // Fail early on an assembly error; the first agent names the loops.
    let loops = crate::trace::loop_names(make_agent()?.loop_names());
    run_attempts(config, loops, progress, |episodes| {
        episodes
            .par_iter()
            .map_init(
                || (make_agent(), make_world(), make_labeller(), Decisions::default()),
                |(agent, world, labeller, decisions), episode| {
                    if config.cancelled() {
                        return Err(BatteryError::Cancelled);
                    }
                    let agent = agent.as_mut().map_err(|e| BatteryError::Assembly(e.clone()))?;
                    episode.run(agent, world, labeller, decisions)
                },
            )
            .collect()
    })
}

/// The attempts of a battery, chunk by chunk, until enough are kept: `run_chunk` flies a
/// chunk's episodes and returns one result per episode, in the chunk's order.
fn run_attempts<O: EpisodeOutcome>(
    config: &BatteryConfig,
    loops: Vec<String>,
    progress: &(dyn Fn(u64) + Sync),
    mut run_chunk: impl FnMut(&[Episode<'_>]) -> Vec<Result<Option<Kept<O>>, BatteryError>>,
) -> Result<BatteryReport<O>, BatteryError> {
    // Selections are kept as one byte per step, u8::MAX meaning a fusion.
    if loops.len() > MAX_LOOPS {
        return Err(BatteryError::TooManyLoops(loops.len()));
    }
    // Fail early on rules that name a missing loop.
    config
        .rules
        .check(&loops)
        .map_err(|source| BatteryError::Episode { index: 0, source })?;
    let root = SeedTree::new(config.seed).child("episode");
    let (shard, shards) = (config.shard.0, config.shard.1.max(1));
    let wanted = config.episodes;
    let discards = config.discards;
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
        config.name.clone()
    } else {
        config.label.clone()
    };
    let mut kept: Vec<Kept<O>> = Vec::new();
    let mut next = 0u64;
    let threads = rayon::current_num_threads() as u64;
    let chunk = (64 * threads * shards).max(1);
    while (kept.len() as u64) < target && next < max_attempts {
        let end = if discards {
            // Enough attempts to finish if most are acceptable.
            let missing = (target - kept.len() as u64) * shards;
            (next + missing.max(threads * shards).min(chunk)).min(max_attempts)
        } else {
            (next + chunk).min(max_attempts)
        };
        // Trace every attempt of a chunk while fewer than the limit are kept.
        let trace = (kept.len() as u64) < trace_limit;
        let episodes: Vec<Episode<'_>> = (next..end)
            .filter(|k| k % shards == shard)
            .map(|k| Episode {
                index: k,
                seed: root.index(k),
                rules: &config.rules,
                label: &label,
                trace,
                percepts: config.trace_percepts,
            })
            .collect();
        next = end;
        for r in run_chunk(&episodes) {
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
        name: config.name.clone(),
        attempts: needed,
        reached: next,
        shard: (shard, shards),
        wanted,
        loops,
        episodes,
        traces,
    })
}

/// One attempt of a battery.
struct Episode<'a> {
    index: u64,
    seed: SeedTree,
    rules: &'a EpisodeRules,
    label: &'a str,
    trace: bool,
    percepts: bool,
}

impl Episode<'_> {
    fn run<E, S, X, A, L>(
        &self,
        agent: &mut Agent<S, X, A>,
        world: &mut E,
        labeller: &mut L,
        decisions: &mut Decisions,
    ) -> Result<Option<Kept<L::Outcome>>, BatteryError>
    where
        E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
        E::Info: EnvInfo + Serialize,
        S: Sensor,
        S::Percept: Serialize,
        X: CueExtractor<S::Percept>,
        X::Frame: Serialize,
        A: Arbiter<S::Percept, X::Frame>,
        L: Labeller<S::Percept, X::Frame, E::Info>,
    {
        let err = |source| BatteryError::Episode {
            index: self.index,
            source,
        };
        let mut jsonl = JsonlTrace::new(Vec::new()).with_percepts(self.percepts);
        let mut sink = recorder(decisions, labeller, self.trace.then_some(&mut jsonl));
        let summary =
            run_episode(agent, world, self.index, self.seed, self.rules, self.label, &mut sink).map_err(err)?;
        Ok(self.keep(&summary, labeller, decisions, jsonl))
    }

    /// The labeller's verdict on a finished episode, and what the battery keeps of it.
    fn keep<P, F, I, L: Labeller<P, F, I>>(
        &self,
        summary: &EpisodeSummary<I>,
        labeller: &mut L,
        decisions: &mut Decisions,
        jsonl: JsonlTrace<Vec<u8>>,
    ) -> Option<Kept<L::Outcome>> {
        let Verdict::Keep(outcome) = labeller.outcome(summary) else {
            return None;
        };
        let result = EpisodeResult {
            index: self.index,
            seed: self.seed.value(),
            steps: summary.end.steps,
            truncated: summary.end.truncated,
            selections: std::mem::take(&mut decisions.selections),
            scores: std::mem::take(&mut decisions.scores),
            scores_per_step: decisions.scores_per_step.unwrap_or(0),
            outcome,
        };
        Some((result, if self.trace { jsonl.into_inner() } else { Vec::new() }))
    }
}

/// What the battery records of each step, in this order: the decisions, the labeller, and
/// the JSON Lines of a traced episode (`None`: not traced).
type Recorder<'a, L> = ((&'a mut Decisions, &'a mut L), Option<&'a mut JsonlTrace<Vec<u8>>>);

fn recorder<'a, L>(
    decisions: &'a mut Decisions,
    labeller: &'a mut L,
    jsonl: Option<&'a mut JsonlTrace<Vec<u8>>>,
) -> Recorder<'a, L> {
    ((decisions, labeller), jsonl)
}
