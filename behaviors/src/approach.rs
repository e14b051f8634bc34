//! The approach loop (action 1; docs/reference-model.md §4.2).
//!
//! Turn towards the louder ear at 2 °/step per dB of IID (100 °/s per dB), clipped at
//! ±20 °/step (±1000 °/s), and slow down below 1 m: v = 1.5·d_e + 1 m/s for d_e < 1, else
//! 2.5 m/s (minimum 1.06 m/s at d_e = 0.04 m). The paper's text gives −sign(IID)·250 °/s;
//! its Fig. and results come from the code's law, which is what this loop implements.

use crate::echo_cues::EchoCues;
use crate::{check_call_rate, CALL_RATE_HZ};
use brooks::units::{deg_per_step_to_rad_s, m_per_step_to_m_s};
use brooks::{Behavior, BehaviorContext, CommandBounds, MotorCommand};
use std::borrow::Cow;

/// Turn per dB of IID, °/step (code: 2).
pub const TURN_DEG_PER_STEP_PER_DB: f64 = 2.0;
/// Turn cap, °/step (code: 20, i.e. 1000 °/s).
pub const MAX_TURN_DEG_PER_STEP: f64 = 20.0;

/// Forward move of the approach loop, m/step.
pub fn approach_move_m_per_step(onset_distance_m: f64) -> f64 {
    if onset_distance_m < 1.0 {
        0.03 * onset_distance_m + 0.02
    } else {
        0.05
    }
}

/// Turn of the approach loop, °/step.
pub fn approach_turn_deg_per_step(iid_db: f64) -> f64 {
    (TURN_DEG_PER_STEP_PER_DB * iid_db).clamp(-MAX_TURN_DEG_PER_STEP, MAX_TURN_DEG_PER_STEP)
}

#[derive(Clone, Debug, Default)]
pub struct Approach;

impl<F: AsRef<EchoCues>> Behavior<F> for Approach {
    fn propose(&mut self, cues: &F, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        let cues = cues.as_ref();
        // d_e comes from a table starting at 0.04 m; clamp so that a hand-built frame with a
        // negative distance cannot make the bat fly backwards.
        let d = cues.onset_distance_m.max(0.04);
        let rate = 1.0 / ctx.dt_s;
        MotorCommand::new(
            m_per_step_to_m_s(approach_move_m_per_step(d), rate),
            deg_per_step_to_rad_s(approach_turn_deg_per_step(cues.iid_db), rate),
        )
    }

    fn check_step(&self, dt_s: f64) -> Result<(), String> {
        check_call_rate(dt_s)
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("approach")
    }

    fn bounds(&self) -> CommandBounds {
        let w = deg_per_step_to_rad_s(MAX_TURN_DEG_PER_STEP, CALL_RATE_HZ);
        CommandBounds {
            linear_m_s: (1.06, 2.5),
            angular_rad_s: (-w, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use brooks::SeedTree;

    fn command(d: f64, iid: f64) -> MotorCommand {
        let cues = EchoCues {
            onset_distance_m: d,
            iid_db: iid,
            ..EchoCues::default()
        };
        let mut rng = SeedTree::new(0).rng();
        let mut ctx = BehaviorContext::new(0, 0.02, brooks::LoopStatus::Inactive, None, &mut rng);
        Behavior::<EchoCues>::propose(&mut Approach, &cues, &mut ctx)
    }

    #[test]
    fn profile_values_at_the_breakpoints() {
        let deg = |c: MotorCommand| c.angular_rad_s.to_degrees();
        assert_relative_eq!(command(0.04, 0.0).linear_m_s, 1.06, epsilon = 1e-12);
        assert_relative_eq!(command(0.5, 0.0).linear_m_s, 1.75, epsilon = 1e-12);
        assert_relative_eq!(command(0.999999, 0.0).linear_m_s, 2.5, epsilon = 1e-5);
        assert_relative_eq!(command(1.0, 0.0).linear_m_s, 2.5, epsilon = 1e-12);
        assert_relative_eq!(command(3.51, 0.0).linear_m_s, 2.5, epsilon = 1e-12);
        assert_relative_eq!(deg(command(1.0, 1.0)), 100.0, epsilon = 1e-9);
        assert_relative_eq!(deg(command(1.0, -3.0)), -300.0, epsilon = 1e-9);
        assert_relative_eq!(deg(command(1.0, 10.0)), 1000.0, epsilon = 1e-9);
        assert_relative_eq!(deg(command(1.0, -10.0)), -1000.0, epsilon = 1e-9);
    }
}
