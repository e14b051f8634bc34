//! The cochlear model (docs/reference-model.md §2; code E `ears_model.cochlear_model` and
//! `echo_transform_utils.echo2envelope_z`), as a [`Sensor`] so another cochlea can be
//! swapped in.
//!
//! Per ear: band-pass 20–80 kHz (order 4) → gammatone at 40 kHz → half-wave rectifier →
//! x^0.4 → low-pass 1 kHz (order 2) → means over 125-sample blocks (7000 → 56 bins of
//! 0.4167 ms, 0.0708 m) → bins below the quiet threshold 0.75 set to 0 → the first 50 bins
//! divided by glomax = 5.73. Both ears run in lock-step through the same filters.

use crate::compress::Compressor;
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
    compressor: Compressor,
    scratch: BlockScratch,
}

/// Working buffers of one block of both ears, interleaved ([L, R] or [L re, L im, R re, R im]
/// per sample). A buffer that a filter's feed-forward half reads starts with that filter's
/// history (the last samples of the previous block).
#[derive(Clone, Debug, Default)]
struct BlockScratch {
    /// Band-pass input: 8 history samples, then the block (2 values per sample).
    band_pass_in: Vec<f64>,
    /// Feed-forward sums of the band-pass, then of the low-pass (2 per sample).
    feedforward: Vec<f64>,
    /// Gammatone cascade output: 3 history samples, then the block (4 per sample).
    cascade: Vec<f64>,
    /// Gammatone numerator (4 per sample).
    numerator: Vec<f64>,
    /// Gammatone output, then compressed: 2 history samples, then the block (2 per sample).
    low_pass_in: Vec<f64>,
}

/// Samples of history each buffer keeps: the band-pass's order, the gammatone numerator's
/// three delays, the low-pass's order.
const BAND_PASS_HISTORY: usize = BANDPASS4_20_80K.b.len() - 1;
const CASCADE_HISTORY: usize = 3;
const LOW_PASS_HISTORY: usize = LOWPASS2_1K.b.len() - 1;

impl BlockScratch {
    /// Sized for `block` samples, histories zeroed (the filters' zero initial state).
    fn reset(&mut self, block: usize) {
        for (buffer, len) in [
            (&mut self.band_pass_in, 2 * (BAND_PASS_HISTORY + block)),
            (&mut self.feedforward, 2 * block),
            (&mut self.cascade, 4 * (CASCADE_HISTORY + block)),
            (&mut self.numerator, 4 * block),
            (&mut self.low_pass_in, 2 * (LOW_PASS_HISTORY + block)),
        ] {
            buffer.clear();
            buffer.resize(len, 0.0);
        }
    }
}

/// Move the last `values` values of `buffer` to its front: the next block's history.
#[inline(always)]
fn keep_history(buffer: &mut [f64], values: usize) {
    let len = buffer.len();
    buffer.copy_within(len - values.min(len).., 0);
}

impl Cochlea {
    pub fn new(config: CochleaConfig) -> Self {
        let gammatone = Gammatone::new(config.centre_hz, SAMPLE_RATE_HZ, SAMPLES);
        let compressor = Compressor::new(config.exponent);
        Self {
            config,
            gammatone,
            compressor,
            scratch: BlockScratch::default(),
        }
    }

    pub fn config(&self) -> &CochleaConfig {
        &self.config
    }

    /// Samples of a recording the percept depends on: its bins' blocks. Every stage is
    /// causal, so a world may stop synthesising there.
    pub fn samples_read(&self) -> usize {
        self.config.bins.min(FULL_BINS) * self.config.block_samples
    }

    /// Raw block means (before the quiet threshold) of both ears over the first
    /// `left_out.len()` bins. Only the samples those bins cover are processed: the filters
    /// are causal, so later samples cannot change them.
    ///
    /// The stages run block by block (125 samples, so the working set stays in L1), and
    /// every filter is split in two: the parts of it that do not depend on its own past output
    /// (the band-pass's and low-pass's feed-forward sums, the gammatone's demodulation,
    /// numerator and remodulation) run as loops across time, which vectorise; only the
    /// recurrences run sample by sample, the band-pass's feedback and the gammatone's poles in
    /// one loop so that their two dependency chains overlap. Each value is computed by the
    /// same operations in the same order as the per-sample filters
    /// ([`crate::filters::Iir::step_pair`],
    /// [`Gammatone::step_pair`]), so the result is bit for bit that of whole-signal filtering
    /// stage after stage (tested).
    pub fn raw_envelope_pair(&mut self, left: &[f64], right: &[f64], left_out: &mut [f64], right_out: &mut [f64]) {
        let block = self.config.block_samples.max(1);
        let bins = left_out
            .len()
            .min(right_out.len())
            .min(SAMPLES / block)
            .min(self.gammatone.samples() / block)
            .min(left.len() / block)
            .min(right.len() / block);
        let stages = Stages {
            gammatone: &self.gammatone,
            compressor: &self.compressor,
            block,
        };
        envelope_blocks(
            &stages,
            &mut self.scratch,
            left,
            right,
            &mut left_out[..bins],
            &mut right_out[..bins],
        );
    }

    /// The same envelope computed stage by stage with the per-sample filters: the definition
    /// that [`Cochlea::raw_envelope_pair`] must equal bit for bit.
    #[cfg(test)]
    fn raw_envelope_pair_per_sample(&self, left: &[f64], right: &[f64], left_out: &mut [f64], right_out: &mut [f64]) {
        use crate::filters::PairState;
        use crate::gammatone::GammatoneState;
        let block = self.config.block_samples.max(1);
        let bins = left_out
            .len()
            .min(right_out.len())
            .min(left.len() / block)
            .min(right.len() / block);
        let (mut bp, mut gt, mut lp) = (
            PairState::<9>::default(),
            GammatoneState::default(),
            PairState::<3>::default(),
        );
        for b in 0..bins {
            let (mut sum_l, mut sum_r) = (0.0, 0.0);
            for i in b * block..(b + 1) * block {
                let x = BANDPASS4_20_80K.step_pair(&mut bp, [left[i], right[i]]);
                let g = self.gammatone.step_pair(&mut gt, x, i);
                let c = [self.compressor.compress(g[0]), self.compressor.compress(g[1])];
                let e = LOWPASS2_1K.step_pair(&mut lp, c);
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

/// The filters of one cochlea, borrowed for [`envelope_blocks`].
struct Stages<'a> {
    gammatone: &'a Gammatone,
    compressor: &'a Compressor,
    block: usize,
}

brooks::hot_kernel! {
    /// The body of [`Cochlea::raw_envelope_pair`] over `left_out.len()` bins (the caller has
    /// checked that the inputs hold them), compiled per instruction set.
    fn envelope_blocks<'a>(
        stages: &Stages<'a>,
        scratch: &mut BlockScratch,
        left: &[f64],
        right: &[f64],
        left_out: &mut [f64],
        right_out: &mut [f64],
    ) {
        let Stages {
            gammatone,
            compressor,
            block,
        } = *stages;
        scratch.reset(block);
        // The recurrences' states: past outputs of the two filters, the four pole sections.
        let mut band_pass = [[0.0; 2]; BAND_PASS_HISTORY + 1];
        let mut poles = [[0.0; 4]; 4];
        let mut low_pass = [[0.0; 2]; LOW_PASS_HISTORY + 1];
        for (b, (out_l, out_r)) in left_out.iter_mut().zip(right_out.iter_mut()).enumerate() {
            let start = b * block;
            let span = start..start + block;
            // Band-pass, feed-forward half.
            let input = &mut scratch.band_pass_in[2 * BAND_PASS_HISTORY..];
            for ((pair, l), r) in input.chunks_exact_mut(2).zip(&left[span.clone()]).zip(&right[span]) {
                pair.copy_from_slice(&[*l, *r]);
            }
            BANDPASS4_20_80K.feedforward_interleaved(&scratch.band_pass_in, &mut scratch.feedforward);
            keep_history(&mut scratch.band_pass_in, 2 * BAND_PASS_HISTORY);
            // Band-pass feedback and the gammatone's poles, sample by sample.
            let cascade = &mut scratch.cascade[4 * CASCADE_HISTORY..];
            for (i, (acc, out)) in scratch
                .feedforward
                .chunks_exact(2)
                .zip(cascade.chunks_exact_mut(4))
                .enumerate()
            {
                let y = BANDPASS4_20_80K.feedback_pair(&mut band_pass, [acc[0], acc[1]]);
                let demodulated = gammatone.demodulate_at(start + i, y);
                out.copy_from_slice(&gammatone.poles(&mut poles, demodulated));
            }
            let compressed = &mut scratch.low_pass_in[2 * LOW_PASS_HISTORY..];
            gammatone.remodulate_run(start, &scratch.cascade, &mut scratch.numerator, compressed);
            keep_history(&mut scratch.cascade, 4 * CASCADE_HISTORY);
            compressor.apply(compressed);
            // Low-pass: feed-forward half across time, feedback and the block mean in order.
            LOWPASS2_1K.feedforward_interleaved(&scratch.low_pass_in, &mut scratch.feedforward);
            keep_history(&mut scratch.low_pass_in, 2 * LOW_PASS_HISTORY);
            let (mut sum_l, mut sum_r) = (0.0, 0.0);
            for acc in scratch.feedforward.chunks_exact(2) {
                let e = LOWPASS2_1K.feedback_pair(&mut low_pass, [acc[0], acc[1]]);
                sum_l += e[0];
                sum_r += e[1];
            }
            *out_l = sum_l / block as f64;
            *out_r = sum_r / block as f64;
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    /// Bit patterns, so that a difference in the sign of a zero counts.
    fn bits(x: &[f64]) -> Vec<u64> {
        x.iter().map(|v| v.to_bits()).collect()
    }

    #[test]
    fn the_block_form_equals_the_per_sample_filters_bit_for_bit() {
        let mut rng = brooks::SeedTree::new(3).rng();
        let mut cochlea = Cochlea::default();
        let tone =
            |n: usize, f: f64| (0..n).map(move |i| (2.0 * std::f64::consts::PI * f * i as f64 / SAMPLE_RATE_HZ).sin());
        let signals: Vec<(Vec<f64>, Vec<f64>)> = vec![
            (vec![0.0; SAMPLES], vec![-0.0; SAMPLES]),
            (
                (0..SAMPLES).map(|_| rng.gen_range(-3.0..3.0)).collect(),
                (0..SAMPLES).map(|_| rng.gen_range(-1e-3..1e-3)).collect(),
            ),
            (
                tone(SAMPLES, 40_000.0).map(|v| 5.0 * v).collect(),
                tone(SAMPLES, 25_000.0).collect(),
            ),
            // An impulse in the middle of a block, a step, and a length that is not whole blocks.
            (
                (0..6300).map(|i| if i == 3062 { 40.0 } else { 0.0 }).collect(),
                (0..6300).map(|i| if i >= 1000 { -2.0 } else { 0.0 }).collect(),
            ),
        ];
        for (left, right) in &signals {
            for bins in [FULL_BINS, 50, 1] {
                let (mut a_l, mut a_r) = (vec![0.0; bins], vec![0.0; bins]);
                let (mut b_l, mut b_r) = (vec![0.0; bins], vec![0.0; bins]);
                cochlea.raw_envelope_pair(left, right, &mut a_l, &mut a_r);
                cochlea.raw_envelope_pair_per_sample(left, right, &mut b_l, &mut b_r);
                assert_eq!(bits(&a_l), bits(&b_l));
                assert_eq!(bits(&a_r), bits(&b_r));
            }
        }
        // Ears swapped: each ear's lanes are independent.
        let (left, right) = &signals[2];
        let (mut a_l, mut a_r, mut b_l, mut b_r) = ([0.0; 50], [0.0; 50], [0.0; 50], [0.0; 50]);
        cochlea.raw_envelope_pair(left, right, &mut a_l, &mut a_r);
        cochlea.raw_envelope_pair(right, left, &mut b_l, &mut b_r);
        assert_eq!(bits(&a_l), bits(&b_r));
        assert_eq!(bits(&a_r), bits(&b_l));
    }
}
