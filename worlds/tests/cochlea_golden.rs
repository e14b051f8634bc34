//! The cochlea and the summation filter against scipy's output for the same inputs
//! (golden vectors in `tests/fixtures/synthetic`, written by `generate.py` there).

use brooks_worlds::cochlea::{Cochlea, FULL_BINS};
use brooks_worlds::filters::{BANDPASS2_20_80K, BANDPASS4_20_80K};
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
        assert!(e_gt < 1e-8, "gammatone: {e_gt}");
        assert!(e_env < 1e-8, "envelope: {e_env}");
    }
}
