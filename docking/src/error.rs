//! What can go wrong when the nectar bat is assembled, loaded or flown.

use brooks::battery::BatteryError;
use brooks::spec::SpecError;
use brooks::AssemblyError;
use brooks_bat::BatError;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum DockingError {
    #[error(transparent)]
    Bat(#[from] BatError),
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    #[error(transparent)]
    Battery(#[from] BatteryError),
    /// A key of a docking experiment that is not what the task needs.
    #[error("{origin}: key `{key}`: {reason}")]
    Key {
        origin: String,
        key: String,
        reason: String,
    },
    /// The agent an experiment describes cannot be assembled.
    #[error("{origin}: key `{key}`: cannot assemble the agent: {source}")]
    Agent {
        origin: String,
        key: &'static str,
        source: AssemblyError,
    },
    #[error("{0}")]
    Invalid(String),
}
