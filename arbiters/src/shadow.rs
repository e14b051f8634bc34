//! How often arbiters disagree on the same steps: one arbiter drives, the others are asked
//! what they would have chosen on every step it saw, and the steps where their choice differs
//! are counted. `brooks compare` prints the counts for every task.

use brooks::{Arbiter, ArbiterInput, Decision, Rng};
use std::borrow::Cow;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

/// Steps seen, and steps on which each shadow's choice differed from the driver's; shared by
/// the arbiters of a battery's workers.
#[derive(Debug, Default)]
pub struct Disagreements {
    pub steps: AtomicU64,
    pub differ: Vec<AtomicU64>,
}

impl Disagreements {
    pub fn new(shadows: usize) -> Arc<Self> {
        Arc::new(Self {
            steps: AtomicU64::new(0),
            differ: (0..shadows).map(|_| AtomicU64::new(0)).collect(),
        })
    }

    /// The share of steps on which shadow `i` chose otherwise.
    pub fn share(&self, i: usize) -> f64 {
        let steps = self.steps.load(Ordering::Relaxed);
        let differ = self.differ.get(i).map_or(0, |d| d.load(Ordering::Relaxed));
        if steps == 0 {
            0.0
        } else {
            differ as f64 / steps as f64
        }
    }
}

/// The driving arbiter with its shadows. Each shadow draws from its own copy of the
/// episode's arbiter stream taken before the driver decides, so that the driver's decisions, and with
/// them the episodes, are those it makes alone, and the counts are the same however the
/// battery's episodes are spread over threads.
pub struct Shadowed<A> {
    driver: A,
    shadows: Vec<A>,
    counts: Arc<Disagreements>,
}

impl<A> Shadowed<A> {
    pub fn new(driver: A, shadows: Vec<A>, counts: Arc<Disagreements>) -> Self {
        Self {
            driver,
            shadows,
            counts,
        }
    }
}

impl<P: 'static, F: 'static> Shadowed<Box<dyn Arbiter<P, F> + Send>> {
    /// `driver` shadowed by `shadows`, boxed as an arbiter of its own; `driver` itself,
    /// untouched, when there are none (a battery that compares nothing pays nothing).
    pub fn around(
        driver: Box<dyn Arbiter<P, F> + Send>,
        shadows: Vec<Box<dyn Arbiter<P, F> + Send>>,
        counts: &Arc<Disagreements>,
    ) -> Box<dyn Arbiter<P, F> + Send> {
        if shadows.is_empty() {
            driver
        } else {
            Box::new(Self::new(driver, shadows, counts.clone()))
        }
    }
}

impl<P, F, A: Arbiter<P, F>> Arbiter<P, F> for Shadowed<A> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, rng: &mut Rng) -> Decision {
        // Each shadow draws from its own copy of the stream as the driver found it, so that
        // what one shadow decides does not depend on which others are asked before it.
        let before: Rng = rng.clone();
        let decision = self.driver.decide(input, rng);
        self.counts.steps.fetch_add(1, Ordering::Relaxed);
        for (shadow, differ) in self.shadows.iter_mut().zip(&self.counts.differ) {
            let mut own = before.clone();
            if shadow.decide(input, &mut own).selected() != decision.selected() {
                differ.fetch_add(1, Ordering::Relaxed);
            }
        }
        decision
    }

    fn name(&self) -> Cow<'static, str> {
        self.driver.name()
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        self.driver.accepts(loop_names)?;
        self.shadows.iter().try_for_each(|s| s.accepts(loop_names))
    }

    fn reset(&mut self) {
        self.driver.reset();
        self.shadows.iter_mut().for_each(|s| s.reset());
    }
}
