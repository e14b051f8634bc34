//! The cochlea's compression: half-wave rectification, then x ↦ x^p (p = 0.4,
//! docs/reference-model.md §2 step 4), for every sample of both ears of every call.
//!
//! `f64::powf` is a libm call per sample and was the largest cost of a call. Here
//! x = m·2^e is split into its exponent and mantissa: 2^(p·e) comes from a table of the 2046
//! normal exponents, m^p from a table of 256 mantissa intervals times a degree-6 Taylor
//! polynomial of (1 + δ)^p, δ < 1/256 (truncation < 1e-16). Every step is exact or rounded
//! once, so the result is within a few ulp of powf (tested); subnormal inputs (< 2.2e-308)
//! map to 0, an error below 1e-123. The tables are 20 KB and stay in L1.

/// Mantissa intervals: the top 8 bits of the mantissa.
const INTERVALS: usize = 256;

#[derive(Clone, Debug)]
pub struct Compressor {
    exponent: f64,
    /// 2^(p·(e − 1023)) for each biased exponent e (index 0, subnormals, maps to 0).
    /// Fixed-size arrays: the masked indices are provably in range, so no bounds checks.
    by_exponent: Box<[f64; 2048]>,
    /// m_i^p and 1/m_i for the start m_i = 1 + i/256 of each mantissa interval.
    base: Box<[f64; INTERVALS]>,
    inverse: Box<[f64; INTERVALS]>,
    /// Taylor coefficients of (1 + δ)^p, degree 1..=6.
    taylor: [f64; 6],
}

impl Compressor {
    pub fn new(exponent: f64) -> Self {
        let mut by_exponent = Box::new([0.0; 2048]);
        for (e, slot) in by_exponent.iter_mut().enumerate() {
            *slot = {
                // (2^E)^p with 2^E exact: rounding p·E first would cost up to ~100 ulp.
                if e == 0 || e == 2047 {
                    0.0
                } else {
                    f64::from_bits((e as u64) << 52).powf(exponent)
                }
            };
        }
        let (mut base, mut inverse) = (Box::new([0.0; INTERVALS]), Box::new([0.0; INTERVALS]));
        for i in 0..INTERVALS {
            let m = 1.0 + i as f64 / INTERVALS as f64;
            base[i] = m.powf(exponent);
            inverse[i] = 1.0 / m;
        }
        // binomial(p, k) = p(p−1)…(p−k+1)/k!
        let mut taylor = [0.0; 6];
        let mut c = 1.0;
        for (k, t) in taylor.iter_mut().enumerate() {
            c *= (exponent - k as f64) / (k as f64 + 1.0);
            *t = c;
        }
        Self {
            exponent,
            by_exponent,
            base,
            inverse,
            taylor,
        }
    }

    pub fn exponent(&self) -> f64 {
        self.exponent
    }

    /// max(x, 0)^p.
    #[inline(always)]
    pub fn compress(&self, x: f64) -> f64 {
        // Branch-free: the sign of a 40 kHz carrier flips every few samples, which a branch
        // predictor cannot follow; compute on 1.0 instead and select at the end.
        let positive = x > 0.0;
        let bits = if positive { x } else { 1.0 }.to_bits();
        let e = (bits >> 52) as usize & 0x7ff;
        let top = ((bits >> 44) & 0xff) as usize;
        let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
        let d = m.mul_add(self.inverse[top], -1.0);
        let t = &self.taylor;
        let poly = t[5]
            .mul_add(d, t[4])
            .mul_add(d, t[3])
            .mul_add(d, t[2])
            .mul_add(d, t[1])
            .mul_add(d, t[0]);
        let y = self.by_exponent[e] * self.base[top] * d.mul_add(poly, 1.0);
        if positive {
            y
        } else {
            0.0
        }
    }

    /// Rectify and compress a block in place, with the instruction set chosen at run time
    /// ([`brooks::isa`]). A function of its own: with `block` an argument that aliases
    /// nothing, the loop vectorises (table lookups as gathers); inlined into the cochlea's
    /// block loop it was compiled scalar (the cochlea then took 97 µs a call instead of 63).
    pub fn apply(&self, block: &mut [f64]) {
        compress_block(self, block);
    }
}

brooks::hot_kernel! {
    /// [`Compressor::apply`], compiled per instruction set.
    fn compress_block(compressor: &Compressor, block: &mut [f64]) {
        for v in block.iter_mut() {
            *v = compressor.compress(*v);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_powf_to_a_few_ulp() {
        for p in [0.4, 0.3, 1.0 / 3.0] {
            let c = Compressor::new(p);
            let mut worst = 0.0f64;
            let mut x = 1e-300;
            while x < 1e300 {
                for m in [1.0, 1.003_906_25, 1.1, 1.37, 1.414, 1.415, 1.7, 1.999_999] {
                    let v = x * m;
                    worst = worst.max((c.compress(v) / v.powf(p) - 1.0).abs());
                }
                x *= 3.7;
            }
            assert!(worst < 2e-15, "p = {p}: worst relative error {worst:e}");
        }
    }

    /// `apply` runs on the instruction set chosen at run time; this test binary is built for
    /// the portable baseline, so `compress` here is the portable arithmetic.
    #[test]
    fn the_dispatched_block_equals_the_portable_one_bit_for_bit() {
        let c = Compressor::new(0.4);
        let mut x: Vec<f64> = (0..1000).map(|i| ((i * 7919) % 2001) as f64 * 0.37 - 370.0).collect();
        let expected: Vec<u64> = x.iter().map(|v| c.compress(*v).to_bits()).collect();
        c.apply(&mut x);
        assert_eq!(x.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), expected);
    }

    #[test]
    fn rectifies() {
        let c = Compressor::new(0.4);
        let mut b = [-1.0, 0.0, -0.0, 1e-320, 1.0, f64::NAN, f64::INFINITY];
        c.apply(&mut b);
        assert_eq!(&b, &[0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0]);
    }
}
