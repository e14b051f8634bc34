//! Gaussian noise in bulk, for the artificial background of every call (docs/reference-model.md §1.5:
//! 2 × 6418 samples of N(μ, σ) per call, more random numbers than everything else together).
//!
//! Written by hand because the per-sample generators of `rand_distr` (ziggurat on a
//! sequential RNG) cost ~2.5 ns per sample, a fifth of a training step. Here each pair of
//! samples is a pure function of (key, index): two 32-bit hashes of a counter (Wellons'
//! `lowbias32`, a bijective avalanche mixer) give two 24-bit uniforms, and the Box–Muller
//! transform turns them into two independent standard normals. Everything is 32-bit (u32
//! hashes, f32 transform with polynomial ln, sin and cos, error ≲ 1e-7, below f32's
//! resolution), so eight lanes fit a vector and no sample depends on another. The key of a
//! call is a 64-bit draw from the caller's seeded stream, split into the two hash streams'
//! keys. The one approximation: uniforms on a 2⁻²⁴ grid bound |z| by
//! √(48 ln 2) = 5.77, a tail of mass 8e-9 that no envelope bin can notice. The key of each
//! call is drawn from the caller's seeded stream, so runs stay bit-identical per seed.

/// Wellons' lowbias32: a bijective 32-bit mixer with low bias.
#[inline(always)]
fn lowbias32(x: u32) -> u32 {
    let x = (x ^ (x >> 16)).wrapping_mul(0x7feb_352d);
    let x = (x ^ (x >> 15)).wrapping_mul(0x846c_a68b);
    x ^ (x >> 16)
}

/// ln u for u ∈ (0, 1]: exponent and mantissa, atanh series on [√½, √2) to f⁷.
#[inline(always)]
fn ln_unit(u: f32) -> f32 {
    let bits = u.to_bits();
    let field = (bits >> 23) & 0xff;
    let mantissa = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let high = mantissa > std::f32::consts::SQRT_2;
    let m = if high { 0.5 * mantissa } else { mantissa };
    // 2²³ + field as a float, minus 2²³ and the bias: the exponent without a conversion.
    let e = f32::from_bits(0x4b00_0000 | field) - (8_388_608.0 + 127.0) + if high { 1.0 } else { 0.0 };
    let f = (m - 1.0) / (m + 1.0);
    let f2 = f * f;
    let p = f2.mul_add(f2.mul_add(f2.mul_add(1.0 / 7.0, 1.0 / 5.0), 1.0 / 3.0), 1.0);
    e.mul_add(std::f32::consts::LN_2, 2.0 * f * p)
}

/// (sin, cos) of 2π·v for v ∈ [0, 1): the quadrant's centre ± π/4, Taylor to degree 8.
#[inline(always)]
fn sincos_turn(v: f32) -> (f32, f32) {
    use std::f32::consts::{FRAC_1_SQRT_2, FRAC_PI_2};
    let t = 4.0 * v;
    let q = t.floor();
    let a = (t - q - 0.5) * FRAC_PI_2;
    let a2 = a * a;
    let s = a * a2.mul_add(a2.mul_add(a2.mul_add(-1.0 / 5040.0, 1.0 / 120.0), -1.0 / 6.0), 1.0);
    let c = a2.mul_add(
        a2.mul_add(a2.mul_add(a2.mul_add(1.0 / 40_320.0, -1.0 / 720.0), 1.0 / 24.0), -0.5),
        1.0,
    );
    // The quadrant's centre A = qπ/2 + π/4 has sin A, cos A = ±√½.
    let sin_a = if q < 2.0 { FRAC_1_SQRT_2 } else { -FRAC_1_SQRT_2 };
    let cos_a = if q == 0.0 || q == 3.0 {
        FRAC_1_SQRT_2
    } else {
        -FRAC_1_SQRT_2
    };
    (sin_a.mul_add(c, cos_a * s), cos_a.mul_add(c, -(sin_a * s)))
}

/// Pair `i` of the streams `keys`: two independent standard normals. `mixed_index` is
/// `lowbias32(i)` (the same for every call, so callers keep a table of it).
#[inline(always)]
fn gaussian_pair(keys: (u32, u32), mixed_index: u32) -> (f32, f32) {
    const SCALE: f32 = 1.0 / (1u32 << 24) as f32;
    let h1 = lowbias32(keys.0 ^ mixed_index);
    let h2 = lowbias32(keys.1 ^ mixed_index);
    let u1 = ((h1 >> 8) as i32 + 1) as f32 * SCALE; // (0, 1]
    let u2 = (h2 >> 8) as i32 as f32 * SCALE; // [0, 1)
    let r = (-2.0 * ln_unit(u1)).sqrt();
    let (s, c) = sincos_turn(u2);
    (r * c, r * s)
}

/// A generator with its scratch buffer (so that the per-call path allocates nothing).
#[derive(Clone, Debug, Default)]
pub struct GaussianNoise {
    normals: Vec<f32>,
    /// lowbias32(i) for the pair indices used so far: a third of the hashing, the same in
    /// every call, so computed once.
    mixed_indices: Vec<u32>,
}

impl GaussianNoise {
    /// Add N(mean, sd) noise to `out`. Equal keys give equal noise. The two normals of pair
    /// i go to samples i and half + i (the samples are independent, so any placement is;
    /// this one keeps both streams contiguous). Two simple loops, one all-32-bit, one
    /// all-64-bit, so that each vectorises at its own width.
    pub fn add(&mut self, key: u64, mean: f64, sd: f64, out: &mut [f64]) {
        let keys = ((key >> 32) as u32, key as u32);
        let half = out.len().div_ceil(2);
        self.normals.resize(2 * half, 0.0);
        for i in self.mixed_indices.len()..half {
            self.mixed_indices.push(lowbias32(i as u32));
        }
        let (first, second) = self.normals.split_at_mut(half);
        gaussian_pairs(keys, &self.mixed_indices, first, second);
        add_scaled(out, &self.normals, mean, sd);
    }
}

brooks::hot_kernel! {
    /// Pair i of the streams `keys` into `first[i]` and `second[i]`, compiled per
    /// instruction set.
    fn gaussian_pairs(keys: (u32, u32), mixed_indices: &[u32], first: &mut [f32], second: &mut [f32]) {
        for ((a, b), mixed) in first.iter_mut().zip(second.iter_mut()).zip(mixed_indices) {
            (*a, *b) = gaussian_pair(keys, *mixed);
        }
    }
}

brooks::hot_kernel! {
    /// out += mean + sd·z, compiled per instruction set.
    fn add_scaled(out: &mut [f64], normals: &[f32], mean: f64, sd: f64) {
        for (o, z) in out.iter_mut().zip(normals) {
            *o += sd.mul_add(*z as f64, mean);
        }
    }
}

/// [`GaussianNoise::add`] with a temporary buffer.
pub fn add_gaussian(key: u64, mean: f64, sd: f64, out: &mut [f64]) {
    GaussianNoise::default().add(key, mean, sd, out);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_elementary_functions_are_accurate_to_f32() {
        let (mut worst_ln, mut worst_trig) = (0.0f64, 0.0f64);
        for i in 1..=(1 << 16) {
            let u = i as f32 / (1 << 16) as f32;
            worst_ln = worst_ln.max((ln_unit(u) as f64 - (u as f64).ln()).abs());
            let (s, c) = sincos_turn(u - 1.0 / (1 << 16) as f32);
            let a = 2.0 * std::f64::consts::PI * (u - 1.0 / (1 << 16) as f32) as f64;
            worst_trig = worst_trig
                .max((s as f64 - a.sin()).abs())
                .max((c as f64 - a.cos()).abs());
        }
        assert!(
            worst_ln < 1e-6 && worst_trig < 5e-7,
            "ln {worst_ln:e}, sin/cos {worst_trig:e}"
        );
        assert!((ln_unit(1.0 / (1 << 24) as f32) as f64 - (1.0f64 / (1 << 24) as f64).ln()).abs() < 1e-5);
    }

    #[test]
    fn the_noise_is_standard_normal() {
        let mut x = vec![0.0; 400_001];
        add_gaussian(7, 0.0, 1.0, &mut x);
        let n = x.len() as f64;
        let mean = x.iter().sum::<f64>() / n;
        let var = x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let kurt = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n / (var * var);
        assert!(
            mean.abs() < 0.005 && (var - 1.0).abs() < 0.01 && (kurt - 3.0).abs() < 0.05,
            "{mean} {var} {kurt}"
        );
        // Tail masses of N(0, 1): P(|z| > 1) = 0.3173, P(|z| > 2) = 0.0455, P(|z| > 3) = 0.0027.
        for (t, p) in [(1.0, 0.3173), (2.0, 0.0455), (3.0, 0.0027)] {
            let f = x.iter().filter(|v| v.abs() > t).count() as f64 / n;
            assert!((f - p).abs() < 0.1 * p + 0.0005, "P(|z| > {t}) = {f}");
        }
        // Neighbours, within and across pairs, are uncorrelated.
        for lag in [1, 2, 3] {
            let c = x.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / n;
            assert!(c.abs() < 0.005, "lag {lag}: {c}");
        }
    }

    #[test]
    fn a_reused_generator_equals_a_fresh_one() {
        // The table of mixed indices grows with the longest call so far; a short call after a
        // long one, and a long one after a short one, read it as a fresh generator would.
        let mut reused = GaussianNoise::default();
        for (key, len) in [(5u64, 11usize), (6, 6001), (7, 3), (8, 7000)] {
            let (mut a, mut b) = (vec![0.25; len], vec![0.25; len]);
            reused.add(key, 0.1, 0.7, &mut a);
            GaussianNoise::default().add(key, 0.1, 0.7, &mut b);
            let direct: Vec<f64> = (0..len)
                .map(|j| {
                    let half = len.div_ceil(2);
                    let (z1, z2) = gaussian_pair(((key >> 32) as u32, key as u32), lowbias32((j % half) as u32));
                    0.25 + 0.7f64.mul_add((if j < half { z1 } else { z2 }) as f64, 0.1)
                })
                .collect();
            assert_eq!(a, b);
            assert_eq!(a, direct);
        }
    }

    #[test]
    fn keys_give_reproducible_independent_streams() {
        let (mut a, mut b, mut c) = (vec![0.0; 101], vec![0.0; 101], vec![0.0; 101]);
        add_gaussian(1, 0.5, 2.0, &mut a);
        add_gaussian(1, 0.5, 2.0, &mut b);
        add_gaussian(2, 0.5, 2.0, &mut c);
        assert_eq!(a, b);
        assert_ne!(a, c);
    }
}
