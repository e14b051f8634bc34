//! What can go wrong when a tool asks a task for something, as one typed error.

use thiserror::Error;

/// A task's own error, kept whole so that its message reaches the user unchanged.
pub type TaskSource = Box<dyn std::error::Error + Send + Sync>;

#[derive(Debug, Error)]
pub enum TaskError {
    /// An experiment, schedule or trace names a task this program does not have.
    #[error("{origin}: key `{key}`: unknown task `{name}`; registered: {}", .known.join(", "))]
    UnknownTask {
        origin: String,
        key: String,
        name: String,
        known: Vec<String>,
    },
    /// A second task under a name already taken.
    #[error("a task called `{0}` is already registered")]
    Duplicate(String),
    /// The task has no such part (no training environment, no default policy, …).
    #[error("task `{task}` {what}")]
    Unsupported { task: String, what: String },
    /// A key of a file that is not what the tool or the task needs.
    #[error("{origin}: key `{key}`: {reason}")]
    Key {
        origin: String,
        key: String,
        reason: String,
    },
    /// A request that cannot be run (an empty battery, a bad bank name, …).
    #[error("{0}")]
    Invalid(String),
    /// The task's own error.
    #[error(transparent)]
    Task(TaskSource),
}

impl TaskError {
    /// The task's own error `e`.
    pub fn task(e: impl Into<TaskSource>) -> Self {
        Self::Task(e.into())
    }
}
