//! An arbiter under the name it was registered and chosen by: what a trace's header and a
//! table print. One constructor may serve several names (docking's `subsumption` is a
//! [`crate::Priority`], whose own name is `priority`); without this wrapper a trace of
//! `--arbiter subsumption` would name its type instead, and `brooks replay` would rebuild it
//! under a name nobody chose.

use brooks::{Arbiter, ArbiterInput, Decision, Rng};
use std::borrow::Cow;

/// `inner`, decided as it decides, named `name`.
#[derive(Clone, Debug)]
pub struct Registered<A> {
    name: Cow<'static, str>,
    inner: A,
}

impl<A> Registered<A> {
    pub fn new(name: impl Into<Cow<'static, str>>, inner: A) -> Self {
        Self {
            name: name.into(),
            inner,
        }
    }

    /// The arbiter it names.
    pub fn inner(&self) -> &A {
        &self.inner
    }
}

impl<P, F, A: Arbiter<P, F>> Arbiter<P, F> for Registered<A> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, rng: &mut Rng) -> Decision {
        self.inner.decide(input, rng)
    }

    fn name(&self) -> Cow<'static, str> {
        self.name.clone()
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        self.inner.accepts(loop_names)
    }

    fn reset(&mut self) {
        self.inner.reset()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Fixed;
    use brooks::{MotorCommand, SeedTree};

    #[test]
    fn it_decides_as_its_arbiter_under_its_registered_name() {
        let names = [Cow::Borrowed("avoid"), Cow::Borrowed("dock")];
        let proposals = [MotorCommand::new(1.0, 0.0), MotorCommand::new(0.5, 0.0)];
        let input = ArbiterInput {
            step: 0,
            percept: &(),
            cues: &(),
            proposals: &proposals,
            loop_names: &names,
            previous: None,
            truth: None,
        };
        let mut rng = SeedTree::new(1).rng();
        let mut plain = Fixed::new("dock".to_string());
        let mut named = Registered::new("always-dock", Fixed::new("dock".to_string()));
        assert_eq!(Arbiter::<(), ()>::name(&named), "always-dock");
        assert_eq!(Arbiter::<(), ()>::name(named.inner()), "fixed:dock");
        assert_eq!(named.decide(&input, &mut rng), plain.decide(&input, &mut rng));
        assert_eq!(
            Arbiter::<(), ()>::accepts(&named, &names[..1]),
            Arbiter::<(), ()>::accepts(&plain, &names[..1])
        );
    }
}
