//! Property tests of the bat's cues and loops (docs/reference-model.md §3–§4): the invariants a
//! user of the loops would state.

use brooks::testkit::{check_behavior, cue_frame, ContractConfig};
use brooks::{
    Behavior, BehaviorContext, BinauralEnvelope, CueContext, CueExtractor, LoopStatus, MotorCommand, SeedTree,
};
use brooks_behaviors::onset::GLOMAX;
use brooks_behaviors::{Approach, Avoid, EchoCueExtractor, EchoCues, ONSET_DISTANCE_TABLE_M};
use proptest::prelude::*;

/// The faithful emission background (raw units, bins 1–5; docs/reference-model.md §2), as a
/// normalised reference percept.
fn emission_reference() -> BinauralEnvelope {
    let mut r = BinauralEnvelope::zeros(50);
    for (i, v) in [(1, 3.15), (2, 5.10), (3, 2.89), (4, 1.87), (5, 1.02)] {
        r.left[i] = v / GLOMAX;
        r.right[i] = v / GLOMAX;
    }
    r
}

fn cues_of(percept: &BinauralEnvelope, reference: Option<&BinauralEnvelope>, seed: u64) -> EchoCues {
    let mut x = EchoCueExtractor::default();
    x.reset(reference);
    let mut frame = EchoCues::default();
    let mut rng = SeedTree::new(seed).rng();
    let mut ctx = CueContext {
        step: 0,
        dt_s: 0.02,
        executed: None,
        rng: &mut rng,
    };
    x.extract(percept, &mut ctx, &mut frame);
    frame
}

fn propose<B: Behavior<EchoCues>>(b: &mut B, cues: &EchoCues) -> MotorCommand {
    let mut rng = SeedTree::new(9).rng();
    let mut ctx = BehaviorContext::new(0, 0.02, LoopStatus::Active, None, &mut rng);
    b.propose(cues, &mut ctx)
}

/// Sparse echo content in bins 6–49 (beyond the emission), thresholded like a cochlea's
/// output: 0 or ≥ 0.75/5.73.
fn echo_bins() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(prop_oneof![3 => Just(0.0), 1 => (0.75 / GLOMAX)..1.5], 44)
}

fn envelope(left_echo: &[f64], right_echo: &[f64], with_emission: bool) -> BinauralEnvelope {
    let mut p = if with_emission {
        emission_reference()
    } else {
        BinauralEnvelope::zeros(50)
    };
    for (i, (l, r)) in left_echo.iter().zip(right_echo).enumerate() {
        p.left[6 + i] = *l;
        p.right[6 + i] = *r;
    }
    p
}

/// `v` delayed by `delay` bins, zero-filled at the front, same length.
fn delayed(v: &[f64], delay: usize) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    out[delay..].copy_from_slice(&v[..v.len() - delay]);
    out
}

fn frames() -> impl Strategy<Value = EchoCues> {
    // onset_bin, d_e, iid, window_left, window_right, silent
    (
        cue_frame::<EchoCues>(vec![(0.0, 49.0), (0.04, 3.51), (-15.0, 15.0), (0.0, 5.0), (0.0, 5.0)]),
        any::<bool>(),
    )
        .prop_map(|(mut f, silent)| {
            f.silent = if silent { 1.0 } else { 0.0 };
            f
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, failure_persistence: None, ..ProptestConfig::default() })]

    /// Swapping the ears (and the background with them) negates the IID, unless nothing
    /// was heard (then the IID is the small random value on both sides).
    #[test]
    fn iid_is_antisymmetric_under_swapping_the_ears(l in echo_bins(), r in echo_bins(), seed in any::<u64>()) {
        let reference = emission_reference();
        let p = envelope(&l, &r, true);
        let a = cues_of(&p, Some(&reference), seed);
        let b = cues_of(&p.mirrored(), Some(&reference.mirrored()), seed);
        if a.is_silent() {
            prop_assert!(b.is_silent());
            prop_assert!(a.iid_db.abs() < 0.05 && b.iid_db.abs() < 0.05);
        } else {
            prop_assert!((a.iid_db + b.iid_db).abs() <= 1e-12 * (1.0 + a.iid_db.abs()), "{} vs {}", a.iid_db, b.iid_db);
        }
    }

    /// Delaying the echo (an object further away) never brings the onset nearer.
    #[test]
    fn onset_distance_is_non_decreasing_when_the_echo_is_delayed(l in echo_bins(), r in echo_bins(), delay in 0usize..44) {
        let reference = emission_reference();
        let shift = |v: &[f64]| delayed(v, delay);
        let near = cues_of(&envelope(&l, &r, true), Some(&reference), 1);
        let far = cues_of(&envelope(&shift(&l), &shift(&r), true), Some(&reference), 1);
        prop_assert!(far.onset_distance_m >= near.onset_distance_m, "{} < {}", far.onset_distance_m, near.onset_distance_m);
    }

    /// Without a background, delaying a whole envelope whose bin 0 is quiet never brings the
    /// onset nearer either.
    #[test]
    fn onset_distance_is_non_decreasing_when_an_envelope_is_delayed(l in echo_bins(), r in echo_bins(), delay in 0usize..50) {
        let p = envelope(&l, &r, false);
        let shift = |v: &[f64]| delayed(v, delay);
        let delayed = BinauralEnvelope { left: shift(&p.left), right: shift(&p.right) };
        let near = cues_of(&p, None, 1);
        let far = cues_of(&delayed, None, 1);
        prop_assert!(far.onset_distance_m >= near.onset_distance_m);
    }

    /// A louder left ear makes avoid turn right and approach turn left.
    #[test]
    fn a_louder_left_ear_turns_avoid_right_and_approach_left(base in echo_bins(), gain in 1.05f64..10.0) {
        let left: Vec<f64> = base.iter().map(|v| v * gain).collect();
        let cues = cues_of(&envelope(&left, &base, true), Some(&emission_reference()), 3);
        prop_assume!(!cues.is_silent());
        prop_assert!(cues.iid_db > 0.0);
        prop_assert!(propose(&mut Avoid, &cues).angular_rad_s < 0.0);
        prop_assert!(propose(&mut Approach, &cues).angular_rad_s > 0.0);
    }

    /// Speeds stay within the paper's ranges for every d_e the table can give.
    #[test]
    fn linear_velocities_stay_in_range(bin in 0usize..50, iid in -20.0f64..20.0) {
        let cues = EchoCues { onset_distance_m: ONSET_DISTANCE_TABLE_M[bin], iid_db: iid, ..EchoCues::default() };
        let v = propose(&mut Avoid, &cues).linear_m_s;
        prop_assert!((0.05..=2.5).contains(&v), "avoid {v}");
        let v = propose(&mut Approach, &cues).linear_m_s;
        prop_assert!((1.06..=2.5 + 1e-12).contains(&v), "approach {v}");
    }

    /// Where the paper's profiles are continuous (everywhere for approach; everywhere but
    /// d_e = 0.5 m for avoid), a small change of d_e changes v by at most 1.5·Δ.
    #[test]
    fn linear_velocity_is_continuous_where_the_profile_is(d in 0.04f64..3.51, eps in 0.0f64..1e-3) {
        let v = |b: &mut dyn FnMut(&EchoCues) -> MotorCommand, d: f64| b(&EchoCues { onset_distance_m: d, ..EchoCues::default() }).linear_m_s;
        let mut avoid = |c: &EchoCues| propose(&mut Avoid, c);
        let mut approach = |c: &EchoCues| propose(&mut Approach, c);
        let crosses_avoid_jump = d <= 0.5 && d + eps > 0.5;
        if !crosses_avoid_jump {
            prop_assert!((v(&mut avoid, d + eps) - v(&mut avoid, d)).abs() <= 1.5 * eps + 1e-12);
        }
        prop_assert!((v(&mut approach, d + eps) - v(&mut approach, d)).abs() <= 1.5 * eps + 1e-12);
    }

    /// Avoid turns less the further the echo.
    #[test]
    fn avoid_turn_rate_is_non_increasing_in_distance(d1 in 0.0f64..4.0, d2 in 0.0f64..4.0, iid in 0.01f64..10.0) {
        let (near, far) = if d1 <= d2 { (d1, d2) } else { (d2, d1) };
        let w = |d: f64| propose(&mut Avoid, &EchoCues { onset_distance_m: d, iid_db: iid, ..EchoCues::default() }).angular_rad_s.abs();
        prop_assert!(w(far) <= w(near) + 1e-12);
    }

    /// Approach never turns faster than 1000 °/s.
    #[test]
    fn approach_turn_rate_is_capped(d in 0.04f64..3.51, iid in -1e6f64..1e6) {
        let w = propose(&mut Approach, &EchoCues { onset_distance_m: d, iid_db: iid, ..EchoCues::default() }).angular_rad_s;
        prop_assert!(w.abs().to_degrees() <= 1000.0 + 1e-9);
    }
}

#[test]
fn both_loops_satisfy_the_behavior_contract() {
    check_behavior(|| Avoid, frames(), ContractConfig::default()).unwrap();
    check_behavior(|| Approach, frames(), ContractConfig::default()).unwrap();
}

#[test]
fn a_pole_on_the_left_gives_a_positive_iid() {
    // A strong echo in bins 13–15, louder on the left: IID > 0, onset 13 → d_e 0.96 m.
    let mut p = emission_reference();
    for (i, (l, r)) in [(13, (1.9, 0.9)), (14, (1.5, 0.7)), (15, (1.2, 0.5))] {
        p.left[i] = l / GLOMAX;
        p.right[i] = r / GLOMAX;
    }
    let cues = cues_of(&p, Some(&emission_reference()), 0);
    assert_eq!(cues.onset_bin, 13.0);
    assert_eq!(cues.onset_distance_m, 0.96);
    assert!(cues.iid_db > 0.0);
}
