//! Many selection environments stepped together, their stimuli sensed in one call.
//!
//! In EchoVR most of a step is the cochlea, whose filters are chains of dependent operations
//! that leave most of a core idle; the chains of other environments fill it. So a batch steps
//! each of its environments up to its perception ([`SelectionEnv`]'s loop, world, record
//! and episode end), then senses all their new stimuli with one [`BatchSensor`] call, then
//! extracts each one's cues. Each environment's percepts, rewards, flags and infos are the
//! bits the environment gives stepped alone (`worlds/tests/batch_env.rs`): the batch changes
//! when things are computed, never what.
//!
//! Like Gymnasium's vector environments, the batch is driven from outside: one action per
//! environment per step, and the caller resets an environment whose episode ended before
//! stepping it again (the autoreset rule is the caller's, as the seeds are).

use crate::agent::AssemblyError;
use crate::cue::CueExtractor;
use crate::env::{EnvError, Environment};
use crate::motor::MotorCommand;
use crate::selection_env::{SelectionEnv, Stepped};
use crate::sensor::{BatchSensor, Sensor};
use smallvec::SmallVec;
use thiserror::Error;

/// The most stimuli one sensor call takes: the inline capacity of the lists handed to the
/// sensor, so that a step allocates nothing.
pub(crate) const MOST_PER_CALL: usize = 8;

/// An environment of the batch refused a step (the others have stepped and sensed).
#[derive(Debug, Error)]
#[error("environment {index} of the batch: {source}")]
pub struct BatchError {
    pub index: usize,
    #[source]
    pub source: EnvError,
}

/// `N` selection environments and the sensor that senses for all of them.
pub struct BatchSelectionEnv<E: Environment, S: BatchSensor, X: CueExtractor<S::Percept>> {
    envs: Vec<SelectionEnv<E, S, X>>,
    sensor: S,
    /// The last step's results (kept from step to step, so that stepping allocates nothing).
    stepped: Vec<Stepped<E::Info>>,
    /// The same for [`BatchSelectionEnv::step_some`]: `None` for the environments left alone.
    some: Vec<Option<Stepped<E::Info>>>,
}

impl<E, S, X> BatchSelectionEnv<E, S, X>
where
    S: BatchSensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    /// The batch of `envs`, sensed by `sensor` (one like the environments' own: a
    /// [`BatchSensor`] carries no state, so one instance serves them all).
    pub fn new(envs: Vec<SelectionEnv<E, S, X>>, sensor: S) -> Result<Self, AssemblyError> {
        if envs.is_empty() {
            return Err(AssemblyError::EmptyBatch);
        }
        let (stepped, some) = (Vec::with_capacity(envs.len()), Vec::with_capacity(envs.len()));
        Ok(Self {
            envs,
            sensor,
            stepped,
            some,
        })
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Never true: [`BatchSelectionEnv::new`] refuses an empty batch.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    pub fn envs(&self) -> &[SelectionEnv<E, S, X>] {
        &self.envs
    }

    /// Environment `index`, e.g. to read its observation or its world.
    pub fn env(&self, index: usize) -> Option<&SelectionEnv<E, S, X>> {
        self.envs.get(index)
    }

    /// Environment `index`, to change its world between episodes or phases (a curriculum's
    /// task). Stepping it here steps it alone, with its own sensor.
    pub fn env_mut(&mut self, index: usize) -> Option<&mut SelectionEnv<E, S, X>> {
        self.envs.get_mut(index)
    }

    /// Reset environment `index` with `seed` ([`Environment::reset`] of that environment:
    /// resets are rare, so each senses its own).
    pub fn reset(&mut self, index: usize, seed: u64) -> Result<(), BatchError> {
        let env = self.envs.get_mut(index).ok_or_else(|| BatchError {
            index,
            source: EnvError::InvalidAction(format!("no environment {index}")),
        })?;
        env.reset(seed)
            .map(|_| ())
            .map_err(|source| BatchError { index, source })
    }

    /// Step every environment with its action (`actions[i]` for environment i) and return
    /// what each step gave; the observations are read from [`BatchSelectionEnv::env`].
    ///
    /// On a refused step (an environment not reset, its episode over, a bad action, the
    /// world's error) the other environments still step and sense, and the first refusal is
    /// returned.
    pub fn step(&mut self, actions: &[usize]) -> Result<&[Stepped<E::Info>], BatchError> {
        self.check_actions(actions.len())?;
        self.stepped.clear();
        let stepped = &mut self.stepped;
        let refused = act_and_perceive(
            &mut self.envs,
            &mut self.sensor,
            actions.iter().copied().map(Some),
            |s| {
                if let Some(s) = s {
                    stepped.push(s);
                }
            },
        );
        match refused {
            Some(e) => Err(e),
            None => Ok(&self.stepped),
        }
    }

    /// One action per environment, or the error that says how many there were.
    fn check_actions(&self, actions: usize) -> Result<(), BatchError> {
        if actions == self.envs.len() {
            return Ok(());
        }
        Err(BatchError {
            index: actions.min(self.envs.len()),
            source: EnvError::InvalidAction(format!("{actions} actions for {} environments", self.envs.len())),
        })
    }

    /// Step the environments whose `actions[i]` is `Some` (the others do not move) and
    /// return what each gave, `None` for those left alone; e.g. a trainer whose other
    /// environments spend this step on a reset. Errors as [`BatchSelectionEnv::step`].
    pub fn step_some(&mut self, actions: &[Option<usize>]) -> Result<&[Option<Stepped<E::Info>>], BatchError> {
        self.check_actions(actions.len())?;
        self.some.clear();
        let some = &mut self.some;
        let refused = act_and_perceive(&mut self.envs, &mut self.sensor, actions.iter().copied(), |s| {
            some.push(s);
        });
        match refused {
            Some(e) => Err(e),
            None => Ok(&self.some),
        }
    }
}

/// Each environment acts on its action (`None`: it stays), what it gave goes to `keep` in
/// order (`None` for those that stayed or refused), then those that acted are sensed
/// together. Returns the first refusal.
fn act_and_perceive<E, S, X>(
    envs: &mut [SelectionEnv<E, S, X>],
    sensor: &mut S,
    actions: impl Iterator<Item = Option<usize>>,
    mut keep: impl FnMut(Option<Stepped<E::Info>>),
) -> Option<BatchError>
where
    S: BatchSensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    let mut refused = None;
    for (index, (env, action)) in envs.iter_mut().zip(actions).enumerate() {
        match action.map(|a| env.act(a)) {
            Some(Ok(stepped)) => keep(Some(stepped)),
            Some(Err(source)) => {
                keep(None);
                refused.get_or_insert(BatchError { index, source });
            }
            None => keep(None),
        }
    }
    // Those that refused or stayed wait for no percept, and `perceive_all` passes them by.
    perceive_all(sensor, envs.iter_mut());
    refused
}

/// Rule 7 for many environments that have acted ([`SelectionEnv::act`]): their new stimuli
/// sensed by `sensor`, one call per group of its [`BatchSensor::batch_width`], then each
/// one's cues. Each gets the percept and cues its own sensor would give it
/// ([`SelectionEnv::perceive`]). Environments that wait for no percept are left alone.
pub fn perceive_all<'a, E, S, X>(sensor: &mut S, envs: impl IntoIterator<Item = &'a mut SelectionEnv<E, S, X>>)
where
    S: BatchSensor + 'a,
    X: CueExtractor<S::Percept> + 'a,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus> + 'a,
{
    sense_waiting(sensor, envs);
}

/// An agent beside the stimulus it is to perceive: an environment that has acted, a
/// battery's lane.
pub(crate) trait AwaitsPercept<S: Sensor> {
    /// Whether it waits for the percept of its stimulus.
    fn awaits_percept(&self) -> bool;
    /// The world's stimulus and the agent's percept, for a batch's sensor to write.
    fn stimulus_and_percept(&mut self) -> (&S::Stimulus, &mut S::Percept);
    /// The cue frame of the percept the sensor wrote (rule 2), ending rule 7.
    fn extract_cues(&mut self);
}

impl<E, S, X> AwaitsPercept<S> for SelectionEnv<E, S, X>
where
    S: Sensor,
    X: CueExtractor<S::Percept>,
    E: Environment<Action = MotorCommand, Observation = S::Stimulus>,
{
    fn awaits_percept(&self) -> bool {
        SelectionEnv::awaits_percept(self)
    }
    fn stimulus_and_percept(&mut self) -> (&S::Stimulus, &mut S::Percept) {
        SelectionEnv::stimulus_and_percept(self)
    }
    fn extract_cues(&mut self) {
        SelectionEnv::extract_cues(self);
    }
}

/// Rule 7 for those of `waiting` that wait for a percept: one `sensor` call per group of
/// its batch width, then each one's cues. Allocates nothing.
pub(crate) fn sense_waiting<'a, S, T>(sensor: &mut S, waiting: impl IntoIterator<Item = &'a mut T>)
where
    S: BatchSensor,
    T: AwaitsPercept<S> + 'a,
{
    let width = sensor.batch_width().clamp(1, MOST_PER_CALL);
    let mut group: SmallVec<[&mut T; MOST_PER_CALL]> = SmallVec::new();
    let mut pending = waiting.into_iter().filter(|e| e.awaits_percept()).peekable();
    while pending.peek().is_some() {
        group.extend(pending.by_ref().take(width));
        {
            let mut stimuli: SmallVec<[&S::Stimulus; MOST_PER_CALL]> = SmallVec::new();
            let mut percepts: SmallVec<[&mut S::Percept; MOST_PER_CALL]> = SmallVec::new();
            for one in group.iter_mut() {
                let (stimulus, percept) = one.stimulus_and_percept();
                stimuli.push(stimulus);
                percepts.push(percept);
            }
            sensor.sense_batch(&stimuli, &mut percepts);
        }
        for one in group.drain(..) {
            one.extract_cues();
        }
    }
}
