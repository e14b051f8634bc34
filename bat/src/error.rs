//! What can go wrong when the bat is assembled, loaded or flown, as one typed error.

use brooks::battery::BatteryError;
use brooks::spec::SpecError;
use brooks::AssemblyError;
use brooks_sen::policy::PolicyError;
use brooks_worlds::echo_bank::BankError;
use std::path::PathBuf;
use thiserror::Error;

#[derive(Debug, Error)]
pub enum BatError {
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error("cannot open the echo bank {bank}: {source}")]
    Bank { bank: String, source: BankError },
    #[error("{path}: {source}")]
    Policy { path: String, source: PolicyError },
    #[error(transparent)]
    Assembly(#[from] AssemblyError),
    /// The agent an experiment describes cannot be assembled.
    #[error("{origin}: key `{key}`: cannot assemble the agent: {source}")]
    Agent {
        origin: String,
        key: &'static str,
        source: AssemblyError,
    },
    #[error(transparent)]
    Battery(#[from] BatteryError),
    #[error("training: {0}")]
    Train(#[from] brooks_sen::train::TrainError),
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Invalid(String),
}

impl BatError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
