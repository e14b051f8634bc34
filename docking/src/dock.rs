//! The docking loop: home on the flower, slow down as the range shrinks, hover in.
//!
//! - **Turn**: toward the louder ear, `turn_deg_s_per_db` per dB of IID, clipped at
//!   `max_turn_deg_s` (the approach loop's law, in SI units and gentler). Well inside the
//!   flower's cone its echo is the loud one; outside it, the echo fades and the loop is not
//!   chosen (its arbiter reads the flower cue).
//! - **Range**: the cue frame's `flower_range_m`, the last fix on the flower dead-reckoned
//!   since ([`crate::cues`]: inside half a metre the emission leak masks the onset), or the
//!   echo-onset distance before any fix.
//! - **Speed**: `hover_speed_m_s` within `hover_range_m`, rising linearly with range to
//!   `max_speed_m_s` at `slow_from_m`: it never grows as the range shrinks.
//! - **Ending**: success when the range is within `dock_range_m` (the flower's contact
//!   radius) at hover speed; failure when the body has flown `overshoot_m` past the fix
//!   without touching the flower (the
//!   world ends the episode at any contact, and the task's labeller judges its side and
//!   speed: a contact from the side or the back is the loop's failure there).

use crate::cues::{DockingCues, FORGET_PAST_M};
use crate::flower::CONTACT_RADIUS_M;
use brooks::{Behavior, BehaviorContext, CommandBounds, MotorCommand};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// The docking loop's laws. Units in the names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DockConfig {
    pub hover_speed_m_s: f64,
    pub max_speed_m_s: f64,
    /// At or below this range the loop flies at hover speed.
    pub hover_range_m: f64,
    /// At or beyond this range it flies at its top speed.
    pub slow_from_m: f64,
    pub turn_deg_s_per_db: f64,
    pub max_turn_deg_s: f64,
    /// Docked within this range, m.
    pub dock_range_m: f64,
    /// Flown this far past the fix without contact: the flower was missed, m. Less than
    /// [`FORGET_PAST_M`], the distance past a fix at which the cue forgets it.
    pub overshoot_m: f64,
}

impl Default for DockConfig {
    fn default() -> Self {
        Self {
            hover_speed_m_s: 0.3,
            max_speed_m_s: 1.5,
            hover_range_m: 0.2,
            slow_from_m: 1.5,
            turn_deg_s_per_db: 100.0,
            max_turn_deg_s: 500.0,
            dock_range_m: CONTACT_RADIUS_M,
            overshoot_m: 0.2,
        }
    }
}

impl DockConfig {
    /// The speed at an estimated range, m/s: non-decreasing in range, within
    /// [hover, max], hover within `hover_range_m`.
    pub fn speed_m_s(&self, range_m: f64) -> f64 {
        let span = (self.slow_from_m - self.hover_range_m).max(f64::EPSILON);
        let x = if range_m.is_nan() {
            0.0
        } else {
            ((range_m - self.hover_range_m) / span).clamp(0.0, 1.0)
        };
        self.hover_speed_m_s + (self.max_speed_m_s - self.hover_speed_m_s) * x
    }

    /// The turn for an IID, rad/s: toward the louder ear (+ = left), at most the bound.
    pub fn turn_rad_s(&self, iid_db: f64) -> f64 {
        let max = self.max_turn_deg_s.to_radians();
        let turn = (self.turn_deg_s_per_db * iid_db).to_radians();
        if turn.is_nan() {
            0.0
        } else {
            turn.clamp(-max, max)
        }
    }

    /// Whether its laws make a loop: finite, 0 ≤ hover ≤ max, ranges ordered.
    pub fn check(&self) -> Result<(), String> {
        let values = [
            self.hover_speed_m_s,
            self.max_speed_m_s,
            self.hover_range_m,
            self.slow_from_m,
            self.turn_deg_s_per_db,
            self.max_turn_deg_s,
            self.dock_range_m,
            self.overshoot_m,
        ];
        if values.iter().any(|v| !v.is_finite() || *v < 0.0) {
            return Err("every law of the docking loop must be finite and ≥ 0".into());
        }
        if self.hover_speed_m_s > self.max_speed_m_s || self.hover_range_m >= self.slow_from_m {
            return Err("hover speed ≤ top speed and hover range < slow-from range".into());
        }
        if self.overshoot_m >= FORGET_PAST_M {
            return Err(format!(
                "the overshoot must be less than the {FORGET_PAST_M} m past a fix at which the cue forgets it"
            ));
        }
        Ok(())
    }
}

/// The docking loop.
#[derive(Clone, Debug, Default)]
pub struct Dock {
    pub config: DockConfig,
}

impl Dock {
    pub fn new(config: DockConfig) -> Result<Self, String> {
        config.check()?;
        Ok(Self { config })
    }

    /// The range the loop flies by, m: the flower's, else the first echo's (infinite when
    /// nothing is heard: the onset then reads its last bin, 3.51 m).
    pub fn range_m(cues: &DockingCues) -> f64 {
        if cues.flower_range_m.is_finite() {
            cues.flower_range_m
        } else if cues.echo.is_silent() || cues.echo.onset_distance_m.is_nan() {
            f64::INFINITY
        } else {
            cues.echo.onset_distance_m
        }
    }
}

impl Behavior<DockingCues> for Dock {
    fn propose(&mut self, cues: &DockingCues, ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        let range_m = Self::range_m(cues);
        let c = &self.config;
        let last_speed = ctx.executed.map_or(f64::INFINITY, |e| e.linear_m_s);
        if range_m <= -c.overshoot_m {
            ctx.fail();
        } else if range_m <= c.dock_range_m && last_speed <= c.hover_speed_m_s + 1e-9 {
            ctx.succeed();
        }
        MotorCommand::new(c.speed_m_s(range_m.max(0.0)), c.turn_rad_s(cues.echo.iid_db))
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("dock")
    }

    fn bounds(&self) -> CommandBounds {
        let w = self.config.max_turn_deg_s.to_radians();
        CommandBounds {
            linear_m_s: (self.config.hover_speed_m_s, self.config.max_speed_m_s),
            angular_rad_s: (-w, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::{LoopStatus, SeedTree};
    use brooks_behaviors::EchoCues;
    use proptest::prelude::*;

    proptest! {
        /// Speed never increases as the range shrinks, stays within its bounds, and is at or
        /// below hover speed in the last 10 cm.
        #[test]
        fn the_speed_profile_is_monotone_bounded_and_hovers_at_the_end(a in -1.0f64..5.0, b in -1.0f64..5.0) {
            let c = DockConfig::default();
            let (near, far) = if a < b { (a, b) } else { (b, a) };
            prop_assert!(c.speed_m_s(near) <= c.speed_m_s(far));
            for r in [a, b] {
                let v = c.speed_m_s(r);
                prop_assert!((c.hover_speed_m_s..=c.max_speed_m_s).contains(&v));
                if r <= 0.1 {
                    prop_assert!(v <= c.hover_speed_m_s);
                }
            }
        }

        /// The turn goes toward the louder ear and never exceeds its bound.
        #[test]
        fn the_turn_goes_toward_the_louder_ear_within_its_bound(iid in -200.0f64..200.0) {
            let c = DockConfig::default();
            let w = c.turn_rad_s(iid);
            prop_assert!(w.abs() <= c.max_turn_deg_s.to_radians() + 1e-12);
            prop_assert_eq!(w.signum() * iid.signum() >= 0.0, true);
            if iid.abs() > 1e-9 {
                prop_assert_eq!(w.signum(), iid.signum());
            }
        }

        /// Whatever the cues, the loop's command is inside its bounds.
        #[test]
        fn every_proposal_is_within_the_bounds(d in -1.0f64..10.0, range in -1.0f64..10.0, fixed in any::<bool>(), iid in -100.0f64..100.0, v in 0.0f64..3.0) {
            let mut dock = Dock::default();
            let mut rng = SeedTree::new(1).rng();
            let mut cues = DockingCues { flower_range_m: if fixed { range } else { f64::INFINITY }, ..DockingCues::default() };
            cues.echo = EchoCues { onset_distance_m: d, iid_db: iid, ..EchoCues::default() };
            let executed = Some(MotorCommand::new(v, 0.0));
            let mut ctx = BehaviorContext::new(3, 0.02, LoopStatus::Active, executed, &mut rng);
            let command = dock.propose(&cues, &mut ctx);
            prop_assert!(dock.bounds().contains(&command), "{command:?}");
        }
    }

    #[test]
    fn it_docks_at_hover_speed_and_fails_when_it_has_flown_past() {
        let mut dock = Dock::default();
        let mut rng = SeedTree::new(1).rng();
        let at = |range: f64| DockingCues {
            flower_range_m: range,
            ..DockingCues::default()
        };
        let hover = Some(MotorCommand::new(0.3, 0.0));
        let fast = Some(MotorCommand::new(1.0, 0.0));
        let ending = |dock: &mut Dock, range: f64, executed: Option<MotorCommand>, rng: &mut brooks::Rng| {
            let mut ctx = BehaviorContext::new(1, 0.02, LoopStatus::Active, executed, rng);
            let command = dock.propose(&at(range), &mut ctx);
            (ctx.ending(), command)
        };
        let (e, command) = ending(&mut dock, 0.05, hover, &mut rng);
        assert_eq!(e, Some(brooks::LoopEnding::Succeeded));
        assert!(command.linear_m_s <= 0.3);
        assert_eq!(ending(&mut dock, 0.05, fast, &mut rng).0, None, "too fast to dock");
        assert_eq!(ending(&mut dock, 0.5, hover, &mut rng).0, None);
        assert_eq!(
            ending(&mut dock, -0.4, hover, &mut rng).0,
            Some(brooks::LoopEnding::Failed)
        );
        // Before any fix it flies by the first echo.
        let mut cues = at(f64::INFINITY);
        cues.echo.onset_distance_m = 2.0;
        assert_eq!(Dock::range_m(&cues), 2.0);
    }

    #[test]
    fn bad_laws_are_refused() {
        let bad = DockConfig {
            hover_speed_m_s: 2.0,
            ..DockConfig::default()
        };
        assert!(Dock::new(bad).unwrap_err().contains("hover speed"));
        let nan = DockConfig {
            dock_range_m: f64::NAN,
            ..DockConfig::default()
        };
        assert!(Dock::new(nan).is_err());
    }
}
