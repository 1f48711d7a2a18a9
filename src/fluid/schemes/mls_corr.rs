//! MLS-corrected SPH (`method = "mls-corr"`): the SPH momentum and continuity equations with
//! `∇_i W_ij` replaced by the order-2 corrected kernel gradient `∇̃_i W_ij` (Eq. 18), and the
//! viscous term by `ν (∇²v)_i` from the order-2 MLS Laplacian (Eq. 17). Formulas in [`super`].

use super::{MlsRow, Scheme, mls_interactions};
use crate::Real;
use crate::fluid::forces::{
    Derivs, FluidKernel, ForceError, ForceParams, One, Particles, artificial_of, diff, dot,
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
    // The particle arrays cut to one length: the bounds check of `pos[j]` covers the others.
    let n = parts.pos.len();
    let (pos, vel, rho, prr, snd) = (
        &parts.pos[..n],
        &parts.vel[..n],
        &parts.rho[..n],
        &parts.p_rho2[..n],
        &parts.sound[..n],
    );
    let (xi, vi, pri, rhoi, ci) = (pos[i], vel[i], prr[i], rho[i], snd[i]);
    let mut one: One<T, D> = One {
        fallback: info.fell_back,
        ..Default::default()
    };
    let mut lap = [T::zero(); D];
    for (&j, row) in nb.iter().zip(rows) {
        let j = j as usize;
        // `nb` leaves the centre out (`close_neighbours`).
        debug_assert!(j != i);
        let grad: [T; D] = crate::real::arr(|k| row[k]);
        let alap = row[D];
        let x = diff(&xi, &pos[j]);
        let r2 = dot(&x, &x);
        // `nb` holds the neighbours within 2h only (`close_neighbours`), so every pair has Π_ij.
        debug_assert!(r2 < FluidKernel::radius(h) * FluidKernel::radius(h));
        let v = diff(&vi, &vel[j]);
        let rj = rho[j];
        let inv_rs = T::one() / (rhoi + rj);
        let (pi_ij, mu) =
            artificial_of(fp, ci + snd[j], dot(&v, &x), T::one() / (r2 + eta2), inv_rs);
        // A plain comparison (μ is never NaN for finite input; `max` would test for it).
        if mu > one.mu {
            one.mu = mu;
        }
        // u_ji = u_j − u_i = −v_ij.
        for k in 0..D {
            lap[k] = (-alap).mul_add(v[k], lap[k]);
        }
        // m_j ∇̃_i W_ij = m_j α_ij / V_j = ρ_j α_ij.
        let pc = -rj * (pri + prr[j] + pi_ij);
        for k in 0..D {
            one.acc[k] = pc.mul_add(grad[k], one.acc[k]);
        }
        one.drho = rj.mul_add(dot(&v, &grad), one.drho);
    }
    one.nu = fp.nu;
    for k in 0..D {
        one.acc[k] += fp.nu * lap[k];
    }
    one
}
