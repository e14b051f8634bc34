//! The flower cue on the procedural bank's own recordings: a flower inside its cone scores
//! above the plants' foliage at the same distance, azimuth and repeat; the score ignores the
//! recording's scale; silence and clipping leave it finite.

use brooks_docking::cues::FlowerTemplates;
use brooks_docking::ear::DockingEar;
use brooks_docking::flower::FLOWER;
use brooks_docking::spectrum::{OnsetSpectrum, SpectralStage};
use brooks_docking::NectarBat;
use brooks_worlds::classes::ClassRegistry;
use brooks_worlds::echo_bank::procedural::{ProceduralConfig, ProceduralSource};
use brooks_worlds::echo_bank::CellId;
use proptest::prelude::*;
use std::sync::OnceLock;

struct Fixture {
    classes: ClassRegistry,
    templates: FlowerTemplates,
    source: ProceduralSource,
}

fn fixture() -> &'static Fixture {
    static F: OnceLock<Fixture> = OnceLock::new();
    F.get_or_init(|| {
        let classes = NectarBat::new().unwrap().catalog.classes.as_ref().clone();
        let templates = FlowerTemplates::learn(&classes, &mut SpectralStage::default()).unwrap();
        // Another seed than the one the templates were learned from: other noise, other leaves.
        let source = ProceduralSource::new(ProceduralConfig {
            seed: 7,
            ..ProceduralConfig::default()
        });
        Fixture {
            classes,
            templates,
            source,
        }
    })
}

/// The recording of `class` at (d, azimuth, aspect), repeat `row`, scaled by `gain`.
fn recording(class: &str, d: f64, azimuth: i32, aspect: i32, row: usize, gain: f64) -> (Vec<f64>, Vec<f64>) {
    let f = fixture();
    let id = f.classes.resolve(class).unwrap();
    let cell = CellId {
        class: id,
        distance_m: d,
        azimuth_deg: azimuth,
        aspect_deg: aspect,
    };
    let c = f.classes.class(id);
    let scale = |v: Vec<f64>| v.into_iter().map(|x| x * gain).collect::<Vec<_>>();
    (
        scale(f.source.recording(c, cell, row, true)),
        scale(f.source.recording(c, cell, row, false)),
    )
}

fn score(left: &[f64], right: &[f64]) -> f64 {
    let mut ear = DockingEar::default();
    let n = ear.samples_read();
    let mut s = OnsetSpectrum::default();
    ear.spectral.analyse(&left[..n], &right[..n], &mut s);
    fixture().templates.score(&s, &mut Vec::new())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// Inside its cone (|aspect| ≤ 30°, the cone being 45° with a 10° edge), at every
    /// recording distance from 0.5 to 2.5 m and every azimuth of the field of view, the flower
    /// scores above the plant in the same cell.
    #[test]
    fn a_flower_scores_above_foliage(step in 2u32..=10, azimuth in -40i32..=40, aspect in -30i32..=30, row in 0usize..5) {
        let d = 0.25 * f64::from(step);
        let (fl, fr) = recording(FLOWER, d, azimuth, aspect, row, 1.0);
        let (pl, pr) = recording("plant", d, azimuth, 0, row, 1.0);
        let (flower, plant) = (score(&fl, &fr), score(&pl, &pr));
        prop_assert!(flower > plant, "at {d} m, {azimuth}°, aspect {aspect}°: flower {flower} plant {plant}");
    }

    /// The score does not change when the recording is scaled.
    #[test]
    fn the_score_ignores_the_scale(step in 2u32..=10, azimuth in -40i32..=40, gain in 0.05f64..20.0) {
        let d = 0.25 * f64::from(step);
        for class in [FLOWER, "plant"] {
            let (l, r) = recording(class, d, azimuth, 0, 0, 1.0);
            let (sl, sr) = recording(class, d, azimuth, 0, 0, gain);
            let (a, b) = (score(&l, &r), score(&sl, &sr));
            prop_assert!((a - b).abs() < 1e-9, "{class} at {d} m ×{gain}: {a} vs {b}");
        }
    }

    /// Clipped recordings, and arbitrary ones, score a finite number in [0, 1].
    #[test]
    fn the_score_is_finite_on_clipped_and_wild_input(clip in 0.0f64..50.0, wild in proptest::collection::vec(-1e6f64..1e6, 0..64)) {
        let (l, r) = recording(FLOWER, 1.0, 0, 0, 0, 1.0);
        let clipped = |v: &[f64]| v.iter().map(|x| x.clamp(-clip, clip)).collect::<Vec<_>>();
        let s = score(&clipped(&l), &clipped(&r));
        prop_assert!(s.is_finite() && (0.0..=1.0).contains(&s));
        let mut w = vec![0.0; 7000];
        for (i, v) in wild.iter().enumerate() {
            w[(i * 97) % 7000] = *v;
        }
        let s = score(&w, &w);
        prop_assert!(s.is_finite() && (0.0..=1.0).contains(&s));
    }
}

#[test]
fn silence_scores_zero() {
    let zeros = vec![0.0; 7000];
    assert_eq!(score(&zeros, &zeros), 0.0);
    let nan = vec![f64::NAN; 7000];
    assert_eq!(score(&nan, &nan), 0.0);
}
