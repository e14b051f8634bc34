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

/// The instruction set the hot kernels run on, as the benchmarks report it.
pub fn selected() -> &'static str {
    #[cfg(target_arch = "x86_64")]
    {
        let avx512 = std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512bw")
            && std::arch::is_x86_feature_detected!("avx512cd")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx512vl");
        let fma = std::arch::is_x86_feature_detected!("fma") && std::arch::is_x86_feature_detected!("avx");
        if avx512 && fma && std::arch::is_x86_feature_detected!("avx2") {
            return "x86-64 AVX-512";
        }
        if fma && std::arch::is_x86_feature_detected!("avx2") {
            return "x86-64 AVX2+FMA";
        }
        if fma {
            return "x86-64 AVX+FMA";
        }
        "x86-64 baseline (SSE2)"
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        std::env::consts::ARCH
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
