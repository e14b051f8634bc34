//! A battery's results as every tool reads them, whatever the task: each episode with its
//! outcome's label, the rates the task prints, and the summary its `--json` gives.

use brooks::battery::{BatteryReport, EpisodeOutcome};
use serde::{Deserialize, Serialize};

/// An outcome reduced to its label (one of the task's [`crate::OutcomeLabel`]s).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Labelled {
    pub label: String,
}

impl EpisodeOutcome for Labelled {
    fn label(&self) -> &str {
        &self.label
    }
}

/// One rate a task prints for a battery, in the order it prints them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// The key in tables and JSON (`success`, `docked`, `relaxed_success`, …).
    pub key: String,
    /// The fraction of episodes; `None` where the rate has no meaning for this experiment
    /// (relaxed success in a trap).
    pub value: Option<f64>,
    /// How the rate is counted, where that needs saying (printed beside it).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

impl Rate {
    pub fn new(key: impl Into<String>, value: f64) -> Self {
        Self {
            key: key.into(),
            value: Some(value),
            note: String::new(),
        }
    }
}

/// A battery of a task.
#[derive(Clone, Debug)]
pub struct TaskReport {
    /// The arbiter flown, by its registered name.
    pub arbiter: String,
    /// The policy it flew, for a learned arbiter (`builtin:NAME` or a path).
    pub policy: Option<String>,
    /// The episodes, each with its label, and the traces.
    pub report: BatteryReport<Labelled>,
    /// The rates the task prints: its outcome labels, then any rate of its own.
    pub rates: Vec<Rate>,
    /// What `brooks run --json` prints for the battery.
    pub summary: serde_json::Value,
    /// For each shadow of the request, the share of the driver's steps on which it would have
    /// chosen another loop.
    pub disagreements: Vec<f64>,
}

impl TaskReport {
    /// The rate of `key`, if the task gives it.
    pub fn rate(&self, key: &str) -> Option<f64> {
        self.rates.iter().find(|r| r.key == key).and_then(|r| r.value)
    }
}

/// `report` with each outcome reduced to its label.
pub fn labelled<O: EpisodeOutcome>(report: BatteryReport<O>) -> BatteryReport<Labelled> {
    report.map_outcomes(|o| Labelled {
        label: o.label().to_string(),
    })
}

/// The share of `report`'s episodes with each of `labels`, as rates in that order.
pub fn label_rates<O: EpisodeOutcome>(report: &BatteryReport<O>, labels: &[String]) -> Vec<Rate> {
    report
        .label_rates(labels)
        .into_iter()
        .map(|(key, value)| Rate::new(key, value))
        .collect()
}
