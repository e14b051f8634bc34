//! `Arbiter`: everything the agent knows this step → which loop drives (or a fused command),
//! with the reasons written to the trace.

use crate::motor::MotorCommand;
use crate::seed::Rng;
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;
use std::borrow::Cow;

/// Privileged world knowledge (true target distance, …) that only oracle arbiters read.
/// Worlds expose it through their step info; ordinary agents never see it.
///
/// A foraging world's truth: the food's true range (m) and bearing (degrees, + = left):
///
/// ```
/// use brooks::nalgebra::Point2;
/// use brooks::{GroundTruth, Pose};
///
/// struct Foraging {
///     body: Pose,
///     food: Point2<f64>,
/// }
///
/// impl GroundTruth for Foraging {
///     fn truth(&self, key: &str) -> Option<f64> {
///         match key {
///             "target_distance_m" => Some(self.body.distance_to(&self.food)),
///             "target_azimuth_deg" => Some(self.body.relative_bearing(&self.food).to_degrees()),
///             _ => None,
///         }
///     }
/// }
///
/// let world = Foraging { body: Pose::new(0.0, 0.0, 0.0), food: Point2::new(3.0, 4.0) };
/// let truth: &dyn GroundTruth = &world; // what an oracle arbiter is handed
/// assert_eq!(truth.truth("target_distance_m"), Some(5.0));
/// assert!(truth.truth("target_azimuth_deg").is_some_and(|az| az > 0.0)); // food on the left
/// assert_eq!(truth.truth("wind_m_s"), None); // a quantity the world does not know
/// ```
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
///
/// An arbiter that hands the body to `avoid` when an obstacle is within 1 m, else to `cruise`:
///
/// ```
/// use brooks::{Arbiter, ArbiterInput, Decision, MotorCommand, Reasons, Rng, SeedTree};
/// use std::borrow::Cow;
///
/// /// The cue it reads: range to the nearest obstacle, m.
/// struct Range {
///     obstacle_m: f64,
/// }
///
/// struct NearFirst;
///
/// impl Arbiter<(), Range> for NearFirst {
///     fn decide(&mut self, input: &ArbiterInput<'_, (), Range>, _rng: &mut Rng) -> Decision {
///         // By name, so that it works whatever the loops' order (`accepts` checked both exist).
///         let find = |name: &str| input.loop_names.iter().position(|n| n == name).unwrap_or(0);
///         if input.cues.obstacle_m < 1.0 {
///             Decision::select(find("avoid"), Reasons::rule("obstacle within 1 m"))
///         } else {
///             Decision::select(find("cruise"), Reasons::rule("clear"))
///         }
///     }
///     fn accepts(&self, loop_names: &[Cow<'static, str>]) -> Result<(), String> {
///         match ["avoid", "cruise"].into_iter().find(|n| !loop_names.iter().any(|l| l == n)) {
///             Some(missing) => Err(format!("needs a loop called `{missing}`")),
///             None => Ok(()),
///         }
///     }
/// }
///
/// let names = [Cow::Borrowed("cruise"), Cow::Borrowed("avoid")];
/// let proposals = [MotorCommand::new(2.5, 0.0), MotorCommand::new(0.5, 1.0)];
/// let cues = Range { obstacle_m: 0.6 };
/// let input = ArbiterInput {
///     step: 0,
///     percept: &(),
///     cues: &cues,
///     proposals: &proposals,
///     loop_names: &names,
///     previous: None,
///     truth: None,
/// };
/// let decision = NearFirst.decide(&input, &mut SeedTree::new(1).rng());
/// assert_eq!(decision.selected(), Some(1)); // `avoid`: an existing loop
/// assert!(NearFirst.accepts(&names).is_ok());
/// assert!(NearFirst.accepts(&names[..1]).is_err()); // no `avoid` loop to hand the body to
/// ```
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
///
/// Two layers over an obstacle range cue (m): `avoid` (loop 0) subsumes `wander` within 1 m:
///
/// ```
/// use brooks::testkit::{arbiter_sequences, check_subsumption, ContractConfig};
/// use brooks::{Arbiter, ArbiterInput, Decision, Layered, Reasons, Rng};
/// use proptest::strategy::Just;
///
/// struct Subsumption;
///
/// impl Layered<(), f64> for Subsumption {
///     fn layer_count(&self) -> usize {
///         2
///     }
///     fn layer_loop(&self, layer: usize, _input: &ArbiterInput<'_, (), f64>) -> Option<usize> {
///         Some(layer) // layer 0 drives loop 0 (`avoid`), layer 1 loop 1 (`wander`)
///     }
///     fn layer_active(&self, layer: usize, input: &ArbiterInput<'_, (), f64>) -> bool {
///         layer == 1 || *input.cues < 1.0
///     }
/// }
///
/// impl Arbiter<(), f64> for Subsumption {
///     fn decide(&mut self, input: &ArbiterInput<'_, (), f64>, _rng: &mut Rng) -> Decision {
///         let top = (0..self.layer_count()).find(|&l| self.layer_active(l, input)).unwrap_or(1);
///         Decision::select(top, Reasons::rule(if top == 0 { "obstacle" } else { "clear" }))
///     }
/// }
///
/// // Obstacle ranges from 0 to 3 m, any proposals, any previous driver.
/// let sequences = arbiter_sequences(Just(()), 0.0..3.0f64, &["avoid", "wander"]);
/// let config = ContractConfig { cases: 64, ..ContractConfig::default() };
/// let verdict = check_subsumption(|| Subsumption, sequences, config);
/// assert!(verdict.is_ok(), "{verdict:?}");
/// ```
pub trait Layered<P, F> {
    /// Number of layers, top (highest priority) first.
    fn layer_count(&self) -> usize;
    /// The loop a layer drives, among the input's loops.
    fn layer_loop(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> Option<usize>;
    /// Whether the layer's activation condition holds for this input.
    fn layer_active(&self, layer: usize, input: &ArbiterInput<'_, P, F>) -> bool;
}
