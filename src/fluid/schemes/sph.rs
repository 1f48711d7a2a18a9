//! Standard SPH (`method = "sph"`): the symmetric pressure gradient, Monaghan's artificial
//! viscosity and Morris's viscous term (formulas in [`super`]), each fluid–fluid pair evaluated
//! once and applied to both particles.

use super::Scheme;
use crate::Real;
use crate::fluid::forces::{
    Derivs, ForceError, ForceParams, Particles, SphConsts, diff, dot, pair_factors,
};
use crate::neighbors::NeighborList;
use rayon::prelude::*;

/// Fixed chunks of the pair-once SPH evaluation (independent of the thread count, so that the
/// sums, and the runs, are reproducible).
const SPH_CHUNKS: usize = 8;

/// Pairs per block of the pair loop: the pair terms of a block are computed as straight-line
/// code over `LANES` pairs, which the compiler turns into vector code (one AVX2 register of
/// `f64`).
const LANES: usize = 4;

/// Particles per task of the sum of the chunks' buffers.
const SUM_BLOCK: usize = 1024;

/// Standard SPH.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sph;

impl<T: Real, const D: usize> Scheme<T, D> for Sph {
    fn name(&self) -> &'static str {
        "sph"
    }

    /// Each fluid–fluid pair once, applied to both particles (the pair terms are antisymmetric
    /// in `x_ij`, `v_ij`; `dρ` is symmetric), fluid–ghost pairs from the fluid side. The fluid
    /// particles are cut into `SPH_CHUNKS` (8) fixed ranges, each accumulating into its own buffer
    /// in a fixed order, and the buffers are summed in chunk order: the result does not depend
    /// on the scheduling. Equal to [`crate::fluid::forces::sph_particle`] for every particle up
    /// to rounding (tests/fluid.rs).
    ///
    /// Per particle `i`:
    /// 1. a first pass keeps the neighbours `j > i` inside the support, with their `x_ij` and
    ///    `r²`, without branches (the list's skin makes about a third of them fall outside, an
    ///    unpredictable test), into blocks of `LANES` (4) pairs, one array per quantity;
    /// 2. per block, the pair terms of its 4 pairs are computed together, as vector code (the
    ///    AVX2 copy of [`crate::wide`] where the CPU has it), from the same formula as
    ///    [`crate::fluid::forces::pair_terms`] ([`pair_factors`]), so the same bits;
    /// 3. then they are added, pair by pair in list order, to `i`'s sums and to `j`'s.
    ///
    /// A chunk's buffer spans only the indices its pairs reach (from its first particle to
    /// its largest fluid neighbour: a few cell rows beyond the chunk when the particles are
    /// sorted by cell), not all the particles.
    fn interactions(
        &self,
        fp: &ForceParams<T>,
        parts: &Particles<T, D>,
        nl: &NeighborList,
        out: &mut Derivs<T, D>,
    ) -> Result<(), ForceError> {
        let n = parts.n_fluid;
        let c = SphConsts::new::<D>(fp);
        let chunk = n.div_ceil(SPH_CHUNKS).max(1);
        let zero = ([T::zero(); D], T::zero());
        let bufs: Vec<Buf<T, D>> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|ck| {
                let (lo, hi) = (ck * chunk, ((ck + 1) * chunk).min(n));
                crate::wide::run(SphChunk {
                    fp,
                    c: &c,
                    parts,
                    nl,
                    lo,
                    hi,
                })
            })
            .collect();
        // Per particle, from zero, the buffers that reach it in chunk order (only chunks
        // starting at or before i reach it: their pairs have j > i ≥ lo); in blocks of
        // `SUM_BLOCK` particles, each buffer's overlap with the block added as one slice.
        out.acc
            .par_chunks_mut(SUM_BLOCK)
            .zip(out.drho.par_chunks_mut(SUM_BLOCK))
            .enumerate()
            .for_each(|(blk, (a, d))| {
                let start = blk * SUM_BLOCK;
                let end = start + a.len();
                a.fill(zero.0);
                d.fill(zero.1);
                for (lo, b, _) in &bufs {
                    let (from, to) = (start.max(*lo), end.min(lo + b.len()));
                    if from >= to {
                        continue;
                    }
                    let (a, d) = (&mut a[from - start..to - start], &mut d[from - start..]);
                    for ((ai, di), e) in a.iter_mut().zip(d).zip(&b[from - lo..to - lo]) {
                        for k in 0..D {
                            ai[k] += e.0[k];
                        }
                        *di += e.1;
                    }
                }
            });
        out.max_mu = bufs.iter().fold(out.max_mu, |m, b| m.max(b.2));
        Ok(())
    }
}

/// What a chunk gives: its first particle, `dv/dt` and `dρ/dt` from that index on, the largest
/// `|μ|`.
type Buf<T, const D: usize> = (usize, Vec<([T; D], T)>, T);

/// `LANES` kept neighbours of one particle: their indices, `x_ij` and `r²`, one array per
/// quantity (lanes past the particle's count hold stale values, computed and ignored).
#[derive(Clone, Copy)]
struct Block<T, const D: usize> {
    j: [u32; LANES],
    x: [[T; LANES]; D],
    r2: [T; LANES],
}

/// The particles `lo..hi` of the pair-once loop, as a [`crate::wide::Task`].
struct SphChunk<'a, T, const D: usize> {
    fp: &'a ForceParams<T>,
    c: &'a SphConsts<T>,
    parts: &'a Particles<T, D>,
    nl: &'a NeighborList,
    lo: usize,
    hi: usize,
}

impl<T: Real, const D: usize> crate::wide::Task for SphChunk<'_, T, D> {
    type Output = Buf<T, D>;

    #[inline(always)]
    fn call(self) -> Buf<T, D> {
        let SphChunk {
            fp,
            c,
            parts,
            nl,
            lo,
            hi,
        } = self;
        let n = parts.n_fluid;
        let zero = ([T::zero(); D], T::zero());
        let mut b = vec![zero; hi - lo];
        let mut mu_max = T::zero();
        let empty = Block {
            j: [0; LANES],
            x: [[T::zero(); LANES]; D],
            r2: [T::zero(); LANES],
        };
        // The kept neighbours of the current particle, in blocks of LANES.
        let mut cand: Vec<Block<T, D>> = Vec::new();
        for i in lo..hi {
            // Each fluid pair once (j > i); ghosts (j ≥ n) only act on i. In the fluid's list
            // (`cell_list_unsorted`) the larger indices follow the centre as one run, whose
            // length the list records (`NeighborList::upper`, no search); any other list
            // order works too, only more slowly.
            let upper = nl.upper(i);
            let blocks = upper.len().div_ceil(LANES);
            if cand.len() < blocks {
                cand.resize(blocks, empty);
            }
            let xi = parts.pos[i];
            let mut m = 0;
            // The largest fluid index of the row (i if none): `b` is grown to reach it before
            // the sums, so that the loop adding them calls nothing (a call inside it kept `i`'s
            // sums and `mu_max` in memory, not in registers: every vector register is
            // caller-saved).
            let mut jmax = i;
            for &j in upper {
                let x = diff(&xi, &parts.pos[j as usize]);
                let r2 = dot(&x, &x);
                let (bk, l) = (m / LANES, m % LANES);
                let blk = &mut cand[bk];
                blk.j[l] = j;
                for k in 0..D {
                    blk.x[k][l] = x[k];
                }
                blk.r2[l] = r2;
                m += ((j as usize > i) & (r2 < c.r2max)) as usize;
                jmax = jmax.max(if (j as usize) < n { j as usize } else { i });
            }
            if jmax - lo >= b.len() {
                b.resize(jmax - lo + 1, zero);
            }
            let mut ai = zero;
            for (bk, blk) in cand[..m.div_ceil(LANES)].iter().enumerate() {
                let t = block_terms(fp, c, parts, i, blk);
                for l in 0..(m - bk * LANES).min(LANES) {
                    mu_max = mu_max.max(t.mu[l]);
                    for k in 0..D {
                        ai.0[k] += t.a[k][l];
                    }
                    ai.1 += t.afd[l];
                    let j = blk.j[l] as usize;
                    if j < n {
                        let bj = &mut b[j - lo];
                        for k in 0..D {
                            bj.0[k] += t.b[k][l];
                        }
                        bj.1 += t.bfd[l];
                    }
                }
            }
            let bi = &mut b[i - lo];
            for k in 0..D {
                bi.0[k] += ai.0[k];
            }
            bi.1 += ai.1;
        }
        (lo, b, mu_max)
    }
}

/// The pair terms of a block, per lane: what `i` gains (`a`, `afd`), what `j` gains (`b`,
/// `bfd`) and `|μ_ij|`.
struct BlockTerms<T, const D: usize> {
    a: [[T; LANES]; D],
    afd: [T; LANES],
    b: [[T; LANES]; D],
    bfd: [T; LANES],
    mu: [T; LANES],
}

/// The pair terms of `i` with the `LANES` neighbours of `blk`, lane by lane, from
/// [`pair_factors`] (the formula of [`crate::fluid::forces::pair_terms`]): `i` gains `m_j (k v − g x)` and `m_j fd`, `j` gains `m_i (g x − k v)` and
/// `m_i fd`.
#[inline(always)]
fn block_terms<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    c: &SphConsts<T>,
    parts: &Particles<T, D>,
    i: usize,
    blk: &Block<T, D>,
) -> BlockTerms<T, D> {
    // Gather the neighbours' quantities into one array per quantity.
    let z = [T::zero(); LANES];
    let (mut vj, mut rj, mut pj, mut sj, mut mj) = ([z; D], z, z, z, z);
    for l in 0..LANES {
        let j = blk.j[l] as usize;
        let v = parts.vel[j];
        for k in 0..D {
            vj[k][l] = v[k];
        }
        rj[l] = parts.rho[j];
        pj[l] = parts.p_rho2[j];
        sj[l] = parts.sound[j];
        mj[l] = parts.mass[j];
    }
    let (vi, ri, pi, si, mi) = (
        parts.vel[i],
        parts.rho[i],
        parts.p_rho2[i],
        parts.sound[i],
        parts.mass[i],
    );
    let mut t = BlockTerms {
        a: [z; D],
        afd: z,
        b: [z; D],
        bfd: z,
        mu: z,
    };
    for l in 0..LANES {
        let r2 = blk.r2[l];
        let x: [T; D] = crate::real::arr(|k| blk.x[k][l]);
        let v: [T; D] = crate::real::arr(|k| vi[k] - vj[k][l]);
        let (g, kv, fd, mu) = pair_factors(
            fp,
            c,
            r2,
            dot(&v, &x),
            [ri, rj[l]],
            [pi, pj[l]],
            [si, sj[l]],
        );
        for k in 0..D {
            t.a[k][l] = mj[l] * (kv * v[k] - g * x[k]);
            t.b[k][l] = mi * (g * x[k] - kv * v[k]);
        }
        t.afd[l] = mj[l] * fd;
        t.bfd[l] = mi * fd;
        t.mu[l] = mu;
    }
    t
}
