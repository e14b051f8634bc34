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
pub trait EnvInfo {
    fn pose(&self) -> Pose;
    fn event(&self) -> &Event;
    /// Privileged knowledge for oracle arbiters, if the world offers it.
    fn ground_truth(&self) -> Option<&dyn GroundTruth> {
        None
    }
}
