//! Echo synthesis end to end (docs/reference-model.md §1.3–§1.5, Q12): through the cochlea and the
//! bat's cues, on the embedded procedural bank.

mod common;

use brooks::{BinauralEnvelope, CueContext, CueExtractor, Environment, Pose, SeedTree, Sensor};
use brooks_behaviors::{EchoCueExtractor, EchoCues};
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::echo_bank::{CellId, Ear};
use brooks_worlds::synthesis::{EchoSynth, Object, SynthConfig};
use brooks_worlds::waveform::BinauralWaveform;
use common::{bank, echo_vr, spec, PLANT, POLE};

/// The cues of one call at the origin facing east, with these objects, and the reference.
fn hear(objects: &[Object], seed: u64) -> (EchoCues, BinauralEnvelope) {
    let mut synth = EchoSynth::new(bank(), SynthConfig::default());
    let mut rng = SeedTree::new(seed).rng();
    let (mut wave, mut reference) = (BinauralWaveform::zeros(), BinauralWaveform::zeros());
    synth.artificial_background(&mut rng, &mut reference).unwrap();
    synth
        .synthesize(&Pose::new(0.0, 0.0, 0.0), objects, &mut rng, &mut wave)
        .unwrap();
    let mut cochlea = Cochlea::default();
    let (mut percept, mut reference_percept) = (cochlea.blank_percept(), cochlea.blank_percept());
    cochlea.sense(&reference, &mut reference_percept);
    cochlea.sense(&wave, &mut percept);
    let mut cues = EchoCueExtractor::default();
    cues.reset(Some(&reference_percept));
    let mut frame = EchoCues::default();
    let mut rng = SeedTree::new(seed).child("cues").rng();
    let mut ctx = CueContext {
        step: 0,
        dt_s: 0.02,
        executed: None,
        rng: &mut rng,
    };
    cues.extract(&percept, &mut ctx, &mut frame);
    (frame, percept)
}

fn pole_at(distance: f64, azimuth_deg: f64) -> Object {
    let a = azimuth_deg.to_radians();
    Object::new(distance * a.cos(), distance * a.sin(), POLE)
}

#[test]
fn a_pole_on_the_left_gives_a_positive_iid() {
    for seed in 0..5 {
        let (left, _) = hear(&[pole_at(1.2, 20.0)], seed);
        let (right, _) = hear(&[pole_at(1.2, -20.0)], seed);
        assert!(left.iid_db > 0.5, "pole at +20°: IID {}", left.iid_db);
        assert!(right.iid_db < -0.5, "pole at −20°: IID {}", right.iid_db);
    }
}

#[test]
fn the_onset_distance_follows_the_pole() {
    let mut previous = 0.0;
    for d in [0.6, 1.0, 1.4, 1.8] {
        let (cues, _) = hear(&[pole_at(d, 0.0)], 3);
        assert!(
            cues.onset_distance_m > previous,
            "{d} m: onset {} after {previous}",
            cues.onset_distance_m
        );
        assert!(
            (cues.onset_distance_m - d).abs() < 0.3,
            "{d} m: onset {}",
            cues.onset_distance_m
        );
        previous = cues.onset_distance_m;
    }
}

#[test]
fn a_plant_in_front_hides_the_pole_behind() {
    let plant = Object::new(0.8, 0.0, PLANT);
    let mut synth = EchoSynth::new(bank(), SynthConfig::default());
    let mut wave = BinauralWaveform::zeros();
    synth
        .synthesize(
            &Pose::new(0.0, 0.0, 0.0),
            &[plant, pole_at(1.6, 1.0)],
            &mut SeedTree::new(1).rng(),
            &mut wave,
        )
        .unwrap();
    let heard: Vec<_> = synth.in_view().iter().map(|v| v.class).collect();
    assert_eq!(heard, [PLANT], "the pole in the plant's 5° bin is occluded");
}

#[test]
fn with_nothing_in_view_the_output_is_a_measured_background() {
    let mut synth = EchoSynth::new(bank(), SynthConfig::default());
    let mut wave = BinauralWaveform::zeros();
    let far = Object::new(-3.0, 0.0, PLANT);
    synth
        .synthesize(
            &Pose::new(0.0, 0.0, 0.0),
            &[far],
            &mut SeedTree::new(2).rng(),
            &mut wave,
        )
        .unwrap();
    let bg = bank().cell(CellId::background(0)).cloned().unwrap();
    let matches = (0..bg.rows).any(|r| {
        bg.row(Ear::Left, r)
            .iter()
            .zip(&wave.left)
            .all(|(a, b)| (*a as f64 - b).abs() == 0.0)
    });
    assert!(
        matches,
        "the left channel is one of the background recordings, unfiltered"
    );
}

#[test]
fn the_training_environment_starts_from_a_zero_observation() {
    let mut world = echo_vr(&spec("foraging"));
    let (obs, info) = world.reset(5).unwrap();
    assert!(obs.left.iter().chain(&obs.right).all(|v| *v == 0.0));
    assert_eq!(info.level, 0);
    assert!(
        world.reference_observation().is_some_and(|r| r.left[150].abs() > 100.0),
        "the reference holds the emission"
    );
}

#[test]
fn a_reset_reports_the_same_info_whatever_ran_before() {
    // A battery hands episodes to whichever env is free: the info of a reset must not depend
    // on that env's earlier episodes (it once reported the previous episode's last view).
    let spec = spec("foraging");
    let mut fresh = echo_vr(&spec);
    let mut used = echo_vr(&spec);
    used.reset(1).unwrap();
    for _ in 0..30 {
        if used
            .step(&brooks::MotorCommand {
                linear_m_s: 5.0,
                angular_rad_s: 0.0,
            })
            .unwrap()
            .terminated
        {
            break;
        }
    }
    assert!(!used.synth().in_view().is_empty(), "the used env heard something");
    let (_, a) = fresh.reset(9).unwrap();
    let (_, b) = used.reset(9).unwrap();
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    assert_eq!(b.objects_in_view, 0);
}
