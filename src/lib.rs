//! # Brooks: behavior-based robotics
//!
//! Agents made of simple sensorimotor loops plus an arbiter that decides, every step, which
//! loop drives the body (or how their commands blend). This crate is the framework and
//! knows nothing of any particular animal; the reference instantiation (the echolocating bat
//! of Nguyen & Vanderelst, SSCI 2022) is assembled in `brooks-bat` from `brooks-behaviors`
//! (its cues and loops), `brooks-arbiters` (the classic arbiters), `brooks-sen` (the learned
//! strategy-selection network) and `brooks-worlds` (EchoVR).
//!
//! The seams are four traits, in the order data flows through one step:
//!
//! | trait | from → to |
//! | --- | --- |
//! | [`Sensor`] | stimulus (what the world delivers) → percept |
//! | [`Cue`] / [`CueExtractor`] | percept → typed cue values, collected in a [`CueFrame`] |
//! | [`Behavior`] | cue frame → [`MotorCommand`] (every loop proposes every step) |
//! | [`Arbiter`] | percept + cues + proposals → [`Decision`] (a selection or a fused command) |
//!
//! An [`Agent`] composes them; a world implements the Gymnasium-shaped [`Environment`];
//! [`run_episode`] drives the two under one [`SeedTree`] and writes a per-step trace to a
//! [`TraceSink`]; [`battery::run_battery`] runs many episodes on all cores and labels them
//! with a [`battery::Labeller`] of the task's ([`battery::run_battery_batched`] flies a few
//! per core side by side, sensing their stimuli together with a [`BatchSensor`]). Open sets
//! (loops, arbiters, cue extractors) are chosen by name through a [`registry::Registry`].
//! The exact order of operations is `specs/semantics.md`, each rule proved by a named test.
//!
//! Units are SI and live in names (`_m`, `_m_s`, `_rad_s`, `_db`); [`units`] holds the one
//! conversion from the paper's per-step units.

pub mod agent;
pub mod arbiter;
pub mod batch_env;
pub mod battery;
pub mod behavior;
pub mod body;
pub mod cue;
pub mod env;
pub mod episode;
pub mod isa;
pub mod lifecycle;
pub mod motor;
pub mod percept;
pub mod pose;
pub mod registry;
pub mod seed;
pub mod selection_env;
pub mod sensor;
pub mod spec;
pub mod trace;
pub mod units;

#[cfg(feature = "testkit")]
pub mod testkit;

/// The geometry crate of poses and positions, re-exported so that user crates share its version.
pub use nalgebra;

pub use agent::{Agent, AssemblyError, BoxedBehavior};
pub use arbiter::{Arbiter, ArbiterInput, Choice, Decision, GroundTruth, Layered, Reasons, ScoreKind};
pub use batch_env::{perceive_all, BatchError, BatchSelectionEnv};
pub use behavior::{Behavior, BehaviorContext};
pub use body::{Body, BodyModel, BodySpec, DifferentialDrive, Unicycle};
pub use cue::{Cue, CueContext, CueExtractor, CueFrame, CueKind};
pub use env::{EnvError, EnvInfo, Environment, Event, Transition};
pub use episode::{run_episode, EndOnLoop, EpisodeError, EpisodeRules, EpisodeSummary};
pub use lifecycle::{LifecycleEvent, LifecycleKind, LoopEnding, LoopStatus};
pub use motor::{CommandBounds, MotorCommand};
pub use percept::{BinauralEnvelope, Features};
pub use pose::Pose;
pub use registry::{Registry, RegistryError};
pub use seed::{Rng, SeedTree};
pub use selection_env::{SelectionEnv, Stepped};
pub use sensor::{BatchSensor, Sensor};
pub use trace::{JsonlTrace, NoTrace, TraceSink};
