//! The SEN's policy files for the bat: the committed default (embedded in this crate, so that
//! the paper's bat flies from anywhere) or a file, loaded once, checked against the bat's
//! loops and named by its verified content hash.

use crate::BatError;
use brooks_sen::policy::{self, PolicyMeta};
use brooks_sen::Sen;
use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// The bytes of `models/sen-default.safetensors`, trained with the faithful schedule
/// (`specs/experiments/foraging-train.toml`, seed 1; docs/training.md, "The default policy").
pub const DEFAULT_POLICY_BYTES: &[u8] = include_bytes!("../../models/sen-default.safetensors");

/// How traces and results name the embedded default.
const BUILTIN: &str = "builtin:sen-default";

/// Where a policy comes from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PolicySource {
    /// The committed default policy, embedded in this crate.
    Default,
    File(PathBuf),
}

impl fmt::Display for PolicySource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Default => f.write_str(BUILTIN),
            Self::File(path) => write!(f, "{}", path.display()),
        }
    }
}

impl FromStr for PolicySource {
    type Err = std::convert::Infallible;
    /// `builtin:sen-default` (as [`PolicySource`] prints the default), else a path.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(if s == BUILTIN {
            Self::Default
        } else {
            Self::File(PathBuf::from(s))
        })
    }
}

/// How the bat's SEN forms its observation, as its policy files describe it.
pub fn observation() -> serde_json::Value {
    serde_json::json!({
        "features": 100,
        "layout": "left ear bins 0-49, then right ear bins 0-49",
        "percept": "cochlear envelope (docs/reference-model.md §2): 125-sample block means, bins < 0.75 set to 0, divided by 5.73",
    })
}

/// A checked policy, ready to fly.
#[derive(Clone, Debug)]
pub struct Policy {
    pub source: PolicySource,
    /// The verified content hash (`sha256:…`).
    pub hash: String,
    pub meta: PolicyMeta,
    pub sen: Sen,
}

impl Policy {
    /// Read and check a policy; its actions must be the bat's loops, in order.
    pub fn load(source: &PolicySource) -> Result<Self, BatError> {
        let bytes = match source {
            PolicySource::Default => DEFAULT_POLICY_BYTES.to_vec(),
            PolicySource::File(path) => std::fs::read(path).map_err(|e| BatError::io(path, e))?,
        };
        let name = source.to_string();
        let (weights, meta, hash) = policy::from_bytes_checked(&bytes).map_err(|e| BatError::Policy {
            path: name.clone(),
            source: e,
        })?;
        // Its actions are checked against the agent's loops when the agent is assembled.
        let sen = Sen::from_policy(weights, &meta).named(name);
        Ok(Self {
            source: source.clone(),
            hash,
            meta,
            sen,
        })
    }

    /// The committed default.
    pub fn default_policy() -> Result<Self, BatError> {
        Self::load(&PolicySource::Default)
    }
}

/// The content hash of a policy file, `None` when it cannot be read or is not a valid policy
/// (the run that loads it reports why).
pub fn policy_hash(path: &Path) -> Option<String> {
    let bytes = std::fs::read(path).ok()?;
    policy::checked_hash(&bytes).ok()
}
