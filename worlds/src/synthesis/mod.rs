//! Echo synthesis per call (docs/reference-model.md §1.3–§1.5, code E `get_total_echo`): the
//! binaural recording the bat would make at a pose, built from a bank's reference echoes.
//!
//! For each object in view ([`view`]): its class's rule
//! ([`EchoWindows`](crate::classes::EchoWindows)) picks the reference distance just below it;
//! interpolate linearly between the two integer azimuths around it, and for each: cut the
//! class's windows from a random repeat with a random background repeat subtracted and move
//! them to the object's distance ([`shift`]; the pole's second packet is one of its windows). Sum all objects, add the artificial background (the first 582
//! samples of a measured background — the emission — then Gaussian noise), and band-pass
//! 20–80 kHz. With nothing in view the output is a measured background recording as is.

pub mod shift;
pub mod view;
pub mod windows;

use crate::classes::Piece;
use crate::echo_bank::{BankError, CachedCell, CellId, Ear, EchoBank};
use crate::filters::band_pass2_both_ears;
use crate::noise::GaussianNoise;
use crate::waveform::{BinauralWaveform, SAMPLES};
use brooks::{Pose, Rng};
use rand::{Rng as _, RngCore as _};
use serde::{Deserialize, Serialize};
use std::sync::Arc;
pub use view::{InView, Object, ViewConfig};

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    pub view: ViewConfig,
    /// Samples of the measured background kept at the start of the artificial one (582:
    /// ranges ≤ 0.33 m, the emission).
    pub emission_samples: usize,
    /// Mean and sd of the artificial background's noise (0.00049, 0.57307; code E).
    pub noise_mean: f64,
    pub noise_sd: f64,
    /// Samples synthesised (7000). A world whose sensor reads fewer (the cochlea's 50 bins
    /// read 6250) may stop there: every later stage is causal, so the percept is the same.
    pub samples: usize,
}

impl Default for SynthConfig {
    fn default() -> Self {
        Self {
            view: ViewConfig::default(),
            emission_samples: 582,
            noise_mean: 0.00049,
            noise_sd: 0.57307,
            samples: SAMPLES,
        }
    }
}

/// The synthesiser, with its scratch list of objects in view.
pub struct EchoSynth {
    bank: Arc<EchoBank>,
    config: SynthConfig,
    in_view: Vec<InView>,
    /// Per-sample gains of the window being pasted.
    spreading: shift::SpreadingGains,
    /// The pieces of the object being pasted.
    pieces: Vec<Piece>,
    noise: GaussianNoise,
}

impl EchoSynth {
    pub fn new(bank: Arc<EchoBank>, config: SynthConfig) -> Self {
        Self {
            bank,
            config,
            in_view: Vec::with_capacity(64),
            spreading: shift::SpreadingGains::default(),
            pieces: Vec::with_capacity(4),
            noise: GaussianNoise::default(),
        }
    }

    pub fn bank(&self) -> &Arc<EchoBank> {
        &self.bank
    }

    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// The objects heard at the last [`EchoSynth::synthesize`] (none after
    /// [`EchoSynth::forget_view`]).
    pub fn in_view(&self) -> &[InView] {
        &self.in_view
    }

    /// Forget what the last call heard: for an observation made without synthesis (the zero
    /// first observation of an episode), which hears nothing.
    pub fn forget_view(&mut self) {
        self.in_view.clear();
    }

    /// The recording at `pose`.
    pub fn synthesize(
        &mut self,
        pose: &Pose,
        objects: &[Object],
        rng: &mut Rng,
        out: &mut BinauralWaveform,
    ) -> Result<(), BankError> {
        self.config.view.in_view(pose, objects, &mut self.in_view);
        let n = self.config.samples.min(SAMPLES);
        if self.in_view.is_empty() {
            return self.measured_background(rng, out);
        }
        out.left[..n]
            .iter_mut()
            .chain(out.right[..n].iter_mut())
            .for_each(|v| *v = 0.0);
        for seen in &self.in_view {
            Self::add_object(&self.bank, &mut self.spreading, &mut self.pieces, seen, rng, out)?;
        }
        self.add_artificial_background(rng, out)?;
        band_pass2_both_ears(&mut out.left[..n], &mut out.right[..n]);
        Ok(())
    }

    /// The artificial background alone (no band-pass): what the reference code subtracts in
    /// its cues (docs/reference-model.md §3), drawn at each reset.
    pub fn artificial_background(&mut self, rng: &mut Rng, out: &mut BinauralWaveform) -> Result<(), BankError> {
        out.clear();
        self.add_artificial_background(rng, out)
    }

    fn measured_background(&self, rng: &mut Rng, out: &mut BinauralWaveform) -> Result<(), BankError> {
        let bg = self.bank.cell(CellId::background(0))?;
        let row = rng.gen_range(0..bg.rows.max(1));
        for (ear, dst) in [(Ear::Left, &mut out.left), (Ear::Right, &mut out.right)] {
            let src = bg.row(ear, row);
            for (d, s) in dst.iter_mut().zip(src) {
                *d = *s as f64;
            }
        }
        Ok(())
    }

    fn add_artificial_background(&mut self, rng: &mut Rng, out: &mut BinauralWaveform) -> Result<(), BankError> {
        let bg = self.bank.cell(CellId::background(0))?;
        let row = rng.gen_range(0..bg.rows.max(1));
        let n = self.config.samples.min(SAMPLES);
        let e = self.config.emission_samples.min(n);
        let (mu, sd) = (self.config.noise_mean, self.config.noise_sd);
        for (ear, dst) in [(Ear::Left, &mut out.left), (Ear::Right, &mut out.right)] {
            let src = bg.row(ear, row);
            for (d, s) in dst[..e].iter_mut().zip(src) {
                *d += *s as f64;
            }
            // Independent per ear: each ear's block gets its own key from the call's stream.
            self.noise.add(rng.next_u64(), mu, sd, &mut dst[e..n]);
        }
        Ok(())
    }

    /// One object: the two azimuth neighbours around it, weighted linearly (§1.4), at the
    /// class's recorded aspect nearest to the object's. Both neighbours share the reference
    /// distance, hence the windows, the moves and the per-sample gains, which are computed
    /// once and applied to both neighbours and ears in one pass.
    fn add_object<'a>(
        bank: &'a EchoBank,
        spreading: &mut shift::SpreadingGains,
        pieces: &mut Vec<Piece>,
        seen: &InView,
        rng: &mut Rng,
        out: &mut BinauralWaveform,
    ) -> Result<(), BankError> {
        let (r, azimuth_deg) = (seen.distance_m, seen.azimuth_deg);
        let class = bank.classes().class(seen.class);
        let aspect_deg = if class.is_oriented() {
            class.nearest_aspect(seen.aspect_deg)
        } else {
            0
        };
        let sign = if azimuth_deg < 0.0 { -1.0 } else { 1.0 };
        let magnitude = azimuth_deg.abs();
        let frac = magnitude - magnitude.floor();
        let r_ref = class.windows.reference_distance(r);
        let mut refs: [Option<Reference<'a>>; 2] = [None, None];
        for (slot, (az, weight)) in refs
            .iter_mut()
            .zip([(magnitude.floor(), 1.0 - frac), (magnitude.ceil(), frac)])
        {
            // An integer azimuth needs only one reference (the other's weight is 0).
            if weight == 0.0 {
                continue;
            }
            let azimuth = (sign * az) as i32;
            let cell = bank.cell(CellId {
                class: seen.class,
                distance_m: r_ref,
                azimuth_deg: azimuth,
                aspect_deg,
            })?;
            let background = bank.cell(CellId::background(azimuth))?;
            let row = rng.gen_range(0..cell.rows.max(1));
            let bg_row = rng.gen_range(0..background.rows.max(1));
            *slot = Some(Reference {
                cell,
                background,
                row,
                bg_row,
                weight,
            });
        }
        class.windows.pieces(r_ref, r, pieces);
        for &Piece { from, len, placement } in pieces.iter() {
            // A class's windows are a user's: a piece placed past the end is silent.
            if placement.to >= out.left.len() {
                continue;
            }
            let n = len.min(out.left.len() - placement.to);
            let gains = spreading.fill(placement, n);
            for (ear, dst) in [(Ear::Left, &mut out.left), (Ear::Right, &mut out.right)] {
                let dst = &mut dst[placement.to..placement.to + n];
                let snippet = |reference: &Reference<'a>| reference.snippet(ear, from, n);
                match &refs {
                    [Some(first), Some(second)] => paste_both(dst, gains, snippet(first), snippet(second)),
                    _ => {
                        for reference in refs.iter().flatten() {
                            paste_one(dst, gains, snippet(reference));
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

impl<'a> Reference<'a> {
    /// The `n`-sample window of `ear` starting at sample `from`: the echo, the background
    /// (same window), and the weight; shorter where a recording ends first.
    fn snippet(&self, ear: Ear, from: usize, n: usize) -> Snippet<'a> {
        let echo = self.cell.row(ear, self.row);
        let back = self.background.row(ear, self.bg_row);
        // Clamped, so that a window starting past a recording's end is empty, not a panic.
        let lo = from.saturating_sub(self.cell.start).min(echo.len());
        let from = from.min(back.len());
        let m = n.min(echo.len() - lo).min(back.len() - from);
        (&echo[lo..lo + m], &back[from..from + m], self.weight)
    }
}

/// A window of one reference, as pasted: the echo, the background (same window), and the
/// interpolation weight.
type Snippet<'a> = (&'a [f32], &'a [f32], f64);

/// dst += w·g·(echo − back), sample by sample, over the shortest of the slices.
#[inline(always)]
fn add_weighted_difference(dst: &mut [f64], gains: &[f64], (echo, back, w): Snippet<'_>) {
    for (((d, g), e), b) in dst.iter_mut().zip(gains).zip(echo).zip(back) {
        *d += w * g * (*e as f64 - *b as f64);
    }
}

brooks::hot_kernel! {
    /// One reference pasted ([`add_weighted_difference`]), compiled per instruction set.
    fn paste_one<'a>(dst: &mut [f64], gains: &[f64], snippet: Snippet<'a>) {
        add_weighted_difference(dst, gains, snippet);
    }
}

brooks::hot_kernel! {
    /// Both azimuth neighbours of an object in one pass: per sample the first's term is
    /// added, then the second's, the order of two passes, so the same bits; then the tail of
    /// the longer one. Compiled per instruction set.
    fn paste_both<'a>(dst: &mut [f64], gains: &[f64], a: Snippet<'a>, b: Snippet<'a>) {
        let both = a.0.len().min(b.0.len());
        for (((((d, g), e1), b1), e2), b2) in dst
            .iter_mut()
            .zip(gains.iter())
            .zip(&a.0[..both])
            .zip(&a.1[..both])
            .zip(&b.0[..both])
            .zip(&b.1[..both])
        {
            *d += a.2 * g * (*e1 as f64 - *b1 as f64);
            *d += b.2 * g * (*e2 as f64 - *b2 as f64);
        }
        // Slices no longer than `dst` and `gains` (`Reference::snippet`), so `both` is in
        // range of all four.
        for (echo, back, w) in [a, b] {
            add_weighted_difference(&mut dst[both..], &gains[both..], (&echo[both..], &back[both..], w));
        }
    }
}

/// One azimuth neighbour of an object: its reference cell, a background cell, the repeats
/// drawn from them, and its interpolation weight.
struct Reference<'a> {
    cell: &'a CachedCell,
    background: &'a CachedCell,
    row: usize,
    bg_row: usize,
    weight: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filters::BANDPASS2_20_80K;

    /// The pastes and the band-pass run on the instruction set chosen at run time; this test
    /// binary is built for the portable baseline, so the loops here are the portable
    /// arithmetic.
    #[test]
    fn the_dispatched_kernels_equal_the_portable_loops_bit_for_bit() {
        let wave = |n: usize, k: usize| -> Vec<f32> { (0..n).map(|i| (((i * k) % 97) as f32 - 48.0) * 0.3).collect() };
        let (e1, b1, e2, b2) = (wave(700, 13), wave(700, 7), wave(650, 29), wave(650, 3));
        let gains: Vec<f64> = (0..700).map(|i| 0.5 + (i % 11) as f64 * 0.01).collect();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut dispatched = vec![0.25; 700];
        paste_both(&mut dispatched, &gains, (&e1, &b1, 0.3), (&e2, &b2, 0.7));
        paste_one(&mut dispatched, &gains, (&e2, &b1, 0.9));
        let mut portable = vec![0.25; 700];
        for (i, d) in portable.iter_mut().enumerate() {
            *d += 0.3 * gains[i] * (e1[i] as f64 - b1[i] as f64);
            if i < 650 {
                *d += 0.7 * gains[i] * (e2[i] as f64 - b2[i] as f64);
            }
        }
        for (i, d) in portable.iter_mut().enumerate().take(650) {
            *d += 0.9 * gains[i] * (e2[i] as f64 - b1[i] as f64);
        }
        assert_eq!(bits(&dispatched), bits(&portable));
        let (mut l, mut r): (Vec<f64>, Vec<f64>) = (
            e1.iter().map(|v| *v as f64).collect(),
            b1.iter().map(|v| *v as f64).collect(),
        );
        let (mut l2, mut r2) = (l.clone(), r.clone());
        band_pass2_both_ears(&mut l, &mut r);
        BANDPASS2_20_80K.filter_pair(&mut l2, &mut r2);
        assert_eq!((bits(&l), bits(&r)), (bits(&l2), bits(&r2)));
    }
}
