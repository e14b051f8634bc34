//! The spectral stage: what the cochlear envelope throws away. The bat's cochlea
//! (`brooks_worlds::cochlea`) keeps one smoothed envelope per ear, and with it the echo's
//! timing and level but not its spectrum. This stage reads the same recording: it finds the
//! first echo in the raw pressure and keeps the power spectrum of its onset window, summed
//! over both ears, in the band of the call.
//!
//! - **Onset**: the first sample past the emission leak whose |pressure| in either ear exceeds
//!   `onset_db` below the leak's own peak. The threshold is relative to the call, so scaling
//!   the recording (a louder call, a gain) moves nothing.
//! - **Window**: `window_samples` from `lead_samples` before the onset, Hann-tapered and
//!   zero-padded to `fft_len` (rustfft).
//! - **Band**: the bins from `band_hz.0` to `band_hz.1`, the call's carrier ± a few kHz.
//!
//! Silence (no leak, or no echo above the threshold) leaves a band of zeros and says so.

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Sample rate of the recordings, Hz.
use brooks_worlds::waveform::SAMPLE_RATE_HZ;

/// The stage's settings.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectralConfig {
    /// The emission leak lies before this sample (0.45 m one way): no echo is looked for in it.
    pub leak_end_sample: usize,
    /// An echo starts where |pressure| first exceeds the leak's peak by this much, dB (< 0):
    /// −40 dB is 8.8 units for the procedural leak, above the room's static clutter (≤ 4)
    /// with its noise (σ 0.62).
    pub onset_db: f64,
    /// Samples of the window before the onset.
    pub lead_samples: usize,
    /// Samples in the window (1.5 ms: the pulse and a flower's second surface, and as little
    /// as may be of the floor's copy of the echo, which follows 0.1–0.4 m later).
    pub window_samples: usize,
    /// FFT length (zero-padded), a power of two ≥ `window_samples`.
    pub fft_len: usize,
    /// The band kept, Hz.
    pub band_hz: (f64, f64),
}

impl Default for SpectralConfig {
    fn default() -> Self {
        Self {
            leak_end_sample: 794,
            onset_db: -40.0,
            lead_samples: 16,
            window_samples: 448,
            fft_len: 1024,
            band_hz: (37_000.0, 43_500.0),
        }
    }
}

impl SpectralConfig {
    /// The FFT bins of the band, `[first, end)`.
    pub fn band_bins(&self) -> (usize, usize) {
        let hz_per_bin = SAMPLE_RATE_HZ / self.fft_len as f64;
        let first = (self.band_hz.0 / hz_per_bin).ceil().max(0.0) as usize;
        let end = ((self.band_hz.1 / hz_per_bin).floor() as usize + 1).min(self.fft_len / 2);
        (first, end.max(first))
    }

    /// The frequency of band bin `i`, Hz.
    pub fn frequency_hz(&self, i: usize) -> f64 {
        (self.band_bins().0 + i) as f64 * SAMPLE_RATE_HZ / self.fft_len as f64
    }
}

/// The spectrum of one call's first echo.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OnsetSpectrum {
    /// The sample the echo starts at (`None`: nothing heard past the leak).
    pub onset_sample: Option<usize>,
    /// Power per band bin, summed over both ears, recordings' units squared.
    pub power: Vec<f64>,
}

impl OnsetSpectrum {
    pub fn is_silent(&self) -> bool {
        self.onset_sample.is_none()
    }
}

/// The stage: its plan and buffers, reused every call (nothing is allocated per step).
#[derive(Clone)]
pub struct SpectralStage {
    config: SpectralConfig,
    fft: Arc<dyn Fft<f64>>,
    taper: Vec<f64>,
    buffer: Vec<Complex<f64>>,
    scratch: Vec<Complex<f64>>,
}

impl std::fmt::Debug for SpectralStage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectralStage").field("config", &self.config).finish()
    }
}

impl Default for SpectralStage {
    fn default() -> Self {
        Self::new(SpectralConfig::default())
    }
}

impl SpectralStage {
    pub fn new(config: SpectralConfig) -> Self {
        let fft_len = config.fft_len.max(config.window_samples).next_power_of_two().max(2);
        let config = SpectralConfig { fft_len, ..config };
        let fft = FftPlanner::new().plan_fft_forward(fft_len);
        let n = config.window_samples.max(1);
        let taper = (0..n)
            .map(|i| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * i as f64 / n as f64).cos())
            .collect();
        let scratch = vec![Complex::new(0.0, 0.0); fft.get_inplace_scratch_len()];
        Self {
            config,
            fft,
            taper,
            buffer: vec![Complex::new(0.0, 0.0); fft_len],
            scratch,
        }
    }

    pub fn config(&self) -> &SpectralConfig {
        &self.config
    }

    /// The number of band bins every spectrum has.
    pub fn band_len(&self) -> usize {
        let (a, b) = self.config.band_bins();
        b - a
    }

    /// The first echo's onset in a two-ear recording (see the module's doc).
    pub fn onset(&self, left: &[f64], right: &[f64]) -> Option<usize> {
        let n = left.len().min(right.len());
        let leak_end = self.config.leak_end_sample.min(n);
        let peak = left[..leak_end]
            .iter()
            .chain(&right[..leak_end])
            .filter(|v| v.is_finite())
            .fold(0.0f64, |m, v| m.max(v.abs()));
        if peak <= 0.0 {
            return None;
        }
        let threshold = peak * 10f64.powf(self.config.onset_db / 20.0);
        (leak_end..n).find(|&i| left[i].abs() > threshold || right[i].abs() > threshold)
    }

    /// Fill `out` with the spectrum of the first echo of `left`/`right`.
    pub fn analyse(&mut self, left: &[f64], right: &[f64], out: &mut OnsetSpectrum) {
        let band = self.band_len();
        out.power.clear();
        out.power.resize(band, 0.0);
        out.onset_sample = self.onset(left, right);
        let Some(onset) = out.onset_sample else {
            return;
        };
        let start = onset.saturating_sub(self.config.lead_samples);
        let (first, _) = self.config.band_bins();
        for ear in [left, right] {
            for (i, b) in self.buffer.iter_mut().enumerate() {
                let v = match (self.taper.get(i), ear.get(start + i)) {
                    (Some(w), Some(x)) if x.is_finite() => w * x,
                    _ => 0.0,
                };
                *b = Complex::new(v, 0.0);
            }
            self.fft.process_with_scratch(&mut self.buffer, &mut self.scratch);
            for (p, c) in out.power.iter_mut().zip(&self.buffer[first..]) {
                *p += c.norm_sqr();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(hz: f64, at: usize, len: usize, amplitude: f64) -> Vec<f64> {
        (0..7000)
            .map(|n| {
                let leak = if n < 200 { 880.0 * (n as f64 * 0.8).sin() } else { 0.0 };
                let echo = if (at..at + len).contains(&n) {
                    amplitude * (2.0 * std::f64::consts::PI * hz * n as f64 / SAMPLE_RATE_HZ).sin()
                } else {
                    0.0
                };
                leak + echo
            })
            .collect()
    }

    #[test]
    fn a_tone_peaks_in_its_bin_and_the_onset_is_found() {
        let mut stage = SpectralStage::default();
        let x = tone(40_000.0, 2000, 400, 20.0);
        let mut s = OnsetSpectrum::default();
        stage.analyse(&x, &x, &mut s);
        assert_eq!(s.onset_sample.map(|o| o.abs_diff(2000) <= 2), Some(true), "{s:?}");
        let peak = (0..s.power.len())
            .max_by(|a, b| s.power[*a].total_cmp(&s.power[*b]))
            .unwrap();
        assert!((stage.config().frequency_hz(peak) - 40_000.0).abs() < 300.0);
    }

    #[test]
    fn silence_and_a_leak_alone_are_silent() {
        let mut stage = SpectralStage::default();
        let mut s = OnsetSpectrum::default();
        let zeros = vec![0.0; 7000];
        stage.analyse(&zeros, &zeros, &mut s);
        assert!(s.is_silent() && s.power.iter().all(|p| *p == 0.0));
        let leak = tone(40_000.0, 0, 0, 0.0);
        stage.analyse(&leak, &leak, &mut s);
        assert!(s.is_silent());
        assert_eq!(s.power.len(), stage.band_len());
    }
}
