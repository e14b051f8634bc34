//! A utility arbiter, after big-brain's scorers and pickers: each loop has a scorer that reads
//! the arbiter's input (percept, cues, proposals) and says how much that loop wants the body,
//! in [0, 1]; the highest score drives. Hysteresis keeps the loop that drove unless another
//! beats it by more than a margin, so that two scores near each other do not make the body
//! chatter between loops from step to step.
//!
//! ```
//! use brooks::{ArbiterInput, BinauralEnvelope};
//! use brooks_arbiters::Utility;
//! use brooks_behaviors::EchoCues;
//!
//! type Input<'a> = ArbiterInput<'a, BinauralEnvelope, EchoCues>;
//! // Avoid wants the body the more, the nearer the first echo; approach while it is far.
//! let utility = Utility::new(0.1)
//!     .unwrap()
//!     .score("avoid", |i: &Input<'_>| 1.0 - i.cues.onset_distance_m / 3.5)
//!     .score("approach", |i: &Input<'_>| i.cues.onset_distance_m / 3.5);
//! ```

use brooks::{Arbiter, ArbiterInput, Decision, Reasons, Rng, ScoreKind};
use std::borrow::Cow;

/// How much a loop wants the body, from the arbiter's input; read as [0, 1] (clamped, and a
/// NaN is 0: a scorer's bad arithmetic never takes the body).
pub type Scorer<P, F> = Box<dyn Fn(&ArbiterInput<'_, P, F>) -> f64 + Send + Sync>;

/// Scorers by loop name, and the margin a challenger must beat the driving loop by.
pub struct Utility<P, F> {
    scorers: Vec<(Cow<'static, str>, Scorer<P, F>)>,
    hysteresis: f64,
    /// The scorer of each of the agent's loops, resolved against the loop names of the first
    /// decision (fixed per agent; `reset` forgets them). A loop without a scorer scores 0.
    resolved: Option<Vec<Option<usize>>>,
}

impl<P, F> Utility<P, F> {
    /// `hysteresis`: the score by which another loop must beat the one that drove to take
    /// the body, in [0, 1] (0: the highest score always wins).
    pub fn new(hysteresis: f64) -> Result<Self, String> {
        if !(0.0..=1.0).contains(&hysteresis) {
            return Err(format!("hysteresis {hysteresis} is not in [0, 1]"));
        }
        Ok(Self {
            scorers: Vec::new(),
            hysteresis,
            resolved: None,
        })
    }

    /// Score `loop_name` with `scorer` (a later scorer for the same loop replaces it).
    pub fn score(
        mut self,
        loop_name: impl Into<Cow<'static, str>>,
        scorer: impl Fn(&ArbiterInput<'_, P, F>) -> f64 + Send + Sync + 'static,
    ) -> Self {
        let name = loop_name.into();
        self.scorers.retain(|(n, _)| *n != name);
        self.scorers.push((name, Box::new(scorer)));
        self
    }

    fn resolve(&self, loop_names: &[Cow<'static, str>]) -> Vec<Option<usize>> {
        loop_names
            .iter()
            .map(|name| self.scorers.iter().position(|(n, _)| n == name))
            .collect()
    }
}

/// A score as the picker reads it: clamped to [0, 1], NaN as 0.
fn clamp(score: f64) -> f64 {
    if score.is_nan() {
        0.0
    } else {
        score.clamp(0.0, 1.0)
    }
}

impl<P, F> Arbiter<P, F> for Utility<P, F> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        if self.resolved.as_ref().is_none_or(|r| r.len() != input.loop_names.len()) {
            self.resolved = Some(self.resolve(input.loop_names));
        }
        let resolved = self.resolved.as_deref().unwrap_or(&[]);
        let scores: Vec<f64> = resolved
            .iter()
            .map(|s| s.map_or(0.0, |s| clamp((self.scorers[s].1)(input))))
            .collect();
        // The first highest score (ties go to the earlier loop).
        let best = (0..scores.len()).fold(0, |best, i| if scores[i] > scores[best] { i } else { best });
        let choice = match input.previous {
            Some(p) if p < scores.len() && scores[best] - scores[p] <= self.hysteresis => p,
            _ => best,
        };
        let mut reasons = Reasons::scores(ScoreKind::Utilities, scores);
        reasons.rule = Some(Cow::Borrowed(if Some(choice) == input.previous && choice != best {
            "hysteresis"
        } else {
            "highest"
        }));
        Decision::select(choice, reasons)
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("utility")
    }

    /// Every scorer names one of the loops, and some loop has a scorer.
    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        crate::require_loops(loop_names, self.scorers.iter().map(|(n, _)| n))?;
        if self.scorers.is_empty() {
            return Err("has no scorer: give one loop at least a score".into());
        }
        Ok(())
    }

    fn reset(&mut self) {
        self.resolved = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::{MotorCommand, SeedTree};
    use proptest::prelude::*;

    /// An input whose "cues" are the loops' scores themselves.
    fn decide(
        utility: &mut Utility<(), Vec<f64>>,
        names: &[Cow<'static, str>],
        scores: &[f64],
        previous: Option<usize>,
    ) -> usize {
        let proposals = vec![MotorCommand::STOP; names.len()];
        let input = ArbiterInput {
            step: 0,
            percept: &(),
            cues: &scores.to_vec(),
            proposals: &proposals,
            loop_names: names,
            previous,
            truth: None,
        };
        utility
            .decide(&input, &mut SeedTree::new(1).rng())
            .selected()
            .unwrap_or(usize::MAX)
    }

    fn names(n: usize) -> Vec<Cow<'static, str>> {
        (0..n).map(|i| Cow::Owned(format!("loop{i}"))).collect()
    }

    /// Loop `i` scores `cues[i]`.
    fn utility(n: usize, hysteresis: f64) -> Utility<(), Vec<f64>> {
        (0..n).fold(Utility::new(hysteresis).unwrap(), |u, i| {
            u.score(format!("loop{i}"), move |input: &ArbiterInput<'_, (), Vec<f64>>| {
                input.cues[i]
            })
        })
    }

    fn scores(n: usize) -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(prop_oneof![8 => 0.0..1.0f64, 1 => Just(f64::NAN), 1 => -5.0..5.0f64], n)
    }

    proptest! {
        /// Without a loop that drove, the (first) highest clamped score wins.
        #[test]
        fn the_highest_score_drives(s in (1usize..6).prop_flat_map(scores), h in 0.0..1.0f64) {
            let n = s.len();
            let chosen = decide(&mut utility(n, h), &names(n), &s, None);
            let clamped: Vec<f64> = s.iter().map(|v| clamp(*v)).collect();
            let max = clamped.iter().cloned().fold(f64::MIN, f64::max);
            prop_assert_eq!(clamped[chosen], max);
            prop_assert!(clamped[..chosen].iter().all(|v| *v < max), "ties go to the earlier loop");
        }

        /// The loop that drove keeps the body unless another beats it by more than the
        /// margin; then the best takes it. With no margin the picker is the plain maximum.
        #[test]
        fn hysteresis_keeps_the_driver_within_its_margin(
            s in (2usize..6).prop_flat_map(scores),
            h in 0.0..0.5f64,
            previous in 0usize..6,
        ) {
            let n = s.len();
            let previous = previous % n;
            let chosen = decide(&mut utility(n, h), &names(n), &s, Some(previous));
            let clamped: Vec<f64> = s.iter().map(|v| clamp(*v)).collect();
            let max = clamped.iter().cloned().fold(f64::MIN, f64::max);
            if max - clamped[previous] <= h {
                prop_assert_eq!(chosen, previous);
            } else {
                prop_assert_eq!(clamped[chosen], max);
            }
            let plain = decide(&mut utility(n, 0.0), &names(n), &s, Some(previous));
            prop_assert!(clamped[plain] == max);
        }

        /// Scores that drift by less than the margin never switch the driver: no chatter.
        #[test]
        fn scores_that_drift_within_the_margin_never_switch(
            start in prop::collection::vec(0.2..0.8f64, 3),
            drift in prop::collection::vec(prop::collection::vec(-0.05..0.05f64, 3), 1..40),
        ) {
            let mut u = utility(3, 0.1);
            let names = names(3);
            let mut previous = decide(&mut u, &names, &start, None);
            let first = previous;
            for d in &drift {
                let s: Vec<f64> = start.iter().zip(d).map(|(a, b)| a + b).collect();
                previous = decide(&mut u, &names, &s, Some(previous));
                prop_assert_eq!(previous, first);
            }
        }
    }

    #[test]
    fn scorers_route_by_name_and_are_checked_against_the_loops() {
        let u = Utility::<(), Vec<f64>>::new(0.0)
            .unwrap()
            .score("approach", |i: &ArbiterInput<'_, (), Vec<f64>>| i.cues[0])
            .score("dock", |i: &ArbiterInput<'_, (), Vec<f64>>| i.cues[1]);
        let names: Vec<Cow<'static, str>> = vec!["avoid".into(), "approach".into()];
        assert_eq!(u.accepts(&names), Err("needs a loop called `dock`".into()));
        let mut u = u.score("avoid", |_: &ArbiterInput<'_, (), Vec<f64>>| 0.5);
        let three: Vec<Cow<'static, str>> = vec!["dock".into(), "avoid".into(), "approach".into()];
        assert!(u.accepts(&three).is_ok());
        // dock scores cues[1] = 0.9, whatever its place among the loops.
        assert_eq!(decide(&mut u, &three, &[0.2, 0.9], None), 0);
        assert!(Utility::<(), ()>::new(1.5).is_err());
        assert!(Utility::<(), ()>::new(f64::NAN).is_err());
        assert!(
            Utility::<(), ()>::new(0.2).unwrap().accepts(&three).is_err(),
            "no scorer"
        );
    }
}
