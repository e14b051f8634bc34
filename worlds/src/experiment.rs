//! Experiments as data (`specs/experiments/*.toml`): arena, task, run, test protocol,
//! synthesis settings. Read with serde, unknown keys refused, values validated on load.

use crate::arena::ArenaKind;
use crate::outcome::LabelRules;
use crate::synthesis::SynthConfig;
use crate::task::TaskSpec;
use brooks::spec::{RunSpec, Validate, Validator};
use brooks::Pose;
use serde::{Deserialize, Serialize};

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
        let polar = pose.y_m.atan2(pose.x_m).to_degrees();
        self.x_above_m.is_none_or(|v| pose.x_m > v)
            && self.x_below_m.is_none_or(|v| pose.x_m < v)
            && self.y_above_m.is_none_or(|v| pose.y_m > v)
            && self.y_below_m.is_none_or(|v| pose.y_m < v)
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
    pub labels: LabelRules,
    /// Episodes that end at the time limit are discarded and re-drawn (the Monte Carlo
    /// protocol keeps 3000 episodes that did not time out).
    #[serde(default)]
    pub redraw_timeouts: bool,
    /// Keep only successful episodes until `episodes` of them are gathered (the heat map).
    #[serde(default)]
    pub successes_only: bool,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    pub name: String,
    #[serde(default)]
    pub description: String,
    pub arena: ArenaKind,
    pub task: TaskSpec,
    pub run: RunSpec,
    pub protocol: Protocol,
    #[serde(default)]
    pub synthesis: SynthConfig,
}

impl Validate for ExperimentSpec {
    fn validate(&self, v: &mut Validator) {
        v.require("name", !self.name.trim().is_empty(), || "must not be empty".into());
        v.nested("task", |v| self.task.validate(v));
        v.nested("run", |v| self.run.validate(v));
        v.nested("protocol", |v| {
            v.nested("labels", |v| self.protocol.labels.validate(v));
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
            v.require(
                "labels.trap",
                self.protocol.labels.trap == (self.task.target == crate::task::TargetKind::Trap),
                || "must be true exactly when task.target is \"trap\"".into(),
            );
            // Relaxed success is "the environment rewarded the contact" (outcome.rs): its cone
            // is the task's capture cone, or the count means something else.
            let (relaxed, capture) = (self.protocol.labels.relaxed_cone_deg, self.task.capture_cone_deg);
            v.require(
                "labels.relaxed_cone_deg",
                self.protocol.labels.trap || relaxed == capture,
                || format!("must equal task.capture_cone_deg ({capture}), the cone within which the environment rewards a contact; got {relaxed}"),
            );
        });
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
    pub fn load(path: &std::path::Path) -> Result<Self, brooks::spec::SpecError> {
        brooks::spec::load(path)
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, brooks::spec::SpecError> {
        brooks::spec::parse(text, origin)
    }
}
