//! The gammatone filter of the cochlea (docs/reference-model.md §2 step 2), computed recursively and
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
    /// The numerator's coefficients 4r² and r³ (rounded once, here).
    r4: f64,
    r3: f64,
    /// Output scale K.
    k: f64,
    /// e^{−iθn} for the samples of one recording, once per ear: [cos θn, −sin θn, cos θn,
    /// −sin θn], the layout of the complex lanes [left re, left im, right re, right im].
    /// Storing −sin θn turns the demodulation's −x·sin θn and the remodulation's
    /// w_re·cos θn − w_im·sin θn into products and sums with the same bits (rounding to
    /// nearest is symmetric in sign), so that one vector multiply serves all four lanes.
    phasor: Vec<[f64; 4]>,
}

impl Gammatone {
    /// A gammatone at `centre_hz` for signals of up to `samples` samples at `sample_rate_hz`.
    pub fn new(centre_hz: f64, sample_rate_hz: f64, samples: usize) -> Self {
        let bw = 1.019 * erb_hz(centre_hz);
        let r = (-2.0 * PI * bw / sample_rate_hz).exp();
        let k = 2.0 * (2.0 * PI * bw).powi(4) / 6.0 / sample_rate_hz / sample_rate_hz.powi(3);
        let theta = 2.0 * PI * centre_hz / sample_rate_hz;
        let phasor = (0..samples)
            .map(|n| {
                let (c, s) = ((theta * n as f64).cos(), (theta * n as f64).sin());
                [c, -s, c, -s]
            })
            .collect();
        Self {
            r,
            r4: 4.0 * r * r,
            r3: r * r * r,
            k,
            phasor,
        }
    }

    /// Samples this filter was built for.
    pub fn samples(&self) -> usize {
        self.phasor.len()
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

    /// Sample `n` of both ears (`n` < the `samples` given at construction), the four steps
    /// in turn. The block form of the cochlea runs the same steps (demodulation and
    /// remodulation vectorised across time, the poles sample by sample) and gets the same bits.
    #[inline(always)]
    pub fn step_pair(&self, state: &mut GammatoneState, input: [f64; 2], n: usize) -> [f64; 2] {
        let phasor = self.phasor_at(n);
        let v = self.poles(&mut state.poles, demodulate(&phasor, input));
        let d = &mut state.delay;
        let w = self.numerator(d[0], d[1], d[2]);
        (d[2], d[1], d[0]) = (d[1], d[0], v);
        self.remodulate(&phasor, w)
    }

    /// The four one-pole sections 1/(1 − r z⁻¹) in cascade, one sample of the four lanes.
    #[inline(always)]
    pub fn poles(&self, poles: &mut [[f64; 4]; 4], v: [f64; 4]) -> [f64; 4] {
        self.poles_lanes(poles, v)
    }

    /// [`Gammatone::poles`] over `G` lanes (re and im of each ear of one or several
    /// recordings): each lane by the same operations, whatever `G` is.
    #[inline(always)]
    pub fn poles_lanes<const G: usize>(&self, poles: &mut [[f64; G]; 4], mut v: [f64; G]) -> [f64; G] {
        for stage in poles.iter_mut() {
            for lane in 0..G {
                stage[lane] = self.r.mul_add(stage[lane], v[lane]);
                v[lane] = stage[lane];
            }
        }
        v
    }

    /// w[n] = r·v[n−1] + 4r²·v[n−2] + r³·v[n−3], the numerator of G(z).
    #[inline(always)]
    fn numerator(&self, v1: [f64; 4], v2: [f64; 4], v3: [f64; 4]) -> [f64; 4] {
        std::array::from_fn(|lane| self.numerator_lane(v1[lane], v2[lane], v3[lane]))
    }

    #[inline(always)]
    fn numerator_lane(&self, v1: f64, v2: f64, v3: f64) -> f64 {
        self.r.mul_add(v1, self.r4.mul_add(v2, self.r3 * v3))
    }

    /// y = K·Re(e^{iθn}·w) per ear (the conjugate of the demodulating phasor).
    #[inline(always)]
    fn remodulate(&self, phasor: &[f64; 4], w: [f64; 4]) -> [f64; 2] {
        [
            self.remodulate_ear([w[0], w[1]], [phasor[0], phasor[1]]),
            self.remodulate_ear([w[2], w[3]], [phasor[2], phasor[3]]),
        ]
    }

    /// One ear: `w` = [re, im], `phasor` = [cos θn, −sin θn].
    #[inline(always)]
    fn remodulate_ear(&self, w: [f64; 2], phasor: [f64; 2]) -> f64 {
        self.k * (w[0] * phasor[0] + w[1] * phasor[1])
    }

    /// The phasor of sample `n`; past the samples built for, that of θn = 0 (with −0 for the
    /// sine, so that the products keep the signs of the subtracting form).
    #[inline(always)]
    fn phasor_at(&self, n: usize) -> [f64; 4] {
        self.phasor.get(n).copied().unwrap_or([1.0, -0.0, 1.0, -0.0])
    }

    /// Sample `n` of both ears demodulated: the four lanes that [`Gammatone::poles`] takes.
    #[inline(always)]
    pub fn demodulate_at(&self, n: usize, x: [f64; 2]) -> [f64; 4] {
        demodulate(&self.phasor_at(n), x)
    }

    /// Sample `n` of `G` / 2 signals demodulated (the first `G` / 2 values of `x`): lanes 2l
    /// and 2l + 1 are the re and im of signal l, the `G` lanes that
    /// [`Gammatone::poles_lanes`] takes. The products are those of
    /// [`Gammatone::demodulate_at`] (all signals share sample n's phasor).
    #[inline(always)]
    pub fn demodulate_lanes<const G: usize>(&self, n: usize, x: &[f64]) -> [f64; G] {
        let phasor = self.phasor_at(n);
        let x = &x[..G / 2];
        std::array::from_fn(|lane| x[lane / 2] * phasor[lane % 2])
    }

    /// The numerator and remodulation for a run starting at sample `start`, for `L`
    /// interleaved signals (2·`L` cascade lanes per sample): `v` holds the cascade's output
    /// for the 3 samples before the run, then the run; `w` is scratch of 2·`L` values per
    /// sample; `out` gets the `L` signals interleaved. Two loops across time over flat arrays
    /// (the numerator is the same for all lanes), which vectorise at full width.
    #[inline(always)]
    pub fn remodulate_run<const L: usize>(&self, start: usize, v: &[f64], w: &mut [f64], out: &mut [f64]) {
        let width = 2 * L;
        let phasor = self.phasor.get(start..).unwrap_or(&[]);
        let n = (out.len() / L)
            .min(v.len().saturating_sub(3 * width) / width)
            .min(phasor.len())
            .min(w.len() / width);
        // w[n] = r·v[n−1] + 4r²·v[n−2] + r³·v[n−3]; sample i of the run is sample i + 3 of v.
        let (v3, v2, v1) = (
            &v[..width * n],
            &v[width..width * n + width],
            &v[2 * width..width * n + 2 * width],
        );
        for (((w, v1), v2), v3) in w[..width * n].iter_mut().zip(v1).zip(v2).zip(v3) {
            *w = self.numerator_lane(*v1, *v2, *v3);
        }
        for ((o, w), p) in out[..L * n].chunks_exact_mut(L).zip(w.chunks_exact(width)).zip(phasor) {
            for (o, w) in o.iter_mut().zip(w.chunks_exact(2)) {
                *o = self.remodulate_ear([w[0], w[1]], [p[0], p[1]]);
            }
        }
    }
}

/// u[n] = e^{−iθn}·x[n] for both ears.
#[inline(always)]
fn demodulate(phasor: &[f64; 4], x: [f64; 2]) -> [f64; 4] {
    // Written lane by lane over [x_l, x_l, x_r, x_r] so that it compiles to one shuffle and one
    // four-lane multiply.
    let x = [x[0], x[0], x[1], x[1]];
    std::array::from_fn(|lane| x[lane] * phasor[lane])
}

/// The running state of a [`Gammatone`] on both ears.
#[derive(Clone, Copy, Debug, Default)]
pub struct GammatoneState {
    /// Four one-pole sections, lanes [left re, left im, right re, right im].
    poles: [[f64; 4]; 4],
    /// The numerator's delay line: v[n−1], v[n−2], v[n−3].
    delay: [[f64; 4]; 3],
}
