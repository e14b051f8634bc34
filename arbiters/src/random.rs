//! A uniformly random loop each step, from the arbiter's own seeded stream: the chance
//! baseline every experiment compares against.

use brooks::{Arbiter, ArbiterInput, Decision, Reasons, Rng};
use rand::Rng as _;
use std::borrow::Cow;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RandomChoice;

impl<P, F> Arbiter<P, F> for RandomChoice {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, rng: &mut Rng) -> Decision {
        let n = input.proposals.len().max(1);
        Decision::select(rng.gen_range(0..n), Reasons::rule("random"))
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("random")
    }
}
