//! The authors' kind of rule: approach when the food is known to be within hearing (from the
//! world's ground truth), otherwise avoid. It reads privileged information, so it is an
//! ORACLE, an upper reference for the arbiters that only hear echoes.

use brooks::{Arbiter, ArbiterInput, Decision, Reasons, Rng};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OracleConfig {
    /// Approach when the target is nearer than this …
    pub range_m: f64,
    /// … and within this |azimuth| (the field of view of the echoes, 2.5 m and 45°).
    pub half_angle_deg: f64,
}

impl Default for OracleConfig {
    fn default() -> Self {
        Self {
            range_m: 2.5,
            half_angle_deg: 45.0,
        }
    }
}

/// The oracle over two loops named at construction (the bat's `avoid` and `approach`).
#[derive(Clone, Debug)]
pub struct Oracle {
    pub config: OracleConfig,
    away: Cow<'static, str>,
    toward: Cow<'static, str>,
    resolved: Option<(usize, usize)>,
}

impl Oracle {
    /// `toward` drives while the target is in view, `away` otherwise.
    pub fn new(config: OracleConfig, away: impl Into<Cow<'static, str>>, toward: impl Into<Cow<'static, str>>) -> Self {
        Self {
            config,
            away: away.into(),
            toward: toward.into(),
            resolved: None,
        }
    }
}

impl<P, F> Arbiter<P, F> for Oracle {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        let (avoid, approach) = *self
            .resolved
            .get_or_insert_with(|| crate::loop_pair(input.loop_names, &self.away, &self.toward));
        let truth = |key| input.truth.and_then(|t| t.truth(key));
        match (truth("target_distance_m"), truth("target_azimuth_deg")) {
            (Some(d), Some(az)) if d < self.config.range_m && az.abs() < self.config.half_angle_deg => {
                Decision::select(approach, Reasons::rule("target-in-view"))
            }
            (Some(_), Some(_)) => Decision::select(avoid, Reasons::rule("target-out-of-view")),
            _ => Decision::select(avoid, Reasons::rule("no-ground-truth")),
        }
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("oracle")
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        crate::require_loops(loop_names, [&self.away, &self.toward])
    }

    fn reset(&mut self) {
        self.resolved = None;
    }
}
