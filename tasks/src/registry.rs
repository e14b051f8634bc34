//! Tasks by name, after Gymnasium's `register`/`make`: a program registers the tasks it
//! serves, and every tool resolves an experiment's, a schedule's or a trace's task here.

use crate::error::TaskError;
use crate::run_label::RunLabel;
use crate::task::Task;
use brooks_sen::config::TrainingSpec;
use brooks_worlds::experiment::ExperimentSpec;
use std::path::Path;

/// The key an experiment names its task by.
pub const TASK_KEY: &str = "agent.task";

/// The tasks a program serves. The first one registered is the default: the task of an
/// experiment that names none (the reference bat's, so that the paper's specs need no key).
#[derive(Default)]
pub struct TaskRegistry {
    tasks: Vec<Box<dyn Task>>,
}

impl TaskRegistry {
    pub fn new() -> Self {
        Self::default()
    }

    /// Register `task` under its name; a name already taken is refused.
    pub fn register(&mut self, task: impl Task + 'static) -> Result<(), TaskError> {
        self.register_boxed(Box::new(task))
    }

    /// [`TaskRegistry::register`] for a task already boxed.
    pub fn register_boxed(&mut self, task: Box<dyn Task>) -> Result<(), TaskError> {
        if self.tasks.iter().any(|t| t.name() == task.name()) {
            return Err(TaskError::Duplicate(task.name().to_string()));
        }
        self.tasks.push(task);
        Ok(())
    }

    /// The registered names, the default first.
    pub fn names(&self) -> Vec<String> {
        self.tasks.iter().map(|t| t.name().to_string()).collect()
    }

    /// Every task, the default first.
    pub fn iter(&self) -> impl Iterator<Item = &dyn Task> {
        self.tasks.iter().map(|t| t.as_ref())
    }

    /// The task called `name` (`None`: the default); an unknown name is an error naming
    /// `origin` and `key` and listing the registered tasks.
    pub fn get(&self, name: Option<&str>, origin: &str, key: &str) -> Result<&dyn Task, TaskError> {
        let found = match name {
            None => self.tasks.first(),
            Some(name) => self.tasks.iter().find(|t| t.name() == name),
        };
        found.map(|t| t.as_ref()).ok_or_else(|| TaskError::UnknownTask {
            origin: origin.to_string(),
            key: key.to_string(),
            name: name.unwrap_or("(default)").to_string(),
            known: self.names(),
        })
    }

    /// The task `spec` names, checked against the spec.
    pub fn of_spec(&self, spec: &ExperimentSpec) -> Result<&dyn Task, TaskError> {
        let task = self.get(spec.agent.task.as_deref(), &spec.origin, TASK_KEY)?;
        task.check(spec)?;
        Ok(task)
    }

    /// The task of a trace's run label; `path` names the trace in errors. The label's spec
    /// must name the same task as the label.
    pub fn of_label(&self, label: &RunLabel, spec: &ExperimentSpec, path: &str) -> Result<&dyn Task, TaskError> {
        // The label's task, else (a trace written before tasks were named) its spec's.
        let task = match label.task.as_deref() {
            Some(recorded) => self.get(Some(recorded), path, "label.task")?,
            None => self.get(spec.agent.task.as_deref(), &spec.origin, TASK_KEY)?,
        };
        if let (Some(recorded), Some(in_spec)) = (label.task.as_deref(), spec.agent.task.as_deref()) {
            if recorded != in_spec {
                return Err(TaskError::Key {
                    origin: path.to_string(),
                    key: "label.task".into(),
                    reason: format!(
                        "the trace names task `{recorded}`, but its experiment's `{TASK_KEY}` is `{in_spec}`"
                    ),
                });
            }
        }
        task.check(spec)?;
        Ok(task)
    }

    /// The task of a training schedule: the one its first phase's experiment names.
    pub fn of_schedule(&self, path: &Path) -> Result<&dyn Task, TaskError> {
        let spec: TrainingSpec = brooks::spec::load(path).map_err(TaskError::task)?;
        let Some(first) = spec.phases.first() else {
            return Err(TaskError::Key {
                origin: path.display().to_string(),
                key: "phase".into(),
                reason: "a training schedule needs at least one phase".into(),
            });
        };
        let dir = path.parent().unwrap_or(Path::new("."));
        let experiment = ExperimentSpec::load(&dir.join(&first.experiment)).map_err(TaskError::task)?;
        self.get(experiment.agent.task.as_deref(), &experiment.origin, TASK_KEY)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{BatteryRequest, OutcomeLabel, Part, TaskReport};
    use brooks_worlds::classes::ClassRegistry;
    use brooks_worlds::experiment::World;
    use std::sync::Arc;

    /// A task that only has a name.
    struct Named(&'static str);

    impl Task for Named {
        fn name(&self) -> &str {
            self.0
        }
        fn description(&self) -> &str {
            "a name"
        }
        fn outcomes(&self) -> Vec<OutcomeLabel> {
            vec![OutcomeLabel::success("done")]
        }
        fn loops(&self) -> Vec<Part> {
            Vec::new()
        }
        fn arbiters(&self) -> Vec<Part> {
            Vec::new()
        }
        fn classes(&self) -> Result<Arc<ClassRegistry>, TaskError> {
            Ok(Arc::new(ClassRegistry::new()))
        }
        fn world(&self, _: &ExperimentSpec) -> Result<World, TaskError> {
            Err(self.unsupported("has no world"))
        }
        fn battery(&self, _: &ExperimentSpec, _: &BatteryRequest) -> Result<TaskReport, TaskError> {
            Err(self.unsupported("flies nothing"))
        }
    }

    fn label(task: Option<&str>) -> RunLabel {
        RunLabel {
            experiment: "e".into(),
            task: task.map(String::from),
            spec: String::new(),
            dir: None,
            arbiter: "fixed:a".into(),
            policy: None,
            policy_hash: None,
            bank: "procedural".into(),
            bank_seed: 1,
        }
    }

    const SPEC: &str = r#"
name = "e"
[agent]
task = "second"
cues = "c"
loops = ["a"]
[arena]
name = "empty"
[task]
max_level = 0
time_limit_steps = 10
capture_cone_deg = 45.0
food_reward = 0.0
collision_reward = -1.0
[run]
call_rate_hz = 50.0
max_steps = 10
episodes = 1
start = { x_m = 0.0, y_m = 0.0, heading_deg = 0.0 }
[protocol]
labeller = "l"
outcomes = ["a"]
"#;

    #[test]
    fn the_first_task_is_the_default_and_names_are_unique() {
        let mut tasks = TaskRegistry::new();
        tasks.register(Named("first")).unwrap();
        tasks.register(Named("second")).unwrap();
        assert_eq!(tasks.get(None, "x", TASK_KEY).unwrap().name(), "first");
        assert_eq!(tasks.names(), ["first", "second"]);
        let err = tasks.register(Named("first")).unwrap_err().to_string();
        assert_eq!(err, "a task called `first` is already registered");
        assert!(TaskRegistry::new().get(None, "x", TASK_KEY).is_err());
    }

    #[test]
    fn a_trace_resolves_the_task_it_names_and_must_agree_with_its_spec() {
        let mut tasks = TaskRegistry::new();
        tasks.register(Named("first")).unwrap();
        tasks.register(Named("second")).unwrap();
        let spec = ExperimentSpec::parse(SPEC, "e.toml").unwrap();
        assert_eq!(tasks.of_spec(&spec).unwrap().name(), "second");
        // An old trace names no task: its spec's.
        assert_eq!(tasks.of_label(&label(None), &spec, "t.jsonl").unwrap().name(), "second");
        assert_eq!(
            tasks.of_label(&label(Some("second")), &spec, "t.jsonl").unwrap().name(),
            "second"
        );
        let err = tasks
            .of_label(&label(Some("first")), &spec, "t.jsonl")
            .err()
            .unwrap()
            .to_string();
        assert_eq!(
            err,
            "t.jsonl: key `label.task`: the trace names task `first`, but its experiment's `agent.task` is `second`"
        );
        let err = tasks
            .of_label(&label(Some("third")), &spec, "t.jsonl")
            .err()
            .unwrap()
            .to_string();
        assert!(
            err.starts_with("t.jsonl: key `label.task`: unknown task `third`"),
            "{err}"
        );
    }

    #[test]
    fn run_labels_read_back_as_written_and_old_ones_name_no_task() {
        let l = label(Some("second"));
        assert_eq!(RunLabel::parse(&l.to_label()).unwrap(), l);
        let old = label(None).to_label();
        assert!(!old.contains("\"task\""), "{old}");
        assert_eq!(RunLabel::parse(&old).unwrap().task, None);
        assert!(RunLabel::parse("box-maze").is_err());
    }
}
