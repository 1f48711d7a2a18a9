//! Standard SPH (`method = "sph"`): the symmetric pressure gradient, Monaghan's artificial
//! viscosity and Morris's viscous term (formulas in [`super`]), each fluid–fluid pair evaluated
//! once and applied to both particles.

use super::Scheme;
use crate::Real;
use crate::fluid::forces::{Derivs, ForceError, ForceParams, Particles, SphConsts, sph_pair};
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
        // Per chunk: dv/dt and dρ/dt for every fluid particle, and the largest |μ|.
        type Buf<T, const D: usize> = (Vec<([T; D], T)>, T);
        let bufs: Vec<Buf<T, D>> = (0..n.div_ceil(chunk))
            .into_par_iter()
            .map(|ck| {
                let mut b = vec![([T::zero(); D], T::zero()); n];
                let mut mu_max = T::zero();
                for i in ck * chunk..((ck + 1) * chunk).min(n) {
                    let mi = parts.mass[i];
                    let mut ai = ([T::zero(); D], T::zero());
                    for &j in nl.neighbors(i) {
                        let j = j as usize;
                        // Each fluid pair once (j > i); ghosts (j ≥ n) only act on i.
                        if j <= i {
                            continue;
                        }
                        let Some(t) = sph_pair(fp, &c, parts, i, j) else {
                            continue;
                        };
                        mu_max = mu_max.max(t.mu);
                        let mj = parts.mass[j];
                        for k in 0..D {
                            ai.0[k] += mj * (t.k * t.v[k] - t.g * t.x[k]);
                        }
                        ai.1 += mj * t.fd;
                        if j < n {
                            let bj = &mut b[j];
                            for k in 0..D {
                                bj.0[k] += mi * (t.g * t.x[k] - t.k * t.v[k]);
                            }
                            bj.1 += mi * t.fd;
                        }
                    }
                    let bi = &mut b[i];
                    for k in 0..D {
                        bi.0[k] += ai.0[k];
                    }
                    bi.1 += ai.1;
                }
                (b, mu_max)
            })
            .collect();
        out.acc
            .par_iter_mut()
            .zip(out.drho.par_iter_mut())
            .enumerate()
            .for_each(|(i, (a, d))| {
                let mut s = ([T::zero(); D], T::zero());
                for (b, _) in &bufs {
                    for k in 0..D {
                        s.0[k] += b[i].0[k];
                    }
                    s.1 += b[i].1;
                }
                *a = s.0;
                *d = s.1;
            });
        out.max_mu = bufs.iter().fold(out.max_mu, |m, b| m.max(b.1));
        Ok(())
    }
}
