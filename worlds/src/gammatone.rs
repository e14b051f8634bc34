//! The gammatone filter of the cochlea (REFERENCE_MODEL §2 step 2), computed recursively and
//! exactly equal to scipy's `gammatone(fc, 'fir', fs)` (order 4, 4500 taps at 300 kHz).
//!
//! scipy's FIR is h[n] = K·n³·rⁿ·cos(θn) with r = exp(−2π·b/fs), θ = 2π·fc/fs, b = 1.019·ERB(fc)
//! and K = 2(2πb)⁴/3!/fs⁴. Writing cos(θn) = Re e^{iθn},
//!
//! y[n] = Σₖ h[k]·x[n−k] = K·Re( e^{iθn} · w[n] ),  w = G(z)·u,  u[m] = e^{−iθm}·x[m],
//!
//! where G(z) = Σₖ k³rᵏz⁻ᵏ = r z⁻¹ (1 + 4r z⁻¹ + r² z⁻²) / (1 − r z⁻¹)⁴ has REAL coefficients.
//! So the filter is: demodulate, four real one-pole sections and a three-tap numerator on
//! the complex signal, remodulate. The FIR's truncation at 4500 taps (15 ms) drops terms
//! below r⁴⁵⁰⁰ ≈ e^−417, i.e. nothing representable in f64: the two forms agree to rounding
//! (tested against scipy's taps and outputs to 1e-9 relative).

use std::f64::consts::PI;

/// ERB of a centre frequency (Glasberg & Moore): fc/9.26449 + 24.7 Hz, as scipy.
pub fn erb_hz(centre_hz: f64) -> f64 {
    centre_hz / 9.26449 + 24.7
}

#[derive(Clone, Debug)]
pub struct Gammatone {
    /// Pole radius r.
    r: f64,
    /// Output scale K.
    k: f64,
    /// e^{iθn} for the samples of one recording: (cos θn, sin θn).
    phasor: Vec<(f64, f64)>,
}

impl Gammatone {
    /// A gammatone at `centre_hz` for signals of up to `samples` samples at `sample_rate_hz`.
    pub fn new(centre_hz: f64, sample_rate_hz: f64, samples: usize) -> Self {
        let bw = 1.019 * erb_hz(centre_hz);
        let r = (-2.0 * PI * bw / sample_rate_hz).exp();
        let k = 2.0 * (2.0 * PI * bw).powi(4) / 6.0 / sample_rate_hz / sample_rate_hz.powi(3);
        let theta = 2.0 * PI * centre_hz / sample_rate_hz;
        let phasor = (0..samples)
            .map(|n| ((theta * n as f64).cos(), (theta * n as f64).sin()))
            .collect();
        Self { r, k, phasor }
    }

    /// The first `n` taps of the equivalent FIR (for tests and documentation).
    pub fn fir_taps(&self, n: usize) -> Vec<f64> {
        let mut x = vec![0.0; n];
        if let Some(first) = x.first_mut() {
            *first = 1.0;
        }
        let (mut y, mut same) = (vec![0.0; n], vec![0.0; n]);
        self.filter_pair(&x, &x, &mut y, &mut same);
        y
    }

    /// Filter both ears: `left`/`right` in, `out_left`/`out_right` out (same lengths, at most
    /// the `samples` given at construction; longer inputs are filtered up to that length).
    pub fn filter_pair(&self, left: &[f64], right: &[f64], out_left: &mut [f64], out_right: &mut [f64]) {
        let n = left
            .len()
            .min(right.len())
            .min(out_left.len())
            .min(out_right.len())
            .min(self.phasor.len());
        let mut state = GammatoneState::default();
        for i in 0..n {
            [out_left[i], out_right[i]] = self.step_pair(&mut state, [left[i], right[i]], i);
        }
    }

    /// Sample `n` of both ears (`n` < the `samples` given at construction).
    #[inline(always)]
    pub fn step_pair(&self, state: &mut GammatoneState, input: [f64; 2], n: usize) -> [f64; 2] {
        let (c, sn) = self.phasor.get(n).copied().unwrap_or((1.0, 0.0));
        let r = self.r;
        let (r4, r3) = (4.0 * r * r, r * r * r);
        // Lanes: [left re, left im, right re, right im]; u = e^{−iθn}·x.
        let mut v = [input[0] * c, -input[0] * sn, input[1] * c, -input[1] * sn];
        for stage in state.poles.iter_mut() {
            for lane in 0..4 {
                stage[lane] = r.mul_add(stage[lane], v[lane]);
                v[lane] = stage[lane];
            }
        }
        // w[n] = r·v[n−1] + 4r²·v[n−2] + r³·v[n−3]
        let d = &mut state.delay;
        let mut w = [0.0; 4];
        for lane in 0..4 {
            w[lane] = r.mul_add(d[0][lane], r4.mul_add(d[1][lane], r3 * d[2][lane]));
            d[2][lane] = d[1][lane];
            d[1][lane] = d[0][lane];
            d[0][lane] = v[lane];
        }
        [self.k * (w[0] * c - w[1] * sn), self.k * (w[2] * c - w[3] * sn)]
    }
}

/// The running state of a [`Gammatone`] on both ears.
#[derive(Clone, Copy, Debug, Default)]
pub struct GammatoneState {
    /// Four one-pole sections, lanes [left re, left im, right re, right im].
    poles: [[f64; 4]; 4],
    /// The numerator's delay line: v[n−1], v[n−2], v[n−3].
    delay: [[f64; 4]; 3],
}
