//! The docking experiments, embedded so that they run from anywhere: `docking/specs/*.toml`.

use crate::DockingError;
use brooks_worlds::experiment::ExperimentSpec;

/// (name, text) of every docking experiment.
pub const EMBEDDED: [(&str, &str); 3] = [
    ("meadow", include_str!("../specs/meadow.toml")),
    ("hedge", include_str!("../specs/hedge.toml")),
    ("two-flowers", include_str!("../specs/two-flowers.toml")),
];

/// The embedded experiment called `name`.
pub fn embedded(name: &str) -> Result<ExperimentSpec, DockingError> {
    let (_, text) = EMBEDDED.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let known: Vec<&str> = EMBEDDED.iter().map(|(n, _)| *n).collect();
        DockingError::Invalid(format!(
            "no docking experiment `{name}`; embedded: {}",
            known.join(", ")
        ))
    })?;
    Ok(brooks_bat::experiments::parse(
        text,
        &format!("docking/specs/{name}.toml"),
    )?)
}
