//! The operators as [faer](https://docs.rs/faer) sparse matrices (feature `sparse`, on by
//! default): [`MlsStencil::to_sparse`] for every MLS derivative and [`sph_gradient_matrix`],
//! [`morris_laplacian_matrix`] for the SPH ones, ready for faer's sparse LU and products.
//!
//! Every matrix is `SparseRowMat<usize, T>` with **row = target (centre `i`), column = source
//! (neighbour `j`)**; `A u` gives the operator at every centre to round-off. Terms in `u_i` (the
//! `− u_i` of the difference forms, the `+ u_i` of the plus form, the `u_i/ρ_i²` of the
//! symmetric form, the `u_i` of Morris' `u_i − u_j`) are gathered on the diagonal; see
//! [`operators`](crate::operators) for the MLS case:
//! `A_ij = α_ij[k]`, `A_ii = −Σ_{j≠i} α_ij[k]`.
//!
//! The SPH gradients of [`sph::gradient`](crate::sph::gradient), component `a`, with per-pair
//! kernel gradients `g_ij = ∇_i W_ij` and `V_j = m_j / ρ_j`:
//!
//! | form | `A_ij` (j ≠ i) | `A_ii` |
//! |---|---|---|
//! | `Plain` | `V_j g_ij` | `V_i g_ii` |
//! | `Plus` | `V_j g_ij` | `Σ_j V_j g_ij + V_i g_ii` |
//! | `Minus` | `V_j g_ij` | `−Σ_{j≠i} V_j g_ij` |
//! | `Density` | `(m_j/ρ_i) g_ij` | `−Σ_{j≠i} (m_j/ρ_i) g_ij` |
//! | `Symmetric` | `ρ_i m_j/ρ_j² g_ij` | `Σ_j (m_j/ρ_i) g_ij + ρ_i m_i/ρ_i² g_ii` |
//!
//! (`g_ii = 0` for the crate's kernels.) The Morris Laplacian
//! `Σ_j c_ij (u_i − u_j)`, `c_ij = m_j 4/(ρ_i + ρ_j) (x_ij·g_ij)/(r_ij² + 0.01 h²)`, has
//! `A_ij = −c_ij` and `A_ii = Σ_{j≠i} c_ij`.

use crate::Real;
use crate::basis::Basis;
use crate::mls::{MlsStencil, StencilError};
use crate::neighbors::NeighborList;
use crate::operators::{Component, Csr};
use crate::real::{dot, sub};
use crate::sph::{GradientForm, MORRIS_EPS};
use faer::sparse::{SparseRowMat, SymbolicSparseRowMat};
use rayon::prelude::*;

impl<T: Real> Csr<T> {
    /// The same matrix as a faer `SparseRowMat` (the arrays are moved, not copied).
    pub fn into_faer(self) -> SparseRowMat<usize, T> {
        let sym = SymbolicSparseRowMat::new_checked(
            self.nrows,
            self.ncols,
            self.offsets,
            None,
            self.indices,
        );
        SparseRowMat::new(sym, self.values)
    }
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>> MlsStencil<T, D, N, B> {
    /// One [`Component`] (a gradient component, a Hessian entry, the Laplacian or the
    /// divergence) as a faer sparse matrix: [`csr`](Self::csr) converted. Row = target, column
    /// = source, the difference form's `− u_i` on the diagonal (see the [module docs](self)).
    pub fn to_sparse(&self, component: Component) -> Result<SparseRowMat<usize, T>, StencilError> {
        Ok(self.csr(component)?.into_faer())
    }
}

/// Checks the lengths of the SPH operators' per-point and per-pair inputs.
fn check_sph<T, const D: usize>(
    nl: &NeighborList,
    grad: &[[T; D]],
    masses: &[T],
    densities: &[T],
) -> Result<(), StencilError> {
    if grad.len() != nl.n_pairs() {
        return Err(StencilError::BadParameter(format!(
            "{} kernel gradients given for {} neighbour pairs; give one per pair of the list",
            grad.len(),
            nl.n_pairs()
        )));
    }
    if masses.len() != nl.len() || densities.len() != nl.len() {
        return Err(StencilError::BadParameter(format!(
            "{} masses and {} densities given for {} points; give one of each per point",
            masses.len(),
            densities.len(),
            nl.len()
        )));
    }
    Ok(())
}

/// Component `axis` of the SPH gradient [`sph::gradient`](crate::sph::gradient) with `form`
/// as an `n × n` faer matrix (see the [module docs](self) for the entries).
pub fn sph_gradient_matrix<T: Real, const D: usize>(
    form: GradientForm,
    nl: &NeighborList,
    grad: &[[T; D]],
    masses: &[T],
    densities: &[T],
    axis: usize,
) -> Result<SparseRowMat<usize, T>, StencilError> {
    check_sph(nl, grad, masses, densities)?;
    if axis >= D {
        return Err(StencilError::BadParameter(format!(
            "gradient axis {axis} does not exist in {D}D: use 0..{D}"
        )));
    }
    let n = nl.len();
    let rows = (0..n)
        .into_par_iter()
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let rho_i = densities[i];
            let mut row = Vec::with_capacity(r.len() + 1);
            let mut diag = T::zero();
            for (&j, gw) in nl.indices[r.clone()].iter().zip(&grad[r]) {
                let j = j as usize;
                let g = gw[axis];
                let vj = masses[j] / densities[j];
                // (coefficient of u_j, coefficient of u_i) of the pair's term.
                let (cj, ci) = match form {
                    GradientForm::Plain => (vj * g, T::zero()),
                    GradientForm::Plus => (vj * g, vj * g),
                    GradientForm::Minus => (vj * g, -vj * g),
                    GradientForm::Density => (masses[j] / rho_i * g, -masses[j] / rho_i * g),
                    GradientForm::Symmetric => (
                        rho_i * masses[j] / (densities[j] * densities[j]) * g,
                        masses[j] / rho_i * g,
                    ),
                };
                row.push((j, cj));
                diag += ci;
            }
            row.push((i, diag));
            row
        })
        .collect();
    Ok(Csr::from_rows(n, n, rows).into_faer())
}

/// The Morris Laplacian [`sph::laplacian_morris`](crate::sph::laplacian_morris) (Eq. 14 with
/// plain kernel gradients, Eq. 15 with corrected ones) as an `n × n` faer matrix.
pub fn morris_laplacian_matrix<T: Real, const D: usize>(
    points: &[[T; D]],
    nl: &NeighborList,
    grad: &[[T; D]],
    masses: &[T],
    densities: &[T],
    h: T,
) -> Result<SparseRowMat<usize, T>, StencilError> {
    check_sph(nl, grad, masses, densities)?;
    if points.len() != nl.len() {
        return Err(StencilError::BadParameter(format!(
            "{} points given for a neighbour list of {} rows",
            points.len(),
            nl.len()
        )));
    }
    let eta2 = T::c(MORRIS_EPS) * h * h;
    let n = nl.len();
    let rows = (0..n)
        .into_par_iter()
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let mut row = Vec::with_capacity(r.len() + 1);
            let mut diag = T::zero();
            for (&j, gw) in nl.indices[r.clone()].iter().zip(&grad[r]) {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let x_ij = sub(&points[i], &points[j]);
                let c = masses[j] * T::c(4.0) / (densities[i] + densities[j]) * dot(&x_ij, gw)
                    / (dot(&x_ij, &x_ij) + eta2);
                row.push((j, -c));
                diag += c;
            }
            row.push((i, diag));
            row
        })
        .collect();
    Ok(Csr::from_rows(n, n, rows).into_faer())
}
