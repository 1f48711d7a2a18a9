//! Wider vector registers where the CPU has them, chosen at run time.
//!
//! The MLS assembly (`mls::assemble`) is written as straight-line loops over blocks of 4
//! neighbours, which the compiler turns into vector code. The portable x86-64 baseline (SSE2)
//! holds 2 `f64` per register; [`run`] compiles the code a second time with AVX2 enabled (4
//! `f64`, 8 `f32`) and takes that copy when the CPU reports AVX2. It is used per row by
//! [`crate::mls::MlsStencil::build`], by the convergence study, and per particle by the MLS
//! fluid schemes. On the order-2 rows (`cargo bench --bench stencils -- order2_gradlap`,
//! `ldlt_f64` against `wide_f64`, six interleaved one-thread pairs on a 2-core AMD EPYC) the
//! AVX2 copy was faster in five pairs (1.17–1.82×) and slower in one (0.83×); an `mls-corr`
//! force evaluation gained about 15 %. The SPH pair loop computes its pair terms in blocks of 4
//! pairs in the AVX2 copy: on its own that gained nothing measurable (an in-process best-of-30
//! timing on a 2-core Xeon; most of the loop's time is its first pass over the neighbour list).
//! The density-noise diagnostic computes its kernel weights in it (with the in-support kernel
//! [`crate::kernel::Kernel::w_inside`], no branch: 2.5 → 1.1 ms per sample of the paper case).
//! A third copy with AVX-512F and AVX-512VL (32 vector registers instead of 16, the same
//! bits) was tried on the fluid's order-2 rows and gained nothing measurable (one thread, paper
//! case, 4.3–4.8 ms per evaluation either way), so the spilled partial sums of the assembly are
//! not what bounds it; it is not kept.
//!
//! **The results do not depend on the copy taken**: both execute the same IEEE operations in
//! the same order (Rust never fuses `a * b + c` into an FMA on its own, and AVX2 adds no other
//! rounding), so a run gives the same bits on any x86-64 CPU, with or without AVX2
//! (`tests/mls.rs`, `wide_copy_gives_the_same_bits`, compares the two copies bit for bit).

/// A piece of hot code for [`run`]. Implement [`call`](Task::call) with `#[inline(always)]`
/// (and keep what it calls `#[inline(always)]`), so that it is compiled into each copy.
pub trait Task {
    /// What it returns.
    type Output;
    /// Runs it.
    fn call(self) -> Self::Output;
}

/// Runs `task`, compiled with AVX2 enabled when the CPU has it (x86-64), else as is.
#[inline(always)]
pub fn run<K: Task>(task: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU reports AVX2, the only feature this copy is compiled with.
            return unsafe { run_avx2(task) };
        }
    }
    task.call()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn run_avx2<K: Task>(task: K) -> K::Output {
    task.call()
}

/// True when [`run`] takes the AVX2 copy on this CPU (for reports).
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
