//! Proptest strategies for poses, commands, percepts and cue frames.

use super::contracts::ArbiterCase;
use crate::cue::CueFrame;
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

/// Cue frames of any [`CueFrame`] type, cue `i` uniform in `ranges[i]` (missing ranges
/// give 0).
pub fn cue_frame<F: CueFrame>(ranges: Vec<(f64, f64)>) -> impl Strategy<Value = F> {
    let n = F::NAMES.len();
    let parts: Vec<BoxedStrategy<f64>> = (0..n)
        .map(|i| match ranges.get(i) {
            Some(&(lo, hi)) if lo < hi => (lo..=hi).boxed(),
            Some(&(lo, _)) => Just(lo).boxed(),
            None => Just(0.0).boxed(),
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

/// Arbiter inputs for `loops` loops: a percept, a cue frame, one proposal per loop, a seed.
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
