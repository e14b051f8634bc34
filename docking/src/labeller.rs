//! The docking task's outcomes, and the labeller that assigns them while an episode runs.
//!
//! | label | when |
//! | --- | --- |
//! | `docked` | the head touched a flower from inside its opening cone at or below hover speed |
//! | `collision` | the head touched a plant, or a flower too fast |
//! | `wrong_side` | the head touched a flower from outside its cone (its side or back) |
//! | `lost` | the episode ran out with no flower-like echo heard for `lost_after_steps` (or none at all) |
//! | `timeout` | the episode ran out with a flower still in earshot |
//!
//! Its parameters are the experiment's `[protocol.params]` (`cone_deg`, `hover_speed_m_s`,
//! `lost_after_steps`, `flower_score`), checked when the experiment is loaded.

use crate::cues::DockingCues;
use crate::cues::FLOWER_LIKE;
use crate::dock::DockConfig;
use crate::ear::DockingPercept;
use crate::flower::FlowerModel;
use brooks::battery::{EpisodeOutcome, Labeller, Verdict};
use brooks::trace::{StepRecord, TraceError};
use brooks::{EpisodeSummary, Event, TraceSink};
use brooks_worlds::echo_vr::{Contact, EchoInfo};
use serde::{Deserialize, Serialize};

/// The label of a docking.
pub const DOCKED: &str = "docked";
/// The labels, in the order tables print them.
pub const LABELS: [&str; 5] = [DOCKED, "collision", "wrong_side", "lost", "timeout"];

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

/// The defaults are the flower's cone, the dock loop's hover speed and the cue's flower-like
/// score: a task that changes those says so in its params.
impl Default for DockingRules {
    fn default() -> Self {
        Self {
            cone_deg: FlowerModel::default().cone_deg,
            hover_speed_m_s: DockConfig::default().hover_speed_m_s,
            lost_after_steps: 100,
            flower_score: FLOWER_LIKE,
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

    /// The label of the episode whose last step reported `info` (its event and contact).
    pub fn judge(&self, info: &EchoInfo) -> DockingOutcome {
        let contact = info.contact.as_ref();
        let (speed, aspect) = (contact.map(|c| c.speed_m_s), contact.map(|c| c.aspect_deg));
        let r = &self.rules;
        // Written so that a NaN aspect or speed is not a docking.
        let from_front = |c: &Contact| c.aspect_deg.abs() <= r.cone_deg;
        let hovering = |c: &Contact| c.speed_m_s <= r.hover_speed_m_s + 1e-3;
        let label = match (&info.event, contact) {
            (Event::Contact { .. }, Some(c)) if from_front(c) && hovering(c) => DOCKED,
            (Event::Contact { .. }, Some(c)) if !from_front(c) => "wrong_side",
            (Event::Contact { .. }, _) | (Event::Collision { .. }, _) => "collision",
            _ => match self.last_flower_step {
                Some(s) if self.steps - s < r.lost_after_steps => "timeout",
                _ => "lost",
            },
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
        self.observe(r.step, r.cues.flower_score);
        Ok(())
    }
}

impl DockingLabeller {
    /// Step `step` was flown with this flower score.
    fn observe(&mut self, step: u64, flower_score: f64) {
        self.steps = step + 1;
        if flower_score >= self.rules.flower_score {
            self.last_flower_step = Some(self.steps);
        }
    }
}

impl Labeller<DockingPercept, DockingCues, EchoInfo> for DockingLabeller {
    type Outcome = DockingOutcome;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<DockingOutcome> {
        Verdict::Keep(self.judge(&summary.last_info))
    }
}

/// The labeller over a recorded trace (`brooks view`), reading each step's `flower_score`
/// from its recorded cues.
impl TraceSink<serde_json::Value, serde_json::Value, EchoInfo> for DockingLabeller {
    fn reset(&mut self, _episode: u64, _info: &EchoInfo) -> Result<(), TraceError> {
        self.last_flower_step = None;
        self.steps = 0;
        Ok(())
    }

    fn record(&mut self, r: &StepRecord<'_, serde_json::Value, serde_json::Value, EchoInfo>) -> Result<(), TraceError> {
        let score = r.cues["flower_score"].as_f64().ok_or_else(|| {
            TraceError::Json(serde::de::Error::custom(format!(
                "step {}: the recorded cues have no `flower_score`",
                r.step
            )))
        })?;
        self.observe(r.step, score);
        Ok(())
    }
}

impl Labeller<serde_json::Value, serde_json::Value, EchoInfo> for DockingLabeller {
    type Outcome = DockingOutcome;

    fn outcome(&mut self, summary: &EpisodeSummary<EchoInfo>) -> Verdict<DockingOutcome> {
        Verdict::Keep(self.judge(&summary.last_info))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn info(event: Event, aspect_deg: f64, speed_m_s: f64) -> EchoInfo {
        EchoInfo {
            pose: brooks::Pose::new(0.0, 0.0, 0.0),
            event,
            target: None,
            contact_azimuth_deg: None,
            contact: Some(Contact {
                object: 0,
                class: "flower".into(),
                azimuth_deg: 0.0,
                aspect_deg,
                speed_m_s,
            }),
            level: 0,
            steps_since_capture: 0,
            objects_in_view: 1,
        }
    }

    #[test]
    fn contacts_are_judged_by_side_and_speed_and_nan_is_no_docking() {
        let l = DockingLabeller::new(DockingRules::default());
        let contact = Event::Contact { object: 0 };
        let label = |aspect: f64, speed: f64| l.judge(&info(contact.clone(), aspect, speed)).label;
        assert_eq!(label(10.0, 0.3), "docked");
        assert_eq!(label(-44.0, 0.1), "docked");
        assert_eq!(label(60.0, 0.3), "wrong_side");
        assert_eq!(label(170.0, 2.0), "wrong_side");
        assert_eq!(label(0.0, 0.5), "collision");
        assert_eq!(label(f64::NAN, 0.3), "wrong_side");
        assert_eq!(label(0.0, f64::NAN), "collision");
        assert_eq!(
            l.judge(&info(Event::Collision { object: 1 }, 0.0, 0.3)).label,
            "collision"
        );
        // Out of time, never having heard a flower: lost, however short the episode.
        assert_eq!(l.judge(&info(Event::TimeLimit, 0.0, 0.0)).label, "lost");
    }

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
