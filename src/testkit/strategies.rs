//! Proptest strategies for poses, commands, percepts and cue frames.

use super::contracts::{ArbiterCase, ArbiterSequence};
use crate::cue::{CueFrame, CueKind};
use crate::motor::MotorCommand;
use crate::percept::BinauralEnvelope;
use crate::pose::Pose;
use proptest::prelude::*;
use std::f64::consts::PI;

/// Poses within a square of half-width `extent_m`, any heading in [−π, π).
pub fn pose(extent_m: f64) -> impl Strategy<Value = Pose> {
    (-extent_m..=extent_m, -extent_m..=extent_m, -PI..PI).prop_map(|(x, y, h)| Pose::new(x, y, h))
}

/// Commands with |v| ≤ `max_linear_m_s` and |ω| ≤ `max_angular_rad_s`.
pub fn motor_command(max_linear_m_s: f64, max_angular_rad_s: f64) -> impl Strategy<Value = MotorCommand> {
    (-max_linear_m_s..=max_linear_m_s, -max_angular_rad_s..=max_angular_rad_s)
        .prop_map(|(v, w)| MotorCommand::new(v, w))
}

/// Binaural envelopes of `bins` bins per ear. Each bin is silent (0) with probability ½,
/// otherwise uniform in [`min_loud`, `max`]: sparse, like a thresholded cochlear output.
pub fn binaural_envelope(bins: usize, min_loud: f64, max: f64) -> impl Strategy<Value = BinauralEnvelope> {
    let bin = prop_oneof![Just(0.0), min_loud..=max];
    (
        prop::collection::vec(bin.clone(), bins),
        prop::collection::vec(bin, bins),
    )
        .prop_map(|(left, right)| BinauralEnvelope { left, right })
}

/// Cue frames of any [`CueFrame`] type, cue `i` drawn from `ranges[i]` as its
/// [`CueFrame::kind`] says: continuous cues uniform in the range, whole numbers as whole
/// numbers in it, flags as 0 or 1 with equal chance (whatever the range). Missing ranges give
/// 0.
pub fn cue_frame<F: CueFrame>(ranges: Vec<(f64, f64)>) -> impl Strategy<Value = F> {
    let n = F::NAMES.len();
    let parts: Vec<BoxedStrategy<f64>> = (0..n)
        .map(|i| match (F::kind(i), ranges.get(i)) {
            (CueKind::Flag, _) => prop_oneof![Just(0.0), Just(1.0)].boxed(),
            (CueKind::Integer, Some(&(lo, hi))) if lo < hi => {
                let (lo, hi) = (lo.ceil() as i64, hi.floor() as i64);
                (lo..=hi.max(lo)).prop_map(|v| v as f64).boxed()
            }
            (_, Some(&(lo, hi))) if lo < hi => (lo..=hi).boxed(),
            (_, Some(&(lo, _))) => Just(lo).boxed(),
            (_, None) => Just(0.0).boxed(),
        })
        .collect();
    parts.prop_map(|values| {
        let mut f = F::default();
        for (i, v) in values.into_iter().enumerate() {
            f.set(i, v);
        }
        f
    })
}

/// Arbiter inputs for an agent with loops `loop_names`: a percept, a cue frame, one
/// proposal per loop, a seed.
pub fn arbiter_cases<P: std::fmt::Debug + Clone, F: std::fmt::Debug + Clone>(
    percepts: impl Strategy<Value = P>,
    frames: impl Strategy<Value = F>,
    loops: usize,
) -> impl Strategy<Value = ArbiterCase<P, F>> {
    (
        percepts,
        frames,
        prop::collection::vec(motor_command(3.0, 30.0), loops),
        any::<u64>(),
    )
        .prop_map(|(percept, cues, proposals, seed)| ArbiterCase {
            percept,
            cues,
            proposals,
            seed,
        })
}

/// Sequences of 1–16 arbiter inputs for loops called `loop_names` (the user's names), with
/// any driver before the first step (or none) and a first step anywhere in an episode.
pub fn arbiter_sequences<P, F>(
    percepts: impl Strategy<Value = P>,
    frames: impl Strategy<Value = F>,
    loop_names: &[&str],
) -> impl Strategy<Value = ArbiterSequence<P, F>>
where
    P: std::fmt::Debug + Clone,
    F: std::fmt::Debug + Clone,
{
    let names: Vec<String> = loop_names.iter().map(|n| n.to_string()).collect();
    let n = names.len();
    (
        prop::option::of(0..n.max(1)),
        0u64..10_000,
        prop::collection::vec(arbiter_cases(percepts, frames, n), 1..16),
    )
        .prop_map(move |(previous, first_step, steps)| ArbiterSequence {
            loop_names: names.clone(),
            previous: previous.filter(|_| n > 0),
            first_step,
            steps,
        })
}
