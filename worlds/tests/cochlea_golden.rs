//! The cochlea and the summation filter against scipy's output for the same inputs
//! (golden vectors in `tests/fixtures/synthetic`, written by `generate.py` there).

use brooks_worlds::cochlea::{Cochlea, FULL_BINS};
use brooks_worlds::filters::{BANDPASS2_20_80K, BANDPASS4_20_80K, LOWPASS2_1K};
use brooks_worlds::gammatone::Gammatone;
use brooks_worlds::npy::{self, Matrix};
use std::path::PathBuf;

fn fixture(name: &str) -> Matrix {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/fixtures/synthetic")
        .join(name);
    npy::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// max |a − b| / max |b|
fn relative_error(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// The coefficients scipy designed (`filters.json`), bit for bit: a slip in copying one digit
/// moves every envelope by ~1e-8, which the stage tolerances below would also catch, but
/// this names the filter.
#[test]
fn the_filters_have_scipys_coefficients_bit_for_bit() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/synthetic/filters.json");
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let coefficients = |key: &str| -> Vec<u64> {
        json[key]
            .as_array()
            .unwrap_or_else(|| panic!("{key} missing"))
            .iter()
            .map(|v| v.as_f64().unwrap().to_bits())
            .collect()
    };
    let bits = |c: &[f64]| c.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    for (name, b, a) in [
        ("bandpass4", &BANDPASS4_20_80K.b[..], &BANDPASS4_20_80K.a[..]),
        ("bandpass2", &BANDPASS2_20_80K.b[..], &BANDPASS2_20_80K.a[..]),
        ("lowpass2", &LOWPASS2_1K.b[..], &LOWPASS2_1K.a[..]),
    ] {
        assert_eq!(bits(b), coefficients(&format!("{name}_b")), "{name} b");
        assert_eq!(bits(a), coefficients(&format!("{name}_a")), "{name} a");
    }
}

/// The envelope low-pass alone, on what reaches it (the rectified, compressed gammatone
/// output of two echo-like recordings).
#[test]
fn the_low_pass_matches_scipy_on_the_compressed_signal() {
    let input = fixture("echo-compressed.npy");
    let expected = fixture("echo-lowpass2.npy");
    for row in 0..input.rows {
        let mut y = input.row(row).unwrap().to_vec();
        LOWPASS2_1K.filter(&mut y);
        let err = relative_error(&y, expected.row(row).unwrap());
        println!("row {row}: low-pass {err:.1e}");
        assert!(err < 1e-13, "low-pass: {err}");
    }
}

#[test]
fn the_recursive_gammatone_equals_scipys_4500_tap_fir() {
    let taps = fixture("gammatone-40k-fir.npy");
    assert_eq!(taps.columns, 4500);
    let ours = Gammatone::new(40_000.0, 300_000.0, 7000).fir_taps(4500);
    let err = relative_error(&ours, &taps.data);
    println!("gammatone taps: max relative error {err:.2e}");
    assert!(err < 1e-10, "{err}");
}

#[test]
fn each_stage_matches_scipy_on_echo_like_inputs() {
    let input = fixture("echo-input.npy");
    let bp4 = fixture("echo-bandpass4.npy");
    let gt = fixture("echo-gammatone.npy");
    let env = fixture("echo-envelope56.npy");
    let bp2 = fixture("echo-bandpass2.npy");
    let gammatone = Gammatone::new(40_000.0, 300_000.0, 7000);
    let mut cochlea = Cochlea::default();
    for row in 0..input.rows {
        let x = input.row(row).unwrap();
        let mut y = x.to_vec();
        BANDPASS4_20_80K.filter(&mut y);
        let e_bp4 = relative_error(&y, bp4.row(row).unwrap());
        let (mut g, mut g2) = (vec![0.0; 7000], vec![0.0; 7000]);
        gammatone.filter_pair(&y, &y, &mut g, &mut g2);
        let e_gt = relative_error(&g, gt.row(row).unwrap());
        let ours: [f64; FULL_BINS] = cochlea.raw_envelope(x);
        let e_env = relative_error(&ours, env.row(row).unwrap());
        let mut s = x.to_vec();
        BANDPASS2_20_80K.filter(&mut s);
        let e_bp2 = relative_error(&s, bp2.row(row).unwrap());
        println!(
            "row {row}: band-pass 4 {e_bp4:.1e}, gammatone {e_gt:.1e}, envelope {e_env:.1e}, band-pass 2 {e_bp2:.1e}"
        );
        assert!(e_bp4 < 1e-10 && e_bp2 < 1e-10, "band-passes: {e_bp4} {e_bp2}");
        // The recursive gammatone's rounding is ~1e-14; a wrong low-pass digit at the 10th
        // place moved the envelope by 1.7e-8, which these bounds refuse.
        assert!(e_gt < 1e-12, "gammatone: {e_gt}");
        assert!(e_env < 1e-12, "envelope: {e_env}");
    }
}
