//! What the run label of a trace's header lets the viewer rebuild through the task it names:
//! the experiment's name, its arena (objects by class, the field of view) and its labeller,
//! which labels each recorded episode as the battery did while it flew it.
//!
//! A trace without such a label (a toy world's, a user's own runner's) is still viewed: without
//! an arena, and with the plain outcome (terminated, truncated, the loop ending).

use super::page::{plain_outcome, ArenaView, ClassView, FieldOfView, ObjectView, OutcomeView, Rebuilt, TargetClass};
use brooks::battery::Verdict;
use brooks::trace::read::{RecordedEpisode, TraceReadError};
use brooks_tasks::{RunLabel, Task, TaskRegistry};
use brooks_worlds::classes::Shape;
use brooks_worlds::experiment::ExperimentSpec;
use brooks_worlds::task::ContactRole;

#[derive(Clone, Debug, Default)]
pub struct RunContext {
    /// The experiment's name, its arena (or why not) and the task's percept channels.
    pub rebuilt: Rebuilt,
    /// The run label, when the header holds one brooks writes.
    pub run: Option<RunLabel>,
    /// The task, and its outcome labels with which are failures.
    pub task: Option<String>,
    pub outcomes: Vec<OutcomeView>,
    /// The task and the experiment whose labeller labels the episodes.
    labelled_by: Option<(String, ExperimentSpec)>,
}

impl RunContext {
    /// Rebuild what `label` (a header's `label`) names; what cannot be rebuilt is left out,
    /// with a warning for a label that names a run brooks should know.
    pub fn of_label(label: &str, path: &str, tasks: &TaskRegistry) -> Self {
        let Ok(run) = RunLabel::parse(label) else {
            return Self::default();
        };
        let mut context = Self {
            rebuilt: Rebuilt {
                experiment: Some(run.experiment.clone()),
                ..Rebuilt::default()
            },
            ..Self::default()
        };
        let mut task_of = None;
        let built = (|| -> Result<(ArenaView, ExperimentSpec), Box<dyn std::error::Error>> {
            let spec = run.experiment_spec(&format!("{} (from {path})", run.experiment))?;
            let task = tasks.of_label(&run, &spec, path)?;
            task_of = Some(task);
            Ok((arena_of(task, &spec)?, spec))
        })();
        if let Some(task) = task_of {
            context.task = Some(task.name().to_string());
            context.outcomes = task
                .outcomes()
                .into_iter()
                .map(|o| OutcomeView {
                    name: o.name,
                    failure: o.failure,
                })
                .collect();
            context.rebuilt.channels = task.percept_channels();
        }
        match built {
            Ok((arena, spec)) => {
                context.rebuilt.arena = Some(arena);
                context.labelled_by = context.task.clone().map(|task| (task, spec));
            }
            Err(e) => {
                tracing::warn!(
                    "{path}: the run of experiment `{}` cannot be rebuilt ({e}); showing it without its arena and labels",
                    run.experiment
                );
                context.rebuilt.problem = Some(format!(
                    "The run of experiment `{}` cannot be rebuilt, so its arena and labels are not shown: {e}",
                    run.experiment
                ));
            }
        }
        context.run = Some(run);
        context
    }

    /// The episode's outcome: its task's label, else how it ended.
    pub fn outcome(
        &self,
        path: &str,
        episode: &RecordedEpisode,
        tasks: &TaskRegistry,
    ) -> Result<String, TraceReadError> {
        let labelled = self
            .labelled_by
            .as_ref()
            .and_then(|(name, spec)| Some((tasks.get(Some(name), path, "label.task").ok()?, spec)));
        let Some((task, spec)) = labelled else {
            return Ok(plain_outcome(episode));
        };
        Ok(match task.label_recorded(spec, path, episode) {
            Ok(Verdict::Keep(label)) => label,
            Ok(Verdict::Discard) => "discarded by the protocol".to_string(),
            Err(brooks_tasks::TaskError::Unsupported { .. }) => plain_outcome(episode),
            // The reader's own error names the step's line already: pass it on as it is.
            Err(brooks_tasks::TaskError::Task(e)) if e.is::<TraceReadError>() => {
                return Err(e
                    .downcast_ref::<TraceReadError>()
                    .cloned()
                    .unwrap_or_else(|| TraceReadError {
                        path: path.to_string(),
                        line: episode.end_line,
                        reason: e.to_string(),
                    }))
            }
            Err(e) => {
                return Err(TraceReadError {
                    path: path.to_string(),
                    line: episode.end_line,
                    reason: e.to_string(),
                })
            }
        })
    }
}

/// The arena of `spec` as the page draws it: every class of the task, every object, the
/// field of view.
fn arena_of(task: &dyn Task, spec: &ExperimentSpec) -> Result<ArenaView, Box<dyn std::error::Error>> {
    let world = task.world(spec)?;
    let classes = task.classes()?;
    // The target's class plays the target's role; the others the task's contact roles.
    let target = world.task.target.as_ref();
    let role = |i: usize| match target
        .filter(|t| t.class.index() == i)
        .map(|t| &t.role)
        .or(world.task.roles.get(i))
    {
        Some(ContactRole::Food) => "food",
        Some(ContactRole::Goal) => "goal",
        _ => "obstacle",
    };
    Ok(ArenaView {
        classes: classes
            .iter()
            .map(|(id, c)| ClassView {
                name: c.name.clone(),
                contact_radius_m: c.contact_radius_m,
                oriented: c.is_oriented(),
                role: role(id.index()),
                colour: c.look.as_ref().map(|l| l.colour.clone()),
                shape: c.look.as_ref().map_or(Shape::Disc, |l| l.shape).name(),
            })
            .collect(),
        objects: world
            .arena
            .objects
            .iter()
            .map(|o| ObjectView {
                x: o.position.x,
                y: o.position.y,
                class: o.class.index(),
                orientation_deg: o.orientation_deg,
            })
            .collect(),
        view: Some(FieldOfView {
            range_m: spec.synthesis.view.range_m,
            half_angle_deg: spec.synthesis.view.half_angle_deg,
        }),
        target: world.task.target.as_ref().map(|t| TargetClass {
            class: t.class.index(),
            orientation_deg: t.orientation_deg,
        }),
    })
}
