//! Wider vector registers where the CPU has them, chosen at run time.
//!
//! The MLS assembly (`mls::assemble`) is written as straight-line loops over blocks of 4
//! neighbours, which the compiler turns into vector code. The portable x86-64 baseline (SSE2)
//! holds 2 `f64` per register; [`run`] compiles the code a second time with AVX2 and FMA
//! enabled (4 `f64`, 8 `f32`; fused multiply-adds) and takes that copy when the CPU reports
//! both (every x86-64 CPU with AVX2 since 2013 has FMA). It is used per row by
//! [`crate::mls::MlsStencil::build`], by the convergence study, and per particle by the MLS
//! fluid schemes. On the order-2 rows (`cargo bench --bench stencils -- order2_gradlap`, then
//! `ldlt_f64`, the portable copy, against `wide_f64`, six interleaved one-thread pairs on a
//! 2-core AMD EPYC, before the fused multiply-adds below) the
//! AVX2 copy was faster in five pairs (1.17–1.82×) and slower in one (0.83×); an `mls-corr`
//! force evaluation gained about 15 %. The SPH pair loop computes its pair terms in blocks of 4
//! pairs in the AVX2 copy: on its own that gained nothing measurable (an in-process best-of-30
//! timing on a 2-core Xeon; most of the loop's time is its first pass over the neighbour list).
//! The density-noise diagnostic computes its kernel weights in it (with the in-support kernel
//! [`crate::kernel::Kernel::w_inside`], no branch: 2.5 → 1.1 ms per sample of the paper case).
//! A third copy with AVX-512F and AVX-512VL (32 vector registers instead of 16, the same
//! bits) was tried on the fluid's order-2 rows and gained nothing measurable (one thread, paper
//! case, 4.3–4.8 ms per evaluation either way), so the spilled partial sums of the assembly are
//! not what bounds it; it is not kept. Nor is a hand-written AVX2 kernel of the 2D order-2
//! assembly (`f64`, quadratic basis, Wendland C2: one 256-bit register per basis component and
//! 15 register accumulators, the same operations in the same order, so the same bits): on the
//! paper case it took about 28 % of the samples of `mls-corr`'s interactions in `perf`, and
//! the interactions ran no faster than with the generic loop (one thread, in-process p10 of 40
//! repeats, three runs interleaved with the generic build: generic 10.0–11.7 ms, hand-written
//! 10.2–12.6 ms), so the generic loop compiled here is already close to what the vector units
//! give. Splitting the assembly into a weights pass and a sums pass changed nothing measurable
//! either.
//!
//! **Fused multiply-adds.** The MLS assembly's products into `M`, the projection of the rows and
//! the MLS schemes' sums over their rows are written as `a.mul_add(b, c)`: `a b + c` with one
//! rounding. In the AVX2 copy that is one instruction (`vfmadd`) instead of a multiply and an
//! add, and the interactions of `mls-corr` and `mls` got about 4 % cheaper (the paper case
//! after 300 steps, one thread, best of repeats of the two builds alternated: 5.69 → 5.44 ms
//! and 6.51 → 6.28 ms; December 2026). The gain is small because the CPUs measured (AMD Zen)
//! have separate pipes for adds and for multiplies, so a multiply and an add were already
//! issued side by side; the fused form saves instructions, not pipe cycles. Rust never fuses
//! `a * b + c` on its own, so everything else keeps its separate roundings.
//!
//! **The results do not depend on the copy taken**: both execute the same IEEE operations in
//! the same order (`mul_add` is the correctly rounded fused operation in either: the vector
//! instruction here, the C library's `fma` in the baseline copy, slower but exact, and AVX2
//! adds no other rounding), so a run gives the same bits on any x86-64 CPU, with or without
//! AVX2 (`tests/mls.rs`, `wide_copy_gives_the_same_bits`, compares the two copies bit for
//! bit).
//!
//! **The price of the same bits** is paid on a CPU without AVX2 and FMA (or one whose
//! hypervisor hides them): there every fused multiply-add is a call, and the loops around them
//! are not vectorised. The order-2 2D gradient-and-Laplacian rows took 3.2 ms in the baseline
//! copy against 0.30–0.34 ms in the AVX2 copy (`cargo bench --bench stencils`,
//! `order2_gradlap_baseline_f64` against `order2_gradlap_ldlt_f64`, two rounds; December 2026),
//! and 0.49–0.54 ms at commit `8143ccc` (the portable code then, without fused multiply-adds
//! and without the assembly's later changes; the same bench, alternated). Separate
//! roundings in the baseline copy would win that back, but a run would then depend on the CPU.
//! Code outside [`run`] takes the baseline copy too, which is why the public per-row
//! functions ([`crate::mls::stencil_row`], [`crate::mls::stencil_row_projected`]) call [`run`]
//! themselves.

/// A piece of hot code for [`run`]. Implement [`call`](Task::call) with `#[inline(always)]`
/// (and keep what it calls `#[inline(always)]`), so that it is compiled into each copy.
pub trait Task {
    /// What it returns.
    type Output;
    /// Runs it.
    fn call(self) -> Self::Output;
}

/// Runs `task`, compiled with AVX2 and FMA enabled when the CPU has them (x86-64), else as is.
#[inline(always)]
pub fn run<K: Task>(task: K) -> K::Output {
    #[cfg(target_arch = "x86_64")]
    {
        if avx2() {
            // SAFETY: the CPU reports AVX2 and FMA, the only features this copy is compiled
            // with.
            return unsafe { run_avx2(task) };
        }
    }
    task.call()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn run_avx2<K: Task>(task: K) -> K::Output {
    task.call()
}

/// Set by [`set_baseline_only`].
static BASELINE_ONLY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// With `true`, [`run`] takes the portable baseline copy from now on, in every thread, even
/// where the CPU has AVX2 and FMA; `false` (the default) restores the choice by the CPU. For
/// checking that a result does not depend on the copy (`tests/mls.rs` compares the stencil rows
/// of the two bit for bit) and for timing the baseline (`benches/stencils.rs`). Results do not
/// change, only speed: the baseline's fused multiply-adds are calls of the library's `fma`,
/// not one instruction, and its loops are not vectorised with them.
pub fn set_baseline_only(on: bool) {
    BASELINE_ONLY.store(on, std::sync::atomic::Ordering::Relaxed);
}

/// True when [`run`] takes the AVX2 (and FMA) copy on this CPU (also for reports): the CPU has
/// both, and [`set_baseline_only`] is not in force.
#[inline(always)]
pub fn avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        !BASELINE_ONLY.load(std::sync::atomic::Ordering::Relaxed)
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Writes the indices `idx[t]` of the entries with `d2[t] < r2` to the front of `out`, in
/// order; returns their number (`out.len() ≥ d2.len() = idx.len()`; what lies beyond the kept
/// ones is unspecified).
///
/// The neighbour search's compaction: with AVX2 (and `T` being `f64` or `f32`) 4 entries at a
/// time, the kept ones packed by a byte shuffle chosen by the mask of the comparison (one
/// 16-byte store and a population count per 4 entries, against a store and an add per entry
/// in the branch-free scalar loop, which took about a quarter of a list build of the paper's
/// case in a profile); else that scalar loop. Both keep the same entries in the same order (the
/// comparison is the same, false for NaN).
#[inline(always)]
pub fn compact_below<T: crate::Real>(d2: &[T], idx: &[u32], r2: T, out: &mut [u32]) -> usize {
    assert!(d2.len() == idx.len() && out.len() >= idx.len());
    #[cfg(target_arch = "x86_64")]
    {
        use std::any::TypeId;
        if std::arch::is_x86_feature_detected!("avx2") {
            let (len, r) = (d2.len(), r2.f64());
            if TypeId::of::<T>() == TypeId::of::<f64>() {
                // SAFETY: AVX2 is reported; `T` is `f64`, so the slice is one of `f64`.
                return unsafe {
                    let d = std::slice::from_raw_parts(d2.as_ptr() as *const f64, len);
                    compact_f64_avx2(d, idx, r, out)
                };
            }
            if TypeId::of::<T>() == TypeId::of::<f32>() {
                // SAFETY: as above, for `f32` (`r2` converts back exactly).
                return unsafe {
                    let d = std::slice::from_raw_parts(d2.as_ptr() as *const f32, len);
                    compact_f32_avx2(d, idx, r as f32, out)
                };
            }
        }
    }
    compact_scalar(d2, idx, r2, out)
}

/// [`compact_below`] without branches, one entry at a time.
#[inline(always)]
fn compact_scalar<T: crate::Real>(d2: &[T], idx: &[u32], r2: T, out: &mut [u32]) -> usize {
    let mut m = 0usize;
    for (&d, &j) in d2.iter().zip(idx) {
        out[m] = j;
        m += (d < r2) as usize;
    }
    m
}

/// The byte shuffles of [`compact_below`]: for each 4-bit mask, the bytes of the kept 32-bit
/// lanes in order, then zeros (`0x80`).
#[cfg(target_arch = "x86_64")]
const PACK: [[u8; 16]; 16] = {
    let mut t = [[0x80u8; 16]; 16];
    let mut mask = 0;
    while mask < 16 {
        let (mut k, mut lane) = (0, 0);
        while lane < 4 {
            if mask & (1 << lane) != 0 {
                let mut b = 0;
                while b < 4 {
                    t[mask][4 * k + b] = (4 * lane + b) as u8;
                    b += 1;
                }
                k += 1;
            }
            lane += 1;
        }
        mask += 1;
    }
    t
};

/// [`compact_below`] for `f64` with AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn compact_f64_avx2(d2: &[f64], idx: &[u32], r2: f64, out: &mut [u32]) -> usize {
    use std::arch::x86_64::*;
    let r = _mm256_set1_pd(r2);
    // SAFETY (of the load): `pack_kept` asks for the mask of entries `t..t + 4 ≤ d2.len()`.
    let (m, t) = pack_kept(idx, out, |t| unsafe {
        let d = _mm256_loadu_pd(d2.as_ptr().add(t));
        _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(d, r)) as usize
    });
    m + compact_scalar(&d2[t..], &idx[t..], r2, &mut out[m..])
}

/// [`compact_below`] for `f32` with AVX2 (4 entries at a time, as for `f64`).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn compact_f32_avx2(d2: &[f32], idx: &[u32], r2: f32, out: &mut [u32]) -> usize {
    use std::arch::x86_64::*;
    let r = _mm_set1_ps(r2);
    // SAFETY (of the load): as for `f64`.
    let (m, t) = pack_kept(idx, out, |t| unsafe {
        let d = _mm_loadu_ps(d2.as_ptr().add(t));
        _mm_movemask_ps(_mm_cmplt_ps(d, r)) as usize
    });
    m + compact_scalar(&d2[t..], &idx[t..], r2, &mut out[m..])
}

/// The loop of [`compact_below`] with AVX2 over the whole blocks of 4 entries of `idx`:
/// `mask(t)` gives the kept ones of entries `t..t + 4` (bit `k` for entry `t + k`), which are
/// packed to `out[m..]` by a byte shuffle. Returns `m` and the first entry not done.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
fn pack_kept(idx: &[u32], out: &mut [u32], mask: impl Fn(usize) -> usize) -> (usize, usize) {
    use std::arch::x86_64::*;
    assert!(out.len() >= idx.len());
    let n = idx.len();
    let (mut m, mut t) = (0usize, 0usize);
    while t + 4 <= n {
        let keep = mask(t) & 15;
        // SAFETY: `t + 4 ≤ n` for the load; the store writes `out[m..m + 4]` with `m ≤ t`, so
        // within `out` (`out.len() ≥ n`).
        unsafe {
            let j = _mm_loadu_si128(idx.as_ptr().add(t) as *const __m128i);
            let s = _mm_loadu_si128(PACK[keep].as_ptr() as *const __m128i);
            _mm_storeu_si128(
                out.as_mut_ptr().add(m) as *mut __m128i,
                _mm_shuffle_epi8(j, s),
            );
        }
        m += keep.count_ones() as usize;
        t += 4;
    }
    (m, t)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The AVX2 compaction keeps exactly the entries of the scalar loop, in the same order, for
    /// every length from 0 to 40 (every tail), with NaN and values equal to the bound.
    #[test]
    fn compaction_equals_the_scalar_loop() {
        fn check<T: crate::Real>() {
            let mut x = 99u64;
            for len in 0..=40usize {
                for _ in 0..20 {
                    let d2: Vec<T> = (0..len)
                        .map(|_| {
                            x = x
                                .wrapping_mul(6364136223846793005)
                                .wrapping_add(1442695040888963407);
                            match x >> 60 {
                                0 => T::nan(),
                                1 => T::one(),
                                _ => T::c((x >> 11) as f64 / (1u64 << 53) as f64 * 2.0),
                            }
                        })
                        .collect();
                    let idx: Vec<u32> = (0..len as u32).map(|k| 3 * k + 1).collect();
                    let (mut a, mut b) = (vec![0u32; len], vec![0u32; len]);
                    let ma = compact_below(&d2, &idx, T::one(), &mut a);
                    let mb = compact_scalar(&d2, &idx, T::one(), &mut b);
                    assert_eq!(ma, mb, "{} len {len}", T::NAME);
                    assert_eq!(a[..ma], b[..mb], "{} len {len}", T::NAME);
                }
            }
        }
        check::<f64>();
        check::<f32>();
    }
}
