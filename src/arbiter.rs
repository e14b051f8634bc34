//! `Arbiter`: everything the agent knows this step → which loop drives (or a fused command),
//! with the reasons written to the trace.

use crate::motor::MotorCommand;
use crate::seed::Rng;
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;
use std::borrow::Cow;

/// Privileged world knowledge (true target distance, …) that only oracle arbiters read.
/// Worlds expose it through their step info; ordinary agents never see it.
pub trait GroundTruth {
    /// A named quantity, units in the name (e.g. `target_distance_m`).
    fn truth(&self, key: &str) -> Option<f64>;
}

/// The input of one decision.
pub struct ArbiterInput<'a, P, F> {
    pub step: u64,
    pub percept: &'a P,
    pub cues: &'a F,
    /// One proposal per loop, in the agent's loop order.
    pub proposals: &'a [MotorCommand],
    pub loop_names: &'a [Cow<'static, str>],
    /// The loop that drove at the previous step (`None` at the first step or after fusion).
    pub previous: Option<usize>,
    pub truth: Option<&'a dyn GroundTruth>,
}

/// What an arbiter decided.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Choice {
    /// This loop (index into the proposals) drives the body.
    Select(usize),
    /// This command, blended from the proposals, drives the body.
    Fuse(MotorCommand),
}

/// What the numbers in [`Reasons::scores`] are.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ScoreKind {
    #[default]
    None,
    /// Action values of a learned arbiter, one per loop.
    QValues,
    /// Utilities or fusion weights, one per loop.
    Utilities,
    /// Whether each layer's activation condition held (1/0), top layer first.
    LayerActivity,
}

/// Why an arbiter decided what it did. Stack-allocated for up to eight loops.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reasons {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rule: Option<Cow<'static, str>>,
    #[serde(default, skip_serializing_if = "SmallVec::is_empty")]
    pub scores: SmallVec<[f64; 8]>,
    #[serde(default)]
    pub kind: ScoreKind,
}

impl Reasons {
    pub fn rule(rule: impl Into<Cow<'static, str>>) -> Self {
        Self {
            rule: Some(rule.into()),
            ..Self::default()
        }
    }

    pub fn scores(kind: ScoreKind, scores: impl IntoIterator<Item = f64>) -> Self {
        Self {
            rule: None,
            scores: scores.into_iter().collect(),
            kind,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    pub choice: Choice,
    pub reasons: Reasons,
}

impl Decision {
    pub fn select(index: usize, reasons: Reasons) -> Self {
        Self {
            choice: Choice::Select(index),
            reasons,
        }
    }

    pub fn fuse(command: MotorCommand, reasons: Reasons) -> Self {
        Self {
            choice: Choice::Fuse(command),
            reasons,
        }
    }

    /// The loop selected, if this is a selection.
    pub fn selected(&self) -> Option<usize> {
        match self.choice {
            Choice::Select(i) => Some(i),
            Choice::Fuse(_) => None,
        }
    }
}

/// Decides which loop drives. Selection and fusion arbiters implement the same trait.
///
/// Contract (checked by `testkit::check_arbiter`): a selection names an existing loop; a
/// fused command is finite; equal inputs and equal random streams give equal decisions.
pub trait Arbiter<P, F> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, rng: &mut Rng) -> Decision;

    fn name(&self) -> Cow<'static, str> {
        let full = std::any::type_name::<Self>();
        Cow::Borrowed(full.rsplit("::").next().unwrap_or(full))
    }

    /// Checked when an agent is assembled: can this arbiter drive these loops? (A learned
    /// arbiter checks that its action names are the loop names, in order.)
    fn accepts(&self, _loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        Ok(())
    }

    /// Start of an episode.
    fn reset(&mut self) {}
}

impl<P, F, A: Arbiter<P, F> + ?Sized> Arbiter<P, F> for Box<A> {
    fn decide(&mut self, input: &ArbiterInput<'_, P, F>, rng: &mut Rng) -> Decision {
        (**self).decide(input, rng)
    }
    fn name(&self) -> Cow<'static, str> {
        (**self).name()
    }
    fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
        (**self).accepts(loop_names)
    }
    fn reset(&mut self) {
        (**self).reset()
    }
}

/// An arbiter organised in layers (Brooks' subsumption), so the test kit can check that no
/// lower layer ever wins while a higher one is active.
pub trait Layered<P, F> {
    /// Number of layers, top (highest priority) first.
    fn layer_count(&self) -> usize;
    /// The loop a layer drives, among the input's loops.
    fn layer_loop(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> Option<usize>;
    /// Whether the layer's activation condition holds for this input.
    fn layer_active(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> bool;
}
