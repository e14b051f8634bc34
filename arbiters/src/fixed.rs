//! Always the same loop: the "avoid only" / "approach only" baselines.

use brooks::{Arbiter, ArbiterInput, Decision, Reasons, Rng};
use std::borrow::Cow;

#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Fixed {
    /// The name of the loop that always drives.
    pub loop_name: Cow<'static, str>,
}

impl Fixed {
    pub fn new(loop_name: impl Into<Cow<'static, str>>) -> Self {
        Self {
            loop_name: loop_name.into(),
        }
    }
}

impl<P, F> Arbiter<P, F> for Fixed {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        // `accepts` guarantees the name exists in an assembled agent; a bare call with other
        // loops falls back to the first loop rather than panic.
        let index = crate::loop_index(input.loop_names, &self.loop_name).unwrap_or(0);
        Decision::select(index, Reasons::rule("fixed"))
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Owned(format!("fixed:{}", self.loop_name))
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        match crate::loop_index(loop_names, &self.loop_name) {
            Some(_) => Ok(()),
            None => Err(format!("no loop called `{}`", self.loop_name)),
        }
    }
}
