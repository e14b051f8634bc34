//! The paper's experiments, embedded so that the bat flies them from anywhere.

use crate::BatError;
use brooks_sen::config::TrainingSpec;
use brooks_worlds::experiment::ExperimentSpec;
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

/// What a trace's episode header says for `brooks replay` to rebuild the run (it lives in
/// `brooks-tasks`, beside the task interface every tool resolves it with).
pub use brooks_tasks::RunLabel;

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
