//! Command fusion: every loop's proposal, weighted by a utility, blended into one command
//! (a `Fuse` decision). Utilities are clamped at zero and normalised; when all are zero the
//! body stops.

use brooks::{Arbiter, ArbiterInput, Decision, MotorCommand, Reasons, Rng, ScoreKind};
use std::borrow::Cow;

/// A utility per loop, from the step's input.
pub type Utility<P, F> = Box<dyn Fn(&ArbiterInput<'_, P, F>) -> f64 + Send + Sync>;

pub struct Fusion<P, F> {
    utilities: Vec<Utility<P, F>>,
}

impl<P, F> Fusion<P, F> {
    /// One utility per loop, in the agent's loop order.
    pub fn new(utilities: Vec<Utility<P, F>>) -> Self {
        Self { utilities }
    }
}

impl<P, F> Arbiter<P, F> for Fusion<P, F> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        let weights: smallvec::SmallVec<[f64; 8]> = self
            .utilities
            .iter()
            .map(|u| {
                let w = u(input);
                if w.is_finite() {
                    w.max(0.0)
                } else {
                    0.0
                }
            })
            .collect();
        let total: f64 = weights.iter().sum();
        let mut fused = MotorCommand::STOP;
        if total > 0.0 {
            for (w, p) in weights.iter().zip(input.proposals) {
                fused.linear_m_s += w / total * p.linear_m_s;
                fused.angular_rad_s += w / total * p.angular_rad_s;
            }
        }
        Decision::fuse(
            fused,
            Reasons::scores(
                ScoreKind::Utilities,
                weights.iter().map(|w| if total > 0.0 { w / total } else { 0.0 }),
            ),
        )
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("fusion")
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        if self.utilities.len() == loop_names.len() {
            Ok(())
        } else {
            Err(format!(
                "{} utilities for {} loops",
                self.utilities.len(),
                loop_names.len()
            ))
        }
    }
}
