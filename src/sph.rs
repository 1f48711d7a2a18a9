//! Classic SPH operators (the paper's Section 1 and Eqs. 13–15), in the same stencil shape as
//! the MLS ones: per-pair kernel gradients aligned with a CSR [`NeighborList`].
//!
//! With `∇_i W_ij = x_ij F_ij` ([`kernel_gradients`]), or the MLS-corrected `∇̃_i W_ij`
//! ([`MlsStencil::corrected_kernel_gradients`](crate::mls::MlsStencil::corrected_kernel_gradients)),
//! the same functions give plain and corrected SPH:
//!
//! - interpolation `⟨u⟩_i = Σ_j V_j u_j W_ij` and Shepard `Σ_j V_j u_j W_ij / Σ_j V_j W_ij`;
//! - gradients, [`GradientForm`]: (3) `Σ_j V_j u_j ∇_i W_ij`; (4±) `Σ_j V_j (u_j ∓ u_i) ∇_i W_ij`;
//!   (5) `(1/ρ_i) Σ_j m_j (u_j − u_i) ∇_i W_ij`; (6) `ρ_i Σ_j m_j (u_i/ρ_i² + u_j/ρ_j²) ∇_i W_ij`;
//! - the Morris Laplacian of a scalar (Eq. 14 with plain gradients, Eq. 15 with corrected ones):
//!   `∇²u_i ≈ Σ_j m_j 4/(ρ_i + ρ_j) · (x_ij · ∇_i W_ij)/(r_ij² + 0.01 h²) · (u_i − u_j)`.
//!   With plain gradients `x_ij · ∇_i W_ij = r_ij² F_ij`, finite for overlapping particles.

use crate::Real;
use crate::kernel::Kernel;
use crate::neighbors::NeighborList;
use crate::real::{dist2, dot, sub};
use rayon::prelude::*;

/// The regularisation `ε_v` of the Morris Laplacian and the artificial viscosity: `r² + ε_v h²`.
pub const MORRIS_EPS: f64 = 0.01;

/// The SPH gradient formulas of the paper's Eqs. 3–6.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GradientForm {
    /// Eq. 3: `Σ_j V_j u_j ∇_i W_ij`.
    Plain,
    /// Eq. 4 with the plus sign: `Σ_j V_j (u_j + u_i) ∇_i W_ij` (antisymmetric).
    Plus,
    /// Eq. 4 with the minus sign: `Σ_j V_j (u_j − u_i) ∇_i W_ij` (zero for constants).
    Minus,
    /// Eq. 5: `(1/ρ_i) Σ_j m_j (u_j − u_i) ∇_i W_ij`.
    Density,
    /// Eq. 6: `ρ_i Σ_j m_j (u_i/ρ_i² + u_j/ρ_j²) ∇_i W_ij` (conserves momentum).
    Symmetric,
}

/// `∇_i W_ij = x_ij F(r_ij, h)` for every pair of the list, aligned with its CSR indices.
pub fn kernel_gradients<T: Real, const D: usize, K: Kernel>(
    points: &[[T; D]],
    nl: &NeighborList,
    h: T,
) -> Vec<[T; D]> {
    let mut g = Vec::new();
    kernel_gradients_into::<T, D, K>(points, nl, h, &mut g);
    g
}

/// [`kernel_gradients`] into `g` (resized to the list; its allocation is reused, as a
/// time-stepping code rebuilds the gradients every step).
pub fn kernel_gradients_into<T: Real, const D: usize, K: Kernel>(
    points: &[[T; D]],
    nl: &NeighborList,
    h: T,
    g: &mut Vec<[T; D]>,
) {
    g.resize(nl.indices.len(), [T::zero(); D]);
    let rows = crate::mls::split_rows_mut(g, &nl.offsets);
    rows.into_par_iter().enumerate().for_each(|(i, row)| {
        for (o, &j) in row.iter_mut().zip(nl.neighbors(i)) {
            let x_ij = sub(&points[i], &points[j as usize]);
            *o = K::gradient::<T, D>(&x_ij, h);
        }
    });
}

/// `W_ij` for every pair of the list, aligned with its CSR indices.
pub fn kernel_values<T: Real, const D: usize, K: Kernel>(
    points: &[[T; D]],
    nl: &NeighborList,
    h: T,
) -> Vec<T> {
    (0..nl.len())
        .into_par_iter()
        .flat_map_iter(|i| {
            nl.neighbors(i)
                .iter()
                .map(move |&j| K::value::<T, D>(dist2(&points[i], &points[j as usize]).sqrt(), h))
        })
        .collect()
}

/// `⟨u⟩_i = Σ_j V_j u_j W_ij`.
pub fn interpolate<T: Real, const D: usize, K: Kernel>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h: T,
    u: &[T],
) -> Vec<T> {
    (0..nl.len())
        .into_par_iter()
        .map(|i| {
            nl.neighbors(i)
                .iter()
                .map(|&j| {
                    let j = j as usize;
                    volumes[j] * u[j] * K::value::<T, D>(dist2(&points[i], &points[j]).sqrt(), h)
                })
                .sum()
        })
        .collect()
}

/// Shepard interpolation `Σ_j V_j u_j W_ij / Σ_j V_j W_ij` (exact for constants).
pub fn shepard<T: Real, const D: usize, K: Kernel>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h: T,
    u: &[T],
) -> Vec<T> {
    (0..nl.len())
        .into_par_iter()
        .map(|i| {
            let (mut num, mut den) = (T::zero(), T::zero());
            for &j in nl.neighbors(i) {
                let j = j as usize;
                let vw = volumes[j] * K::value::<T, D>(dist2(&points[i], &points[j]).sqrt(), h);
                num += vw * u[j];
                den += vw;
            }
            num / den
        })
        .collect()
}

/// The SPH gradient of a scalar field at every centre, with per-pair kernel gradients `grad`
/// (plain or corrected) aligned with the list. `V_j = m_j / ρ_j`.
pub fn gradient<T: Real, const D: usize>(
    form: GradientForm,
    nl: &NeighborList,
    grad: &[[T; D]],
    masses: &[T],
    densities: &[T],
    u: &[T],
) -> Vec<[T; D]> {
    (0..nl.len())
        .into_par_iter()
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let (ui, rho_i) = (u[i], densities[i]);
            let mut g = [T::zero(); D];
            for (&j, gw) in nl.indices[r.clone()].iter().zip(&grad[r]) {
                let j = j as usize;
                let vj = masses[j] / densities[j];
                let c = match form {
                    GradientForm::Plain => vj * u[j],
                    GradientForm::Plus => vj * (u[j] + ui),
                    GradientForm::Minus => vj * (u[j] - ui),
                    GradientForm::Density => masses[j] * (u[j] - ui) / rho_i,
                    GradientForm::Symmetric => {
                        rho_i
                            * masses[j]
                            * (ui / (rho_i * rho_i) + u[j] / (densities[j] * densities[j]))
                    }
                };
                for d in 0..D {
                    g[d] += c * gw[d];
                }
            }
            g
        })
        .collect()
}

/// The Morris Laplacian of a scalar field (Eq. 14 with plain kernel gradients; Eq. 15, the
/// MLS-1-corrected variant, with corrected ones):
/// `Σ_j m_j 4/(ρ_i + ρ_j) (x_ij · ∇_i W_ij)/(r_ij² + 0.01 h²) (u_i − u_j)`.
pub fn laplacian_morris<T: Real, const D: usize>(
    points: &[[T; D]],
    nl: &NeighborList,
    grad: &[[T; D]],
    masses: &[T],
    densities: &[T],
    h: T,
    u: &[T],
) -> Vec<T> {
    let eta2 = T::c(MORRIS_EPS) * h * h;
    (0..nl.len())
        .into_par_iter()
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let mut s = T::zero();
            for (&j, gw) in nl.indices[r.clone()].iter().zip(&grad[r]) {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let x_ij = sub(&points[i], &points[j]);
                let r2 = dot(&x_ij, &x_ij);
                s += masses[j] * T::c(4.0) / (densities[i] + densities[j]) * dot(&x_ij, gw)
                    / (r2 + eta2)
                    * (u[i] - u[j]);
            }
            s
        })
        .collect()
}
