//! Causal IIR filters in transposed direct form II, zero initial state, output length =
//! input length: scipy's `lfilter(b, a, x)`, which the reference code uses everywhere
//! (docs/reference-model.md §1.5, §2). Coefficients are scipy's Butterworth designs, copied to full
//! precision from `tests/fixtures/synthetic/filters.json` (written by `generate.py` there);
//! `worlds/tests/cochlea_golden.rs` holds them to that file bit for bit and the filters to
//! scipy's output.

/// A rational transfer function b(z)/a(z) with `M` coefficients each (order M − 1), a[0] = 1.
#[derive(Clone, Debug, PartialEq)]
pub struct Iir<const M: usize> {
    pub b: [f64; M],
    pub a: [f64; M],
}

/// `butter(4, [20e3, 80e3], 'band', fs=300e3)`: the cochlea's input band-pass (§2 step 1).
pub const BANDPASS4_20_80K: Iir<9> = Iir {
    b: [
        0.046582906636443676,
        0.0,
        -0.1863316265457747,
        0.0,
        0.27949743981866204,
        0.0,
        -0.1863316265457747,
        0.0,
        0.046582906636443676,
    ],
    a: [
        1.0,
        -2.955497369816083,
        4.229821300806417,
        -4.15290492547814,
        3.2146803672344504,
        -1.8426810508779519,
        0.7207584256656185,
        -0.18735774404833505,
        0.030118875043169253,
    ],
};

/// `butter(2, [20e3, 80e3], 'band', fs=300e3)`: applied to the summed echo (§1.5).
pub const BANDPASS2_20_80K: Iir<5> = Iir {
    b: [0.20657208382614792, 0.0, -0.41314416765229584, 0.0, 0.20657208382614792],
    a: [
        1.0,
        -1.4644484564764655,
        0.9674352336791583,
        -0.4704220108818508,
        0.1958157126558331,
    ],
};

brooks::hot_kernel! {
    /// [`BANDPASS2_20_80K`] on both ears of a summed echo, in place (§1.5), compiled per
    /// instruction set and chosen at run time: the form to call from a hot loop (echo
    /// synthesis does). [`Iir::filter_pair`] itself runs on its caller's instruction set.
    pub fn band_pass2_both_ears(left: &mut [f64], right: &mut [f64]) {
        BANDPASS2_20_80K.filter_pair(left, right);
    }
}

/// `butter(2, 1e3, 'low', fs=300e3)`: the cochlea's envelope low-pass (§2 step 5).
pub const LOWPASS2_1K: Iir<3> = Iir {
    b: [0.00010805808154678766, 0.00021611616309357532, 0.00010805808154678766],
    a: [1.0, -1.9703828983741989, 0.970815130700386],
};

impl<const M: usize> Iir<M> {
    /// Filter one signal in place.
    pub fn filter(&self, x: &mut [f64]) {
        let mut z = [0.0f64; M];
        for v in x.iter_mut() {
            let input = *v;
            let y = self.b[0].mul_add(input, z[0]);
            // Only the last operation of each state update waits for y, so the loop-carried
            // chain is two FMAs per sample.
            for i in 0..M - 1 {
                z[i] = (-self.a[i + 1]).mul_add(y, self.b[i + 1].mul_add(input, z[i + 1]));
            }
            *v = y;
        }
    }

    /// Filter two signals of equal length in place, in lock-step (both ears at once: the two
    /// independent recurrences share one SIMD register). Always inlined, so that the zero taps
    /// of a const filter are dropped at compile time — and so it runs on its caller's
    /// instruction set: without FMA, `mul_add` is a library call per tap. Call it inside a
    /// [`brooks::hot_kernel!`] (as [`band_pass2_both_ears`] does) for full speed in a build
    /// without `-C target-cpu` flags.
    #[inline(always)]
    pub fn filter_pair(&self, left: &mut [f64], right: &mut [f64]) {
        let mut state = PairState::<M>::default();
        for (l, r) in left.iter_mut().zip(right.iter_mut()) {
            [*l, *r] = self.step_pair(&mut state, [*l, *r]);
        }
    }

    /// One sample of both ears, in direct form I with the feedback summed so that only the
    /// a1·y[n−1] term waits for the previous output: the loop-carried chain is one FMA per
    /// sample, and every other product overlaps with it. Same transfer function as
    /// [`Iir::filter`] (scipy's DF2T); the outputs agree to rounding (tested).
    ///
    /// The sum is [`Iir::feedforward`] then [`Iir::feedback_pair`]; the block form of the
    /// cochlea calls the two halves separately and gets the same bits.
    #[inline(always)]
    pub fn step_pair(&self, state: &mut PairState<M>, input: [f64; 2]) -> [f64; 2] {
        let x = &mut state.x;
        // Shift the input history: x[k] = x[n−k].
        for k in (1..M).rev() {
            x[k] = x[k - 1];
        }
        x[0] = input;
        let acc = [self.feedforward(|k| x[k][0]), self.feedforward(|k| x[k][1])];
        self.feedback_pair(&mut state.y, acc)
    }

    /// The feed-forward half of one output: Σₖ b_k·x[n−k] for k = 0, 1, …, M − 1, summed in
    /// that order from +0 with one FMA per non-zero tap. `x_lag(k)` is x[n−k]. This order is
    /// part of the filter's definition: every form of the filter in this crate sums it so, so
    /// that they all give the same bits.
    #[inline(always)]
    pub fn feedforward(&self, x_lag: impl Fn(usize) -> f64) -> f64 {
        let mut acc = 0.0;
        for (k, b) in self.b.iter().enumerate() {
            // The band-passes' odd taps are zero; for the const filters this test is
            // resolved at compile time and the product disappears.
            if *b != 0.0 {
                acc = b.mul_add(x_lag(k), acc);
            }
        }
        acc
    }

    /// [`Iir::feedforward`] for a run of samples of `lanes` interleaved signals (`lanes`
    /// values per sample: the two ears of one recording, or of several recordings at once):
    /// `x` holds the M − 1 samples before the run, then the run; `acc` gets one sum per
    /// value of the run. No sum depends on another, so this loop vectorises across time, which
    /// the recurrence cannot.
    #[inline(always)]
    pub fn feedforward_interleaved(&self, lanes: usize, x: &[f64], acc: &mut [f64]) {
        let history = lanes * (M - 1);
        if x.len() < history {
            return;
        }
        let n = acc.len().min(x.len() - history);
        // Tap k reads x[n − k]: the run shifted back by k samples. Slices of equal length
        // let the loop run without bounds checks.
        let lagged: [&[f64]; M] = std::array::from_fn(|k| &x[history - lanes * k..history - lanes * k + n]);
        for (j, a) in acc[..n].iter_mut().enumerate() {
            *a = self.feedforward(|k| lagged[k][j]);
        }
    }

    /// The feedback half of one sample of both ears ([`Iir::feedback_lanes`] of two lanes).
    #[inline(always)]
    pub fn feedback_pair(&self, y: &mut [[f64; 2]; M], acc: [f64; 2]) -> [f64; 2] {
        self.feedback_lanes(y, acc)
    }

    /// The feedback half of one sample of `L` independent signals: y[n] = acc − Σ a_k·y[n−k]
    /// for k = M − 1 down to 1, so that only the last FMA waits for y[n−1]. `y` holds
    /// y[n−1−k] at index k and is shifted to take y[n]. Each lane is computed alone, by the
    /// same operations whatever `L` is, so a lane's bits do not depend on its neighbours.
    #[inline(always)]
    pub fn feedback_lanes<const L: usize>(&self, y: &mut [[f64; L]; M], acc: [f64; L]) -> [f64; L] {
        let mut out = [0.0; L];
        for lane in 0..L {
            let mut acc = acc[lane];
            for k in (1..M - 1).rev() {
                acc = (-self.a[k + 1]).mul_add(y[k][lane], acc);
            }
            out[lane] = if M > 1 {
                (-self.a[1]).mul_add(y[0][lane], acc)
            } else {
                acc
            };
        }
        for k in (1..M).rev() {
            y[k] = y[k - 1];
        }
        y[0] = out;
        out
    }
}

/// The state of a filter running on both ears: the last M inputs and outputs.
#[derive(Clone, Copy, Debug)]
pub struct PairState<const M: usize> {
    x: [[f64; 2]; M],
    /// y[n−1−k] at index k (the layout [`Iir::feedback_pair`] takes).
    y: [[f64; 2]; M],
}

impl<const M: usize> Default for PairState<M> {
    fn default() -> Self {
        Self {
            x: [[0.0; 2]; M],
            y: [[0.0; 2]; M],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lowpass_has_unit_dc_gain_and_the_bandpasses_block_dc() {
        let mut dc = vec![1.0; 20_000];
        LOWPASS2_1K.filter(&mut dc);
        assert!((dc[19_999] - 1.0).abs() < 1e-9);
        for m in [&BANDPASS4_20_80K.b[..], &BANDPASS2_20_80K.b[..]] {
            assert!(m.iter().sum::<f64>().abs() < 1e-12);
        }
    }

    /// The split form (feed-forward across a run, then the feedback sample by sample) of a
    /// filter with `M` coefficients, from zero state.
    fn split_form<const M: usize>(filter: &Iir<M>, left: &[f64], right: &[f64]) -> Vec<[f64; 2]> {
        let mut x = vec![0.0; 2 * (M - 1)];
        x.extend(left.iter().zip(right).flat_map(|(l, r)| [*l, *r]));
        let mut acc = vec![0.0; 2 * left.len()];
        filter.feedforward_interleaved(2, &x, &mut acc);
        let mut y = [[0.0; 2]; M];
        acc.chunks_exact(2)
            .map(|a| filter.feedback_pair(&mut y, [a[0], a[1]]))
            .collect()
    }

    /// [`Iir::step_pair`] over both signals, from zero state.
    fn per_sample<const M: usize>(filter: &Iir<M>, left: &[f64], right: &[f64]) -> Vec<[f64; 2]> {
        let mut state = PairState::default();
        left.iter()
            .zip(right)
            .map(|(l, r)| filter.step_pair(&mut state, [*l, *r]))
            .collect()
    }

    #[test]
    fn the_split_form_equals_the_per_sample_filter_bit_for_bit() {
        let a: Vec<f64> = (0..700).map(|i| (((i * 37) % 11) as f64 - 5.0) * 1e-3).collect();
        let b: Vec<f64> = (0..700)
            .map(|i| if i % 3 == 0 { -0.0 } else { ((i * 13) % 7) as f64 })
            .collect();
        let bits = |v: Vec<[f64; 2]>| {
            v.iter()
                .flat_map(|p| [p[0].to_bits(), p[1].to_bits()])
                .collect::<Vec<_>>()
        };
        assert_eq!(
            bits(split_form(&BANDPASS4_20_80K, &a, &b)),
            bits(per_sample(&BANDPASS4_20_80K, &a, &b))
        );
        assert_eq!(
            bits(split_form(&LOWPASS2_1K, &a, &b)),
            bits(per_sample(&LOWPASS2_1K, &a, &b))
        );
        // Too short an input (less than the history) leaves the sums alone.
        let mut acc = [7.0; 4];
        BANDPASS4_20_80K.feedforward_interleaved(2, &[1.0; 5], &mut acc);
        assert_eq!(acc, [7.0; 4]);
    }

    #[test]
    fn pair_filtering_equals_filtering_each_signal() {
        let a: Vec<f64> = (0..500).map(|i| ((i * 37) % 11) as f64 - 5.0).collect();
        let b: Vec<f64> = (0..500).map(|i| ((i * 13) % 7) as f64 - 3.0).collect();
        let (mut a1, mut b1) = (a.clone(), b.clone());
        BANDPASS4_20_80K.filter(&mut a1);
        BANDPASS4_20_80K.filter(&mut b1);
        let (mut a2, mut b2) = (a, b);
        BANDPASS4_20_80K.filter_pair(&mut a2, &mut b2);
        // Direct form I (pairs) and scipy's transposed direct form II agree to rounding.
        let close = |x: &[f64], y: &[f64]| x.iter().zip(y).all(|(p, q)| (p - q).abs() <= 1e-12 * (1.0 + q.abs()));
        assert!(close(&a1, &a2) && close(&b1, &b2));
    }
}
