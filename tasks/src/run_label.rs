//! The run label a trace's episode header carries, so that `brooks replay` and `brooks view`
//! can rebuild the run that wrote it: its task, its experiment, its arbiter and its bank.

use brooks::spec::SpecError;
use brooks_worlds::experiment::ExperimentSpec;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Everything a trace's episode header must say for a tool to rebuild the run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunLabel {
    pub experiment: String,
    /// The task that flew the run, by its registered name; `None` in traces written before
    /// tasks were named, which are the default task's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub task: Option<String>,
    /// The experiment spec's TOML.
    pub spec: String,
    /// The folder the spec was read from, against which its arena file and coordinate files
    /// are resolved: relative to the working directory of the run when it lies inside it (so
    /// that a trace names no folder of the machine that wrote it), else absolute; `None` for
    /// an embedded experiment.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dir: Option<String>,
    /// The arbiter's registered name (`sen`, `rule`, `fixed:avoid`, `subsumption`, …).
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
    /// The folder of `spec`, as a label records it: relative to the working directory when
    /// inside it, else absolute.
    pub fn dir_of(spec: &ExperimentSpec) -> Option<String> {
        let dir = spec.dir.as_ref()?;
        let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.clone());
        let here = std::env::current_dir().ok();
        let shown = match here.as_deref().and_then(|h| absolute.strip_prefix(h).ok()) {
            Some(inside) if inside.as_os_str().is_empty() => PathBuf::from("."),
            Some(inside) => inside.to_path_buf(),
            None => absolute,
        };
        Some(shown.to_string_lossy().into_owned())
    }

    /// The spec the label holds, its files resolved where the run read them (a relative
    /// folder against the working directory).
    pub fn experiment_spec(&self, origin: &str) -> Result<ExperimentSpec, SpecError> {
        let mut spec = ExperimentSpec::parse(&self.spec, origin)?;
        spec.dir = self.dir.as_ref().map(|d| Path::new(d).to_path_buf());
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
