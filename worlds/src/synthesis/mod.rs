//! Echo synthesis per call (REFERENCE_MODEL §1.3–§1.5, code E `get_total_echo`): the
//! binaural recording the bat would make at a pose, built from a bank's reference echoes.
//!
//! For each object in view ([`view`]): pick the reference distance just below it
//! ([`windows::reference_distance`]), interpolate linearly between the two integer azimuths
//! around it, and for each: cut the class's window from a random repeat with a random
//! background repeat subtracted, move it to the object's distance ([`shift`]), and for a pole
//! add its second packet. Sum all objects, add the artificial background (the first 582
//! samples of a measured background — the emission — then Gaussian noise), and band-pass
//! 20–80 kHz. With nothing in view the output is a measured background recording as is.

pub mod shift;
pub mod view;
pub mod windows;

use crate::echo_bank::{BankError, CellId, Ear, EchoBank, EchoClass};
use crate::filters::BANDPASS2_20_80K;
use crate::waveform::{sample_at_range, BinauralWaveform, SAMPLES};
use brooks::{Pose, Rng};
use rand::Rng as _;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use shift::{paste_difference, Placement};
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
}

/// A pole's second packet arrives 1.134·e^(−2.532·r) + 0.14 m after the main one (code E).
fn reverb_delay_m(r: f64) -> f64 {
    1.134 * (-2.532 * r).exp() + 0.14
}

impl EchoSynth {
    pub fn new(bank: Arc<EchoBank>, config: SynthConfig) -> Self {
        Self {
            bank,
            config,
            in_view: Vec::with_capacity(64),
        }
    }

    pub fn bank(&self) -> &Arc<EchoBank> {
        &self.bank
    }

    pub fn config(&self) -> &SynthConfig {
        &self.config
    }

    /// The objects heard at the last [`EchoSynth::synthesize`].
    pub fn in_view(&self) -> &[InView] {
        &self.in_view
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
        out.clear();
        for k in 0..self.in_view.len() {
            let seen = self.in_view[k];
            self.add_object(seen.class, seen.distance_m, seen.azimuth_deg, rng, out)?;
        }
        self.add_artificial_background(rng, out)?;
        BANDPASS2_20_80K.filter_pair(&mut out.left[..n], &mut out.right[..n]);
        Ok(())
    }

    /// The artificial background alone (no band-pass): what the reference code subtracts in
    /// its cues (REFERENCE_MODEL §3), drawn at each reset.
    pub fn artificial_background(&self, rng: &mut Rng, out: &mut BinauralWaveform) -> Result<(), BankError> {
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

    fn add_artificial_background(&self, rng: &mut Rng, out: &mut BinauralWaveform) -> Result<(), BankError> {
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
            for d in dst[e..n].iter_mut() {
                let z: f64 = StandardNormal.sample(rng);
                *d += mu + sd * z;
            }
        }
        Ok(())
    }

    /// One object: the two azimuth neighbours, weighted (§1.4).
    fn add_object(
        &self,
        class: EchoClass,
        r: f64,
        azimuth_deg: f64,
        rng: &mut Rng,
        out: &mut BinauralWaveform,
    ) -> Result<(), BankError> {
        let sign = if azimuth_deg < 0.0 { -1.0 } else { 1.0 };
        let magnitude = azimuth_deg.abs();
        let (floor, ceil) = (magnitude.floor(), magnitude.ceil());
        let frac = magnitude - floor;
        self.add_reference(class, r, (sign * floor) as i32, 1.0 - frac, rng, out)?;
        if frac > 0.0 {
            self.add_reference(class, r, (sign * ceil) as i32, frac, rng, out)?;
        }
        Ok(())
    }

    /// One reference echo (a random repeat, minus a random background) moved to `r`.
    fn add_reference(
        &self,
        class: EchoClass,
        r: f64,
        azimuth_deg: i32,
        weight: f64,
        rng: &mut Rng,
        out: &mut BinauralWaveform,
    ) -> Result<(), BankError> {
        let r_ref = windows::reference_distance(class, r);
        let cell = self.bank.cell(CellId {
            class,
            distance_m: r_ref,
            azimuth_deg,
        })?;
        let bg = self.bank.cell(CellId::background(azimuth_deg))?;
        let row = rng.gen_range(0..cell.rows.max(1));
        let bg_row = rng.gen_range(0..bg.rows.max(1));
        // Cut [from, from + len) of both recordings and paste it by `placement`.
        let mut paste = |from: usize, len: usize, placement: Placement| {
            for (ear, dst) in [(Ear::Left, &mut out.left), (Ear::Right, &mut out.right)] {
                let echo = cell.row(ear, row);
                let back = bg.row(ear, bg_row);
                let lo = from.saturating_sub(cell.start);
                let hi = (lo + len).min(echo.len());
                if lo >= hi || from + (hi - lo) > back.len() {
                    continue;
                }
                paste_difference(&echo[lo..hi], &back[from..from + (hi - lo)], placement, dst);
            }
        };
        let window_len = |w: windows::Window| {
            let (s, e) = w.samples();
            (s, e.saturating_sub(s))
        };
        match class {
            EchoClass::Background => {}
            EchoClass::Plant => {
                if let Some(w) = windows::plant(r_ref) {
                    let (s, len) = window_len(w);
                    let p = Placement::shift(w.start_m, r_ref, r, weight);
                    paste(s, len, p);
                }
            }
            EchoClass::Pole => {
                let Some(main) = windows::pole_main(r_ref) else {
                    return Ok(());
                };
                let (s, len) = window_len(main);
                let p = Placement::shift(main.start_m, r_ref, r, weight);
                paste(s, len, p);
                if r < 2.5 {
                    if (0.5..1.0).contains(&r) {
                        // The second packet of the next reference (0.75 or 1 m), cut from this
                        // recording, with a scalar gain and its own timing.
                        let r2 = if r < 0.75 { 0.75 } else { 1.0 };
                        if let (Some(rev), Some(main2)) = (windows::pole_reverb(r2), windows::pole_main(r2)) {
                            let (s, len) = window_len(rev);
                            let to = sample_at_range(main2.start_m + (r - r2) + reverb_delay_m(r));
                            let p = Placement {
                                from: s,
                                to,
                                gain: weight * (1.2 * (r - r2) + 0.7),
                                spreading: false,
                            };
                            paste(s, len, p);
                        }
                    } else if let Some(rev) = windows::pole_reverb(r_ref) {
                        let (s, len) = window_len(rev);
                        let to = sample_at_range(main.start_m + (r - r_ref) + reverb_delay_m(r));
                        let p = if r >= 1.0 {
                            Placement {
                                from: s,
                                to,
                                gain: weight * shift::absorption(r - r_ref),
                                spreading: true,
                            }
                        } else {
                            Placement {
                                from: s,
                                to,
                                gain: weight,
                                spreading: false,
                            }
                        };
                        paste(s, len, p);
                    }
                }
            }
        }
        Ok(())
    }
}
