//! Experiments as data (`specs/experiments/*.toml`): the agent by names, the arena, the task,
//! the run, the test protocol and the synthesis settings. Read with serde, unknown keys
//! refused, values validated on load; names (classes, the arena) are resolved against a
//! [`Catalog`] when the world is built ([`ExperimentSpec::world`]).

use crate::arena::{Arena, ArenaRef, ArenaRegistry};
use crate::classes::{ClassId, ClassRegistry};
use crate::outcome::{LabelRules, Rates};
use crate::synthesis::SynthConfig;
use crate::task::{ContactRole, Placement, TaskSpec};
use brooks::spec::{AgentSpec, Problem, RunSpec, SpecError, Validate, Validator};
use brooks::Pose;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A test boundary: the episode ends when ALL of its conditions hold at the new pose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Boundary {
    pub name: String,
    #[serde(default)]
    pub x_above_m: Option<f64>,
    #[serde(default)]
    pub x_below_m: Option<f64>,
    #[serde(default)]
    pub y_above_m: Option<f64>,
    #[serde(default)]
    pub y_below_m: Option<f64>,
    /// The bat's polar angle about the origin, degrees (donut boundaries).
    #[serde(default)]
    pub polar_above_deg: Option<f64>,
    #[serde(default)]
    pub polar_below_deg: Option<f64>,
}

impl Boundary {
    pub fn crossed(&self, pose: &Pose) -> bool {
        let (x, y) = (pose.x_m(), pose.y_m());
        let polar = y.atan2(x).to_degrees();
        self.x_above_m.is_none_or(|v| x > v)
            && self.x_below_m.is_none_or(|v| x < v)
            && self.y_above_m.is_none_or(|v| y > v)
            && self.y_below_m.is_none_or(|v| y < v)
            && self.polar_above_deg.is_none_or(|v| polar > v)
            && self.polar_below_deg.is_none_or(|v| polar < v)
    }

    fn conditions(&self) -> [Option<f64>; 6] {
        [
            self.x_above_m,
            self.x_below_m,
            self.y_above_m,
            self.y_below_m,
            self.polar_above_deg,
            self.polar_below_deg,
        ]
    }
}

/// How a battery of this experiment is run and scored.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Protocol {
    #[serde(default)]
    pub boundaries: Vec<Boundary>,
    /// The labeller of the episodes, by name: `foraging` ([`crate::outcome`]) is the
    /// reference protocols', the one the bat's `Bat::battery` knows; a task of one's own
    /// names its labeller here and passes it to `Bat::battery_labelled` (or
    /// `brooks::battery::run_battery`), which labels with it.
    #[serde(default = "foraging")]
    pub labeller: String,
    /// The outcome labels the task declares (the columns of its rate tables); the foraging
    /// protocol's six when not given.
    #[serde(default)]
    pub outcomes: Vec<String>,
    /// The foraging protocol's thresholds (§5.8).
    #[serde(default)]
    pub labels: Option<LabelRules>,
    /// Parameters of another labeller, as it reads them.
    #[serde(default, skip_serializing_if = "toml::Table::is_empty")]
    pub params: toml::Table,
    /// Episodes that end at the time limit are discarded and re-drawn (the Monte Carlo
    /// protocol keeps 3000 episodes that did not time out).
    #[serde(default)]
    pub redraw_timeouts: bool,
    /// Keep only successful episodes until `episodes` of them are gathered (the heat map).
    #[serde(default)]
    pub successes_only: bool,
}

/// What the paper reports for an experiment (Nguyen & Vanderelst, SSCI 2022), for a
/// reproduction to set beside its own results. Kept in the experiment's file, so that the
/// protocol and the figures it is compared with are read together.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperFigures {
    /// Where in the paper the figures are printed.
    #[serde(default)]
    pub source: String,
    /// Outcome rates as fractions, keyed as [`Rates::KEYS`]; the ones the paper gives.
    #[serde(default)]
    pub rates: BTreeMap<String, f64>,
    /// Fraction of the first 100 steps of successful episodes that each named loop drove.
    #[serde(default)]
    pub loop_share_first_100: BTreeMap<String, f64>,
    /// Fraction of the last 20 steps of successful episodes that each named loop drove.
    #[serde(default)]
    pub loop_share_last_20: BTreeMap<String, f64>,
}

impl PaperFigures {
    /// The paper's rate for a key, if it gives one.
    pub fn rate(&self, key: &str) -> Option<f64> {
        self.rates.get(key).copied()
    }
}

impl Validate for PaperFigures {
    fn validate(&self, v: &mut Validator) {
        for (key, value) in &self.rates {
            v.require(&format!("rates.{key}"), Rates::KEYS.contains(&key.as_str()), || {
                format!("is not a rate; the rates are {}", Rates::KEYS.join(", "))
            });
            v.within(&format!("rates.{key}"), *value, 0.0, 1.0);
        }
        for (table, shares) in [
            ("loop_share_first_100", &self.loop_share_first_100),
            ("loop_share_last_20", &self.loop_share_last_20),
        ] {
            for (name, value) in shares {
                v.within(&format!("{table}.{name}"), *value, 0.0, 1.0);
            }
        }
    }
}

fn foraging() -> String {
    "foraging".into()
}

impl Protocol {
    /// The outcome labels of the protocol: the declared ones, or the foraging protocol's.
    pub fn outcome_labels(&self) -> Vec<String> {
        if self.outcomes.is_empty() && self.labeller == "foraging" {
            crate::outcome::Label::ALL
                .iter()
                .map(|l| l.name().to_string())
                .collect()
        } else {
            self.outcomes.clone()
        }
    }

    /// Whether the protocol discards episodes (and so needs more attempts than episodes).
    pub fn discards(&self) -> bool {
        self.redraw_timeouts || self.successes_only
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub agent: AgentSpec,
    pub arena: ArenaRef,
    pub task: TaskSpec,
    pub run: RunSpec,
    pub protocol: Protocol,
    #[serde(default)]
    pub synthesis: SynthConfig,
    /// The paper's figures for this experiment, when it reports any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperFigures>,
    /// The folder the spec was read from (its arena and coordinate files are relative to it).
    #[serde(skip)]
    pub dir: Option<PathBuf>,
    /// Where the spec came from, for messages (a file, or an embedded name).
    #[serde(skip)]
    pub origin: String,
}

impl Validate for ExperimentSpec {
    fn validate(&self, v: &mut Validator) {
        v.require("name", !self.name.trim().is_empty(), || "must not be empty".into());
        v.nested("agent", |v| self.agent.validate(v));
        v.nested("task", |v| self.task.validate(v));
        v.nested("run", |v| {
            self.run.validate(v);
            // A rule that ends episodes on a loop's ending must name one of the agent's loops.
            for (i, rule) in self.run.end_on.iter().enumerate() {
                v.require(
                    &format!("end_on[{i}].loop"),
                    self.agent.loops.contains(&rule.loop_name),
                    || {
                        format!(
                            "names loop `{}`, and the agent's loops are {}",
                            rule.loop_name,
                            self.agent.loops.join(", ")
                        )
                    },
                );
            }
        });
        v.nested("protocol", |v| {
            let protocol = &self.protocol;
            v.require("labeller", !protocol.labeller.trim().is_empty(), || {
                "must name a labeller".into()
            });
            if protocol.labeller == "foraging" {
                self.validate_foraging(v);
            } else {
                v.require("outcomes", !protocol.outcomes.is_empty(), || {
                    format!("the `{}` labeller's outcome labels must be declared", protocol.labeller)
                });
            }
            for (i, b) in self.protocol.boundaries.iter().enumerate() {
                let conditions = b.conditions();
                v.require(
                    &format!("boundaries[{i}]"),
                    conditions.iter().any(Option::is_some),
                    || "needs at least one condition (x_above_m, y_below_m, polar_above_deg, …)".into(),
                );
                v.require(
                    &format!("boundaries[{i}]"),
                    conditions.iter().flatten().all(|c| c.is_finite()),
                    || "conditions must be finite".into(),
                );
            }
        });
        if let Some(paper) = &self.paper {
            v.nested("paper", |v| paper.validate(v));
        }
        v.nested("synthesis", |v| {
            let s = &self.synthesis;
            v.within("view.range_m", s.view.range_m, 0.0, 100.0);
            v.within("view.half_angle_deg", s.view.half_angle_deg, 0.0, 180.0);
            v.within("view.occlusion_bin_deg", s.view.occlusion_bin_deg, 0.0, 90.0);
            v.require("samples", (1..=crate::waveform::SAMPLES).contains(&s.samples), || {
                format!("must be in 1..={}", crate::waveform::SAMPLES)
            });
            v.require("emission_samples", s.emission_samples <= s.samples, || {
                "must not exceed samples".into()
            });
            v.non_negative("noise_sd", s.noise_sd);
            v.within("noise_mean", s.noise_mean, -1e3, 1e3);
        });
    }
}

impl ExperimentSpec {
    /// The foraging protocol's checks: its thresholds, a placed target, and the relaxed cone
    /// as the task's capture cone.
    fn validate_foraging(&self, v: &mut Validator) {
        let Some(labels) = &self.protocol.labels else {
            v.require("labels", false, || {
                "the foraging protocol needs its thresholds (`labels`)".into()
            });
            return;
        };
        v.nested("labels", |v| labels.validate(v));
        let role = self.task.target_role();
        v.require("labels", role.is_some(), || {
            "the foraging protocol labels episodes by their target: the task must place one".into()
        });
        v.require(
            "labels.trap",
            labels.trap == (role == Some(ContactRole::Obstacle)),
            || "must be true exactly when the task's target is an obstacle (a trap)".into(),
        );
        // Relaxed success is "the environment rewarded the contact" (outcome.rs): its cone is
        // the task's capture cone, or the count means something else.
        let (relaxed, capture) = (labels.relaxed_cone_deg, self.task.capture_cone_deg);
        v.require("labels.relaxed_cone_deg", labels.trap || relaxed == capture, || {
            format!("must equal task.capture_cone_deg ({capture}), the cone within which the environment rewards a contact; got {relaxed}")
        });
    }

    /// Read, parse and validate a spec file; its arena files are read relative to it.
    pub fn load(path: &Path) -> Result<Self, SpecError> {
        let mut spec: Self = brooks::spec::load(path)?;
        spec.dir = path.parent().map(Path::to_path_buf);
        spec.origin = path.display().to_string();
        Ok(spec)
    }

    /// Parse and validate a spec's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, SpecError> {
        let mut spec: Self = brooks::spec::parse(text, origin)?;
        spec.origin = origin.to_string();
        Ok(spec)
    }

    /// The world this experiment describes, its names resolved against `catalog`: the
    /// arena's objects, the task's target and the contact roles of every class.
    pub fn world(&self, catalog: &Catalog) -> Result<World, SpecError> {
        let arena = self
            .arena
            .build(&catalog.arenas, &catalog.classes, self.dir.as_deref(), &self.origin)?;
        let task = Task::resolve(&self.task, &catalog.classes, &self.origin)?;
        let drawn = matches!(
            task.target.as_ref().map(|t| &t.placement),
            Some(Placement::Areas(_) | Placement::Regions)
        );
        if drawn && arena.food_regions.is_empty() {
            return Err(SpecError::Invalid {
                file: self.origin.clone(),
                problems: vec![Problem {
                    key: "task.target.placement".into(),
                    reason: "draws the target from the arena's food regions, and the arena has none".into(),
                }],
            });
        }
        Ok(World { arena, task })
    }
}

/// What a world knows by name: object classes and arenas. `brooks-bat` fills one with the
/// reference model's pole, plant, box and donut; a user's crate adds its own.
#[derive(Clone, Debug, Default)]
pub struct Catalog {
    pub classes: Arc<ClassRegistry>,
    pub arenas: ArenaRegistry,
}

/// A task's target, its class resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Target {
    pub class: ClassId,
    pub role: ContactRole,
    pub placement: Placement,
    /// Where its opening faces, degrees, for an oriented class (`None` otherwise).
    pub orientation_deg: Option<f64>,
}

/// A task with its classes resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Task {
    pub spec: TaskSpec,
    pub target: Option<Target>,
    /// The contact role of each class, by class index (obstacle unless the task says).
    pub roles: Vec<ContactRole>,
}

impl Task {
    /// Resolve `spec`'s class names; errors name `origin` and the key.
    pub fn resolve(spec: &TaskSpec, classes: &ClassRegistry, origin: &str) -> Result<Self, SpecError> {
        let mut problems = Vec::new();
        let mut class = |key: String, name: &str| match classes.resolve(name) {
            Ok(id) if id != ClassId::BACKGROUND => Some(id),
            Ok(_) => {
                problems.push(Problem {
                    key,
                    reason: "the background is not an object".into(),
                });
                None
            }
            Err(e) => {
                problems.push(Problem {
                    key,
                    reason: e.to_string(),
                });
                None
            }
        };
        let target = spec.target.as_ref().and_then(|t| {
            class("task.target.class".into(), &t.class).map(|id| Target {
                class: id,
                role: t.role,
                placement: t.placement.clone(),
                orientation_deg: t.orientation_deg.filter(|_| classes.class(id).is_oriented()),
            })
        });
        let mut roles = vec![ContactRole::Obstacle; classes.len()];
        let mut food_contacts = Vec::new();
        for (name, role) in &spec.contacts {
            if let Some(id) = class(format!("task.contacts.{name}"), name) {
                roles[id.index()] = *role;
                if *role == ContactRole::Food {
                    food_contacts.push(name);
                }
            }
        }
        // A capture moves the placed target on (§5.5); an arena object touched as food would
        // stay and be captured again at every step.
        for name in food_contacts {
            problems.push(Problem {
                key: format!("task.contacts.{name}"),
                reason:
                    "food is the placed target's role (`task.target`); an arena object can be an obstacle or a goal"
                        .into(),
            });
        }
        if let (Some(t), Some(spec_target)) = (&target, &spec.target) {
            let class = classes.class(t.class);
            if class.is_oriented() && spec_target.orientation_deg.is_none() {
                problems.push(Problem {
                    key: "task.target.orientation_deg".into(),
                    reason: format!(
                        "class `{}` sounds different from different sides: give where its opening faces",
                        class.name
                    ),
                });
            }
        }
        if problems.is_empty() {
            Ok(Self {
                spec: spec.clone(),
                target,
                roles,
            })
        } else {
            Err(SpecError::Invalid {
                file: origin.to_string(),
                problems,
            })
        }
    }
}

/// An experiment's world before it runs: the arena and the resolved task.
#[derive(Clone, Debug, PartialEq)]
pub struct World {
    pub arena: Arena,
    pub task: Task,
}
