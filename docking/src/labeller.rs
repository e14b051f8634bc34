//! The docking task's outcomes, and the labeller that assigns them while an episode runs.
//!
//! | label | when |
//! | --- | --- |
//! | `docked` | the head touched a flower from inside its opening cone at or below hover speed |
//! | `collision` | the head touched a plant, or a flower too fast |
//! | `wrong_side` | the head touched a flower from outside its cone (its side or back) |
//! | `lost` | the episode ran out with no flower-like echo heard for `lost_after_steps` |
//! | `timeout` | the episode ran out with a flower still in earshot |
//!
//! Its parameters are the experiment's `[protocol.params]` (`cone_deg`, `hover_speed_m_s`,
//! `lost_after_steps`, `flower_score`), checked when the experiment is loaded.

use crate::cues::DockingCues;
use crate::ear::DockingPercept;
use brooks::battery::{EpisodeOutcome, Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{EpisodeSummary, Event, TraceSink};
use brooks_worlds::echo_vr::EchoInfo;
use serde::{Deserialize, Serialize};

/// The labels, in the order tables print them.
pub const LABELS: [&str; 5] = ["docked", "collision", "wrong_side", "lost", "timeout"];

/// The labeller's parameters (`[protocol.params]`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DockingRules {
    /// A contact within this of the flower's opening axis is from the front, degrees.
    pub cone_deg: f64,
    /// A docking contact is at or below this speed, m/s (with 1 mm/s for the pose's rounding).
    pub hover_speed_m_s: f64,
    /// Steps without a flower-like echo after which a bat that ran out of time was lost.
    pub lost_after_steps: u64,
    /// A flower-like echo scores at least this.
    pub flower_score: f64,
}

impl Default for DockingRules {
    fn default() -> Self {
        Self {
            cone_deg: 45.0,
            hover_speed_m_s: 0.3,
            lost_after_steps: 100,
            flower_score: 0.9,
        }
    }
}

impl DockingRules {
    /// The rules of `[protocol.params]`, or the reason they are not: the key at fault named.
    pub fn from_params(params: &toml::Table) -> Result<Self, (String, String)> {
        let rules: Self = toml::Value::Table(params.clone())
            .try_into()
            .map_err(|e: toml::de::Error| ("protocol.params".to_string(), e.message().to_string()))?;
        let bad = |key: &str, reason: String| Err((format!("protocol.params.{key}"), reason));
        if !(rules.cone_deg.is_finite() && rules.cone_deg > 0.0 && rules.cone_deg <= 180.0) {
            return bad(
                "cone_deg",
                format!("the cone must be in (0, 180]°, got {}", rules.cone_deg),
            );
        }
        if !(rules.hover_speed_m_s.is_finite() && rules.hover_speed_m_s >= 0.0) {
            return bad(
                "hover_speed_m_s",
                format!("must be finite and ≥ 0, got {}", rules.hover_speed_m_s),
            );
        }
        if !(0.0..=1.0).contains(&rules.flower_score) {
            return bad("flower_score", format!("must be in [0, 1], got {}", rules.flower_score));
        }
        Ok(rules)
    }
}

/// How a docking episode ended.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DockingOutcome {
    pub label: String,
    /// The contact's speed and aspect (the bearing of the bat from the flower's opening axis),
    /// when the episode ended on one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_speed_m_s: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub contact_aspect_deg: Option<f64>,
}

impl EpisodeOutcome for DockingOutcome {
    fn label(&self) -> &str {
        &self.label
    }
}

/// Labels docking episodes: keeps when a flower-like echo was last heard.
#[derive(Clone, Debug)]
pub struct DockingLabeller {
    rules: DockingRules,
    last_flower_step: Option<u64>,
    steps: u64,
}

impl DockingLabeller {
    pub fn new(rules: DockingRules) -> Self {
        Self {
            rules,
            last_flower_step: None,
            steps: 0,
        }
    }

    /// The label of an episode that ended on `event`, with the contact as the world reported it.
    pub fn judge(&self, info: &EchoInfo) -> DockingOutcome {
        let contact = info.contact.as_ref();
        let (speed, aspect) = (contact.map(|c| c.speed_m_s), contact.map(|c| c.aspect_deg));
        let label = match (&info.event, contact) {
            (Event::Contact { .. }, Some(c)) if c.aspect_deg.abs() > self.rules.cone_deg => "wrong_side",
            (Event::Contact { .. }, Some(c)) if c.speed_m_s > self.rules.hover_speed_m_s + 1e-3 => "collision",
            (Event::Contact { .. }, _) => "docked",
            (Event::Collision { .. }, _) => "collision",
            _ => {
                let silent_for = self.last_flower_step.map_or(self.steps, |s| self.steps - s);
                if silent_for >= self.rules.lost_after_steps {
                    "lost"
                } else {
                    "timeout"
                }
            }
        };
        DockingOutcome {
            label: label.to_string(),
            contact_speed_m_s: speed,
            contact_aspect_deg: aspect,
        }
    }
}

impl TraceSink<DockingPercept, DockingCues, EchoInfo> for DockingLabeller {
    fn reset(&mut self, _episode: u64, _info: &EchoInfo) -> Result<(), TraceError> {
        self.last_flower_step = None;
        self.steps = 0;
        Ok(())
    }

    fn record(&mut self, r: &StepRecord<'_, DockingPercept, DockingCues, EchoInfo>) -> Result<(), TraceError> {
        self.steps = r.step + 1;
        if r.cues.flower_score >= self.rules.flower_score {
            self.last_flower_step = Some(self.steps);
        }
        Ok(())
    }
}

impl Labeller<DockingPercept, DockingCues, EchoInfo> for DockingLabeller {
    type Outcome = DockingOutcome;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<DockingOutcome> {
        Verdict::Keep(self.judge(&summary.last_info))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn params_are_checked_naming_the_key() {
        let params: toml::Table = toml::from_str("cone_deg = -10.0").unwrap();
        let (key, reason) = DockingRules::from_params(&params).unwrap_err();
        assert_eq!(key, "protocol.params.cone_deg");
        assert!(reason.contains("(0, 180]"), "{reason}");
        let params: toml::Table = toml::from_str("cone = 10.0").unwrap();
        let (key, reason) = DockingRules::from_params(&params).unwrap_err();
        assert_eq!(key, "protocol.params");
        assert!(reason.contains("unknown field `cone`"), "{reason}");
        let ok = DockingRules::from_params(&toml::Table::new()).unwrap();
        assert_eq!(ok, DockingRules::default());
    }
}
