//! Batteries in lock-step: each thread flies a few episodes side by side ("lanes") and
//! senses their new stimuli with one call of a [`BatchSensor`] per group, which gives each
//! the percept it would get alone (`specs/semantics.md`, rule 7b). An episode's seed is its
//! index's, and a lane resets its agent and world for each episode, so the report is the
//! one [`super::run_battery`] gives, whatever the number of threads and lanes, also when an
//! episode fails or the battery is cancelled (`tests/battery.rs`, and with EchoVR
//! `worlds/tests/experiments.rs`). What it saves is the sensor's time: the cochlea runs
//! the recurrences of several recordings in the lanes of one SIMD register.

use super::{recorder, run_attempts, BatteryConfig, BatteryError, BatteryReport, Decisions, Episode, Kept, Labeller};
use crate::agent::{Agent, AssemblyError};
use crate::arbiter::Arbiter;
use crate::batch_env::{sense_waiting, AwaitsPercept};
use crate::cue::CueExtractor;
use crate::env::{EnvInfo, Environment};
use crate::episode::{EpisodeRun, EpisodeSummary};
use crate::motor::MotorCommand;
use crate::sensor::{BatchSensor, Sensor};
use crate::trace::JsonlTrace;
use rayon::prelude::*;
use serde::Serialize;
use std::sync::atomic::{AtomicUsize, Ordering};

/// An episode's index, and what became of it.
type Done<O> = (u64, Result<Option<Kept<O>>, BatteryError>);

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
    let threads = rayon::current_num_threads().max(1);
    run_attempts(config, loops, progress, |episodes| {
        // The threads take the chunk's episodes in turn from one counter, so that all
        // lanes stay busy until the chunk runs out; a small chunk gets fewer lanes.
        let next = AtomicUsize::new(0);
        let lanes = lanes.min(episodes.len().div_ceil(threads)).max(1);
        let mut results: Vec<Done<L::Outcome>> = (0..threads)
            .into_par_iter()
            .flat_map_iter(|_| {
                let mut done = Vec::new();
                fly(
                    &make_world,
                    &make_agent,
                    &make_labeller,
                    lanes,
                    episodes,
                    &next,
                    config,
                    &mut done,
                );
                done
            })
            .collect();
        results.sort_by_key(|(index, _)| *index);
        results.into_iter().map(|(_, r)| r).collect()
    })
}

/// One thread's lanes, until the chunk's episodes run out: each episode it takes gets
/// exactly one result in `done`, under its index (as in `run_battery`, an episode that fails
/// or is cancelled does not stop the others).
#[allow(clippy::too_many_arguments)]
fn fly<E, S, X, A, L>(
    make_world: &(impl Fn() -> E + Sync),
    make_agent: &(impl Fn() -> Result<Agent<S, X, A>, AssemblyError> + Sync),
    make_labeller: &(impl Fn() -> L + Sync),
    most_lanes: usize,
    episodes: &[Episode<'_>],
    next: &AtomicUsize,
    config: &BatteryConfig,
    done: &mut Vec<Done<L::Outcome>>,
) where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    E::Info: EnvInfo + Serialize,
    S: BatchSensor,
    S::Percept: Serialize,
    X: CueExtractor<S::Percept>,
    X::Frame: Serialize,
    A: Arbiter<S::Percept, X::Frame>,
    L: Labeller<S::Percept, X::Frame, E::Info>,
{
    // Built when the first episode needs them, so that a thread that finds the chunk
    // taken builds nothing.
    let mut sensor: Option<S> = None;
    let mut lanes: Vec<Lane<'_, E, S, X, A, L>> = Vec::with_capacity(most_lanes);
    let build = |sensor: &mut Option<S>| -> Result<Lane<'_, E, S, X, A, L>, AssemblyError> {
        if sensor.is_none() {
            *sensor = Some(make_agent()?.into_sensor());
        }
        Ok(Lane {
            agent: make_agent()?,
            world: make_world(),
            labeller: make_labeller(),
            decisions: Decisions::default(),
            flight: None,
        })
    };
    loop {
        // Idle lanes take the next episodes: reset and first percept, alone (once an
        // episode, so not worth a batch).
        'lanes: for lane in 0..most_lanes {
            while lanes.get(lane).is_none_or(|l| l.flight.is_none()) {
                let Some(episode) = episodes.get(next.fetch_add(1, Ordering::Relaxed)) else {
                    break 'lanes;
                };
                if config.cancelled() {
                    done.push((episode.index, Err(BatteryError::Cancelled)));
                    continue;
                }
                if lane == lanes.len() {
                    match build(&mut sensor) {
                        Ok(new) => lanes.push(new),
                        Err(e) => {
                            done.push((episode.index, Err(BatteryError::Assembly(e))));
                            continue;
                        }
                    }
                }
                if let Err(e) = lanes[lane].start(episode) {
                    done.push((episode.index, Err(e)));
                }
            }
        }
        if lanes.iter().all(|l| l.flight.is_none()) {
            return;
        }
        // Rules 3–8 in every lane; a lane whose episode ended (or failed) hands in its
        // result and is idle.
        done.extend(lanes.iter_mut().filter_map(Lane::advance));
        // Rule 7: the lanes still flying sense their new stimuli, a group per call.
        if let Some(sensor) = sensor.as_mut() {
            sense_waiting(sensor, lanes.iter_mut());
        }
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
        let mut sink = recorder(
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
        let mut sink = recorder(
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

impl<E, S, X, A, L> AwaitsPercept<S> for Lane<'_, E, S, X, A, L>
where
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
    S: Sensor,
    X: CueExtractor<S::Percept>,
    A: Arbiter<S::Percept, X::Frame>,
{
    fn awaits_percept(&self) -> bool {
        self.flight.as_ref().is_some_and(|f| f.awaits_percept)
    }
    fn stimulus_and_percept(&mut self) -> (&S::Stimulus, &mut S::Percept) {
        (self.world.observation(), self.agent.percept_mut())
    }
    fn extract_cues(&mut self) {
        self.agent.extract_cues();
        if let Some(flight) = self.flight.as_mut() {
            flight.awaits_percept = false;
        }
    }
}
