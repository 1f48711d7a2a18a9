//! MLS-corrected SPH (`method = "mls-corr"`): the SPH momentum and continuity equations with
//! `∇_i W_ij` replaced by the order-2 corrected kernel gradient `∇̃_i W_ij` (Eq. 18), and the
//! viscous term by `ν (∇²v)_i` from the order-2 MLS Laplacian (Eq. 17). Formulas in [`super`].

use super::{MlsRow, Scheme, mls_interactions};
use crate::Real;
use crate::fluid::forces::{
    Derivs, FluidKernel, ForceError, ForceParams, One, Particles, artificial, diff, dot,
};
use crate::kernel::Kernel;
use crate::mls::{Dim, MlsDim, RowInfo};
use crate::neighbors::NeighborList;
use crate::solve::SymSolver;
use crate::sph::MORRIS_EPS;
use std::marker::PhantomData;

/// MLS-corrected SPH with the solver `S` for the MLS systems.
#[derive(Clone, Copy, Debug, Default)]
pub struct MlsCorrected<S> {
    _s: PhantomData<S>,
}

impl<T: Real, const D: usize, S: SymSolver> Scheme<T, D> for MlsCorrected<S>
where
    Dim<D>: MlsDim<D>,
{
    fn name(&self) -> &'static str {
        "mls-corr"
    }

    fn interactions(
        &self,
        fp: &ForceParams<T>,
        parts: &Particles<T, D>,
        nl: &NeighborList,
        out: &mut Derivs<T, D>,
    ) -> Result<(), ForceError> {
        mls_interactions::<T, D, S, _>(fp, parts, nl, out, |i, nb, rows, info| {
            particle(fp, parts, i, nb, rows, info)
        })
    }
}

/// The scheme's terms for fluid particle `i` from its neighbours `nb` and their MLS rows.
#[inline(always)]
fn particle<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    i: usize,
    nb: &[u32],
    rows: &[MlsRow<T, D>],
    info: RowInfo,
) -> One<T, D>
where
    Dim<D>: MlsDim<D>,
{
    let h = fp.h;
    let eta2 = T::c(MORRIS_EPS) * h * h;
    let r2max = FluidKernel::radius(h) * FluidKernel::radius(h);
    let (xi, vi, pri, rhoi) = (parts.pos[i], parts.vel[i], parts.p_rho2[i], parts.rho[i]);
    let mut one: One<T, D> = One {
        fallback: info.fell_back,
        ..Default::default()
    };
    let mut lap = [T::zero(); D];
    for (&j, row) in nb.iter().zip(rows) {
        let j = j as usize;
        if j == i {
            continue;
        }
        let grad: [T; D] = crate::real::arr(|k| row[k]);
        let alap = row[D];
        let x = diff(&xi, &parts.pos[j]);
        let r2 = dot(&x, &x);
        let v = diff(&vi, &parts.vel[j]);
        let (pi_ij, mu) = if r2 < r2max {
            let inv_rs = T::one() / (rhoi + parts.rho[j]);
            artificial(fp, parts, i, j, dot(&v, &x), T::one() / (r2 + eta2), inv_rs)
        } else {
            (T::zero(), T::zero())
        };
        one.mu = one.mu.max(mu);
        // u_ji = u_j − u_i = −v_ij.
        for k in 0..D {
            lap[k] -= alap * v[k];
        }
        // m_j ∇̃_i W_ij = m_j α_ij / V_j = ρ_j α_ij.
        let rj = parts.rho[j];
        let pc = -rj * (pri + parts.p_rho2[j] + pi_ij);
        for k in 0..D {
            one.acc[k] += pc * grad[k];
        }
        one.drho += rj * dot(&v, &grad);
    }
    one.nu = fp.nu;
    for k in 0..D {
        one.acc[k] += fp.nu * lap[k];
    }
    one
}
