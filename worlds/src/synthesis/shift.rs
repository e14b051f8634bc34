//! Moving a reference echo from its recorded distance to the object's (REFERENCE_MODEL §1.4):
//! the snippet cut from window [s, e) of a recording at r_ref is pasted at the sample nearest
//! to range (window start + r − r_ref), with two-way atmospheric absorption
//! 10^(−α·2(r − r_ref)/20) (α = 1.31 dB/m) and per-sample geometric spreading
//! (d_from/d_to)^1.5, where d_from and d_to are the ranges of each sample before and after the
//! move (outward spherical 1 + inward cylindrical 0.5).

use crate::waveform::{sample_at_range, SAMPLES};

/// Two-way absorption coefficient of the 42 kHz system, dB per metre of one-way range.
pub const ABSORPTION_DB_PER_M: f64 = 1.31;
/// Exponent of the per-sample spreading: 1 (out) + 0.5 (in).
pub const SPREADING_EXPONENT: f64 = 1.5;

/// Where and how strongly a snippet lands.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// First sample of the snippet in its recording.
    pub from: usize,
    /// First sample it is pasted at.
    pub to: usize,
    /// Scalar gain (absorption, and any extra factor such as interpolation weight).
    pub gain: f64,
    /// Apply the per-sample spreading (the reference skips it for the close reverb cases).
    pub spreading: bool,
}

impl Placement {
    /// The standard move of a window starting at `window_start_m` from `r_ref` to `r`.
    pub fn shift(window_start_m: f64, r_ref: f64, r: f64, extra_gain: f64) -> Self {
        Self {
            from: sample_at_range(window_start_m),
            to: sample_at_range(window_start_m + (r - r_ref)),
            gain: extra_gain * absorption(r - r_ref),
            spreading: true,
        }
    }
}

/// 10^(−α·2Δ/20) for a move of Δ metres.
pub fn absorption(delta_m: f64) -> f64 {
    10f64.powf(-ABSORPTION_DB_PER_M * 2.0 * delta_m / 20.0)
}

/// (d_from/d_to)^1.5 for sample `n` of a snippet moved from `from` to `to`; d ∝ (index + 1).
#[inline]
pub fn spreading(from: usize, to: usize, n: usize) -> f64 {
    let ratio = (from + n + 1) as f64 / (to + n + 1) as f64;
    ratio * ratio.sqrt()
}

/// Add `weight·(echo − background)` over a snippet, moved by `placement`, into `out`. The
/// two slices are the same window of an echo recording and of a background recording.
pub fn paste_difference(echo: &[f32], background: &[f32], placement: Placement, out: &mut [f64]) {
    let n = echo
        .len()
        .min(background.len())
        .min(out.len().min(SAMPLES).saturating_sub(placement.to));
    let dst = &mut out[placement.to..placement.to + n];
    if placement.spreading {
        for (k, d) in dst.iter_mut().enumerate() {
            let x = echo[k] as f64 - background[k] as f64;
            *d += placement.gain * spreading(placement.from, placement.to, k) * x;
        }
    } else {
        for (k, d) in dst.iter_mut().enumerate() {
            *d += placement.gain * (echo[k] as f64 - background[k] as f64);
        }
    }
}

/// Add a moved snippet of one f64 recording into `out` (used to extend measured echoes).
pub fn paste(snippet: &[f64], placement: Placement, out: &mut [f64]) {
    let n = snippet.len().min(out.len().saturating_sub(placement.to));
    for k in 0..n {
        let s = if placement.spreading {
            spreading(placement.from, placement.to, k)
        } else {
            1.0
        };
        out[placement.to + k] += placement.gain * s * snippet[k];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn moving_further_attenuates_and_delays() {
        let p = Placement::shift(0.88, 1.0, 1.2, 1.0);
        assert_eq!(p.to, sample_at_range(1.08));
        assert_relative_eq!(p.gain, 10f64.powf(-1.31 * 0.4 / 20.0), epsilon = 1e-12);
        assert!(spreading(p.from, p.to, 0) < 1.0);
        let mut out = vec![0.0; SAMPLES];
        paste_difference(&[1.0, 1.0], &[0.5, 0.0], p, &mut out);
        assert!(out[p.to] > 0.0 && out[p.to] < 0.5 && out[p.to + 1] > out[p.to]);
    }

    #[test]
    fn a_move_to_the_same_distance_is_the_identity() {
        let p = Placement::shift(0.88, 1.0, 1.0, 1.0);
        assert_eq!(p.from, p.to);
        let mut out = vec![0.0; SAMPLES];
        paste(&[2.0, -3.0], p, &mut out);
        assert_eq!(&out[p.to..p.to + 2], &[2.0, -3.0]);
    }

    #[test]
    fn pastes_past_the_end_are_cut() {
        let p = Placement {
            from: 10,
            to: SAMPLES - 1,
            gain: 1.0,
            spreading: false,
        };
        let mut out = vec![0.0; SAMPLES];
        paste_difference(&[1.0, 1.0, 1.0], &[0.0; 3], p, &mut out);
        assert_eq!(out[SAMPLES - 1], 1.0);
    }
}
