//! Instruction sets chosen at run time, so that Brooks is fast wherever it is built.
//!
//! The hot kernels (the cochlea's filters, echo synthesis, the network's forward pass) are
//! numeric loops that want fused multiply-adds and wide vectors. A build for the baseline
//! x86-64 CPU (what a downstream crate or a Python wheel gets) has neither: there
//! `f64::mul_add` is a call into libm's software FMA, and the step of EchoVR ran 15× slower
//! than a `-C target-cpu=native` build. [`hot_kernel!`](crate::hot_kernel) compiles a kernel
//! once per instruction set of its target list and picks the best one the CPU has, once, at
//! its first call (the `multiversion` crate does the compiling and the choosing).
//!
//! Every version computes the same bits: Rust never fuses, reorders or reassociates
//! floating-point operations on its own, vectorised or not, and `mul_add` is the correctly
//! rounded fused multiply-add in hardware and in libm alike. Tests hold each kernel's
//! dispatched version to its portable code, on whichever instruction set the test machine
//! selects (CI's and ours: AVX-512 or AVX2+FMA), so every variant that runs somewhere is
//! checked where it runs.

/// The instruction sets [`hot_kernel!`](crate::hot_kernel) compiles for, best first.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Level {
    Avx512,
    Avx2Fma,
    AvxFma,
    Baseline,
}

/// The best of [`Level`] this CPU has (the features of each `hot_kernel!` target).
fn level() -> Level {
    #[cfg(target_arch = "x86_64")]
    {
        let avx512 = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512cd")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl");
        let fma = std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx");
        let avx2 = std::arch::is_x86_feature_detected!("avx2");
        if avx512 && fma && avx2 {
            return Level::Avx512;
        }
        if fma && avx2 {
            return Level::Avx2Fma;
        }
        if fma {
            return Level::AvxFma;
        }
    }
    Level::Baseline
}

/// The instruction set the hot kernels run on, as the benchmarks report it.
pub fn selected() -> &'static str {
    if cfg!(not(target_arch = "x86_64")) {
        return std::env::consts::ARCH;
    }
    match level() {
        Level::Avx512 => "x86-64 AVX-512",
        Level::Avx2Fma => "x86-64 AVX2+FMA",
        Level::AvxFma => "x86-64 AVX+FMA",
        Level::Baseline => "x86-64 baseline (SSE2)",
    }
}

/// The width of the vector registers the hot kernels run on, in bits: 512 with AVX-512, 256
/// with AVX, else 128 (SSE2, and the other architectures' vectors as the portable build
/// uses them). Kernels that put independent signals side by side in one register size
/// their groups by it (the cochlea's recordings, [`crate::BatchSensor`]).
pub fn vector_bits() -> usize {
    match level() {
        Level::Avx512 => 512,
        Level::Avx2Fma | Level::AvxFma => 256,
        Level::Baseline => 128,
    }
}

/// Compile a function once per instruction set and call the best one the CPU has: AVX-512,
/// AVX2 with FMA, AVX with FMA, else the portable build (see the [module doc](crate::isa)).
/// The crate that uses it depends on `multiversion`. Its callees are compiled for the chosen
/// instruction set only where they are inlined into it (`#[inline(always)]`).
///
/// ```
/// brooks::hot_kernel! {
///     /// y += a·x.
///     pub fn axpy(a: f64, x: &[f64], y: &mut [f64]) {
///         for (y, x) in y.iter_mut().zip(x) {
///             *y = a.mul_add(*x, *y);
///         }
///     }
/// }
/// let mut y = [1.0, 2.0];
/// axpy(2.0, &[3.0, 4.0], &mut y);
/// assert_eq!(y, [7.0, 10.0]);
/// ```
#[macro_export]
macro_rules! hot_kernel {
    ($(#[$attr:meta])* $vis:vis fn $($rest:tt)*) => {
        $(#[$attr])*
        // Never inlined into the caller: where the base target already has a variant's
        // features (`-C target-cpu=native`), multiversion calls it statically, and a whole
        // kernel inlined into its caller compiled worse (the cochlea took 78 µs per call
        // instead of 47 µs on an AVX-512 Xeon).
        #[inline(never)]
        #[multiversion::multiversion(targets(
            "x86_64+avx+avx2+fma+avx512f+avx512bw+avx512cd+avx512dq+avx512vl",
            "x86_64+avx+avx2+fma",
            "x86_64+avx+fma",
        ))]
        $vis fn $($rest)*
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_vector_width_is_that_of_the_selected_instruction_set() {
        let expected = match selected() {
            "x86-64 AVX-512" => 512,
            "x86-64 AVX2+FMA" | "x86-64 AVX+FMA" => 256,
            _ => 128,
        };
        assert_eq!(vector_bits(), expected, "on {}", selected());
    }
}
