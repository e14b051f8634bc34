//! The search loop: fly on, turn toward a flower-like echo, and cast about in circles once
//! none has been heard for a while.
//!
//! The foraging bat's approach loop homes on whatever echo is loudest and flies straight on
//! through silence; in a meadow that leads it onto plants and then away into the open. A
//! nectar bat searching for flowers does what animals casting for an odour or an echo do: it
//! flies straight on at `speed_m_s`, turns toward the louder ear only while the echo it hears
//! is flower-like, and once it has heard nothing flower-like for `cast_after_steps` calls it
//! casts about in wide circles (`circle_deg_s`: 45 °/s at 1.2 m/s, a radius of about 1.5 m)
//! until it does.
//!
//! "Flower-like" is the cue frame's evidence over calls (`flower_score`, the lowest score of
//! the last three calls, [`crate::cues`]), at least `attract_score`. A single call's score
//! will not do: foliage scores 0.8–0.9 on many single calls, and a bat that turned toward
//! each of them homed on plants, flew past the flower and on into the plants beyond it
//! (`brooks compare docking/specs/meadow.toml`: 78 % docked, 10 % collisions under
//! subsumption, against 98 % and 0 % with the evidence over calls). `attract_score` (0.9)
//! lies below the score at which the arbiters hand the body to `dock` ([`FLOWER_LIKE`],
//! 0.95), so that search turns the bat toward a flower it is beginning to hear.

use crate::cues::DockingCues;
#[cfg(doc)]
use crate::cues::FLOWER_LIKE;
use brooks::{Behavior, BehaviorContext, CommandBounds, MotorCommand};
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// The search loop's laws. Units in the names.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SearchConfig {
    pub speed_m_s: f64,
    /// The turn while nothing flower-like is heard (+ = left), °/s.
    pub circle_deg_s: f64,
    pub turn_deg_s_per_db: f64,
    pub max_turn_deg_s: f64,
    /// The flower evidence over calls (`flower_score`) at which an echo attracts the bat.
    pub attract_score: f64,
    /// Calls without a flower-like echo after which the bat casts about.
    pub cast_after_steps: u64,
}

impl Default for SearchConfig {
    fn default() -> Self {
        Self {
            speed_m_s: 1.2,
            circle_deg_s: 45.0,
            turn_deg_s_per_db: 100.0,
            max_turn_deg_s: 500.0,
            attract_score: 0.9,
            cast_after_steps: 50,
        }
    }
}

/// The search loop and the calls since it last heard a flower-like echo.
#[derive(Clone, Debug, Default)]
pub struct Search {
    pub config: SearchConfig,
    unheard: u64,
}

impl Search {
    /// Whether the echo is flower-like enough to turn toward.
    pub fn attracted(&self, cues: &DockingCues) -> bool {
        cues.flower_score >= self.config.attract_score
    }

    /// The turn for a call's cues after `unheard` calls without a flower-like echo, rad/s:
    /// toward the louder ear for a flower-like echo, straight on for a while, then the
    /// circle; within the bound.
    pub fn turn_rad_s(&self, cues: &DockingCues, unheard: u64) -> f64 {
        let c = &self.config;
        let turn = if self.attracted(cues) && cues.echo.iid_db.is_finite() {
            c.turn_deg_s_per_db * cues.echo.iid_db
        } else if unheard >= c.cast_after_steps {
            c.circle_deg_s
        } else {
            0.0
        };
        let max = c.max_turn_deg_s.abs();
        turn.clamp(-max, max).to_radians()
    }
}

impl Behavior<DockingCues> for Search {
    fn propose(&mut self, cues: &DockingCues, _ctx: &mut BehaviorContext<'_>) -> MotorCommand {
        self.unheard = if self.attracted(cues) {
            0
        } else {
            self.unheard.saturating_add(1)
        };
        MotorCommand::new(self.config.speed_m_s, self.turn_rad_s(cues, self.unheard))
    }

    fn reset(&mut self) {
        self.unheard = 0;
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("search")
    }

    fn bounds(&self) -> CommandBounds {
        let w = self.config.max_turn_deg_s.abs().to_radians();
        CommandBounds {
            linear_m_s: (self.config.speed_m_s, self.config.speed_m_s),
            angular_rad_s: (-w, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::{LoopStatus, SeedTree};
    use proptest::prelude::*;

    /// The loop's count of calls without a flower reads the evidence over calls too: single
    /// flower-like calls do not keep the bat from casting about, and evidence stops it.
    #[test]
    fn single_flower_like_calls_do_not_stop_the_casting() {
        let mut search = Search::default();
        let mut rng = SeedTree::new(1).rng();
        let mut propose = |search: &mut Search, cues: &DockingCues, step: u64| {
            let mut ctx = BehaviorContext::new(step, 0.02, LoopStatus::Active, None, &mut rng);
            search.propose(cues, &mut ctx)
        };
        let single = DockingCues {
            flower_score: 0.5,
            flower_score_now: 1.0,
            ..DockingCues::default()
        };
        let casting = search.config.circle_deg_s.to_radians();
        let mut command = MotorCommand::STOP;
        for step in 0..=search.config.cast_after_steps {
            command = propose(&mut search, &single, step);
        }
        assert_eq!(command.angular_rad_s, casting);
        let evidence = DockingCues {
            flower_score: 0.95,
            ..single
        };
        let step = search.config.cast_after_steps + 1;
        assert_eq!(propose(&mut search, &evidence, step).angular_rad_s, 0.0);
        assert_eq!(
            propose(&mut search, &single, step + 1).angular_rad_s,
            0.0,
            "the count restarted"
        );
    }

    proptest! {
        /// Toward the louder ear for a flower-like echo; otherwise straight on, then the
        /// circle once nothing flower-like was heard for long; never past the bound.
        #[test]
        fn it_turns_toward_flowers_and_casts_about_otherwise(iid in -100.0f64..100.0, score in 0.0f64..1.0, unheard in 0u64..200) {
            let s = Search::default();
            // This call's score alone does not attract: foliage scores high on single calls.
            let mut cues = DockingCues { flower_score: score, flower_score_now: 1.0, ..DockingCues::default() };
            cues.echo.iid_db = iid;
            let w = s.turn_rad_s(&cues, unheard);
            prop_assert!(w.abs() <= s.config.max_turn_deg_s.to_radians() + 1e-12);
            if score >= s.config.attract_score && iid.abs() > 1e-9 {
                prop_assert_eq!(w.signum(), iid.signum());
            } else if score < s.config.attract_score && unheard >= s.config.cast_after_steps {
                prop_assert!((w - s.config.circle_deg_s.to_radians()).abs() < 1e-12);
            } else if score < s.config.attract_score {
                prop_assert_eq!(w, 0.0);
            }
        }
    }
}
