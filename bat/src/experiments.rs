//! The paper's experiments, embedded so that the bat flies them from anywhere, and the run
//! label a trace carries so that `brooks replay` can rebuild the run that wrote it.

use crate::BatError;
use brooks_sen::config::TrainingSpec;
use brooks_worlds::experiment::ExperimentSpec;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The batteries of the paper's Results section, in the order a reproduction runs them:
/// (name, the TOML of `specs/experiments/<name>.toml`).
pub const PAPER_BATTERIES: [(&str, &str); 6] = [
    ("box-maze", include_str!("../../specs/experiments/box-maze.toml")),
    ("donut-maze", include_str!("../../specs/experiments/donut-maze.toml")),
    ("trap-box", include_str!("../../specs/experiments/trap-box.toml")),
    ("trap-donut", include_str!("../../specs/experiments/trap-donut.toml")),
    (
        "actuator-noise",
        include_str!("../../specs/experiments/actuator-noise.toml"),
    ),
    ("heat-map", include_str!("../../specs/experiments/heat-map.toml")),
];

/// The SEN's faithful training schedule, `specs/experiments/foraging-train.toml`.
pub const TRAINING_SCHEDULE: &str = include_str!("../../specs/experiments/foraging-train.toml");

/// The experiments of [`TRAINING_SCHEDULE`]'s phases, by the file names it gives them.
pub const TRAINING_PHASES: [(&str, &str); 3] = [
    (
        "tutorial-1.toml",
        include_str!("../../specs/experiments/tutorial-1.toml"),
    ),
    (
        "tutorial-2.toml",
        include_str!("../../specs/experiments/tutorial-2.toml"),
    ),
    ("foraging.toml", include_str!("../../specs/experiments/foraging.toml")),
];

/// [`TRAINING_SCHEDULE`], parsed (its phases' experiments are not loaded: see
/// [`crate::training::Schedule::load`]).
pub fn training_schedule() -> Result<TrainingSpec, BatError> {
    Ok(brooks::spec::parse(
        TRAINING_SCHEDULE,
        "specs/experiments/foraging-train.toml",
    )?)
}

/// The origin written into errors about an embedded experiment.
fn embedded_origin(name: &str) -> String {
    format!("specs/experiments/{name}.toml")
}

/// One of [`PAPER_BATTERIES`], parsed and validated.
pub fn embedded(name: &str) -> Result<ExperimentSpec, BatError> {
    let (_, text) = PAPER_BATTERIES.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let known: Vec<&str> = PAPER_BATTERIES.iter().map(|(n, _)| *n).collect();
        BatError::Invalid(format!(
            "no embedded experiment `{name}`; there are {}",
            known.join(", ")
        ))
    })?;
    parse(text, &embedded_origin(name))
}

/// An experiment spec from a file.
pub fn load(path: &Path) -> Result<ExperimentSpec, BatError> {
    Ok(ExperimentSpec::load(path)?)
}

/// An experiment spec from TOML text; `origin` names it in errors.
pub fn parse(text: &str, origin: &str) -> Result<ExperimentSpec, BatError> {
    Ok(ExperimentSpec::parse(text, origin)?)
}

/// Everything a trace's episode header must say for `brooks replay` to rebuild the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLabel {
    pub experiment: String,
    /// The experiment spec's TOML.
    pub spec: String,
    /// The folder the spec was read from (absolute), against which its arena file and
    /// coordinate files are resolved; `None` for an embedded experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<String>,
    /// The arbiter's name (`sen`, `rule`, `fixed:avoid`, …).
    pub arbiter: String,
    /// The policy flown (`builtin:sen-default` or a path).
    #[serde(default)]
    pub policy: Option<String>,
    #[serde(default)]
    pub policy_hash: Option<String>,
    pub bank: String,
    pub bank_seed: u64,
}

impl RunLabel {
    /// The folder of `spec`, as a label records it.
    pub fn dir_of(spec: &ExperimentSpec) -> Option<String> {
        let dir = spec.dir.as_ref()?;
        let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.clone());
        Some(absolute.to_string_lossy().into_owned())
    }

    /// The spec the label holds, its files resolved where the run read them.
    pub fn experiment_spec(&self, origin: &str) -> Result<ExperimentSpec, BatError> {
        let mut spec = parse(&self.spec, origin)?;
        spec.dir = self.dir.as_ref().map(std::path::PathBuf::from);
        Ok(spec)
    }

    /// The label as the JSON string a trace header holds.
    pub fn to_label(&self) -> String {
        serde_json::to_string(self).unwrap_or_default()
    }

    /// A label read back from a trace header.
    pub fn parse(label: &str) -> Result<Self, serde_json::Error> {
        serde_json::from_str(label)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_paper_battery_parses_and_names_itself() {
        for (name, _) in PAPER_BATTERIES {
            let spec = embedded(name).unwrap();
            assert_eq!(spec.name, name);
        }
        assert!(embedded("nope")
            .unwrap_err()
            .to_string()
            .contains("box-maze, donut-maze"));
        let paper = training_schedule().unwrap().paper.unwrap();
        assert_eq!((paper.early_stop_iteration, paper.learning_curve.len()), (930_000, 12));
    }
}
