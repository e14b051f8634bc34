//! The cochlear model (REFERENCE_MODEL §2; code E `ears_model.cochlear_model` and
//! `echo_transform_utils.echo2envelope_z`), as a [`Sensor`] so another cochlea can be
//! swapped in.
//!
//! Per ear: band-pass 20–80 kHz (order 4) → gammatone at 40 kHz → half-wave rectifier →
//! x^0.4 → low-pass 1 kHz (order 2) → means over 125-sample blocks (7000 → 56 bins of
//! 0.4167 ms, 0.0708 m) → bins below the quiet threshold 0.75 set to 0 → the first 50 bins
//! divided by glomax = 5.73. Both ears run in lock-step through the same filters.

use crate::filters::{BANDPASS4_20_80K, LOWPASS2_1K};
use crate::gammatone::Gammatone;
use crate::waveform::{BinauralWaveform, SAMPLES, SAMPLE_RATE_HZ};
use brooks::{BinauralEnvelope, Sensor};
use serde::{Deserialize, Serialize};

/// Bins of a full recording: 7000 / 125.
pub const FULL_BINS: usize = 56;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CochleaConfig {
    /// Gammatone centre frequency, Hz. Faithful 40 kHz (code; the paper says 42 kHz).
    pub centre_hz: f64,
    /// Compression exponent (0.4).
    pub exponent: f64,
    /// Samples per envelope bin (125).
    pub block_samples: usize,
    /// Raw bins below this are set to 0 (0.75).
    pub quiet_threshold: f64,
    /// Divisor of the percept (glomax, 5.73).
    pub normaliser: f64,
    /// Bins in the percept (50 of the 56).
    pub bins: usize,
}

impl Default for CochleaConfig {
    fn default() -> Self {
        Self {
            centre_hz: 40_000.0,
            exponent: 0.4,
            block_samples: 125,
            quiet_threshold: 0.75,
            normaliser: 5.73,
            bins: 50,
        }
    }
}

/// The cochlea, with its working buffers (allocated once).
#[derive(Clone, Debug)]
pub struct Cochlea {
    config: CochleaConfig,
    gammatone: Gammatone,
    input: [Vec<f64>; 2],
    output: [Vec<f64>; 2],
}

impl Cochlea {
    pub fn new(config: CochleaConfig) -> Self {
        let gammatone = Gammatone::new(config.centre_hz, SAMPLE_RATE_HZ, SAMPLES);
        Self {
            config,
            gammatone,
            input: [vec![0.0; SAMPLES], vec![0.0; SAMPLES]],
            output: [vec![0.0; SAMPLES], vec![0.0; SAMPLES]],
        }
    }

    pub fn config(&self) -> &CochleaConfig {
        &self.config
    }

    /// Raw block means (before the quiet threshold) of both ears over the first
    /// `left_out.len()` bins. Only the samples those bins cover are processed: the filters
    /// are causal, so later samples cannot change them.
    pub fn raw_envelope_pair(&mut self, left: &[f64], right: &[f64], left_out: &mut [f64], right_out: &mut [f64]) {
        let block = self.config.block_samples.max(1);
        let bins = left_out.len().min(right_out.len()).min(SAMPLES / block);
        let n = (bins * block).min(left.len()).min(right.len());
        let [in_l, in_r] = &mut self.input;
        in_l[..n].copy_from_slice(&left[..n]);
        in_r[..n].copy_from_slice(&right[..n]);
        BANDPASS4_20_80K.filter_pair(&mut in_l[..n], &mut in_r[..n]);
        let [out_l, out_r] = &mut self.output;
        self.gammatone
            .filter_pair(&in_l[..n], &in_r[..n], &mut out_l[..n], &mut out_r[..n]);
        let e = self.config.exponent;
        for v in out_l[..n].iter_mut().chain(out_r[..n].iter_mut()) {
            *v = compress(*v, e);
        }
        LOWPASS2_1K.filter_pair(&mut out_l[..n], &mut out_r[..n]);
        block_means(&out_l[..n], block, &mut left_out[..bins]);
        block_means(&out_r[..n], block, &mut right_out[..bins]);
    }

    /// Raw block means of one recording over all 56 bins (for inspection tools).
    pub fn raw_envelope(&mut self, signal: &[f64]) -> [f64; FULL_BINS] {
        let (mut a, mut b) = ([0.0; FULL_BINS], [0.0; FULL_BINS]);
        self.raw_envelope_pair(signal, signal, &mut a, &mut b);
        a
    }

    /// The percept value of a raw bin: thresholded, then normalised.
    pub fn observe(&self, raw: f64) -> f64 {
        if raw < self.config.quiet_threshold {
            0.0
        } else {
            raw / self.config.normaliser
        }
    }
}

impl Default for Cochlea {
    fn default() -> Self {
        Self::new(CochleaConfig::default())
    }
}

/// Half-wave rectification, then x^e.
#[inline]
fn compress(x: f64, exponent: f64) -> f64 {
    if x > 0.0 {
        x.powf(exponent)
    } else {
        0.0
    }
}

fn block_means(signal: &[f64], block: usize, out: &mut [f64]) {
    for (o, chunk) in out.iter_mut().zip(signal.chunks_exact(block)) {
        *o = chunk.iter().sum::<f64>() / block as f64;
    }
}

impl Sensor for Cochlea {
    type Stimulus = BinauralWaveform;
    type Percept = BinauralEnvelope;

    fn blank_percept(&self) -> BinauralEnvelope {
        BinauralEnvelope::zeros(self.config.bins)
    }

    fn sense(&mut self, stimulus: &BinauralWaveform, percept: &mut BinauralEnvelope) {
        let bins = self.config.bins.min(FULL_BINS);
        percept.left.resize(bins, 0.0);
        percept.right.resize(bins, 0.0);
        let (mut l, mut r) = (std::mem::take(&mut percept.left), std::mem::take(&mut percept.right));
        self.raw_envelope_pair(&stimulus.left, &stimulus.right, &mut l, &mut r);
        for v in l.iter_mut().chain(r.iter_mut()) {
            *v = self.observe(*v);
        }
        percept.left = l;
        percept.right = r;
    }
}
