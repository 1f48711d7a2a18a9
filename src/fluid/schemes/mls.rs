//! Direct MLS (`method = "mls"`): `dρ_i/dt = −ρ_i (∇·v)_i`,
//! `dv_i/dt = −(∇P)_i/ρ_i + ν_i (∇²v)_i`, all derivatives from order-2 MLS, with the
//! free-surface switch of the pressure gradient and the adaptive viscosity `ν_i`. Formulas in
//! [`super`].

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

/// Direct order-2 MLS with the solver `S` for the MLS systems.
#[derive(Clone, Copy, Debug, Default)]
pub struct DirectMls<S> {
    _s: PhantomData<S>,
}

impl<T: Real, const D: usize, S: SymSolver> Scheme<T, D> for DirectMls<S>
where
    Dim<D>: MlsDim<D>,
{
    fn name(&self) -> &'static str {
        "mls"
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
    let (pos, vel, press) = (&parts.pos[..n], &parts.vel[..n], &parts.press[..n]);
    let (xi, vi, pi, rhoi) = (pos[i], vel[i], press[i], parts.rho[i]);
    let mut one: One<T, D> = One {
        fallback: info.fell_back,
        ..Default::default()
    };
    let mut lap = [T::zero(); D];
    let mut grad_p = [T::zero(); D];
    let mut div = T::zero();
    // Σ_j α_ij, the anchor vector of the difference form.
    let mut anchor = [T::zero(); D];
    for (&j, row) in nb.iter().zip(rows) {
        let j = j as usize;
        // `nb` leaves the centre out (`close_neighbours`).
        debug_assert!(j != i);
        let grad: [T; D] = crate::real::arr(|k| row[k]);
        let alap = row[D];
        let x = diff(&xi, &pos[j]);
        let r2 = dot(&x, &x);
        // `nb` holds the neighbours within 2h only (`close_neighbours`).
        debug_assert!(r2 < FluidKernel::radius(h) * FluidKernel::radius(h));
        let v = diff(&vi, &vel[j]);
        // |μ_ij| of the artificial viscosity, for the time step only (no Π_ij: its sound
        // speeds and densities are not needed, and the unused product is dropped).
        let inv_e = T::one() / (r2 + eta2);
        let mu = artificial_of(fp, T::zero(), dot(&v, &x), inv_e, T::zero()).1;
        // A plain comparison (μ is never NaN for finite input; `max` would test for it).
        if mu > one.mu {
            one.mu = mu;
        }
        // u_ji = u_j − u_i = −v_ij.
        for k in 0..D {
            lap[k] = (-alap).mul_add(v[k], lap[k]);
        }
        let pj = press[j];
        for k in 0..D {
            grad_p[k] = grad[k].mul_add(pj, grad_p[k]);
            anchor[k] += grad[k];
        }
        div -= dot(&grad, &v);
    }
    // (∇P)_i = Σ_j α_ij P_j − (1 − 2θ_i) P_i Σ_j α_ij: the difference form at θ = 0, the sum
    // form at θ = 1.
    let theta = match fp.surface {
        Some((lo, hi)) => {
            let s = h * dot(&anchor, &anchor).sqrt();
            ((s - lo) / (hi - lo)).max(T::zero()).min(T::one())
        }
        None => T::zero(),
    };
    let self_p = pi * (T::one() - T::c(2.0) * theta);
    for k in 0..D {
        grad_p[k] -= self_p * anchor[k];
    }
    let nu = if div < T::zero() {
        fp.nu + fp.mls_visc_factor * fp.alpha * fp.tait.c0 * h
    } else {
        fp.nu
    };
    one.nu = nu;
    for k in 0..D {
        one.acc[k] += -grad_p[k] / rhoi + nu * lap[k];
    }
    one.drho = -rhoi * div;
    one
}
