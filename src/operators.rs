//! The operators as a library: from a bare point cloud to a stencil in one call
//! ([`build_stencil`]), whole-field evaluation ([`MlsStencil::gradient_field`] and friends), and
//! the stencil of one derivative as a sparse matrix in CSR form ([`MlsStencil::csr`]).
//!
//! # The matrix of an operator
//!
//! An MLS stencil evaluates `c_i[k] = Σ_j α_ij[k] (u_j − u_i)` (the difference form, see
//! [`mls`](crate::mls)). One [`Component`] of it, `D_i(u) = Σ_j a_ij (u_j − u_i)` with
//! `a_ij = α_ij[k]` (or the sum over the pure second derivatives for the Laplacian), is the
//! linear map `D u = A u` with
//!
//! ```text
//! A_ij = a_ij                  (j ≠ i, j a neighbour of i)
//! A_ii = a_ii − Σ_j a_ij = −Σ_{j ≠ i} a_ij
//! ```
//!
//! so **row = target (centre `i`), column = source (neighbour `j`)**, and the `− u_i` of every
//! difference is gathered on the diagonal: every row sums to zero (constants are in the kernel),
//! which is why the operator is exact for constants whatever the weights. (`a_ii = 0` for the
//! crate's bases, whose `p(0) = 0`.) Entries that are exactly zero (neighbours outside the MLS
//! support) are left out; the diagonal of a square matrix is always stored. Columns are
//! sorted within a row.
//!
//! The divergence maps a vector field, stored interleaved as `[v_0x, v_0y, v_1x, v_1y, …]`
//! (the memory layout of `&[[T; D]]`), to a scalar one: it is `n × D n` with
//! `A_{i, D j + d} = α_ij[∂_d]` and `A_{i, D i + d} = −Σ_{j ≠ i} α_ij[∂_d]`.
//!
//! # Default support and volumes of [`build_stencil`]
//!
//! With `support: None`, `h_mls = k Δp` with `Δp = (V_box / n)^{1/D}`, `V_box` the volume of
//! the cloud's bounding box, and `k` = [`default_support_over_spacing`]: **1.6 in 1D and 2D**
//! (the convergence study's `h/Δp = 1.6` with `h_mls = h`: about 32 neighbours in 2D with the
//! Wendland C2 kernel), **1.44 in 3D** (86–92 neighbours, where 1.6 gives 120–125). The volumes
//! `V_j` are all `Δp^D`; MLS stencils do not depend on a constant factor of the weights (up to
//! the solvers' `ε` test), so this is only a choice for clouds of varying density.
//!
//! ## How the default support was chosen: accuracy, cost and robustness
//!
//! A smaller support has fewer neighbours, so it costs less, and its truncation error is
//! smaller (`O(h_mls²)` for the order-2 gradient); but its fit is noisier on disordered points
//! (the order-2 Laplacian's error grows), and below some size a neighbourhood no longer
//! determines the quadratic: LDLᵀ (the default solver) then stops the build with
//! [`StencilError::Singular`]. Measured with `cargo run --release --example support_tradeoff
//! -- D n rounds` (the path a user takes: the neighbour list, then the order-2 stencils; f64,
//! LDLᵀ, 2 threads, a shared 2-core AMD EPYC, December 2026): ns per point are the median of
//! the rounds, the supports taken in turn in each round; the errors (with `auto`, so that a
//! failed LDLᵀ row still gives one) are of `u = sin(πx) cos(πy)` (times `cos(πz)` in 3D),
//! "int." over the points farther than `3.2 Δp` from the box's faces, "max" over all points.
//!
//! 2D, 160 000 points (`-- 2 400 5`):
//!
//! | `h_mls/Δp` | cloud | neighbours | ns/point | LDLᵀ | `∇u` RMS int. | `∇²u` RMS int. | `∇²u` max |
//! |---|---|---|---|---|---|---|---|
//! | **1.6** | jittered | 31.4 | 750 | builds | 9.07·10⁻⁵ | 3.01·10⁻³ | 0.162 |
//! | 1.44 | jittered | 23.9 | 558 | builds | 7.39·10⁻⁵ | 3.47·10⁻³ | 0.184 |
//! | 1.28 | jittered | 19.7 | 506 | builds | 5.88·10⁻⁵ | 3.64·10⁻³ | 0.365 |
//! | 1.12 | jittered | 15.2 | 428 | builds | 4.70·10⁻⁵ | 4.07·10⁻³ | 2.46 |
//! | **1.6** | random | 32.0 | 1 347 | builds | 9.34·10⁻⁵ | 1.22·10⁻² | 0.472 |
//! | 1.44 | random | 25.9 | 1 036 | builds | 7.72·10⁻⁵ | 1.38·10⁻² | 0.598 |
//! | 1.28 | random | 20.5 | 1 101 | fails (26 rows) | 1.34·10⁻³ | 0.752 | 451 |
//! | 1.12 | random | 15.7 | 742 | fails (175 rows) | 2.04·10⁻² | 43.5 | 1.70·10⁴ |
//!
//! 3D, 64 000 points (`-- 3 40 3`):
//!
//! | `h_mls/Δp` | cloud | neighbours | ns/point | LDLᵀ | `∇u` RMS int. | `∇²u` RMS int. | `∇²u` max |
//! |---|---|---|---|---|---|---|---|
//! | 1.6 | jittered | 120.0 | 5 657 | builds | 1.06·10⁻² | 4.12·10⁻² | 1.77 |
//! | **1.44** | jittered | 85.9 | 4 373 | builds | 8.60·10⁻³ | 3.89·10⁻² | 1.82 |
//! | 1.28 | jittered | 64.6 | 3 477 | builds | 6.89·10⁻³ | 3.93·10⁻² | 2.74 |
//! | 1.12 | jittered | 41.0 | 2 577 | builds | 5.46·10⁻³ | 4.40·10⁻² | 5.96 |
//! | 1.6 | random | 125.1 | 4 479 | builds | 1.10·10⁻² | 8.06·10⁻² | 2.93 |
//! | **1.44** | random | 92.1 | 3 719 | builds | 9.03·10⁻³ | 8.51·10⁻² | 3.19 |
//! | 1.28 | random | 65.3 | 2 707 | builds | 7.30·10⁻³ | 9.54·10⁻² | 3.48 |
//! | 1.12 | random | 44.1 | 2 415 | fails (5 rows) | 5.85·10⁻³ | 0.117 | 15.8 |
//!
//! (The random clouds' ns/point include a neighbour list that has since become cheaper for
//! points in random order: `build_stencil` on the 2D random cloud now takes 0.73–0.85 of the
//! time it took; PERFORMANCE.md, "Stencils of your own cloud". The errors and the LDLᵀ column
//! do not change: the lists are the same.)
//!
//! - **2D stays at 1.6.** 1.44 costs a tenth to a quarter less (0.74–0.77 of 1.6's time in the
//!   run above, 0.87–0.90 in an earlier one) and its gradient error is a fifth smaller, but its
//!   Laplacian is 13–15 % less accurate (27 % at its worst point), so the Laplacian gains
//!   little or nothing per unit of cost; and LDLᵀ rows begin to fail there: the convergence
//!   study's random clouds at `h_mls/h` = 0.9 (1.44 Δp) lose 1–3 boundary rows at each of its
//!   levels from 80 to 640 per side, against 0–1 at 1.6 Δp (the random cloud above happens to
//!   build). At 1.28 the random cloud fails outright. A default has to hold on clouds we do
//!   not know.
//! - **3D takes 1.44.** Against 1.6 it costs a fifth less (0.77–0.83), its gradient error is a
//!   fifth smaller, and its Laplacian is within ±6 % (its worst point +3 to +9 %); LDLᵀ built
//!   every cloud at 1.44 and at 1.28 (jittered and random, 20, 28, 36, 40 and 48 points per
//!   side), and failed on every random one at 1.12 (and on two of the five jittered ones), so
//!   1.44 keeps the same margin of two steps
//!   above systematic failure as 1.6 does in 2D (where 1.28 fails). 1.28 would cost 0.60–0.61
//!   of 1.6's, at a Laplacian from 5 % more to 18 % less accurate (19–55 % worse at its worst
//!   point), with one step of margin.
//! - For a quasi-uniform cloud (a lattice, jittered points) and the gradient alone, 1.28 Δp in
//!   2D (or 1.12 Δp in 3D) is cheaper and, in the RMS, more accurate, though its worst points,
//!   at the cloud's edge, lose (2D: `∇u` max 4.5·10⁻⁴ against 1.6·10⁻⁴): pass `support`
//!   explicitly. For an unknown cloud, the `auto` solver turns a failing LDLᵀ row into a
//!   pseudo-inverse row instead of an error ([`MlsStencil::fallbacks`] counts them).
//!
//! The convergence study's `summary.md` has the same sweep at its own resolution ("MLS support
//! sweep", `support_sweep.csv`, each stencil timed on the list of its own support); the study
//! itself keeps `h_mls = h`, the paper's choice, in every dimension.
//!
//! ## Points the default support cannot fit
//!
//! A uniform random cloud has clusters and gaps, and at its corners and edges a point's
//! one-sided neighbourhood within `1.6 Δp` now and then holds too few points for the quadratic
//! basis: LDLᵀ fails there, or there are no more neighbours than basis terms (5 in 2D), so that
//! the "fit" interpolates them and its error is bounded by nothing but their geometry. With the
//! default support ([`StencilOptions::support`] `= None`), [`build_stencil`] gives each such
//! point, and only those, a support of its own: `h_mls` times [`ENLARGE_FACTOR`] (1.25), then
//! 1.25², …, up to [`ENLARGE_STEPS`] (4) steps, the first at which LDLᵀ factors the matrix
//! (without the pseudo-inverse, for `auto`) with more neighbours than basis terms. Its row
//! then spans the larger support, and [`MlsStencil::enlarged`] lists the point with its
//! `h_mls`; every other row is the one the default support gives, bit for bit. A point that no
//! step fits keeps its row (a thin one, or `auto`'s pseudo-inverse), or, where LDLᵀ failed,
//! the build fails as before; and with more such points than [`enlarge_limit`] (16 plus 1 % of
//! the cloud) none is enlarged, since the support is then too small for the cloud as a whole,
//! or the cloud is degenerate (all its points on a line or a plane). A support given
//! explicitly is used as given, for every point. The `jacobi` solver never fails, and its rows,
//! thin or not, are left as they are.
//!
//! Measured with `cargo run --release --example random_clouds -- D n clouds` (seeds 0 to
//! `clouds − 1`; `u` as above; December 2026):
//!
//! | clouds | LDLᵀ fails at the default support given | enlarged | largest `∇u` error there, at the default support → enlarged | largest `∇²u` error there, default → enlarged | largest errors elsewhere, `∇u` and `∇²u` |
//! |---|---|---|---|---|---|
//! | 2D, 100 × 10 000 points | 8 clouds | 33 points in 23 clouds, each once (1.25×) | 3.74 → 2.02·10⁻² | 88.0 → 1.41 | 6.31·10⁻², 6.52 |
//! | 2D, 10 × 160 000 points | 1 cloud | 8 points in 6 clouds (1.25×) | 0.672 → 9.71·10⁻⁴ | 199 → 0.454 | 1.59·10⁻³, 0.545 |
//! | 3D, 100 × 10 648 points | none | 5 points in 4 clouds (1.25×) | 0.170 → 0.144 | 10.2 → 6.29 | 0.325, 9.28 |
//!
//! ("At the default support": the `auto` solver's rows, the pseudo-inverse where LDLᵀ fails.)
//! In 2D the exact `∇²u` is about 20 at most (`2π²`), so the rows the default support gave
//! those points were useless, and the enlarged ones are as good as their neighbours'. In 3D
//! (default 1.44 Δp, about 90 neighbours) few points are thin and none fails. The enlarged
//! rows are few, so the build costs the same; a kd-tree over the cloud is built only when a
//! point needs one.

use crate::Real;
use crate::basis::Basis;
use crate::kernel::{Kernel, KernelKind, KernelVisitor};
use crate::mls::{MlsStencil, StencilError};
use crate::neighbors::{NeighborError, NeighborList, cell_list, kd_tree_list};
use crate::solve::{Epsilon, SolverKind, SolverVisitor, SymSolver};
use rayon::prelude::*;

/// `h_mls / Δp` of [`build_stencil`] in 1D and 2D when no support is given (see the
/// [module docs](self#how-the-default-support-was-chosen-accuracy-cost-and-robustness)).
pub const DEFAULT_SUPPORT_OVER_SPACING: f64 = 1.6;

/// `h_mls / Δp` of [`build_stencil`] in 3D when no support is given: fewer neighbours than
/// [`DEFAULT_SUPPORT_OVER_SPACING`] would give (86–92 against 120–125): a fifth cheaper, with a
/// more accurate gradient (see the
/// [module docs](self#how-the-default-support-was-chosen-accuracy-cost-and-robustness)).
pub const DEFAULT_SUPPORT_OVER_SPACING_3D: f64 = 1.44;

/// `h_mls / Δp` of [`build_stencil`] in `dim` dimensions when no support is given:
/// [`DEFAULT_SUPPORT_OVER_SPACING_3D`] in 3D, else [`DEFAULT_SUPPORT_OVER_SPACING`].
pub fn default_support_over_spacing(dim: usize) -> f64 {
    if dim >= 3 {
        DEFAULT_SUPPORT_OVER_SPACING_3D
    } else {
        DEFAULT_SUPPORT_OVER_SPACING
    }
}

/// One derivative of a stencil, for [`MlsStencil::csr`] and `MlsStencil::to_sparse`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Component {
    /// `∂u/∂x_a`.
    Gradient(usize),
    /// `∂²u/∂x_a∂x_b` (order 2 only; symmetric in `a, b`).
    Hessian(usize, usize),
    /// `∇²u = Σ_a ∂²u/∂x_a²` (order 2 only, Eq. 17).
    Laplacian,
    /// `∇·v = Σ_a ∂v_a/∂x_a` of a vector field (an `n × D n` matrix).
    Divergence,
}

impl std::fmt::Display for Component {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Component::Gradient(a) => write!(f, "gradient component {a}"),
            Component::Hessian(a, b) => write!(f, "Hessian entry ({a}, {b})"),
            Component::Laplacian => f.write_str("Laplacian"),
            Component::Divergence => f.write_str("divergence"),
        }
    }
}

/// A sparse matrix in compressed sparse row form: the entries of row `r` are
/// `values[offsets[r]..offsets[r + 1]]` in the columns `indices[offsets[r]..offsets[r + 1]]`
/// (sorted ascending). The layout of `scipy.sparse.csr_matrix((values, indices, offsets))` and
/// of faer's `SparseRowMat`.
#[derive(Clone, Debug, PartialEq)]
pub struct Csr<T> {
    /// Number of rows.
    pub nrows: usize,
    /// Number of columns.
    pub ncols: usize,
    /// Row offsets, `nrows + 1` of them, starting at 0.
    pub offsets: Vec<usize>,
    /// Column indices.
    pub indices: Vec<usize>,
    /// Values.
    pub values: Vec<T>,
}

impl<T: Real> Csr<T> {
    /// Builds a CSR matrix from rows of `(column, value)` pairs: sorts each row by column and sums
    /// duplicates; drops zero entries except those in column `r` of row `r` (the diagonal).
    pub fn from_rows(nrows: usize, ncols: usize, rows: Vec<Vec<(usize, T)>>) -> Self {
        let mut offsets = Vec::with_capacity(nrows + 1);
        offsets.push(0);
        let nnz = rows.iter().map(Vec::len).sum();
        let mut indices = Vec::with_capacity(nnz);
        let mut values = Vec::with_capacity(nnz);
        for (r, mut row) in rows.into_iter().enumerate() {
            row.sort_by_key(|e| e.0);
            let start = indices.len();
            for (c, v) in row {
                if indices.len() > start && indices.last() == Some(&c) {
                    *values.last_mut().unwrap() += v;
                } else {
                    indices.push(c);
                    values.push(v);
                }
            }
            // Drop explicit zeros off the diagonal.
            let mut w = start;
            for k in start..indices.len() {
                if values[k] != T::zero() || indices[k] == r {
                    indices[w] = indices[k];
                    values[w] = values[k];
                    w += 1;
                }
            }
            indices.truncate(w);
            values.truncate(w);
            offsets.push(indices.len());
        }
        Csr {
            nrows,
            ncols,
            offsets,
            indices,
            values,
        }
    }

    /// `y = A x` (in parallel over rows). Panics when `x.len() != ncols`.
    pub fn mul_vec(&self, x: &[T]) -> Vec<T> {
        assert_eq!(x.len(), self.ncols, "x needs {} entries", self.ncols);
        (0..self.nrows)
            .into_par_iter()
            .map(|r| {
                let k = self.offsets[r]..self.offsets[r + 1];
                self.indices[k.clone()]
                    .iter()
                    .zip(&self.values[k])
                    .map(|(&c, &v)| v * x[c])
                    .sum()
            })
            .collect()
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }
}

/// Checks that a field has one value per centre.
fn check_len(what: &str, got: usize, want: usize) -> Result<(), StencilError> {
    if got == want {
        Ok(())
    } else {
        Err(StencilError::BadParameter(format!(
            "{what} has {got} entries but the stencil has {want} points; give one per point"
        )))
    }
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>> MlsStencil<T, D, N, B> {
    /// The stencil component index of `∂u/∂x_a`, with an error naming the valid axes.
    fn gradient_component(a: usize) -> Result<usize, StencilError> {
        (a < D)
            .then(|| B::gradient_index(a))
            .flatten()
            .ok_or_else(|| {
                StencilError::BadParameter(format!(
                    "gradient axis {a} does not exist in {D}D: use 0..{D}"
                ))
            })
    }

    /// The stencil component index of `∂²u/∂x_a∂x_b`, with an error naming what to change.
    fn hessian_component(a: usize, b: usize) -> Result<usize, StencilError> {
        if B::ORDER < 2 {
            return Err(StencilError::BadParameter(format!(
                "the {} basis (order {}) has no second derivatives: build an order-2 stencil",
                B::NAME,
                B::ORDER
            )));
        }
        if a >= D || b >= D {
            return Err(StencilError::BadParameter(format!(
                "Hessian entry ({a}, {b}) does not exist in {D}D: use axes 0..{D}"
            )));
        }
        B::hessian_index(a, b).ok_or_else(|| {
            StencilError::BadParameter(format!("the {} basis has no ∂²/∂x{a}∂x{b}", B::NAME))
        })
    }

    /// All `N` components of [`apply`](Self::apply) at every centre, in parallel.
    pub fn apply_field(&self, u: &[T]) -> Result<Vec<[T; N]>, StencilError> {
        check_len("u", u.len(), self.len())?;
        Ok((0..self.len())
            .into_par_iter()
            .map(|i| self.apply(i, u))
            .collect())
    }

    /// The gradient at every centre, in parallel.
    pub fn gradient_field(&self, u: &[T]) -> Result<Vec<[T; D]>, StencilError> {
        check_len("u", u.len(), self.len())?;
        Ok((0..self.len())
            .into_par_iter()
            .map(|i| self.gradient(i, u))
            .collect())
    }

    /// The Hessian at every centre, in parallel (order 2 only).
    pub fn hessian_field(&self, u: &[T]) -> Result<Vec<[[T; D]; D]>, StencilError> {
        Self::hessian_component(0, 0)?;
        check_len("u", u.len(), self.len())?;
        Ok((0..self.len())
            .into_par_iter()
            .map(|i| self.hessian(i, u).expect("order 2 was checked"))
            .collect())
    }

    /// The Laplacian at every centre, in parallel (order 2 only).
    pub fn laplacian_field(&self, u: &[T]) -> Result<Vec<T>, StencilError> {
        Self::hessian_component(0, 0)?;
        check_len("u", u.len(), self.len())?;
        Ok((0..self.len())
            .into_par_iter()
            .map(|i| self.laplacian(i, u).expect("order 2 was checked"))
            .collect())
    }

    /// The divergence of a vector field at every centre, in parallel.
    pub fn divergence_field(&self, v: &[[T; D]]) -> Result<Vec<T>, StencilError> {
        check_len("v", v.len(), self.len())?;
        Ok((0..self.len())
            .into_par_iter()
            .map(|i| self.divergence(i, v))
            .collect())
    }

    /// The weights `a_ij` of a scalar component: one coefficient vector of the basis
    /// components per output (`(component index, factor)` pairs).
    fn component_terms(component: Component) -> Result<Vec<(usize, T)>, StencilError> {
        Ok(match component {
            Component::Gradient(a) => vec![(Self::gradient_component(a)?, T::one())],
            Component::Hessian(a, b) => vec![(Self::hessian_component(a, b)?, T::one())],
            Component::Laplacian => (0..D)
                .map(|a| Self::hessian_component(a, a).map(|k| (k, T::one())))
                .collect::<Result<_, _>>()?,
            Component::Divergence => unreachable!("the divergence has its own layout"),
        })
    }

    /// One [`Component`] of the stencil as a sparse matrix (row = target, column = source; the
    /// `− u_i` of the difference form on the diagonal, see the [module docs](self)), so that
    /// `csr(c).mul_vec(u)` equals the component of [`apply`](Self::apply) at every centre up
    /// to round-off. The divergence is `n × D n` over the interleaved vector field.
    pub fn csr(&self, component: Component) -> Result<Csr<T>, StencilError> {
        let n = self.len();
        if component == Component::Divergence {
            let grad: Vec<usize> = (0..D)
                .map(Self::gradient_component)
                .collect::<Result<_, _>>()?;
            let rows = (0..n)
                .into_par_iter()
                .map(|i| {
                    let (nb, al) = self.row(i);
                    let mut row = Vec::with_capacity(D * (nb.len() + 1));
                    let mut diag = [T::zero(); D];
                    for (&j, a) in nb.iter().zip(al) {
                        for d in 0..D {
                            let w = a[grad[d]];
                            row.push((D * j as usize + d, w));
                            diag[d] -= w;
                        }
                    }
                    for d in 0..D {
                        row.push((D * i + d, diag[d]));
                    }
                    row
                })
                .collect();
            return Ok(Csr::from_rows(n, D * n, rows));
        }
        let terms = Self::component_terms(component)?;
        let rows = (0..n)
            .into_par_iter()
            .map(|i| {
                let (nb, al) = self.row(i);
                let mut row = Vec::with_capacity(nb.len() + 1);
                let mut diag = T::zero();
                for (&j, a) in nb.iter().zip(al) {
                    let w: T = terms.iter().map(|&(k, f)| f * a[k]).sum();
                    row.push((j as usize, w));
                    diag -= w;
                }
                row.push((i, diag));
                row
            })
            .collect();
        Ok(Csr::from_rows(n, n, rows))
    }
}

/// The factor by which [`build_stencil`]'s default support grows, step by step, for a point
/// whose neighbourhood it cannot fit (the module docs, "Points the default support cannot
/// fit").
pub const ENLARGE_FACTOR: f64 = 1.25;

/// The most steps of [`ENLARGE_FACTOR`] a point's support may take: up to `1.25⁴ ≈ 2.44`
/// times the default.
pub const ENLARGE_STEPS: usize = 4;

/// The most rows [`build_stencil`] rebuilds with a larger support for a cloud of `n` points:
/// 16 plus 1 % of the points. Beyond it the default support is too small for the cloud as a
/// whole (or the cloud is degenerate), and the build fails as it would with that support
/// given explicitly.
pub fn enlarge_limit(n: usize) -> usize {
    16 + n / 100
}

/// What [`build_stencil`] needs besides the points.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StencilOptions {
    /// The weight kernel (the paper's Wendland C2 by default).
    pub kernel: KernelKind,
    /// The solver of the MLS matrices (LDLᵀ by default).
    pub solver: SolverKind,
    /// The solvers' zero threshold (the paper's `d_M ε_M` by default).
    pub epsilon: Epsilon,
    /// The MLS support length `h_mls` (the kernel reaches `SUPPORT · h_mls`, `2 h_mls` for
    /// Wendland C2); `None`: [`default_support_over_spacing`] times the mean spacing, and a
    /// larger one of their own for the points it cannot fit (the [module docs](self), "Points
    /// the default support cannot fit").
    pub support: Option<f64>,
}

impl Default for StencilOptions {
    fn default() -> Self {
        StencilOptions {
            kernel: KernelKind::WendlandC2,
            solver: SolverKind::Ldlt,
            epsilon: Epsilon::Paper,
            support: None,
        }
    }
}

/// The mean spacing `Δp = (V_box / n)^{1/D}` of a cloud, `V_box` its bounding box's volume;
/// an error when the box is flat or a coordinate is not finite.
pub fn mean_spacing<T: Real, const D: usize>(points: &[[T; D]]) -> Result<f64, StencilError> {
    if points.is_empty() {
        return Err(StencilError::BadParameter(
            "the cloud has no points; give at least one".into(),
        ));
    }
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for (i, p) in points.iter().enumerate() {
        for a in 0..D {
            let x = p[a].f64();
            if !x.is_finite() {
                return Err(StencilError::BadInput {
                    particle: i,
                    what: format!("coordinate {a} is {x}, not a finite number"),
                });
            }
            lo[a] = lo[a].min(x);
            hi[a] = hi[a].max(x);
        }
    }
    let mut vol = 1.0;
    for a in 0..D {
        let ext = hi[a] - lo[a];
        if !(ext > 0.0) {
            return Err(StencilError::BadParameter(format!(
                "all points have the same coordinate {a}, so the mean spacing is undefined: give \
                 the support h_mls explicitly"
            )));
        }
        vol *= ext;
    }
    Ok((vol / points.len() as f64).powf(1.0 / D as f64))
}

/// A neighbour list of `radius` for a scattered cloud: the cell grid, or the kd-tree when the
/// grid would be too large (very uneven clouds).
pub fn neighbor_list<T: Real, const D: usize>(
    points: &[[T; D]],
    radius: T,
) -> Result<NeighborList, StencilError> {
    let res = match cell_list(points, radius) {
        Err(NeighborError::TooManyCells(_)) => kd_tree_list(points, radius),
        r => r,
    };
    res.map_err(|e| match e {
        NeighborError::NonFiniteCoordinate { index, axis } => StencilError::BadInput {
            particle: index,
            what: format!("coordinate {axis} is not a finite number"),
        },
        e => StencilError::BadParameter(format!("cannot build the neighbour list: {e}")),
    })
}

/// Builds the MLS stencil of a bare point cloud with the basis `B`: the neighbour list of the
/// kernel's support, equal volumes, and the kernel and solver of `opts` (chosen at run time).
/// See the [module docs](self) for the default support, and for the points it cannot fit,
/// which get a larger support of their own ([`MlsStencil::enlarged`]).
///
/// ```
/// use mlsph::basis::Quadratic;
/// use mlsph::mls::MlsStencil;
/// use mlsph::operators::{StencilOptions, build_stencil};
/// let pts: Vec<[f64; 2]> = (0..400).map(|k| [(k % 20) as f64 * 0.05, (k / 20) as f64 * 0.05]).collect();
/// let st: MlsStencil<f64, 2, 5, Quadratic> = build_stencil(&pts, &StencilOptions::default()).unwrap();
/// let u: Vec<f64> = pts.iter().map(|p| p[0] * p[1]).collect();
/// let g = st.gradient_field(&u).unwrap();
/// assert!((g[7][0] - pts[7][1]).abs() < 1e-10 && (g[7][1] - pts[7][0]).abs() < 1e-10);
/// ```
pub fn build_stencil<T: Real, const D: usize, const N: usize, B: Basis<D, N>>(
    points: &[[T; D]],
    opts: &StencilOptions,
) -> Result<MlsStencil<T, D, N, B>, StencilError> {
    let dp = mean_spacing(points)?;
    let h = match opts.support {
        Some(h) if h.is_finite() && h > 0.0 => h,
        Some(h) => {
            return Err(StencilError::BadParameter(format!(
                "the support h_mls must be a finite number > 0, got {h}"
            )));
        }
        None => default_support_over_spacing(D) * dp,
    };
    let radius = T::c(h * opts.kernel.support());
    let nl = neighbor_list(points, radius)?;
    let volumes = vec![T::c(dp.powi(D as i32)); points.len()];
    opts.kernel.dispatch(ByKernel::<T, D, N, B> {
        points,
        volumes: &volumes,
        nl,
        h: T::c(h),
        opts,
        _b: std::marker::PhantomData,
    })
}

/// [`build_stencil`]'s arguments, visited once per kernel and solver type.
struct ByKernel<'a, T, const D: usize, const N: usize, B> {
    points: &'a [[T; D]],
    volumes: &'a [T],
    nl: NeighborList,
    h: T,
    opts: &'a StencilOptions,
    _b: std::marker::PhantomData<B>,
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>> KernelVisitor
    for ByKernel<'_, T, D, N, B>
{
    type Output = Result<MlsStencil<T, D, N, B>, StencilError>;
    fn visit<K: Kernel>(self) -> Self::Output {
        self.opts.solver.dispatch(BySolver::<T, D, N, B, K> {
            args: self,
            _k: std::marker::PhantomData,
        })
    }
}

/// [`ByKernel`] with the kernel fixed.
struct BySolver<'a, T, const D: usize, const N: usize, B, K> {
    args: ByKernel<'a, T, D, N, B>,
    _k: std::marker::PhantomData<K>,
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>, K: Kernel> SolverVisitor
    for BySolver<'_, T, D, N, B, K>
{
    type Output = Result<MlsStencil<T, D, N, B>, StencilError>;
    fn visit<S: SymSolver>(self) -> Self::Output {
        let a = self.args;
        // The list is handed over: it becomes the stencil's rows without a copy.
        let list = std::borrow::Cow::Owned(a.nl);
        if a.opts.support.is_some() || a.opts.solver == SolverKind::Jacobi {
            // The user's support: a row it cannot fit is the user's to see. The pseudo-inverse
            // solver is left as it is (it never fails).
            return MlsStencil::<T, D, N, B>::build_from::<K, S>(
                a.points,
                a.volumes,
                list,
                a.h,
                a.opts.epsilon,
            );
        }
        let (mut st, unbuilt) = MlsStencil::<T, D, N, B>::build_lenient::<K, S>(
            a.points,
            a.volumes,
            list,
            a.h,
            a.opts.epsilon,
        )?;
        st.enlarge_rows::<K, S>(
            a.points,
            a.volumes,
            unbuilt,
            a.opts.epsilon,
            ENLARGE_FACTOR,
            ENLARGE_STEPS,
            enlarge_limit(a.points.len()),
        )?;
        Ok(st)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::basis::Quadratic;
    use crate::kernel::WendlandC2;
    use crate::solve::Ldlt;

    /// Past the limit of rows to rebuild, none is, and the plain build's error stands: a point
    /// off a lattice's corner, with one neighbour in the default support, which one step of
    /// enlargement fits when the limit allows it.
    #[test]
    fn past_the_limit_nothing_is_enlarged() {
        let mut pts: Vec<[f64; 2]> = (0..100)
            .map(|k| [(k % 10) as f64 * 0.1 + 0.05, (k / 10) as f64 * 0.1 + 0.05])
            .collect();
        pts.push([-0.2, -0.2]);
        let dp = mean_spacing(&pts).unwrap();
        let h = DEFAULT_SUPPORT_OVER_SPACING * dp;
        let vol = vec![dp * dp; pts.len()];
        let nl = neighbor_list(&pts, WendlandC2::radius(h)).unwrap();
        let build = |max_rows| {
            let (mut st, unbuilt) =
                MlsStencil::<f64, 2, 5, Quadratic>::build_lenient::<WendlandC2, Ldlt>(
                    &pts,
                    &vol,
                    std::borrow::Cow::Borrowed(&nl),
                    h,
                    Epsilon::Paper,
                )
                .unwrap();
            assert_eq!(unbuilt.len(), 1, "the point off the corner alone");
            st.enlarge_rows::<WendlandC2, Ldlt>(
                &pts,
                &vol,
                unbuilt,
                Epsilon::Paper,
                ENLARGE_FACTOR,
                ENLARGE_STEPS,
                max_rows,
            )
            .map(|()| st)
        };
        assert_eq!(build(1).unwrap().enlarged.len(), 1);
        assert!(matches!(
            build(0),
            Err(StencilError::Singular { particle: 100, .. })
        ));
    }
}
