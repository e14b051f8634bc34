//! The cochlea (docs/reference-model.md §2) on arbitrary raw recordings: any `.npy` the reader accepts
//! with 1–4 finite rows of 7000 samples must give finite envelope bins, a percept that is
//! finite and ≥ 0, the same bins from a fresh cochlea as from one whose buffers were used
//! before, and the same bins for a row whether it goes through the left or the right lane.
//!
//! Samples are limited to |x| ≤ 1e100, 97 orders of magnitude above the recordings (≈ 1e3):
//! the filters amplify an input at the carrier by about 1e4 before the compression, so a
//! full-scale square wave of amplitude ≈ 1e304 overflows to inf and NaN, which says nothing
//! about the model. `brooks echo envelope` refuses such files.
//!
//! The raw bins themselves are not ≥ 0: the 1 kHz low-pass (order-2 Butterworth, as scipy's
//! `lfilter` in the authors' code) undershoots after a packet, so a burst followed by silence
//! (the seed `make_seeds.py` writes to `corpus/raw_echoes`) gives bin 4 ≈ −0.064. The quiet
//! threshold (0.75) maps those to 0 in the percept.
#![no_main]

use brooks_worlds::cochlea::{Cochlea, FULL_BINS};
use brooks_worlds::npy::parse;
use brooks_worlds::waveform::SAMPLES;
use libfuzzer_sys::fuzz_target;

/// Largest sample magnitude fuzzed (see above).
const MAX_ABS: f64 = 1e100;

fuzz_target!(|data: &[u8]| {
    let Ok(m) = parse(data) else { return };
    if m.rows > 4 || m.require_shape(None, Some(SAMPLES)).is_err() || m.require_finite().is_err() {
        return;
    }
    if m.data.iter().any(|v| v.abs() > MAX_ABS) {
        return;
    }
    let rows: Vec<&[f64]> = (0..m.rows).filter_map(|r| m.row(r)).collect();
    assert_eq!(rows.len(), m.rows);
    let mut cochlea = Cochlea::default();
    let bins = cochlea.config().bins;
    let mut envelopes = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let raw = cochlea.raw_envelope(row);
        for (k, v) in raw.iter().enumerate() {
            assert!(v.is_finite(), "row {r}, bin {k}: raw {v}");
        }
        for (k, v) in raw[..bins].iter().enumerate() {
            let seen = cochlea.observe(*v);
            assert!(
                seen.is_finite() && seen >= 0.0,
                "row {r}, bin {k}: raw {v} → percept {seen}"
            );
        }
        envelopes.push(raw);
    }
    let bits = |e: &[f64]| e.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    // Buffers carry nothing from one recording to the next.
    let last = rows.len() - 1;
    assert_eq!(
        bits(&Cochlea::default().raw_envelope(rows[last])),
        bits(&envelopes[last])
    );
    // The two ears run in lock-step but do not mix.
    let (a, b) = (rows[0], rows[last]);
    let (mut left, mut right) = ([0.0; FULL_BINS], [0.0; FULL_BINS]);
    cochlea.raw_envelope_pair(b, a, &mut left, &mut right);
    assert_eq!(bits(&left), bits(&envelopes[last]));
    assert_eq!(bits(&right), bits(&envelopes[0]));
});
