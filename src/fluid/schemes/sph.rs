//! Standard SPH (`method = "sph"`): the symmetric pressure gradient, Monaghan's artificial
//! viscosity and Morris's viscous term (formulas in [`super`]), each fluid–fluid pair evaluated
//! once and applied to both particles.

use super::Scheme;
use crate::Real;
use crate::fluid::forces::{
    Derivs, ForceError, ForceParams, Particles, SphConsts, diff, dot, pair_terms,
};
use crate::neighbors::NeighborList;
use rayon::prelude::*;

/// Fixed chunks of the pair-once SPH evaluation (independent of the thread count, so that the
/// sums, and the runs, are reproducible).
const SPH_CHUNKS: usize = 8;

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
    /// Per particle `i`, a first pass keeps the neighbours `j > i` inside the support, with
    /// their `x_ij` and `r²`, without branches (the list's skin makes about a third of them
    /// fall outside, an unpredictable test); the second pass evaluates the pair terms of those
    /// only. A chunk's buffer spans only the indices its pairs reach (from its first particle to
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
        // Per chunk: its first particle, dv/dt and dρ/dt from that index on, the largest |μ|.
        type Buf<T, const D: usize> = (usize, Vec<([T; D], T)>, T);
        let bufs: Vec<Buf<T, D>> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|ck| {
                let (lo, hi) = (ck * chunk, ((ck + 1) * chunk).min(n));
                let mut b = vec![zero; hi - lo];
                let mut mu_max = T::zero();
                // The kept neighbours of the current particle: index, x_ij, r².
                let mut cand: Vec<(u32, [T; D], T)> = Vec::new();
                for i in lo..hi {
                    // Each fluid pair once (j > i); ghosts (j ≥ n) only act on i. In the
                    // fluid's list (`cell_list_unsorted`) the larger indices follow the centre
                    // as one run (`NeighborList::upper`); any other list order works too, only
                    // more slowly.
                    let upper = nl.upper(i);
                    if cand.len() < upper.len() {
                        cand.resize(upper.len(), (0, [T::zero(); D], T::zero()));
                    }
                    let xi = parts.pos[i];
                    let mut m = 0;
                    for &j in upper {
                        let x = diff(&xi, &parts.pos[j as usize]);
                        let r2 = dot(&x, &x);
                        cand[m] = (j, x, r2);
                        m += ((j as usize > i) & (r2 < c.r2max)) as usize;
                    }
                    let mi = parts.mass[i];
                    let mut ai = zero;
                    for &(j, x, r2) in &cand[..m] {
                        let j = j as usize;
                        let t = pair_terms(fp, &c, parts, i, j, x, r2);
                        mu_max = mu_max.max(t.mu);
                        let mj = parts.mass[j];
                        for k in 0..D {
                            ai.0[k] += mj * (t.k * t.v[k] - t.g * t.x[k]);
                        }
                        ai.1 += mj * t.fd;
                        if j < n {
                            if j - lo >= b.len() {
                                b.resize(j - lo + 1, zero);
                            }
                            let bj = &mut b[j - lo];
                            for k in 0..D {
                                bj.0[k] += mi * (t.g * t.x[k] - t.k * t.v[k]);
                            }
                            bj.1 += mi * t.fd;
                        }
                    }
                    let bi = &mut b[i - lo];
                    for k in 0..D {
                        bi.0[k] += ai.0[k];
                    }
                    bi.1 += ai.1;
                }
                (lo, b, mu_max)
            })
            .collect();
        out.acc
            .par_iter_mut()
            .zip(out.drho.par_iter_mut())
            .enumerate()
            .with_min_len(1024)
            .for_each(|(i, (a, d))| {
                let mut s = zero;
                // Only chunks starting at or before i reach it (their pairs have j > i ≥ lo).
                for (lo, b, _) in bufs.iter().take(i / chunk + 1) {
                    if let Some(e) = b.get(i - lo) {
                        for k in 0..D {
                            s.0[k] += e.0[k];
                        }
                        s.1 += e.1;
                    }
                }
                *a = s.0;
                *d = s.1;
            });
        out.max_mu = bufs.iter().fold(out.max_mu, |m, b| m.max(b.2));
        Ok(())
    }
}
