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
use brooks::{BatchSensor, BinauralEnvelope, Sensor};
use serde::{Deserialize, Serialize};
use smallvec::SmallVec;

/// The most recordings the kernels run at once ([`Cochlea::raw_envelopes`]), and the most
/// one [`BatchSensor`] call takes.
const MOST_AT_ONCE: usize = 4;

/// Recordings per kernel call on this CPU: as many as fill one vector register with both
/// ears of each (64-bit lanes: 4 with AVX-512, 2 with AVX2, 1 with SSE2). A bigger group
/// than that is not faster but slower: on AVX2 a group of four took 69.1 µs per recording
/// against 66.3 µs in groups of two (`cargo bench -p brooks-worlds --bench cochlea`, AMD
/// Zen 2; 5 % slower on a Zen 3), and in groups of two a batch of four training environments
/// stepped in 517 µs instead of 566 µs (`--bench env_step`, means of three alternated runs)
/// and `brooks reproduce --json` took 8 % less time, with the same results.
fn group_for_this_cpu() -> usize {
    (brooks::isa::vector_bits() / 128).clamp(1, MOST_AT_ONCE)
}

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
    /// Recordings per kernel call ([`group_for_this_cpu`]).
    group: usize,
    scratch: BlockScratch,
}

/// Working buffers of one block of `L` signals interleaved (the two ears of one recording or
/// of several): `L` values per sample, or 2·`L` in the gammatone (re and im per signal). A
/// buffer that a filter's feed-forward half reads starts with that filter's history (the
/// last samples of the previous block).
#[derive(Clone, Debug, Default)]
struct BlockScratch {
    /// Band-pass input: 8 history samples, then the block.
    band_pass_in: Vec<f64>,
    /// Feed-forward sums of the band-pass, then of the low-pass.
    feedforward: Vec<f64>,
    /// Gammatone cascade output: 3 history samples, then the block (re and im).
    cascade: Vec<f64>,
    /// Gammatone numerator (re and im).
    numerator: Vec<f64>,
    /// Gammatone output, then compressed: 2 history samples, then the block.
    low_pass_in: Vec<f64>,
}

/// Samples of history each buffer keeps: the band-pass's order, the gammatone numerator's
/// three delays, the low-pass's order.
const BAND_PASS_HISTORY: usize = BANDPASS4_20_80K.b.len() - 1;
const CASCADE_HISTORY: usize = 3;
const LOW_PASS_HISTORY: usize = LOWPASS2_1K.b.len() - 1;

impl BlockScratch {
    /// Sized for `block` samples of `lanes` signals, histories zeroed (the filters' zero
    /// initial state). Allocates only when a call needs more room than any before it.
    fn reset(&mut self, block: usize, lanes: usize) {
        for (buffer, len) in [
            (&mut self.band_pass_in, lanes * (BAND_PASS_HISTORY + block)),
            (&mut self.feedforward, lanes * block),
            (&mut self.cascade, 2 * lanes * (CASCADE_HISTORY + block)),
            (&mut self.numerator, 2 * lanes * block),
            (&mut self.low_pass_in, lanes * (LOW_PASS_HISTORY + block)),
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
            group: group_for_this_cpu(),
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
    /// recurrences run sample by sample, the band-pass's feedback and the gammatone's poles
    /// each in a pass of its own whose state stays in registers. Each value is computed by the
    /// same operations in the same order as the per-sample filters
    /// ([`crate::filters::Iir::step_pair`],
    /// [`Gammatone::step_pair`]), so the result is bit for bit that of whole-signal filtering
    /// stage after stage (tested).
    pub fn raw_envelope_pair(&mut self, left: &[f64], right: &[f64], left_out: &mut [f64], right_out: &mut [f64]) {
        self.raw_envelopes(&[(left, right)], &mut [(left_out, right_out)]);
    }

    /// [`Cochlea::raw_envelope_pair`] of many recordings at once: `recordings[i]` (left and
    /// right) into `outputs[i]`, over the bins that every recording and every output holds
    /// (the shortest), bit for bit what one call per recording gives (tested).
    ///
    /// Several recordings run through the filters together, each ear of each recording in
    /// its own SIMD lane: the recurrences of one recording are chains of dependent FMAs that
    /// leave most of the machine idle, and those of other recordings fill it. Each lane is
    /// computed by the operations of the single recording, in the same order, so the bits
    /// are the same; only the speed depends on the group (4, 2 or 1 at a time, at most as
    /// many as fill a vector register: 2 with AVX2, 4 with AVX-512). A kernel of eight was
    /// slower than two groups of four (`cargo bench -p brooks-worlds --bench cochlea`, before
    /// the recurrences got passes of their own).
    pub fn raw_envelopes(&mut self, recordings: &[(&[f64], &[f64])], outputs: &mut [(&mut [f64], &mut [f64])]) {
        self.raw_envelopes_in_groups(recordings, outputs, self.group);
    }

    /// [`Cochlea::raw_envelopes`] in groups of at most `most` recordings (4, 2 or 1), so that
    /// tests reach every kernel on any CPU.
    fn raw_envelopes_in_groups(
        &mut self,
        recordings: &[(&[f64], &[f64])],
        outputs: &mut [(&mut [f64], &mut [f64])],
        most: usize,
    ) {
        let n = recordings.len().min(outputs.len());
        let wanted = outputs[..n]
            .iter()
            .map(|(l, r)| l.len().min(r.len()))
            .min()
            .unwrap_or(0);
        let shortest = recordings[..n]
            .iter()
            .map(|(l, r)| l.len().min(r.len()))
            .min()
            .unwrap_or(0);
        let bins = self.bins_of(shortest, wanted);
        let mut done = 0;
        while done < n {
            let group = match (n - done).min(most) {
                MOST_AT_ONCE.. => MOST_AT_ONCE,
                2.. => 2,
                _ => 1,
            };
            let (inputs, outs) = (&recordings[done..done + group], &mut outputs[done..done + group]);
            match group {
                4 => self.raw_envelope_group::<8>(inputs, outs, bins, envelope_blocks_4),
                2 => self.raw_envelope_group::<4>(inputs, outs, bins, envelope_blocks_2),
                _ => self.raw_envelope_group::<2>(inputs, outs, bins, envelope_blocks_1),
            }
            done += group;
        }
    }

    /// One group of `L` / 2 recordings through `kernel`, over `bins` bins (which they hold).
    fn raw_envelope_group<const L: usize>(
        &mut self,
        recordings: &[(&[f64], &[f64])],
        outputs: &mut [(&mut [f64], &mut [f64])],
        bins: usize,
        kernel: GroupKernel<L>,
    ) {
        let inputs: [&[f64]; L] = std::array::from_fn(|lane| {
            let (l, r) = recordings[lane / 2];
            if lane % 2 == 0 {
                l
            } else {
                r
            }
        });
        let mut ears = outputs.iter_mut().flat_map(|(l, r)| [&mut l[..], &mut r[..]]);
        let mut outs: [&mut [f64]; L] = std::array::from_fn(|_| ears.next().unwrap_or_default());
        let stages = Stages {
            gammatone: &self.gammatone,
            compressor: &self.compressor,
            block: self.config.block_samples.max(1),
            bins,
        };
        kernel(&stages, &mut self.scratch, &inputs, &mut outs);
    }

    /// The bins the kernels can fill: at most `wanted`, and only whole blocks of the shortest
    /// input and of the filters' tables.
    fn bins_of(&self, shortest: usize, wanted: usize) -> usize {
        let block = self.config.block_samples.max(1);
        wanted
            .min(SAMPLES / block)
            .min(self.gammatone.samples() / block)
            .min(shortest / block)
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

/// The filters of one cochlea, borrowed for the kernels, and the bins to fill (the caller has
/// checked that every input holds them and every output has room).
struct Stages<'a> {
    gammatone: &'a Gammatone,
    compressor: &'a Compressor,
    block: usize,
    bins: usize,
}

/// A kernel over `L` signals: [`envelope_lanes`] compiled per instruction set.
type GroupKernel<const L: usize> = fn(&Stages<'_>, &mut BlockScratch, &[&[f64]; L], &mut [&mut [f64]; L]);

brooks::hot_kernel! {
    /// One recording (both ears), compiled per instruction set.
    fn envelope_blocks_1<'a>(stages: &Stages<'a>, scratch: &mut BlockScratch, inputs: &[&[f64]; 2], outputs: &mut [&mut [f64]; 2]) {
        envelope_lanes::<2, 4, 2, 4>(stages, scratch, inputs, outputs);
    }
}

brooks::hot_kernel! {
    /// Two recordings at once, compiled per instruction set.
    fn envelope_blocks_2<'a>(stages: &Stages<'a>, scratch: &mut BlockScratch, inputs: &[&[f64]; 4], outputs: &mut [&mut [f64]; 4]) {
        envelope_lanes::<4, 8, 4, 8>(stages, scratch, inputs, outputs);
    }
}

brooks::hot_kernel! {
    /// Four recordings at once, compiled per instruction set.
    fn envelope_blocks_4<'a>(stages: &Stages<'a>, scratch: &mut BlockScratch, inputs: &[&[f64]; 8], outputs: &mut [&mut [f64]; 8]) {
        envelope_lanes::<8, 16, 4, 8>(stages, scratch, inputs, outputs);
    }
}

/// The most lane chunks of one recurrence pass: 8 signals in chunks of 4, 16 gammatone lanes
/// in chunks of 8.
const MAX_CHUNKS: usize = 2;

/// The body of the kernels: the raw block means of `L` signals (ears of one or several
/// recordings) over `stages.bins` bins, `G` = 2·`L` gammatone lanes. Always inlined, so that
/// it is compiled for the instruction set of the kernel that calls it.
///
/// The recurrences run in passes over a block, each pass over a chunk of lanes small enough
/// that its state stays in registers: the band-pass's feedback over `W` signals at a time,
/// the gammatone's demodulation and poles over `V` lanes at a time. A state that spills to
/// memory puts a store and a load into every step of its chain, and a pass of one short
/// chain lets the processor run many samples ahead; the lanes of a chunk share each
/// instruction. Every lane still gets the operations of the one-recording filters in their
/// order, so the order of the passes changes no bit.
#[inline(always)]
fn envelope_lanes<const L: usize, const G: usize, const W: usize, const V: usize>(
    stages: &Stages<'_>,
    scratch: &mut BlockScratch,
    inputs: &[&[f64]; L],
    outputs: &mut [&mut [f64]; L],
) {
    // Checked when each kernel is compiled.
    const { assert!(G == 2 * L && L.is_multiple_of(W) && G.is_multiple_of(V) && L / W <= MAX_CHUNKS && G / V <= MAX_CHUNKS) };
    let Stages {
        gammatone,
        compressor,
        block,
        bins,
    } = *stages;
    scratch.reset(block, L);
    // The recurrences' states, per chunk of lanes: past outputs of the two filters, the four
    // pole sections.
    let mut band_pass = [[[0.0; W]; BAND_PASS_HISTORY + 1]; MAX_CHUNKS];
    let mut poles = [[[0.0; V]; 4]; MAX_CHUNKS];
    let mut low_pass = [[0.0; L]; LOW_PASS_HISTORY + 1];
    for b in 0..bins {
        let start = b * block;
        // Band-pass, feed-forward half.
        let input = &mut scratch.band_pass_in[L * BAND_PASS_HISTORY..];
        let blocks: [&[f64]; L] = std::array::from_fn(|lane| inputs[lane].get(start..start + block).unwrap_or(&[]));
        if blocks.iter().all(|x| x.len() == block) {
            for (i, sample) in input.chunks_exact_mut(L).enumerate() {
                for (value, signal) in sample.iter_mut().zip(&blocks) {
                    *value = signal[i];
                }
            }
        }
        BANDPASS4_20_80K.feedforward_interleaved(L, &scratch.band_pass_in, &mut scratch.feedforward);
        keep_history(&mut scratch.band_pass_in, L * BAND_PASS_HISTORY);
        // Band-pass feedback, in place: each sum becomes its output.
        // (Each chunk's state is copied into a local for its pass: kept behind a reference,
        // it stayed in memory.)
        for (chunk, kept) in band_pass.iter_mut().enumerate().take(L / W) {
            let mut state = *kept;
            for sample in scratch.feedforward.chunks_exact_mut(L) {
                let values = &mut sample[chunk * W..chunk * W + W];
                let acc: [f64; W] = std::array::from_fn(|lane| values[lane]);
                values.copy_from_slice(&BANDPASS4_20_80K.feedback_lanes(&mut state, acc));
            }
            *kept = state;
        }
        // The gammatone's demodulation and poles.
        let cascade = &mut scratch.cascade[G * CASCADE_HISTORY..];
        for (chunk, kept) in poles.iter_mut().enumerate().take(G / V) {
            let mut state = *kept;
            let signals = chunk * V / 2;
            for (i, (band_passed, out)) in scratch
                .feedforward
                .chunks_exact(L)
                .zip(cascade.chunks_exact_mut(G))
                .enumerate()
            {
                let demodulated = gammatone.demodulate_lanes::<V>(start + i, &band_passed[signals..]);
                out[chunk * V..chunk * V + V].copy_from_slice(&gammatone.poles_lanes(&mut state, demodulated));
            }
            *kept = state;
        }
        let compressed = &mut scratch.low_pass_in[L * LOW_PASS_HISTORY..];
        gammatone.remodulate_run::<L>(start, &scratch.cascade, &mut scratch.numerator, compressed);
        keep_history(&mut scratch.cascade, G * CASCADE_HISTORY);
        compressor.apply(compressed);
        // Low-pass: feed-forward half across time, feedback and the block mean in order.
        LOWPASS2_1K.feedforward_interleaved(L, &scratch.low_pass_in, &mut scratch.feedforward);
        keep_history(&mut scratch.low_pass_in, L * LOW_PASS_HISTORY);
        let mut sums = [0.0; L];
        for acc in scratch.feedforward.chunks_exact(L) {
            let acc: [f64; L] = std::array::from_fn(|lane| acc[lane]);
            let e = LOWPASS2_1K.feedback_lanes(&mut low_pass, acc);
            for (sum, e) in sums.iter_mut().zip(e) {
                *sum += e;
            }
        }
        for (out, sum) in outputs.iter_mut().zip(sums) {
            if let Some(out) = out.get_mut(b) {
                *out = sum / block as f64;
            }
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

    /// A batch of one ([`BatchSensor::sense_batch`]), so that one code path senses alone and
    /// in batches.
    fn sense(&mut self, stimulus: &BinauralWaveform, percept: &mut BinauralEnvelope) {
        self.sense_batch(&[stimulus], &mut [percept]);
    }
}

/// The cochlea keeps nothing from call to call but its working buffers, so one instance
/// senses for a whole batch of up to four; as many recordings as fill a register share its
/// SIMD lanes ([`Cochlea::raw_envelopes`]).
impl BatchSensor for Cochlea {
    fn batch_width(&self) -> usize {
        MOST_AT_ONCE
    }

    fn sense_batch(&mut self, stimuli: &[&BinauralWaveform], percepts: &mut [&mut BinauralEnvelope]) {
        let bins = self.config.bins.min(FULL_BINS);
        for percept in percepts.iter_mut() {
            percept.left.resize(bins, 0.0);
            percept.right.resize(bins, 0.0);
        }
        for (stimuli, percepts) in stimuli.chunks(MOST_AT_ONCE).zip(percepts.chunks_mut(MOST_AT_ONCE)) {
            // A group fills the bins all of its recordings hold, so a group of recordings
            // of different lengths is sensed one recording at a time.
            let length = |s: &&BinauralWaveform| s.left.len().min(s.right.len());
            if stimuli.iter().any(|s| length(s) != length(&stimuli[0])) {
                for (stimulus, percept) in stimuli.iter().zip(percepts.iter_mut()) {
                    let (l, r) = (&mut percept.left, &mut percept.right);
                    self.raw_envelope_pair(&stimulus.left, &stimulus.right, l, r);
                }
                continue;
            }
            let recordings: SmallVec<[(&[f64], &[f64]); MOST_AT_ONCE]> =
                stimuli.iter().map(|s| (&s.left[..], &s.right[..])).collect();
            let mut outputs: SmallVec<[(&mut [f64], &mut [f64]); MOST_AT_ONCE]> = percepts
                .iter_mut()
                .map(|p| (&mut p.left[..], &mut p.right[..]))
                .collect();
            self.raw_envelopes(&recordings, &mut outputs);
        }
        for percept in percepts.iter_mut() {
            for v in percept.left.iter_mut().chain(percept.right.iter_mut()) {
                *v = self.observe(*v);
            }
        }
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

    #[test]
    fn many_recordings_at_once_give_the_bits_of_one_at_a_time() {
        let mut rng = brooks::SeedTree::new(11).rng();
        let mut cochlea = Cochlea::default();
        // Thirteen recordings: three groups of 4 and one alone; loud, quiet, silent,
        // -0 and impulses, so that no lane could pass for another.
        let recordings: Vec<(Vec<f64>, Vec<f64>)> = (0..13)
            .map(|k| {
                let scale = 10f64.powi(k % 5 - 2);
                let mut left: Vec<f64> = (0..SAMPLES).map(|_| scale * rng.gen_range(-1.0..1.0)).collect();
                let right = if k == 3 {
                    vec![-0.0; SAMPLES]
                } else {
                    (0..SAMPLES).map(|_| rng.gen_range(-1e-2..1e-2)).collect()
                };
                left[(k as usize * 431) % SAMPLES] = 50.0;
                (left, right)
            })
            .collect();
        for n in [1, 2, 3, 5, 8, 13] {
            for bins in [50, FULL_BINS, 7] {
                let mut one_by_one = Vec::new();
                for (left, right) in &recordings[..n] {
                    let (mut l, mut r) = (vec![0.0; bins], vec![0.0; bins]);
                    cochlea.raw_envelope_pair(left, right, &mut l, &mut r);
                    one_by_one.push((bits(&l), bits(&r)));
                }
                let inputs: Vec<(&[f64], &[f64])> = recordings[..n]
                    .iter()
                    .map(|(l, r)| (l.as_slice(), r.as_slice()))
                    .collect();
                // Every kernel, whichever group this CPU runs.
                for most in [1, 2, MOST_AT_ONCE] {
                    let mut buffers = vec![(vec![7.0; bins], vec![7.0; bins]); n];
                    let mut outputs: Vec<(&mut [f64], &mut [f64])> = buffers
                        .iter_mut()
                        .map(|(l, r)| (l.as_mut_slice(), r.as_mut_slice()))
                        .collect();
                    cochlea.raw_envelopes_in_groups(&inputs, &mut outputs, most);
                    let together: Vec<_> = buffers.iter().map(|(l, r)| (bits(l), bits(r))).collect();
                    assert_eq!(together, one_by_one, "{n} recordings in groups of {most}, {bins} bins");
                }
            }
        }
    }

    /// Both ears of each recording of a group, 64 bits a lane, fill one register of the
    /// instruction set the kernels run on (its width and name are tied in `brooks::isa`).
    #[test]
    fn a_group_fills_one_vector_register() {
        let group = Cochlea::default().group;
        assert_eq!(
            group * 2 * 64,
            brooks::isa::vector_bits(),
            "on {}",
            brooks::isa::selected()
        );
    }
}
