//! Brooks' subsumption (Brooks 1986) as an arbiter: an ordered list of layers, each driving
//! one loop when its activation condition holds. The highest active layer suppresses all
//! layers below it; when none is active, the default loop drives.

use brooks::{Arbiter, ArbiterInput, Decision, Layered, Reasons, Rng, ScoreKind};
use std::borrow::Cow;

/// An activation condition.
pub type Condition<P, F> = Box<dyn Fn(&ArbiterInput<'_, P, F>) -> bool + Send + Sync>;

/// One layer: a name (for the trace), the loop it drives, and when it is active.
pub struct Layer<P, F> {
    pub name: Cow<'static, str>,
    pub loop_name: Cow<'static, str>,
    pub condition: Condition<P, F>,
}

impl<P, F> Layer<P, F> {
    pub fn new(
        name: impl Into<Cow<'static, str>>,
        loop_name: impl Into<Cow<'static, str>>,
        condition: impl Fn(&ArbiterInput<'_, P, F>) -> bool + Send + Sync + 'static,
    ) -> Self {
        Self {
            name: name.into(),
            loop_name: loop_name.into(),
            condition: Box::new(condition),
        }
    }
}

/// Layers top (highest priority) first, and the loop that drives when none is active.
pub struct Priority<P, F> {
    layers: Vec<Layer<P, F>>,
    default_loop: Cow<'static, str>,
    // Loop indices of the layers and default, resolved against the loop names of the last
    // decision (names are fixed per agent, so this resolves once).
    resolved: Option<(Vec<usize>, usize)>,
}

impl<P, F> Priority<P, F> {
    pub fn new(layers: Vec<Layer<P, F>>, default_loop: impl Into<Cow<'static, str>>) -> Self {
        Self {
            layers,
            default_loop: default_loop.into(),
            resolved: None,
        }
    }

    fn resolve(&self, loop_names: &[Cow<'static, str>]) -> (Vec<usize>, usize) {
        let find = |n: &str| crate::loop_index(loop_names, n).unwrap_or(0);
        (
            self.layers.iter().map(|l| find(&l.loop_name)).collect(),
            find(&self.default_loop),
        )
    }
}

impl<P, F> Arbiter<P, F> for Priority<P, F> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        if self.resolved.is_none() {
            self.resolved = Some(self.resolve(input.loop_names));
        }
        let (layer_loops, default) = self
            .resolved
            .as_ref()
            .map(|(l, d)| (l.as_slice(), *d))
            .unwrap_or((&[], 0));
        let mut activity = Reasons::scores(ScoreKind::LayerActivity, std::iter::empty());
        let mut winner = None;
        for (i, layer) in self.layers.iter().enumerate() {
            let active = (layer.condition)(input);
            activity.scores.push(if active { 1.0 } else { 0.0 });
            if active && winner.is_none() {
                winner = Some(i);
            }
        }
        match winner {
            Some(i) => {
                activity.rule = Some(self.layers[i].name.clone());
                Decision::select(layer_loops.get(i).copied().unwrap_or(default), activity)
            }
            None => {
                activity.rule = Some(Cow::Borrowed("default"));
                Decision::select(default, activity)
            }
        }
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("priority")
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        for name in self
            .layers
            .iter()
            .map(|l| &l.loop_name)
            .chain(std::iter::once(&self.default_loop))
        {
            if crate::loop_index(loop_names, name).is_none() {
                return Err(format!("no loop called `{name}`"));
            }
        }
        Ok(())
    }

    fn reset(&mut self) {
        self.resolved = None;
    }
}

impl<P, F> Layered<P, F> for Priority<P, F> {
    fn layer_count(&self) -> usize {
        self.layers.len()
    }

    fn layer_loop(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> Option<usize> {
        crate::loop_index(input.loop_names, &self.layers.get(layer)?.loop_name)
    }

    fn layer_active(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> bool {
        (self.layers[layer].condition)(input)
    }
}
