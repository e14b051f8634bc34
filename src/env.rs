//! The episode interface of worlds, shaped after Gymnasium's `Env` (`gymnasium/core.py`).
//!
//! Contract, stated so that nobody has to guess:
//! - `reset(seed)` starts a new episode. Everything random in the episode derives from
//!   `seed`: two resets with the same seed followed by the same actions give bit-identical
//!   observations, rewards, flags and infos (`testkit::check_env` verifies it).
//! - `step(action)` advances one step and returns (observation, reward, terminated,
//!   truncated, info). `terminated` means the task reached a terminal state (capture of
//!   the last food, a collision, a boundary); `truncated` means a limit outside the task
//!   ended it (a time limit). Both may not be true at once.
//! - After `terminated` or `truncated`, `step` returns [`EnvError::EpisodeOver`] until the
//!   next `reset`. Before the first reset it returns [`EnvError::NotReset`].
//! - Observations are returned by reference to the environment's own buffer, so the hot
//!   path allocates nothing; copy what you keep.

use crate::arbiter::GroundTruth;
use crate::pose::Pose;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum EnvError {
    #[error("step() called before reset()")]
    NotReset,
    #[error("step() called after the episode ended; call reset()")]
    EpisodeOver,
    #[error("invalid action: {0}")]
    InvalidAction(String),
    #[error("step() called before the last step's stimulus was sensed (perceive it first)")]
    NotPerceived,
    #[error(transparent)]
    World(Box<dyn std::error::Error + Send + Sync>),
}

/// One step's result.
#[derive(Debug)]
pub struct Transition<'a, O: ?Sized, I> {
    pub observation: &'a O,
    pub reward: f64,
    pub terminated: bool,
    pub truncated: bool,
    pub info: I,
}

/// The episode interface of a world, under the contract of the [module doc](crate::env).
///
/// A corridor whose end wall stands 4.5–5.5 m ahead (drawn from the seed), in steps of 0.1 s:
///
/// ```
/// use brooks::testkit::{check_env, motor_command, ContractConfig};
/// use brooks::{EnvError, Environment, MotorCommand, SeedTree, Transition};
/// use rand::Rng as _;
///
/// struct Corridor {
///     /// Range to the wall, m: the observation.
///     range_m: f64,
///     steps: u32,
///     /// `None` before the first reset; `Some(true)` while an episode runs.
///     running: Option<bool>,
/// }
///
/// impl Environment for Corridor {
///     type Observation = f64;
///     type Action = MotorCommand;
///     type Info = ();
///
///     fn reset(&mut self, seed: u64) -> Result<(&f64, ()), EnvError> {
///         self.range_m = SeedTree::new(seed).child("start").rng().gen_range(4.5..5.5);
///         (self.steps, self.running) = (0, Some(true));
///         Ok((&self.range_m, ()))
///     }
///     fn step(&mut self, action: &MotorCommand) -> Result<Transition<'_, f64, ()>, EnvError> {
///         match self.running {
///             None => return Err(EnvError::NotReset),
///             Some(false) => return Err(EnvError::EpisodeOver),
///             Some(true) => {}
///         }
///         self.range_m -= action.linear_m_s * 0.1;
///         self.steps += 1;
///         let terminated = self.range_m < 0.2; // touched the wall
///         let truncated = !terminated && self.steps >= 100; // 10 s
///         self.running = Some(!(terminated || truncated));
///         let reward = if terminated { -1.0 } else { 0.0 };
///         Ok(Transition { observation: &self.range_m, reward, terminated, truncated, info: () })
///     }
///     fn observation(&self) -> &f64 {
///         &self.range_m
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let fresh = || Corridor { range_m: 0.0, steps: 0, running: None };
/// let mut world = fresh();
/// world.reset(7)?;
/// let end = loop {
///     let t = world.step(&MotorCommand::new(2.0, 0.0))?; // 0.2 m a step, towards the wall
///     if t.terminated || t.truncated {
///         break (t.terminated, t.reward);
///     }
/// };
/// assert_eq!(end, (true, -1.0)); // it reached the wall before the 10 s limit
/// assert!(matches!(world.step(&MotorCommand::STOP), Err(EnvError::EpisodeOver)));
/// // Determinism, flags and the refusals, over any seed and commands of up to 3 m/s.
/// let actions = proptest::collection::vec(motor_command(3.0, 1.0), 0..40);
/// check_env(fresh, actions, ContractConfig { cases: 64, ..ContractConfig::default() })?;
/// # Ok(())
/// # }
/// ```
pub trait Environment {
    type Observation: ?Sized;
    type Action: ?Sized;
    type Info;

    fn reset(&mut self, seed: u64) -> Result<(&Self::Observation, Self::Info), EnvError>;
    fn step(&mut self, action: &Self::Action) -> Result<Transition<'_, Self::Observation, Self::Info>, EnvError>;

    /// The current observation (the one the last `reset` or `step` returned).
    fn observation(&self) -> &Self::Observation;

    /// What the sensors would receive with nothing in view, drawn at the last reset, for
    /// agents that subtract a background. `None` when the world has no such notion.
    fn reference_observation(&self) -> Option<&Self::Observation> {
        None
    }
}

/// What happened at a step, in the terms every embodied world shares.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Event {
    #[default]
    Nothing,
    /// A target was reached (food caught). `object` indexes the world's object list.
    Capture { object: usize },
    /// The body touched an obstacle.
    Collision { object: usize },
    /// The body touched a goal (a flower to dock at): the task judges how.
    Contact { object: usize },
    /// The body crossed a named boundary of the test area.
    Boundary { name: Cow<'static, str> },
    /// A step or time limit ended the episode.
    TimeLimit,
}

/// What an embodied world's step info must tell the runner and traces.
///
/// A foraging world's step info: the body's pose, what happened, and the food's range for oracles:
///
/// ```
/// use brooks::nalgebra::Point2;
/// use brooks::{EnvInfo, Event, GroundTruth, Pose};
///
/// struct StepInfo {
///     pose: Pose,
///     event: Event,
///     food: Point2<f64>,
/// }
///
/// impl EnvInfo for StepInfo {
///     fn pose(&self) -> Pose {
///         self.pose
///     }
///     fn event(&self) -> &Event {
///         &self.event
///     }
///     fn ground_truth(&self) -> Option<&dyn GroundTruth> {
///         Some(self)
///     }
/// }
///
/// impl GroundTruth for StepInfo {
///     fn truth(&self, key: &str) -> Option<f64> {
///         (key == "target_distance_m").then(|| self.pose.distance_to(&self.food))
///     }
/// }
///
/// let (pose, food) = (Pose::new(1.0, 0.0, 0.0), Point2::new(1.0, 0.3));
/// let info = StepInfo { pose, event: Event::Capture { object: 0 }, food };
/// assert_eq!(info.event(), &Event::Capture { object: 0 }); // the food (object 0) was caught
/// let range_m = info.ground_truth().and_then(|t| t.truth("target_distance_m"));
/// assert!(range_m.is_some_and(|r| (r - 0.3).abs() < 1e-12));
/// ```
pub trait EnvInfo {
    fn pose(&self) -> Pose;
    fn event(&self) -> &Event;
    /// Privileged knowledge for oracle arbiters, if the world offers it.
    fn ground_truth(&self) -> Option<&dyn GroundTruth> {
        None
    }
}
