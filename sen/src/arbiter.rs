//! The SEN as an [`Arbiter`]: the loop with the highest Q-value drives.

use crate::network::{Activations, Weights};
use crate::policy::PolicyMeta;
use brooks::{Arbiter, ArbiterInput, Decision, Features, Reasons, Rng, ScoreKind};
use std::borrow::Cow;

/// The SEN as an arbiter: the loop with the highest Q drives; both Q-values go to the trace.
#[derive(Clone, Debug)]
pub struct Sen {
    weights: Weights,
    actions: Vec<String>,
    /// Where the weights came from (a policy file), for messages.
    origin: Option<String>,
    features: Vec<f32>,
    activations: Activations,
    q: Vec<f32>,
}

impl Sen {
    pub fn new(weights: Weights, actions: Vec<String>) -> Self {
        let (inputs, n) = (weights.architecture.inputs, weights.architecture.actions);
        Self {
            weights,
            actions,
            origin: None,
            features: vec![0.0; inputs],
            activations: Activations::default(),
            q: vec![0.0; n],
        }
    }

    pub fn from_policy(weights: Weights, meta: &PolicyMeta) -> Self {
        Self::new(weights, meta.actions.clone())
    }

    pub fn weights(&self) -> &Weights {
        &self.weights
    }

    /// The same SEN, naming `origin` (its policy file) in its messages.
    pub fn named(mut self, origin: impl Into<String>) -> Self {
        self.origin = Some(origin.into());
        self
    }

    /// Its actions: the names of the loops it chooses between, in order.
    pub fn actions(&self) -> &[String] {
        &self.actions
    }

    /// Q-values of a feature vector.
    pub fn q_values(&mut self, features: &[f32]) -> &[f32] {
        self.weights.q_values_into(features, &mut self.activations, &mut self.q);
        &self.q
    }
}

impl<P: Features, F> Arbiter<P, F> for Sen {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, _rng: &mut Rng) -> Decision {
        if input.percept.feature_len() == self.features.len() {
            input.percept.write_features(&mut self.features);
        } else {
            // Assembly checks the action names, not the percept size; a mismatched percept
            // reads as silence rather than out of bounds.
            self.features.iter_mut().for_each(|v| *v = 0.0);
        }
        self.weights
            .q_values_into(&self.features, &mut self.activations, &mut self.q);
        let mut best = 0;
        for (i, v) in self.q.iter().enumerate() {
            if *v > self.q[best] {
                best = i;
            }
        }
        Decision::select(
            best,
            Reasons::scores(ScoreKind::QValues, self.q.iter().map(|v| *v as f64)),
        )
    }

    fn name(&self) -> Cow<'static, str> {
        Cow::Borrowed("sen")
    }

    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        let names: Vec<&str> = loop_names.iter().map(|n| n.as_ref()).collect();
        if names == self.actions.iter().map(String::as_str).collect::<Vec<_>>() {
            Ok(())
        } else {
            Err(format!(
                "the policy{}'s actions are {:?}, the agent's loops {:?}",
                self.origin.as_deref().map_or(String::new(), |o| format!(" {o}")),
                self.actions,
                names
            ))
        }
    }
}
