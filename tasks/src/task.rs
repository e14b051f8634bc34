//! The task interface: what a task crate implements once so that every tool serves it.

use crate::error::TaskError;
use crate::report::TaskReport;
use crate::request::{BatteryRequest, BenchFigures, BenchRequest, ReplayRequest, Replayed, TrainRequest, Trained};
use brooks::battery::Verdict;
use brooks::registry::Registry;
use brooks::trace::read::RecordedEpisode;
use brooks_sen::train::Observer;
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::experiment::{ExperimentSpec, World};
use std::sync::Arc;

/// An outcome label a task declares, and whether it counts as a failure (a viewer colours
/// failures apart; a property or a sweep may count them).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct OutcomeLabel {
    pub name: String,
    pub failure: bool,
}

impl OutcomeLabel {
    pub fn success(name: &str) -> Self {
        Self {
            name: name.into(),
            failure: false,
        }
    }

    pub fn failure(name: &str) -> Self {
        Self {
            name: name.into(),
            failure: true,
        }
    }
}

/// One named channel of a task's percept as traces record it (`--trace-percepts`): where it
/// sits in the recorded percept and what its rows are.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PerceptChannel {
    /// `envelope`, `spectrum`, …
    pub name: String,
    /// A JSON pointer into the recorded percept (`""` for the whole percept, `/envelope`).
    pub pointer: String,
    /// What its rows are (`left ear, right ear`), and its unit.
    pub description: String,
}

/// A named part of a task (a loop, an arbiter) with what it does.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Part {
    pub name: String,
    pub description: String,
}

impl Part {
    pub fn new(name: &str, description: &str) -> Self {
        Self {
            name: name.into(),
            description: description.into(),
        }
    }

    /// Every part `registry` holds (its loops, arbiters, cue extractors), by name.
    pub fn all_of<T: ?Sized, A>(registry: &Registry<T, A>) -> Vec<Part> {
        registry.describe().map(|(n, d)| Part::new(n, d)).collect()
    }
}

/// Everything a tool needs to fly one kind of agent in one kind of world.
///
/// A task is registered by name in a [`crate::TaskRegistry`]; an experiment names it
/// (`[agent] task = "docking"`) and every tool resolves it there. The interface is
/// object-safe and speaks in plain data (experiments, requests, reports), so that one
/// program holds tasks of different percepts, cues and outcomes side by side. What a task
/// cannot do it declines with [`TaskError::Unsupported`] (the provided methods do).
///
/// A task of one's own, over the framework's toy corridor world:
///
/// ```
/// use brooks_tasks::{BatteryRequest, OutcomeLabel, Part, Task, TaskError, TaskRegistry, TaskReport};
/// use brooks_worlds::classes::ClassRegistry;
/// use brooks_worlds::experiment::{ExperimentSpec, World};
/// use std::sync::Arc;
///
/// struct Corridor;
///
/// impl Task for Corridor {
///     fn name(&self) -> &str {
///         "corridor"
///     }
///     fn description(&self) -> &str {
///         "fly down a corridor"
///     }
///     fn outcomes(&self) -> Vec<OutcomeLabel> {
///         vec![OutcomeLabel::success("through"), OutcomeLabel::failure("crashed")]
///     }
///     fn loops(&self) -> Vec<Part> {
///         vec![Part::new("wander", "fly on")]
///     }
///     fn arbiters(&self) -> Vec<Part> {
///         vec![Part::new("fixed", "always one loop")]
///     }
///     fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError> {
///         Ok(Arc::new(ClassRegistry::new()))
///     }
///     fn world(&self, spec: &ExperimentSpec) -> Result<World, TaskError> {
///         Err(TaskError::Invalid(format!("{}: no arena here", spec.origin)))
///     }
///     fn battery(&self, spec: &ExperimentSpec, _: &BatteryRequest) -> Result<TaskReport, TaskError> {
///         Err(TaskError::Invalid(format!("{}: not flown in this example", spec.origin)))
///     }
/// }
///
/// let mut tasks = TaskRegistry::new();
/// tasks.register(Corridor).unwrap();
/// assert_eq!(tasks.get(Some("corridor"), "here", "agent.task").unwrap().name(), "corridor");
/// let err = tasks.get(Some("maze"), "spec.toml", "agent.task").err().unwrap();
/// assert_eq!(err.to_string(), "spec.toml: key `agent.task`: unknown task `maze`; registered: corridor");
/// ```
pub trait Task: Send + Sync {
    /// The name experiments give it (`[agent] task = "…"`).
    fn name(&self) -> &str;

    /// One line on what the agent does, for listings.
    fn description(&self) -> &str;

    /// The outcome labels, in the order tables print them, and which are failures.
    fn outcomes(&self) -> Vec<OutcomeLabel>;

    /// The columns `brooks compare` prints, by rate key: the outcome labels unless the task
    /// says otherwise.
    fn table_columns(&self) -> Vec<String> {
        self.outcomes().into_iter().map(|o| o.name).collect()
    }

    /// Its loops by registered name.
    fn loops(&self) -> Vec<Part>;

    /// Its arbiters by registered name (`fixed:LOOP` is written `fixed`).
    fn arbiters(&self) -> Vec<Part>;

    /// Its cue extractors by registered name (`[agent] cues`).
    fn cues(&self) -> Vec<Part> {
        Vec::new()
    }

    /// Its arenas by registered name (`arena = "NAME"`, `extends = "NAME"`).
    fn arenas(&self) -> Vec<String> {
        Vec::new()
    }

    /// Its labellers by name (`[protocol] labeller`).
    fn labellers(&self) -> Vec<String> {
        Vec::new()
    }

    /// The arbiters `brooks compare` flies when none are named.
    fn compared_arbiters(&self) -> Vec<String> {
        self.arbiters().into_iter().map(|a| a.name).collect()
    }

    /// Whether the arbiter called `name` flies a policy file (`--policy` applies to it).
    fn takes_policy(&self, name: &str) -> bool {
        name == "sen"
    }

    /// The object classes its worlds hold, by name.
    fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError>;

    /// The channels of its percept, as traces record them.
    fn percept_channels(&self) -> Vec<PerceptChannel> {
        Vec::new()
    }

    /// The policy its learned arbiter flies when none is given (`builtin:NAME`).
    fn default_policy(&self) -> Option<String> {
        None
    }

    /// Check that `spec` is an experiment of this task (its cues, loops, labeller); an error
    /// names the file and the key.
    fn check(&self, _spec: &ExperimentSpec) -> Result<(), TaskError> {
        Ok(())
    }

    /// The world of `spec`: its arena with every object, and its task's target.
    fn world(&self, spec: &ExperimentSpec) -> Result<World, TaskError>;

    /// Fly a battery of `spec`.
    fn battery(&self, spec: &ExperimentSpec, request: &BatteryRequest) -> Result<TaskReport, TaskError>;

    /// Fly one recorded episode again and give its trace lines.
    fn replay(&self, _spec: &ExperimentSpec, _request: &ReplayRequest) -> Result<Replayed, TaskError> {
        Err(self.unsupported("cannot replay episodes"))
    }

    /// The label of a recorded episode, as the task's labeller gives it (`Discard` for an
    /// episode its protocol would have re-drawn). Its steps' percepts may be `None` (the viewer
    /// indexes a trace with percepts skipped): a labeller reads the cues and the info.
    fn label_recorded(
        &self,
        _spec: &ExperimentSpec,
        _path: &str,
        _episode: &RecordedEpisode,
    ) -> Result<Verdict<String>, TaskError> {
        Err(self.unsupported("cannot label recorded episodes"))
    }

    /// Train its learned arbiter as the schedule of `request` says, reporting progress to
    /// `observer`.
    fn train(&self, _request: &TrainRequest, _observer: &mut dyn Observer) -> Result<Trained, TaskError> {
        Err(self.unsupported("has no training environment"))
    }

    /// Time its training environment on `spec`.
    fn bench_env(&self, _spec: &ExperimentSpec, _request: &BenchRequest) -> Result<BenchFigures, TaskError> {
        Err(self.unsupported("has no training environment to time"))
    }

    /// The error of a part this task does not have.
    fn unsupported(&self, what: &str) -> TaskError {
        TaskError::Unsupported {
            task: self.name().to_string(),
            what: what.to_string(),
        }
    }
}
