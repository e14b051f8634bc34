//! Criterion benchmarks of the cochlea (docs/reference-model.md §2): both ears of one call, and
//! the summation filter of echo synthesis.

use brooks::Sensor;
use brooks_worlds::cochlea::Cochlea;
use brooks_worlds::filters::band_pass2_both_ears;
use brooks_worlds::waveform::{BinauralWaveform, SAMPLES};
use criterion::{black_box, criterion_group, criterion_main, Criterion};

fn echo_like() -> BinauralWaveform {
    // A deterministic pseudo-random signal with the recordings' scale (noise σ ≈ 0.6, an
    // emission of ≈1000 at the start, an echo packet).
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut noise = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut w = BinauralWaveform::zeros();
    for i in 0..SAMPLES {
        let t = i as f64 / 300_000.0;
        let burst = |start: f64, amp: f64| {
            let s = t - start;
            if s > 0.0 {
                amp * (s / 1e-4).powi(2) * (2.0 - 2.0 * s / 1e-4).exp() * (2.0 * std::f64::consts::PI * 41e3 * s).sin()
            } else {
                0.0
            }
        };
        let x = burst(1.7e-4, 1000.0) + burst(5.2e-3, 100.0);
        w.left[i] = x + 2.0 * noise();
        w.right[i] = 0.7 * x + 2.0 * noise();
    }
    w
}

fn cochlea(c: &mut Criterion) {
    let wave = echo_like();
    let mut cochlea = Cochlea::default();
    let mut percept = cochlea.blank_percept();
    c.bench_function("cochlea both ears (50-bin percept)", |b| {
        b.iter(|| cochlea.sense(black_box(&wave), &mut percept));
    });
    // Many recordings at once, lane-parallel: the time per call, divided by the group size
    // gives the time per recording.
    for n in [2usize, 4, 8] {
        let waves: Vec<BinauralWaveform> = (0..n).map(|_| wave.clone()).collect();
        let inputs: Vec<(&[f64], &[f64])> = waves.iter().map(|w| (&w.left[..], &w.right[..])).collect();
        let mut buffers = vec![([0.0; 50], [0.0; 50]); n];
        c.bench_function(&format!("cochlea raw envelopes, {n} recordings at once"), |b| {
            b.iter(|| {
                let mut outputs: Vec<(&mut [f64], &mut [f64])> =
                    buffers.iter_mut().map(|(l, r)| (&mut l[..], &mut r[..])).collect();
                cochlea.raw_envelopes(black_box(&inputs), &mut outputs);
            });
        });
    }
    let mut w = wave.clone();
    c.bench_function("band-pass 2 both ears (6250 samples)", |b| {
        b.iter(|| band_pass2_both_ears(black_box(&mut w.left[..6250]), &mut w.right[..6250]));
    });
}

criterion_group!(benches, cochlea);
criterion_main!(benches);
