//! The interaural intensity difference cue (docs/reference-model.md §3, paper eq. 1).
//!
//! Sum each ear's background-subtracted envelope over a window of 10 bins (≈ 4.17 ms,
//! 0.71 m) from the onset bin (bins 40–49 when the onset is ≥ 40), then IID =
//! 10·log10(W_L/W_R) dB. When one sum is zero the IID is ±10 dB; when both are, a small
//! uniform value U(−0.05, 0.05) drawn from the cue's stream.

use crate::onset::{Onset, Subtracted};
use brooks::{Cue, Rng};
use rand::Rng as _;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IidConfig {
    /// Bins summed from the onset (faithful 10).
    pub window_bins: usize,
    /// IID when exactly one ear's window is zero (faithful 10 dB).
    pub one_sided_db: f64,
    /// Half-width of the uniform IID drawn when both windows are zero (faithful 0.05 dB).
    pub silent_jitter_db: f64,
}

impl Default for IidConfig {
    fn default() -> Self {
        Self {
            window_bins: 10,
            one_sided_db: 10.0,
            silent_jitter_db: 0.05,
        }
    }
}

/// The IID of one step, with the window sums it came from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Iid {
    pub db: f64,
    pub window_left: f64,
    pub window_right: f64,
    /// Both windows were exactly zero: nothing was heard.
    pub silent: bool,
}

#[derive(Clone, Debug, Default)]
pub struct IidCue {
    pub config: IidConfig,
}

impl IidCue {
    pub fn new(config: IidConfig) -> Self {
        Self { config }
    }

    /// The bins of the window that starts at `onset_bin` (clamped to end at bin 49).
    pub fn window(&self, onset_bin: usize) -> std::ops::Range<usize> {
        let w = self.config.window_bins.clamp(1, 50);
        let start = onset_bin.min(50 - w);
        start..start + w
    }
}

impl Cue<(Subtracted, Onset)> for IidCue {
    type Value = Iid;

    fn extract(&mut self, input: &(Subtracted, Onset), rng: &mut Rng) -> Iid {
        let (subtracted, onset) = input;
        let window = self.window(onset.bin);
        let window_left: f64 = subtracted.left[window.clone()].iter().sum();
        let window_right: f64 = subtracted.right[window].iter().sum();
        // The reference takes log10 of the raw ratio and yields NaN when a window sum is
        // negative (a window reaching into the masked emission bins). Brooks clamps the
        // sums at zero first, so such a window reads like a silent ear: a deliberate,
        // documented deviation that keeps every command finite.
        let (l, r) = (window_left.max(0.0), window_right.max(0.0));
        let c = &self.config;
        let (db, silent) = match (l > 0.0, r > 0.0) {
            (true, true) => (10.0 * (l / r).log10(), false),
            (false, true) => (-c.one_sided_db, false),
            (true, false) => (c.one_sided_db, false),
            (false, false) => {
                let j = c.silent_jitter_db;
                (if j > 0.0 { rng.gen_range(-j..j) } else { 0.0 }, true)
            }
        };
        Iid {
            db,
            window_left,
            window_right,
            silent,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use brooks::SeedTree;

    fn iid(left: &[(usize, f64)], right: &[(usize, f64)], onset_bin: usize) -> Iid {
        let mut s = Subtracted::default();
        for &(i, v) in left {
            s.left[i] = v;
        }
        for &(i, v) in right {
            s.right[i] = v;
        }
        let onset = Onset {
            bin: onset_bin,
            distance_m: 0.0,
        };
        IidCue::default().extract(&(s, onset), &mut SeedTree::new(1).rng())
    }

    #[test]
    fn ratio_of_window_sums_in_db() {
        let v = iid(&[(13, 1.0), (14, 1.0)], &[(13, 0.2)], 13);
        assert!((v.db - 10.0 * (2.0f64 / 0.2).log10()).abs() < 1e-12);
        // Bins outside the window do not count.
        let v = iid(&[(13, 1.0), (30, 100.0)], &[(13, 1.0)], 13);
        assert!(v.db.abs() < 1e-12);
    }

    #[test]
    fn one_sided_and_silent_cases() {
        assert_eq!(iid(&[(20, 1.0)], &[], 20).db, 10.0);
        assert_eq!(iid(&[], &[(20, 1.0)], 20).db, -10.0);
        let silent = iid(&[], &[], 49);
        assert!(silent.silent && silent.db.abs() < 0.05);
    }

    #[test]
    fn late_onsets_use_the_last_ten_bins() {
        let cue = IidCue::default();
        assert_eq!(cue.window(13), 13..23);
        assert_eq!(cue.window(40), 40..50);
        assert_eq!(cue.window(49), 40..50);
    }
}
