//! Experiments as data (`specs/experiments/*.toml`): arena, task, run, test protocol,
//! synthesis settings. Read with serde, unknown keys refused, values validated on load.

use crate::arena::ArenaKind;
use crate::outcome::{LabelRules, Rates};
use crate::synthesis::SynthConfig;
use crate::task::TaskSpec;
use brooks::spec::{RunSpec, Validate, Validator};
use brooks::Pose;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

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
    pub labels: LabelRules,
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
    /// The paper's figures for this experiment, when it reports any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper: Option<PaperFigures>,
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
    pub fn load(path: &std::path::Path) -> Result<Self, brooks::spec::SpecError> {
        brooks::spec::load(path)
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, brooks::spec::SpecError> {
        brooks::spec::parse(text, origin)
    }
}
