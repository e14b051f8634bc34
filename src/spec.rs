//! Specs are data: TOML read with serde, unknown keys refused, values validated on load.
//!
//! Every error names the file, the key and the reason. Parsing never panics, whatever the
//! input (the `spec_toml` fuzz target holds it to that).

use crate::body::{ActuationNoise, BodySpec};
use crate::pose::Pose;
use crate::seed::Rng;
use rand::Rng as _;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::path::Path;
use thiserror::Error;

/// One thing wrong with a spec.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Problem {
    /// Dotted path of the key (`start.jitter_xy_m`).
    pub key: String,
    pub reason: String,
}

#[derive(Debug, Error)]
pub enum SpecError {
    #[error("{file}: cannot read: {source}")]
    Read { file: String, source: std::io::Error },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: {}", ProblemList(.problems))]
    Invalid { file: String, problems: Vec<Problem> },
}

impl SpecError {
    pub fn problems(&self) -> &[Problem] {
        match self {
            Self::Invalid { problems, .. } => problems,
            _ => &[],
        }
    }
}

struct ProblemList<'a>(&'a [Problem]);

impl fmt::Display for ProblemList<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, p) in self.0.iter().enumerate() {
            if i > 0 {
                write!(f, "; ")?;
            }
            write!(f, "key `{}`: {}", p.key, p.reason)?;
        }
        Ok(())
    }
}

/// Collects problems while a spec checks itself.
#[derive(Debug, Default)]
pub struct Validator {
    path: Vec<String>,
    problems: Vec<Problem>,
}

impl Validator {
    pub fn new() -> Self {
        Self::default()
    }

    /// Check the fields of a nested table under `key`.
    pub fn nested(&mut self, key: &str, f: impl FnOnce(&mut Self)) {
        self.path.push(key.to_owned());
        f(self);
        self.path.pop();
    }

    fn key(&self, key: &str) -> String {
        let mut k = self.path.join(".");
        if !key.is_empty() {
            if !k.is_empty() {
                k.push('.');
            }
            k.push_str(key);
        }
        k
    }

    /// Record a problem at `key` unless `ok`.
    pub fn require(&mut self, key: &str, ok: bool, reason: impl FnOnce() -> String) {
        if !ok {
            let key = self.key(key);
            self.problems.push(Problem { key, reason: reason() });
        }
    }

    /// A finite number within `[lo, hi]`.
    pub fn within(&mut self, key: &str, value: f64, lo: f64, hi: f64) {
        self.require(key, value.is_finite() && (lo..=hi).contains(&value), || {
            format!("must be a finite number in [{lo}, {hi}], got {value}")
        });
    }

    /// A finite number > 0.
    pub fn positive(&mut self, key: &str, value: f64) {
        self.require(key, value.is_finite() && value > 0.0, || {
            format!("must be a finite number > 0, got {value}")
        });
    }

    /// A finite number ≥ 0.
    pub fn non_negative(&mut self, key: &str, value: f64) {
        self.require(key, value.is_finite() && value >= 0.0, || {
            format!("must be a finite number ≥ 0, got {value}")
        });
    }

    pub fn finish(self) -> Vec<Problem> {
        self.problems
    }
}

/// A spec type that can check its values after parsing.
///
/// A sonar's spec, whose impossible values are refused by key:
///
/// ```
/// use brooks::spec::{parse, Validate, Validator};
/// use serde::Deserialize;
///
/// #[derive(Debug, Deserialize)]
/// #[serde(deny_unknown_fields)]
/// struct SonarSpec {
///     /// How far it hears, m.
///     range_m: f64,
///     /// Half-width of the beam, degrees.
///     half_angle_deg: f64,
/// }
///
/// impl Validate for SonarSpec {
///     fn validate(&self, v: &mut Validator) {
///         v.positive("range_m", self.range_m);
///         v.within("half_angle_deg", self.half_angle_deg, 0.0, 90.0);
///     }
/// }
///
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let sonar: SonarSpec = parse("range_m = 2.5\nhalf_angle_deg = 45", "sonar.toml")?;
/// assert_eq!(sonar.range_m, 2.5);
/// let err = parse::<SonarSpec>("range_m = -1\nhalf_angle_deg = 45", "sonar.toml").unwrap_err();
/// assert_eq!(err.problems()[0].key, "range_m");
/// assert_eq!(err.to_string(), "sonar.toml: key `range_m`: must be a finite number > 0, got -1");
/// # Ok(())
/// # }
/// ```
pub trait Validate {
    fn validate(&self, v: &mut Validator);
}

/// Parse and validate TOML text. `origin` names the source in errors (a file path).
pub fn parse<T: DeserializeOwned + Validate>(text: &str, origin: &str) -> Result<T, SpecError> {
    let value: T = toml::from_str(text).map_err(|e| SpecError::Parse {
        file: origin.to_owned(),
        message: e.to_string().trim_end().replace('\n', " | "),
    })?;
    let mut v = Validator::new();
    value.validate(&mut v);
    let problems = v.finish();
    if problems.is_empty() {
        Ok(value)
    } else {
        Err(SpecError::Invalid {
            file: origin.to_owned(),
            problems,
        })
    }
}

/// Read, parse and validate a TOML file.
pub fn load<T: DeserializeOwned + Validate>(path: &Path) -> Result<T, SpecError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| SpecError::Read {
        file: file.clone(),
        source,
    })?;
    parse(&text, &file)
}

/// Write a spec back as TOML (what `parse` reads).
pub fn to_toml<T: Serialize>(spec: &T) -> Result<String, toml::ser::Error> {
    toml::to_string(spec)
}

/// A start pose with uniform jitter: x, y and heading each drawn independently from
/// [−j, +j] around the nominal pose (docs/reference-model.md §5.4).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartSpec {
    pub x_m: f64,
    pub y_m: f64,
    pub heading_deg: f64,
    #[serde(default)]
    pub jitter_xy_m: f64,
    #[serde(default)]
    pub jitter_heading_deg: f64,
}

impl StartSpec {
    pub fn nominal(&self) -> Pose {
        Pose::from_degrees(self.x_m, self.y_m, self.heading_deg)
    }

    /// Draw a start pose. The order of draws (x, y, heading) is part of the seeded contract.
    pub fn sample(&self, rng: &mut Rng) -> Pose {
        let mut jitter = |j: f64| if j > 0.0 { rng.gen_range(-j..=j) } else { 0.0 };
        let dx = jitter(self.jitter_xy_m);
        let dy = jitter(self.jitter_xy_m);
        let dh = jitter(self.jitter_heading_deg);
        Pose::from_degrees(self.x_m + dx, self.y_m + dy, self.heading_deg + dh)
    }
}

impl Validate for StartSpec {
    fn validate(&self, v: &mut Validator) {
        v.within("x_m", self.x_m, -1e6, 1e6);
        v.within("y_m", self.y_m, -1e6, 1e6);
        v.within("heading_deg", self.heading_deg, -360.0, 360.0);
        v.within("jitter_xy_m", self.jitter_xy_m, 0.0, 1e3);
        v.within("jitter_heading_deg", self.jitter_heading_deg, 0.0, 180.0);
    }
}

impl Validate for BodySpec {
    fn validate(&self, v: &mut Validator) {
        if let BodySpec::DifferentialDrive { wheelbase_m, noise } = self {
            v.positive("wheelbase_m", *wheelbase_m);
            if let Some(noise) = noise {
                v.nested("noise", |v| noise.validate(v));
            }
        }
    }
}

impl Validate for ActuationNoise {
    fn validate(&self, v: &mut Validator) {
        v.within("diameter_gain_sd", self.diameter_gain_sd, 0.0, 1.0);
        v.within("speed_gain_sd", self.speed_gain_sd, 0.0, 1.0);
    }
}

/// The agent of an experiment, by registered names (`[agent]`): its cue extractor, its loops
/// in order (the order of a learned arbiter's actions), and the arbiter a run flies when the
/// command line names none.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentSpec {
    /// The task the experiment belongs to, by the name a program registered it under
    /// (`brooks-tasks`); none: that program's default task (the reference bat's `foraging`
    /// in the `brooks` command), so that the paper's specs need no key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    pub cues: String,
    pub loops: Vec<String>,
    #[serde(default)]
    pub arbiter: Option<String>,
}

impl Validate for AgentSpec {
    fn validate(&self, v: &mut Validator) {
        if let Some(task) = &self.task {
            v.require("task", !task.trim().is_empty(), || "must name a task".into());
        }
        v.require("cues", !self.cues.trim().is_empty(), || {
            "must name a cue extractor".into()
        });
        v.require("loops", !self.loops.is_empty(), || {
            "an agent needs at least one loop".into()
        });
        for (i, name) in self.loops.iter().enumerate() {
            v.require(&format!("loops[{i}]"), !self.loops[..i].contains(name), || {
                format!("`{name}` is listed twice; loop names are unique")
            });
        }
    }
}

/// The parts of a run every embodied experiment shares: its body, start, clock and size.
/// Worlds embed it in their own experiment specs (`[run]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    pub start: StartSpec,
    #[serde(default)]
    pub body: BodySpec,
    /// Decisions per second (50 Hz for the bat).
    pub call_rate_hz: f64,
    /// Steps after which an episode is truncated.
    pub max_steps: u64,
    /// Episodes in a battery.
    pub episodes: u64,
    /// Loop endings that end an episode (`end_on = [{ loop = "dock", ending = "succeeded" }]`,
    /// `specs/semantics.md` rule 8b).
    #[serde(default)]
    pub end_on: Vec<crate::episode::EndOnLoop>,
}

impl RunSpec {
    /// Seconds per step: the one place the step length is derived from the call rate, for
    /// the world and the agent alike.
    pub fn dt_s(&self) -> f64 {
        crate::units::step_seconds(self.call_rate_hz)
    }

    /// How the episode runner ends this experiment's episodes.
    pub fn rules(&self) -> crate::episode::EpisodeRules {
        crate::episode::EpisodeRules {
            max_steps: self.max_steps,
            end_on: self.end_on.clone(),
        }
    }
}

impl Validate for RunSpec {
    fn validate(&self, v: &mut Validator) {
        v.nested("start", |v| self.start.validate(v));
        v.nested("body", |v| self.body.validate(v));
        v.within("call_rate_hz", self.call_rate_hz, 1e-3, 1e6);
        v.require("max_steps", self.max_steps > 0, || "must be at least 1".into());
        v.require("episodes", self.episodes > 0, || "must be at least 1".into());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
call_rate_hz = 50
max_steps = 600
episodes = 10
[start]
x_m = 0.0
y_m = -5.5
heading_deg = 0.0
jitter_xy_m = 0.1
jitter_heading_deg = 10
[body]
kind = "differential-drive"
wheelbase_m = 0.25
noise = { diameter_gain_sd = 0.1, speed_gain_sd = 0.05 }
"#;

    #[test]
    fn a_good_spec_parses() {
        let spec: RunSpec = parse(GOOD, "good.toml").unwrap();
        assert_eq!(spec.max_steps, 600);
        assert!(matches!(spec.body, BodySpec::DifferentialDrive { .. }));
    }

    #[test]
    fn unknown_keys_name_the_file_and_key() {
        let text = GOOD.replace("heading_deg = 0.0", "heading_rad = 0.0");
        let err = parse::<RunSpec>(&text, "bad.toml").unwrap_err().to_string();
        assert!(err.starts_with("bad.toml: "), "{err}");
        assert!(err.contains("heading_rad"), "{err}");
    }

    #[test]
    fn impossible_values_name_the_key_and_reason() {
        let text = GOOD
            .replace("jitter_xy_m = 0.1", "jitter_xy_m = -1")
            .replace("wheelbase_m = 0.25", "wheelbase_m = 0");
        let err = parse::<RunSpec>(&text, "bad.toml").unwrap_err();
        let keys: Vec<_> = err.problems().iter().map(|p| p.key.as_str()).collect();
        assert_eq!(keys, ["start.jitter_xy_m", "body.wheelbase_m"]);
        assert!(
            err.to_string()
                .contains("key `start.jitter_xy_m`: must be a finite number in [0, 1000], got -1"),
            "{err}"
        );
    }

    #[test]
    fn jitter_stays_within_bounds() {
        let spec: RunSpec = parse(GOOD, "good.toml").unwrap();
        let mut rng = crate::SeedTree::new(1).rng();
        for _ in 0..1000 {
            let p = spec.start.sample(&mut rng);
            assert!((p.x_m() - 0.0).abs() <= 0.1 && (p.y_m() + 5.5).abs() <= 0.1);
            assert!(p.heading_deg().abs() <= 10.0 + 1e-9);
        }
    }
}
