//! Batteries in lock-step: each thread flies a few episodes side by side ("lanes") and
//! senses their new stimuli with one call of a [`BatchSensor`] per group, which gives each
//! the percept it would get alone (`specs/semantics.md`, rule 7b). An episode's seed is its
//! index's, and a lane resets its agent and world for each episode, so the report is the
//! one [`super::run_battery`] gives, whatever the number of threads and lanes
//! (`worlds/tests/experiments.rs`). What it saves is the sensor's time: the cochlea runs
//! the recurrences of several recordings in the lanes of one SIMD register.

use super::{run_attempts, BatteryConfig, BatteryError, BatteryReport, Decisions, Episode, Kept, Labeller, Recorder};
use crate::agent::{Agent, AssemblyError};
use crate::arbiter::Arbiter;
use crate::batch_env::MOST_PER_CALL;
use crate::cue::CueExtractor;
use crate::env::{EnvInfo, Environment};
use crate::episode::{EpisodeRun, EpisodeSummary};
use crate::motor::MotorCommand;
use crate::sensor::{BatchSensor, Sensor};
use crate::trace::JsonlTrace;
use rayon::prelude::*;
use serde::Serialize;
use smallvec::SmallVec;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An episode's index, and what became of it.
type Done<O> = (u64, Result<Option<Kept<O>>, BatteryError>);

/// The lanes sensed in one call.
type LaneGroup<'g, 'a, E, S, X, A, L> = SmallVec<[&'g mut Lane<'a, E, S, X, A, L>; MOST_PER_CALL]>;

/// [`super::run_battery`] with the episodes of each thread flown side by side,
/// `config.lanes` at a time (0: the sensor's batch width), their stimuli sensed together.
pub fn run_battery_batched<E, S, X, A, L>(
    make_world: impl Fn() -> E + Sync,
    make_agent: impl Fn() -> Result<Agent<S, X, A>, AssemblyError> + Sync,
    make_labeller: impl Fn() -> L + Sync,
    config: &BatteryConfig,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<BatteryReport<L::Outcome>, BatteryError>
where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo + Serialize,
    S: BatchSensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept> + Send,
    X::Frame: Serialize,
    A: Arbiter<S::Percept, X::Frame> + Send,
    Agent<S, X, A>: Send,
    L: Labeller<S::Percept, X::Frame, E::Info>,
{
    let first = make_agent()?;
    let loops = crate::trace::loop_names(first.loop_names());
    let lanes = match config.lanes {
        0 => first.into_sensor().batch_width(),
        n => n,
    }
    .max(1);
    let threads = rayon::current_num_threads();
    run_attempts(config, loops, progress, |episodes| {
        // The threads take the chunk's episodes in turn from one counter, so that all
        // lanes stay busy until the chunk runs out.
        let next = AtomicUsize::new(0);
        let mut results: Vec<Done<L::Outcome>> = (0..threads)
            .into_par_iter()
            .flat_map_iter(|_| {
                let mut done = Vec::new();
                if let Err(e) = fly(
                    &make_world,
                    &make_agent,
                    &make_labeller,
                    lanes,
                    episodes,
                    &next,
                    config,
                    &mut done,
                ) {
                    done.push((u64::MAX, Err(e)));
                }
                done
            })
            .collect();
        results.sort_by_key(|(index, _)| *index);
        results.into_iter().map(|(_, r)| r).collect()
    })
}

/// One thread's lanes, until the chunk's episodes run out; each finished (or failed)
/// episode's result goes to `done` under its index.
#[allow(clippy::too_many_arguments)]
fn fly<E, S, X, A, L>(
    make_world: &(impl Fn() -> E + Sync),
    make_agent: &(impl Fn() -> Result<Agent<S, X, A>, AssemblyError> + Sync),
    make_labeller: &(impl Fn() -> L + Sync),
    lanes: usize,
    episodes: &[Episode<'_>],
    next: &AtomicUsize,
    config: &BatteryConfig,
    done: &mut Vec<Done<L::Outcome>>,
) -> Result<(), BatteryError>
where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo + Serialize,
    S: BatchSensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept>,
    X::Frame: Serialize,
    A: Arbiter<S::Percept, X::Frame>,
    L: Labeller<S::Percept, X::Frame, E::Info>,
{
    if next.load(Ordering::Relaxed) >= episodes.len() {
        return Ok(());
    }
    let mut sensor = make_agent()?.into_sensor();
    let mut lanes: Vec<Lane<'_, E, S, X, A, L>> = (0..lanes)
        .map(|_| {
            Ok(Lane {
                agent: make_agent()?,
                world: make_world(),
                labeller: make_labeller(),
                decisions: Decisions::default(),
                flight: None,
            })
        })
        .collect::<Result<_, AssemblyError>>()?;
    loop {
        // Idle lanes take the next episodes: reset and first percept, alone (once an
        // episode, so not worth a batch).
        for lane in lanes.iter_mut().filter(|l| l.flight.is_none()) {
            if let Some(episode) = episodes.get(next.fetch_add(1, Ordering::Relaxed)) {
                if config.cancelled() {
                    done.push((episode.index, Err(BatteryError::Cancelled)));
                    return Ok(());
                }
                if let Err(e) = lane.start(episode) {
                    done.push((episode.index, Err(e)));
                    return Ok(());
                }
            }
        }
        if lanes.iter().all(|l| l.flight.is_none()) {
            return Ok(());
        }
        // Rules 3–8 in every lane; a lane whose episode ended hands in its result.
        for lane in lanes.iter_mut() {
            if let Some((index, result)) = lane.advance() {
                let failed = result.is_err();
                done.push((index, result));
                if failed {
                    return Ok(());
                }
            }
        }
        // Rule 7: the lanes still flying sense their new stimuli, a group per call.
        sense_waiting(&mut sensor, &mut lanes);
    }
}

/// A lane: an agent, a world, a labeller and the decision record, reused across the
/// episodes it flies, and the episode in flight.
struct Lane<'a, E: Environment, S: Sensor, X: CueExtractor<S::Percept>, A, L> {
    agent: Agent<S, X, A>,
    world: E,
    labeller: L,
    decisions: Decisions,
    flight: Option<Flight<'a, E::Info>>,
}

/// The episode a lane flies: which, how far, its trace, and whether the agent waits for
/// the percept of the world's new stimulus.
struct Flight<'a, I> {
    episode: &'a Episode<'a>,
    run: EpisodeRun<I>,
    jsonl: JsonlTrace<Vec<u8>>,
    awaits_percept: bool,
}

impl<'a, E, S, X, A, L> Lane<'a, E, S, X, A, L>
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
    /// Rule 0 and the first percept of `episode`.
    fn start(&mut self, episode: &'a Episode<'a>) -> Result<(), BatteryError> {
        let mut jsonl = JsonlTrace::new(Vec::new()).with_percepts(episode.percepts);
        let mut sink = Recorder::new(
            &mut self.decisions,
            &mut self.labeller,
            episode.trace.then_some(&mut jsonl),
        );
        let run = EpisodeRun::start(
            &mut self.agent,
            &mut self.world,
            episode.index,
            episode.seed,
            episode.rules,
            episode.label,
            &mut sink,
        )
        .map_err(|source| BatteryError::Episode {
            index: episode.index,
            source,
        })?;
        self.flight = Some(Flight {
            episode,
            run,
            jsonl,
            awaits_percept: false,
        });
        Ok(())
    }

    /// One step of the episode in flight: its index and result when it ended (the lane is
    /// then idle), else `None` and the agent waits for its percept.
    fn advance(&mut self) -> Option<Done<L::Outcome>> {
        let flight = self.flight.as_mut()?;
        let episode = flight.episode;
        let mut sink = Recorder::new(
            &mut self.decisions,
            &mut self.labeller,
            episode.trace.then_some(&mut flight.jsonl),
        );
        let summary: EpisodeSummary<E::Info> =
            match flight
                .run
                .advance(&mut self.agent, &mut self.world, episode.rules, &mut sink)
            {
                Ok(None) => {
                    flight.awaits_percept = true;
                    return None;
                }
                Ok(Some(summary)) => summary,
                Err(source) => {
                    self.flight = None;
                    let index = episode.index;
                    return Some((index, Err(BatteryError::Episode { index, source })));
                }
            };
        let flight = self.flight.take()?;
        let kept = episode.keep(&summary, &mut self.labeller, &mut self.decisions, flight.jsonl);
        Some((episode.index, Ok(kept)))
    }
}

impl<E: Environment, S: Sensor, X: CueExtractor<S::Percept>, A, L> Lane<'_, E, S, X, A, L> {
    fn awaits_percept(&self) -> bool {
        self.flight.as_ref().is_some_and(|f| f.awaits_percept)
    }
}

/// Rule 7 for the lanes that wait for a percept: one sensor call per group of the sensor's
/// batch width, then each agent's cues.
fn sense_waiting<E, S, X, A, L>(sensor: &mut S, lanes: &mut [Lane<'_, E, S, X, A, L>])
where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    S: BatchSensor,
    X: CueExtractor<S::Percept>,
    A: Arbiter<S::Percept, X::Frame>,
{
    let width = sensor.batch_width().clamp(1, MOST_PER_CALL);
    let mut waiting = lanes.iter_mut().filter(|l| l.awaits_percept()).peekable();
    let mut group: LaneGroup<'_, '_, E, S, X, A, L> = SmallVec::new();
    while waiting.peek().is_some() {
        group.extend(waiting.by_ref().take(width));
        {
            let mut stimuli: SmallVec<[&S::Stimulus; MOST_PER_CALL]> = SmallVec::new();
            let mut percepts: SmallVec<[&mut S::Percept; MOST_PER_CALL]> = SmallVec::new();
            for lane in group.iter_mut() {
                let lane = &mut **lane;
                stimuli.push(lane.world.observation());
                percepts.push(lane.agent.percept_mut());
            }
            sensor.sense_batch(&stimuli, &mut percepts);
        }
        for lane in group.drain(..) {
            lane.agent.extract_cues();
            if let Some(flight) = lane.flight.as_mut() {
                flight.awaits_percept = false;
            }
        }
    }
}
