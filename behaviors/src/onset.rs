//! The echo-onset cue (docs/reference-model.md §3, code E `strategies.Locomotion.update_state`).
//!
//! Per ear, subtract this episode's background envelope, then take the first bin above the
//! threshold. The earlier of the two ears is the onset; the distance estimate d_e is read
//! from the reference code's 50-value table. With no loud bin, or when the first loud bin is
//! bin 0, the onset is bin 49 (d_e = 3.51 m): numpy's `argmax` of an all-false mask is 0,
//! and the code maps 0 to 49.
//!
//! **Near-range limit.** The emission leak fills the first bins of every recording, and the
//! background subtracted from them masks whatever an echo adds there: an object nearer than
//! about 0.5 m reads as d_e = 0.46 m (bin 6) for any true range from about 0.15 m to 0.5 m,
//! and below about 0.15 m nothing is heard at all (d_e = 3.51 m, as for silence). A loop that
//! must act within centimetres of a target (docking) cannot range it with this cue there:
//! it integrates its own motion from the last reliable reading instead, with the efference
//! copy (`BehaviorContext::executed`). See docs/reference-model.md §3.

use brooks::{BinauralEnvelope, Cue, Rng};
use serde::{Deserialize, Serialize};

/// d_e per onset bin: `floor(100·linspace(0.04, 3.51, 50))/100` (code E), ≈ the bin centres
/// (i + ½)·0.0708 m.
pub const ONSET_DISTANCE_TABLE_M: [f64; 50] = [
    0.04, 0.11, 0.18, 0.25, 0.32, 0.39, 0.46, 0.53, 0.60, 0.67, 0.74, 0.81, 0.88, 0.96, 1.03, 1.10, 1.17, 1.24, 1.31,
    1.38, 1.45, 1.52, 1.59, 1.66, 1.73, 1.81, 1.88, 1.95, 2.02, 2.09, 2.16, 2.23, 2.30, 2.37, 2.44, 2.51, 2.58, 2.66,
    2.73, 2.80, 2.87, 2.94, 3.01, 3.08, 3.15, 3.22, 3.29, 3.36, 3.43, 3.51,
];

/// The cochlear normaliser of the reference code (glomax): observations are raw envelopes
/// divided by 5.73 (docs/reference-model.md §2).
pub const GLOMAX: f64 = 5.73;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OnsetConfig {
    /// A bin is loud when (percept − background) exceeds this, in percept units.
    /// Faithful: 1/5.73, i.e. a raw envelope of 1.0 where the background is silent.
    pub threshold: f64,
    /// Factor applied to the reference percept to obtain the background that is
    /// subtracted. Faithful: 5.73, because the code subtracts the background in RAW units
    /// from the normalised observation (a unit mix, copied on purpose; it masks the
    /// emission bins).
    pub background_scale: f64,
    /// The onset bin reported when no bin is loud (and when bin 0 is the first loud one).
    pub silent_bin: usize,
}

impl Default for OnsetConfig {
    fn default() -> Self {
        Self {
            threshold: 1.0 / GLOMAX,
            background_scale: GLOMAX,
            silent_bin: 49,
        }
    }
}

/// The onset of one step.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Onset {
    pub bin: usize,
    pub distance_m: f64,
}

/// Background-subtracted envelopes ℓ = L − BG_L and ρ = R − BG_R, shared by the onset and
/// IID cues. Fixed-size so that the per-step path allocates nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct Subtracted {
    pub left: [f64; 50],
    pub right: [f64; 50],
}

impl Default for Subtracted {
    fn default() -> Self {
        Self {
            left: [0.0; 50],
            right: [0.0; 50],
        }
    }
}

/// The background of an episode, in the units it is subtracted in.
#[derive(Clone, Debug, PartialEq)]
pub struct Background {
    pub left: [f64; 50],
    pub right: [f64; 50],
}

impl Background {
    pub const SILENT: Self = Self {
        left: [0.0; 50],
        right: [0.0; 50],
    };

    /// `scale` × the first 50 bins of a reference percept.
    pub fn from_reference(reference: &BinauralEnvelope, scale: f64) -> Self {
        let mut bg = Self::SILENT;
        for (b, v) in bg.left.iter_mut().zip(&reference.left) {
            *b = scale * v;
        }
        for (b, v) in bg.right.iter_mut().zip(&reference.right) {
            *b = scale * v;
        }
        bg
    }

    /// ℓ and ρ for a percept (bins beyond the percept's length read as silent).
    pub fn subtract(&self, percept: &BinauralEnvelope, out: &mut Subtracted) {
        for i in 0..50 {
            out.left[i] = percept.left.get(i).copied().unwrap_or(0.0) - self.left[i];
            out.right[i] = percept.right.get(i).copied().unwrap_or(0.0) - self.right[i];
        }
    }
}

/// The onset cue.
#[derive(Clone, Debug, Default)]
pub struct OnsetCue {
    pub config: OnsetConfig,
}

impl OnsetCue {
    pub fn new(config: OnsetConfig) -> Self {
        Self { config }
    }

    /// The onset of one ear: first bin above threshold, with the code's 0 → silent rule.
    pub fn ear_onset(&self, subtracted: &[f64; 50]) -> usize {
        match subtracted.iter().position(|v| *v > self.config.threshold) {
            None | Some(0) => self.config.silent_bin,
            Some(i) => i,
        }
    }
}

impl Cue<Subtracted> for OnsetCue {
    type Value = Onset;

    fn extract(&mut self, input: &Subtracted, _rng: &mut Rng) -> Onset {
        let bin = self.ear_onset(&input.left).min(self.ear_onset(&input.right)).min(49);
        Onset {
            bin,
            distance_m: ONSET_DISTANCE_TABLE_M[bin],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;

    #[test]
    fn table_is_the_codes_floor_of_linspace() {
        for (i, d) in ONSET_DISTANCE_TABLE_M.iter().enumerate() {
            let lin = 0.04 + (3.51 - 0.04) * i as f64 / 49.0;
            // floor(100·x)/100 with numpy's rounding of linspace; allow the one-ulp cases.
            let floored = (100.0 * lin + 1e-9).floor() / 100.0;
            assert!((floored - d).abs() < 1e-12, "bin {i}: {d} vs {floored}");
        }
    }

    fn onset_of(left: &[(usize, f64)], right: &[(usize, f64)]) -> Onset {
        let mut s = Subtracted::default();
        for &(i, v) in left {
            s.left[i] = v;
        }
        for &(i, v) in right {
            s.right[i] = v;
        }
        OnsetCue::default().extract(&s, &mut SeedTree::new(0).rng())
    }

    #[test]
    fn first_loud_bin_of_either_ear() {
        assert_eq!(onset_of(&[(14, 0.5)], &[(13, 0.2)]).bin, 13);
        assert_eq!(onset_of(&[(14, 0.5)], &[(13, 0.2)]).distance_m, 0.96);
        // Exactly at threshold is not loud (strict `>`).
        assert_eq!(onset_of(&[(10, 1.0 / GLOMAX), (12, 0.3)], &[]).bin, 12);
    }

    #[test]
    fn silence_and_bin_zero_read_as_bin_49() {
        assert_eq!(
            onset_of(&[], &[]),
            Onset {
                bin: 49,
                distance_m: 3.51
            }
        );
        assert_eq!(onset_of(&[(0, 1.0), (20, 1.0)], &[]).bin, 49);
        assert_eq!(onset_of(&[(0, 1.0)], &[(20, 1.0)]).bin, 20);
    }

    #[test]
    fn background_is_subtracted_in_raw_units() {
        let mut reference = BinauralEnvelope::zeros(50);
        reference.left[2] = 5.10 / GLOMAX;
        let bg = Background::from_reference(&reference, GLOMAX);
        let mut percept = BinauralEnvelope::zeros(50);
        percept.left[2] = 5.10 / GLOMAX;
        let mut s = Subtracted::default();
        bg.subtract(&percept, &mut s);
        assert!((s.left[2] - (5.10 / GLOMAX - 5.10)).abs() < 1e-12);
    }
}
