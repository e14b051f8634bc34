//! Arbiters: who drives the body this step.
//!
//! | arbiter | decides by |
//! | --- | --- |
//! | [`Priority`] | Brooks' subsumption: ordered layers with activation conditions; the highest active layer suppresses all below |
//! | [`Rule`] | a user closure, or thresholds on named cues (data, from a spec) |
//! | [`Fixed`] | always the same loop (a baseline) |
//! | [`RandomChoice`] | a uniformly random loop from the arbiter's seeded stream (a baseline) |
//! | [`Fusion`] | blends all proposals with utility weights (a `Fuse` decision) |
//! | [`Utility`] | a scorer per loop from the input, the highest score drives, with hysteresis (big-brain's scorers and pickers) |
//! | [`EchoRule`] | the echo-only bat baseline: approach an isolated short packet, else avoid |
//! | [`Oracle`] | approach when the world's ground truth puts the food within hearing (privileged) |
//! | [`Registered`] | another arbiter, under the name it was registered and chosen by (what traces print) |
//! | [`Shadowed`] | one arbiter drives; others are asked on the same steps, and their disagreements counted (`brooks compare`) |
//!
//! The learned strategy-selection network (the SEN) is the `brooks-sen` crate, so that these
//! arbiters compile without a DQN stack.
//!
//! All implement [`brooks::Arbiter`]; the test kit's `check_arbiter` (and
//! `check_subsumption` for [`Priority`]) holds them to the arbiter contract.

pub mod echo_rule;
pub mod fixed;
pub mod fusion;
pub mod oracle;
pub mod priority;
pub mod random;
pub mod registered;
pub mod rule;
pub mod shadow;
pub mod utility;

pub use echo_rule::{EchoRule, EchoRuleConfig};
pub use fixed::Fixed;
pub use fusion::Fusion;
pub use oracle::{Oracle, OracleConfig};
pub use priority::{Layer, Priority};
pub use random::RandomChoice;
pub use registered::Registered;
pub use rule::{Comparison, Rule, RuleError, Threshold, ThresholdSpec};
pub use shadow::{Disagreements, Shadowed};
pub use utility::{Scorer, Utility};

use std::borrow::Cow;

/// The index of a loop by name, for arbiters configured by name.
pub fn loop_index(loop_names: &[Cow<'static, str>], name: &str) -> Option<usize> {
    loop_names.iter().position(|n| n == name)
}

/// The indices of two named loops (the first loop for a missing first, the first of the pair
/// for a missing second: an assembled agent has both, `accepts` saw to it).
fn loop_pair(loop_names: &[Cow<'static, str>], first: &str, second: &str) -> (usize, usize) {
    let a = loop_index(loop_names, first).unwrap_or(0);
    (a, loop_index(loop_names, second).unwrap_or(a))
}

/// `Ok` when every loop in `needed` is among `loop_names`.
fn require_loops<'a>(
    loop_names: &[Cow<'static, str>],
    needed: impl IntoIterator<Item = &'a Cow<'static, str>>,
) -> Result<(), String> {
    for n in needed {
        loop_index(loop_names, n).ok_or_else(|| format!("needs a loop called `{n}`"))?;
    }
    Ok(())
}
