//! The cochlear model (REFERENCE_MODEL §2; code E `ears_model.cochlear_model` and
//! `echo_transform_utils.echo2envelope_z`), as a [`Sensor`] so another cochlea can be
//! swapped in.
//!
//! Per ear: band-pass 20–80 kHz (order 4) → gammatone at 40 kHz → half-wave rectifier →
//! x^0.4 → low-pass 1 kHz (order 2) → means over 125-sample blocks (7000 → 56 bins of
//! 0.4167 ms, 0.0708 m) → bins below the quiet threshold 0.75 set to 0 → the first 50 bins
//! divided by glomax = 5.73. Both ears run in lock-step through the same filters.

use crate::compress::Compressor;
use crate::filters::{PairState, BANDPASS4_20_80K, LOWPASS2_1K};
use crate::gammatone::{Gammatone, GammatoneState};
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
    compressor: Compressor,
    /// One block of gammatone output, both ears (left block, then right block).
    scratch: Vec<f64>,
}

impl Cochlea {
    pub fn new(config: CochleaConfig) -> Self {
        let gammatone = Gammatone::new(config.centre_hz, SAMPLE_RATE_HZ, SAMPLES);
        let scratch = vec![0.0; 2 * config.block_samples.max(1)];
        let compressor = Compressor::new(config.exponent);
        Self {
            config,
            gammatone,
            compressor,
            scratch,
        }
    }

    pub fn config(&self) -> &CochleaConfig {
        &self.config
    }

    /// Raw block means (before the quiet threshold) of both ears over the first
    /// `left_out.len()` bins. Only the samples those bins cover are processed: the filters
    /// are causal, so later samples cannot change them.
    ///
    /// The stages run block by block (125 samples, so the working set stays in L1): band-pass,
    /// gammatone, compression, then the low-pass and the block mean. Filter states carry over from
    /// block to block, so the result is that of whole-signal filtering.
    pub fn raw_envelope_pair(&mut self, left: &[f64], right: &[f64], left_out: &mut [f64], right_out: &mut [f64]) {
        let block = self.config.block_samples.max(1);
        let bins = left_out
            .len()
            .min(right_out.len())
            .min(SAMPLES / block)
            .min(left.len() / block)
            .min(right.len() / block);
        let mut bp = PairState::<9>::default();
        let mut gt = GammatoneState::default();
        let mut lp = PairState::<3>::default();
        let scratch = &mut self.scratch;
        scratch.resize(2 * block, 0.0);
        for b in 0..bins {
            let span = b * block..(b + 1) * block;
            let (gl, gr) = scratch.split_at_mut(block);
            for ((x_l, x_r), (o_l, o_r)) in left[span.clone()]
                .iter()
                .zip(&right[span.clone()])
                .zip(gl.iter_mut().zip(gr.iter_mut()))
            {
                [*o_l, *o_r] = BANDPASS4_20_80K.step_pair(&mut bp, [*x_l, *x_r]);
            }
            for (i, (o_l, o_r)) in span.zip(gl.iter_mut().zip(gr.iter_mut())) {
                [*o_l, *o_r] = self.gammatone.step_pair(&mut gt, [*o_l, *o_r], i);
            }
            self.compressor.apply(scratch);
            let (gl, gr) = scratch.split_at(block);
            let (mut sum_l, mut sum_r) = (0.0, 0.0);
            for (g_l, g_r) in gl.iter().zip(gr) {
                let e = LOWPASS2_1K.step_pair(&mut lp, [*g_l, *g_r]);
                sum_l += e[0];
                sum_r += e[1];
            }
            left_out[b] = sum_l / block as f64;
            right_out[b] = sum_r / block as f64;
        }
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
