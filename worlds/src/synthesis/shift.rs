//! Moving a reference echo from its recorded distance to the object's (docs/reference-model.md §1.4):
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

/// The per-sample gains of a snippet, `placement.gain · spreading(from, to, k)` for
/// k = 0..n (or `placement.gain` throughout where the placement has no spreading), bit for
/// bit, computed without a division per sample.
///
/// A division and a square root per sample share one divider unit and were most of this
/// cost. The quotient (from + k + 1)/(to + k + 1) is computed instead from a table of
/// reciprocals y = RN(1/b) by Markstein's correction: q = RN(a·y), r = a − b·q (exact with an
/// FMA), q' = RN(q + r·y). With y correctly rounded and q within one ulp of a/b, q' is the
/// correctly rounded a/b (Markstein, IBM J. Res. Dev. 34(1), 1990; also in Muller et al.,
/// *Handbook of Floating-Point Arithmetic*). What this code relies on is the test, which
/// checks every pair (a, b) the synthesiser can meet.
#[derive(Clone, Debug)]
pub struct SpreadingGains {
    /// RN(1/b) for b = 0..=SAMPLES + 1 (index 0 unused).
    reciprocals: Vec<f64>,
    /// The gains of the last [`SpreadingGains::fill`] (scratch, so that a call allocates
    /// nothing once it has reached its longest snippet).
    gains: Vec<f64>,
}

impl Default for SpreadingGains {
    fn default() -> Self {
        Self {
            reciprocals: (0..=SAMPLES + 1).map(|b| 1.0 / b as f64).collect(),
            gains: Vec::with_capacity(2048),
        }
    }
}

impl SpreadingGains {
    /// The `n` gains of `placement`.
    pub fn fill(&mut self, placement: Placement, n: usize) -> &[f64] {
        let gains = &mut self.gains;
        gains.clear();
        if !placement.spreading {
            gains.resize(n, placement.gain);
            return gains;
        }
        let (from, to) = (placement.from, placement.to);
        // b = to + k + 1 runs over a contiguous stretch of the table.
        let tabled = self.reciprocals.get(to + 1..).unwrap_or(&[]);
        let fast = n.min(tabled.len());
        spread_tabled(gains, &tabled[..fast], placement);
        gains.extend((fast..n).map(|k| placement.gain * spreading(from, to, k)));
        gains
    }
}

brooks::hot_kernel! {
    /// The gains of the first `reciprocals.len()` samples of `placement`, appended to `gains`:
    /// `reciprocals[k]` is RN(1/(to + k + 1)). Compiled per instruction set.
    fn spread_tabled(gains: &mut Vec<f64>, reciprocals: &[f64], placement: Placement) {
        let (from, to) = (placement.from, placement.to);
        gains.extend(reciprocals.iter().enumerate().map(|(k, y)| {
            let (a, b) = ((from + k + 1) as f64, (to + k + 1) as f64);
            let ratio = quotient(a, b, *y);
            placement.gain * (ratio * ratio.sqrt())
        }));
    }
}

/// a/b, correctly rounded, from y = RN(1/b) (Markstein's correction; see [`SpreadingGains`]).
#[inline(always)]
fn quotient(a: f64, b: f64, y: f64) -> f64 {
    let q = a * y;
    let r = (-q).mul_add(b, a);
    r.mul_add(y, q)
}

/// Add `weight·(echo − background)` over a snippet, moved by `placement`, into `out`. The
/// two slices are the same window of an echo recording and of a background recording.
pub fn paste_difference(echo: &[f32], background: &[f32], placement: Placement, out: &mut [f64]) {
    let n = echo
        .len()
        .min(background.len())
        .min(out.len().min(SAMPLES).saturating_sub(placement.to));
    // A placement past the end pastes nothing (n is then 0).
    let to = placement.to.min(out.len());
    let dst = &mut out[to..to + n];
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
    fn the_tabled_quotient_is_the_division_for_every_pair_the_synthesiser_meets() {
        // a = from + k + 1 ≤ 2·SAMPLES + 1 (a window start plus a window), b = to + k + 1 ≤
        // SAMPLES + 1 (the table's reach).
        let table = SpreadingGains::default();
        let mut wrong = 0usize;
        for b in 1..=SAMPLES + 1 {
            let (bf, y) = (b as f64, table.reciprocals[b]);
            for a in 1..=2 * SAMPLES + 1 {
                let af = a as f64;
                wrong += usize::from(quotient(af, bf, y).to_bits() != (af / bf).to_bits());
            }
        }
        assert_eq!(wrong, 0);
    }

    #[test]
    fn the_gains_equal_the_spreading_formula_bit_for_bit() {
        let mut table = SpreadingGains::default();
        for (from, to, n) in [
            (0, 0, 10),
            (1800, 3400, 900),
            (3400, 1800, 900),
            (6000, 6990, 40),
            (10, SAMPLES, 5),
        ] {
            for spreading_on in [true, false] {
                let p = Placement {
                    from,
                    to,
                    gain: 0.83,
                    spreading: spreading_on,
                };
                let gains = table.fill(p, n);
                let expected: Vec<u64> = (0..n)
                    .map(|k| {
                        if spreading_on {
                            0.83 * spreading(from, to, k)
                        } else {
                            0.83
                        }
                        .to_bits()
                    })
                    .collect();
                assert_eq!(gains.iter().map(|g| g.to_bits()).collect::<Vec<_>>(), expected);
            }
        }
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
