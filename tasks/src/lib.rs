//! # brooks-tasks: what every tool needs of a task
//!
//! A task is everything a tool needs to fly one kind of agent in one kind of world: its
//! registries (loops, arbiters, object classes), its outcome labels and which are failures,
//! its percept's channels, its default policy, its training environment. The reference bat
//! (`brooks-bat`, task `foraging`) and nectar docking (`brooks-docking`, task `docking`)
//! implement [`Task`]; so does a user's crate. Every tool — `brooks run`, `compare`, `train`,
//! `replay`, `view` — resolves an experiment's task through a
//! [`TaskRegistry`] and never guesses it from a cue or labeller name.
//!
//! | module | holds |
//! | --- | --- |
//! | [`task`] | the [`Task`] trait, its outcome labels, percept channels and parts |
//! | [`registry`] | [`TaskRegistry`]: tasks by name, the default first |
//! | [`request`] | what a tool asks: a battery, a replay, a training run, a timing |
//! | [`report`] | a battery's results as every tool reads them |
//! | [`run_label`] | what a trace's header says so that its run can be rebuilt |
//! | [`driver`] | the pieces every task's implementation shares: the timing loop |

pub mod driver;
mod error;
pub mod registry;
pub mod report;
pub mod request;
pub mod run_label;
pub mod task;

pub use error::{TaskError, TaskSource};
pub use registry::{TaskRegistry, TASK_KEY};
pub use report::{Labelled, Rate, TaskReport};
pub use request::{
    ArbiterRequest, BankRequest, BatteryRequest, BenchFigures, BenchRequest, ReplayRequest, Replayed, TrainRequest,
    Trained,
};
pub use run_label::RunLabel;
pub use task::{OutcomeLabel, Part, PerceptChannel, Task};
