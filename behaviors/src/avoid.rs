//! The avoid loop (action 0; docs/reference-model.md §4.1, paper Fig. 3).
//!
//! Slow down and turn harder the nearer the echo, away from the louder ear:
//!
//! | d_e (m) | v (m/s) | \|ω\| (°/s) |
//! | --- | --- | --- |
//! | > 1 | 2.5 | 250 |
//! | (0.5, 1] | 1.5·d_e + 1 | 1000 − 750·d_e |
//! | ≤ 0.5 | 0.05 | 1475 |
//!
//! ω = −sign(IID)·|ω| (IID > 0, left louder → turn right). When nothing is heard (both
//! windows zero) the turn is U(−5, 5) °/step instead. The code computes these in m/step and
//! °/step; [`Avoid`] does the same and converts once.

use crate::echo_cues::EchoCues;
use crate::{check_call_rate, CALL_RATE_HZ};
use brooks::units::{deg_per_step_to_rad_s, m_per_step_to_m_s};
use brooks::{Behavior, BehaviorContext, CommandBounds, MotorCommand};
use rand::Rng as _;
use std::borrow::Cow;

/// Forward move of the avoid loop, m/step (code E `call_strategy`, action 0).
pub fn avoid_move_m_per_step(onset_distance_m: f64) -> f64 {
    if onset_distance_m > 1.0 {
        0.05
    } else if onset_distance_m > 0.5 {
        0.03 * onset_distance_m + 0.02
    } else {
        0.001
    }
}

/// |turn| of the avoid loop for a given move, °/step: 20 − 500·(move − 0.02).
pub fn avoid_turn_magnitude_deg_per_step(move_m_per_step: f64) -> f64 {
    20.0 - 500.0 * (move_m_per_step - 0.02)
}

/// Half-width of the random turn taken when nothing is heard, °/step.
pub const SILENT_TURN_DEG_PER_STEP: f64 = 5.0;

/// numpy's sign: 0 for 0.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

#[derive(Clone, Debug, Default)]
pub struct Avoid;

impl<F: AsRef<EchoCues>> Behavior<F> for Avoid {
    fn propose(&mut self, cues: &F, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        let cues = cues.as_ref();
        let step_move = avoid_move_m_per_step(cues.onset_distance_m);
        // The random turn is drawn every step, heard or not, so that this loop's stream
        // advances the same way whatever was heard before.
        let random_turn = ctx.rng.gen_range(-SILENT_TURN_DEG_PER_STEP..SILENT_TURN_DEG_PER_STEP);
        let turn = if cues.is_silent() {
            random_turn
        } else {
            -sign(cues.iid_db) * avoid_turn_magnitude_deg_per_step(step_move)
        };
        let rate = 1.0 / ctx.dt_s;
        MotorCommand::new(m_per_step_to_m_s(step_move, rate), deg_per_step_to_rad_s(turn, rate))
    }

    fn check_step(&self, dt_s: f64) -> Result<(), String> {
        check_call_rate(dt_s)
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("avoid")
    }

    fn bounds(&self) -> CommandBounds {
        // 29.5 °/step = 1475 °/s, computed exactly as `propose` computes it.
        let w = deg_per_step_to_rad_s(avoid_turn_magnitude_deg_per_step(0.001), CALL_RATE_HZ);
        CommandBounds {
            linear_m_s: (0.05, 2.5),
            angular_rad_s: (-w, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use brooks::SeedTree;

    fn command(d: f64, iid: f64, silent: bool) -> MotorCommand {
        let cues = EchoCues {
            onset_distance_m: d,
            iid_db: iid,
            silent: if silent { 1.0 } else { 0.0 },
            ..EchoCues::default()
        };
        let mut rng = SeedTree::new(0).rng();
        let mut ctx = BehaviorContext::new(0, 0.02, brooks::LoopStatus::Inactive, None, &mut rng);
        Behavior::<EchoCues>::propose(&mut Avoid, &cues, &mut ctx)
    }

    #[test]
    fn profile_values_at_the_breakpoints() {
        // Fig. 3: v and |ω| at and around d_e = 0.5 and 1.0 m.
        let deg = |c: MotorCommand| c.angular_rad_s.to_degrees();
        let c = command(3.51, 1.0, false);
        assert_relative_eq!(c.linear_m_s, 2.5, epsilon = 1e-12);
        assert_relative_eq!(deg(c), -250.0, epsilon = 1e-9);
        let c = command(1.0, 1.0, false);
        assert_relative_eq!(c.linear_m_s, 2.5, epsilon = 1e-12);
        assert_relative_eq!(deg(c), -250.0, epsilon = 1e-9);
        let c = command(0.75, -1.0, false);
        assert_relative_eq!(c.linear_m_s, 1.5 * 0.75 + 1.0, epsilon = 1e-12);
        assert_relative_eq!(deg(c), 1000.0 - 750.0 * 0.75, epsilon = 1e-9);
        let c = command(0.5000001, 1.0, false);
        assert_relative_eq!(c.linear_m_s, 1.75, epsilon = 1e-6);
        assert_relative_eq!(deg(c), -625.0, epsilon = 1e-3);
        let c = command(0.5, 1.0, false);
        assert_relative_eq!(c.linear_m_s, 0.05, epsilon = 1e-12);
        assert_relative_eq!(deg(c), -1475.0, epsilon = 1e-9);
        let c = command(0.04, -2.0, false);
        assert_relative_eq!(deg(c), 1475.0, epsilon = 1e-9);
    }

    #[test]
    fn silence_turns_randomly_within_five_degrees_per_step() {
        let c = command(3.51, 0.01, true);
        assert_relative_eq!(c.linear_m_s, 2.5, epsilon = 1e-12);
        assert!(c.angular_rad_s.to_degrees().abs() <= 250.0);
    }

    #[test]
    fn zero_iid_goes_straight() {
        assert_eq!(command(0.8, 0.0, false).angular_rad_s, 0.0);
    }
}
