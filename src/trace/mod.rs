//! Per-step traces: what the runner records, and where it goes.
//!
//! A trace is JSON Lines: one `episode` line (the seed and everything needed to replay), one
//! `reset` line (the world's info at the start), one `step` line per step, one `end` line. The sink is a type parameter of the runner, so
//! [`NoTrace`] compiles to nothing on the hot path (after bonsai's tracer).

pub mod read;

use crate::arbiter::Decision;
use crate::lifecycle::LifecycleEvent;
use crate::motor::MotorCommand;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::io::Write;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum TraceError {
    #[error("trace output: {0}")]
    Io(#[from] std::io::Error),
    #[error("trace encoding: {0}")]
    Json(#[from] serde_json::Error),
}

/// The first line of an episode: enough to re-run it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeHeader {
    pub episode: u64,
    /// The episode's seed (its node in the run's seed tree).
    pub seed: u64,
    pub loops: Vec<String>,
    pub arbiter: String,
    /// Free-form description of the run (experiment name, spec file, …).
    #[serde(default)]
    pub label: String,
}

/// One step, as borrowed views of the agent's and world's state.
#[derive(Debug, Serialize)]
pub struct StepRecord<'a, P, F, I> {
    pub episode: u64,
    pub step: u64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub percept: Option<&'a P>,
    pub cues: &'a F,
    pub proposals: &'a [MotorCommand],
    pub decision: &'a Decision,
    pub command: MotorCommand,
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub lifecycle: &'a [LifecycleEvent],
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: &'a I,
}

/// How an episode ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEnd {
    pub episode: u64,
    pub steps: u64,
    pub total_reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub lifecycle: Vec<LifecycleEvent>,
    /// The loop ending that terminated the episode (rule 8b), if one did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_ending: Option<LifecycleEvent>,
}

/// Where records go. All methods but `record` default to doing nothing.
///
/// A sink that counts the steps each loop drove, in an episode of the toy echo world:
///
/// ```
/// use brooks::trace::{EpisodeEnd, StepRecord, TraceError};
/// use brooks::{run_episode, Agent, BinauralEnvelope, BoxedBehavior, EpisodeRules, SeedTree, TraceSink};
/// use brooks_arbiters::RandomChoice;
/// use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues};
/// use brooks_worlds::toy::{IdealEar, ToyInfo, ToySpec, ToyWorld};
///
/// #[derive(Default)]
/// struct Drove {
///     steps: [u64; 2],
///     episode_steps: Option<u64>,
/// }
///
/// impl TraceSink<BinauralEnvelope, EchoCues, ToyInfo> for Drove {
///     fn record(&mut self, r: &StepRecord<'_, BinauralEnvelope, EchoCues, ToyInfo>) -> Result<(), TraceError> {
///         if let Some(i) = r.decision.selected() {
///             self.steps[i] += 1;
///         }
///         Ok(())
///     }
///     fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
///         self.episode_steps = Some(end.steps);
///         Ok(())
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let loops: Vec<BoxedBehavior<EchoCues>> = vec![Box::new(Avoid), Box::new(Approach)];
/// let mut agent = Agent::new(IdealEar, EchoCueExtractor::default(), loops, RandomChoice, ToySpec::STEP_S)?;
/// let mut world = ToyWorld::new(ToySpec::corridor());
/// let (mut drove, rules) = (Drove::default(), EpisodeRules::capped(400));
/// let summary = run_episode(&mut agent, &mut world, 0, SeedTree::new(3), &rules, "demo", &mut drove)?;
/// // One record per step, each naming the loop that drove; the end once, with the step count.
/// assert_eq!(drove.episode_steps, Some(summary.end.steps));
/// assert_eq!(drove.steps.iter().sum::<u64>(), summary.end.steps);
/// # Ok(())
/// # }
/// ```
pub trait TraceSink<P, F, I> {
    fn begin_episode(&mut self, _header: &EpisodeHeader) -> Result<(), TraceError> {
        Ok(())
    }
    /// The world's info at reset (the start pose), before the first step.
    fn reset(&mut self, _episode: u64, _info: &I) -> Result<(), TraceError> {
        Ok(())
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError>;
    fn end_episode(&mut self, _end: &EpisodeEnd) -> Result<(), TraceError> {
        Ok(())
    }
    /// Whether records should carry the percept (larger traces, needed for echo figures).
    fn wants_percepts(&self) -> bool {
        false
    }
}

/// Records nothing, costs nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoTrace;

impl<P, F, I> TraceSink<P, F, I> for NoTrace {
    #[inline(always)]
    fn record(&mut self, _record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        Ok(())
    }
}

impl<P, F, I, T: TraceSink<P, F, I> + ?Sized> TraceSink<P, F, I> for &mut T {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        (**self).begin_episode(header)
    }
    fn reset(&mut self, episode: u64, info: &I) -> Result<(), TraceError> {
        (**self).reset(episode, info)
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        (**self).record(record)
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        (**self).end_episode(end)
    }
    fn wants_percepts(&self) -> bool {
        (**self).wants_percepts()
    }
}

/// A sink that may be absent (a trace kept for some episodes only): `None` records nothing.
impl<P, F, I, T: TraceSink<P, F, I>> TraceSink<P, F, I> for Option<T> {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        self.as_mut().map_or(Ok(()), |t| t.begin_episode(header))
    }
    fn reset(&mut self, episode: u64, info: &I) -> Result<(), TraceError> {
        self.as_mut().map_or(Ok(()), |t| t.reset(episode, info))
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        self.as_mut().map_or(Ok(()), |t| t.record(record))
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        self.as_mut().map_or(Ok(()), |t| t.end_episode(end))
    }
    fn wants_percepts(&self) -> bool {
        self.as_ref().is_some_and(|t| t.wants_percepts())
    }
}

/// Two sinks at once (a file and an outcome labeller).
impl<P, F, I, A: TraceSink<P, F, I>, B: TraceSink<P, F, I>> TraceSink<P, F, I> for (A, B) {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        self.0.begin_episode(header)?;
        self.1.begin_episode(header)
    }
    fn reset(&mut self, episode: u64, info: &I) -> Result<(), TraceError> {
        self.0.reset(episode, info)?;
        self.1.reset(episode, info)
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        self.0.record(record)?;
        self.1.record(record)
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        self.0.end_episode(end)?;
        self.1.end_episode(end)
    }
    fn wants_percepts(&self) -> bool {
        self.0.wants_percepts() || self.1.wants_percepts()
    }
}

#[derive(Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
enum Line<'a, T> {
    Episode(&'a EpisodeHeader),
    Reset { episode: u64, info: &'a T },
    Step(&'a T),
    End(&'a EpisodeEnd),
}

/// Writes JSON Lines.
pub struct JsonlTrace<W: Write> {
    out: W,
    percepts: bool,
}

impl<W: Write> JsonlTrace<W> {
    pub fn new(out: W) -> Self {
        Self { out, percepts: false }
    }

    /// Also write each step's percept.
    pub fn with_percepts(mut self, on: bool) -> Self {
        self.percepts = on;
        self
    }

    pub fn into_inner(self) -> W {
        self.out
    }

    fn line<T: Serialize>(&mut self, line: &Line<'_, T>) -> Result<(), TraceError> {
        serde_json::to_writer(&mut self.out, line)?;
        self.out.write_all(b"\n")?;
        Ok(())
    }
}

impl<P: Serialize, F: Serialize, I: Serialize, W: Write> TraceSink<P, F, I> for JsonlTrace<W> {
    fn begin_episode(&mut self, header: &EpisodeHeader) -> Result<(), TraceError> {
        self.line::<()>(&Line::Episode(header))
    }
    fn reset(&mut self, episode: u64, info: &I) -> Result<(), TraceError> {
        self.line(&Line::Reset { episode, info })
    }
    fn record(&mut self, record: &StepRecord<'_, P, F, I>) -> Result<(), TraceError> {
        self.line(&Line::Step(record))
    }
    fn end_episode(&mut self, end: &EpisodeEnd) -> Result<(), TraceError> {
        self.line::<()>(&Line::End(end))?;
        self.out.flush()?;
        Ok(())
    }
    fn wants_percepts(&self) -> bool {
        self.percepts
    }
}

/// A parsed line of a JSON Lines trace, for tools that read traces back (replay, figures).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum TraceLine {
    Episode(EpisodeHeader),
    Reset { episode: u64, info: serde_json::Value },
    Step(serde_json::Map<String, serde_json::Value>),
    End(EpisodeEnd),
}

/// The loop names of a header as the borrowed names agents use.
pub fn loop_names(names: &[Cow<'static, str>]) -> Vec<String> {
    names.iter().map(|n| n.to_string()).collect()
}
