//! An implicit meshfree solve: the Poisson problem `−∇²u = f` with Dirichlet data on a
//! scattered cloud, discretised by the order-2 MLS Laplacian (Eq. 17) and solved by faer's
//! sparse LU (feature `sparse`).
//!
//! # The discrete problem
//!
//! With the Laplacian matrix `L` of [`MlsStencil::csr`] (`(L u)_i = Σ_j α^Δ_ij (u_j − u_i)`, row
//! = target, column = source) and the points split into unknowns `I` and Dirichlet points `B`
//! (where `u = g` is given), the rows of `I` read `−(L u)_i = f_i`, that is
//!
//! ```text
//! A u_I = f_I + L_IB g_B,        A = −L_II,
//! ```
//!
//! a square, sparse and *non-symmetric* system (MLS weights are not symmetric in `i, j`). `A`
//! is not an M-matrix either: on irregular points some off-diagonal weights are positive, and
//! a bad cloud can make it singular or badly conditioned. [`solve_dirichlet`] therefore
//! estimates the 1-norm condition number `κ₁(A) = ‖A‖₁ ‖A⁻¹‖₁` (Hager's estimator with
//! Higham's extra vector, a few solves with the LU factors of `A` and `Aᵀ`) and fails with
//! [`PoissonError::IllConditioned`] above [`PoissonOptions::max_condition`]; an LU that meets a
//! structurally singular matrix fails with [`PoissonError::Singular`].
//!
//! # Expected accuracy
//!
//! The order-2 MLS Laplacian has a truncation error `O(h)` on irregular points (exact for
//! quadratics, the cubic terms leave `O(h)` because the stencil's third moments do not vanish)
//! and `O(h²)` where the points are symmetric. The solution error is `A⁻¹` applied to the
//! truncation error, so with a stable `A` (bounded `‖A⁻¹‖`) it converges at least at rate 1 in
//! `h`; cancellation of the irregular `O(h)` terms (they vary from point to point with zero
//! mean) can give more. [`manufactured`] measures it with a manufactured solution on the unit
//! box ([`unit_box_cloud`]).

use crate::basis::{Basis, Quadratic};
use crate::cloud::{Field, jittered_lattice};
use crate::mls::{MlsStencil, StencilError};
use crate::operators::{Component, Csr, StencilOptions, build_stencil};
use faer::Col;
use faer::linalg::solvers::Solve;
use faer::sparse::linalg::solvers::Lu;
use std::time::Instant;

/// Why the Poisson problem could not be solved.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PoissonError {
    /// The stencil could not be built (the message names the point).
    #[error("the MLS Laplacian could not be built: {0}")]
    Stencil(#[from] StencilError),
    /// Inputs of the wrong size or value.
    #[error("{0}")]
    BadInput(String),
    /// The sparse LU failed.
    #[error(
        "the Poisson matrix is singular ({0}): some point's Laplacian row is degenerate; \
         make the cloud more even, enlarge the MLS support h_mls, or add Dirichlet points"
    )]
    Singular(String),
    /// The estimated condition number is too large for the solution to be trusted.
    #[error(
        "the Poisson matrix is badly conditioned (estimated κ₁ = {condition:.3e}, limit \
         {limit:.1e}): the cloud has points whose MLS Laplacian is nearly degenerate; make the \
         cloud more even, enlarge the MLS support h_mls, or raise max_condition"
    )]
    IllConditioned {
        /// The estimated 1-norm condition number.
        condition: f64,
        /// [`PoissonOptions::max_condition`].
        limit: f64,
    },
}

/// Options of [`solve_dirichlet`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoissonOptions {
    /// The largest acceptable estimated `κ₁(A)` (default `1e12`: beyond it, round-off alone
    /// could leave fewer than four significant digits of the solution in `f64`, since
    /// `κ₁ ε_M ≈ 2·10⁻⁴` there).
    pub max_condition: f64,
}

impl Default for PoissonOptions {
    fn default() -> Self {
        PoissonOptions {
            max_condition: 1e12,
        }
    }
}

/// What [`solve_dirichlet`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct PoissonSolution {
    /// The solution at every point (`g` at the Dirichlet points).
    pub u: Vec<f64>,
    /// Number of unknowns (points without Dirichlet data).
    pub unknowns: usize,
    /// The estimated 1-norm condition number `κ₁(A)` (a lower bound, usually within a factor 3).
    pub condition: f64,
    /// `‖A u_I − b‖∞ / ‖b‖∞` of the computed solution.
    pub residual: f64,
}

/// Solves `−∇²u = f` with `u = g` at the points where `dirichlet` is true, with the Laplacian
/// of an order-2 stencil (see the [module docs](self)). `f` and `g` have one value per point;
/// `f` is read at the unknowns, `g` at the Dirichlet points.
pub fn solve_dirichlet<const D: usize, const N: usize, B: Basis<D, N>>(
    stencil: &MlsStencil<f64, D, N, B>,
    dirichlet: &[bool],
    f: &[f64],
    g: &[f64],
    opts: &PoissonOptions,
) -> Result<PoissonSolution, PoissonError> {
    let n = stencil.len();
    for (name, len) in [
        ("dirichlet", dirichlet.len()),
        ("f", f.len()),
        ("g", g.len()),
    ] {
        if len != n {
            return Err(PoissonError::BadInput(format!(
                "{name} has {len} entries for {n} points; give one per point"
            )));
        }
    }
    let lap = stencil.csr(Component::Laplacian)?;
    // Unknown number of every point (usize::MAX at Dirichlet points).
    let mut unknown = vec![usize::MAX; n];
    let mut points_of = Vec::new();
    for i in 0..n {
        if !dirichlet[i] {
            unknown[i] = points_of.len();
            points_of.push(i);
        }
    }
    let m = points_of.len();
    if m == 0 {
        return Err(PoissonError::BadInput(
            "every point has Dirichlet data: there is nothing to solve".into(),
        ));
    }
    if m == n {
        return Err(PoissonError::BadInput(
            "no point has Dirichlet data, and without it the problem is singular (constants \
             are in the kernel of the Laplacian); mark the boundary points as Dirichlet"
                .into(),
        ));
    }
    let mut rhs = vec![0.0; m];
    let mut rows = Vec::with_capacity(m);
    for (r, &i) in points_of.iter().enumerate() {
        let k = lap.offsets[i]..lap.offsets[i + 1];
        let mut row = Vec::with_capacity(k.len());
        let mut b = f[i];
        for (&j, &v) in lap.indices[k.clone()].iter().zip(&lap.values[k]) {
            if dirichlet[j] {
                b += v * g[j];
            } else {
                row.push((unknown[j], -v));
            }
        }
        rhs[r] = b;
        rows.push(row);
    }
    let a = Csr::from_rows(m, m, rows);
    let norm1 = one_norm(&a);
    let a = a.into_faer();
    let lu = a
        .as_ref()
        .sp_lu()
        .map_err(|e| PoissonError::Singular(format!("faer's sparse LU: {e}")))?;
    let b = Col::<f64>::from_fn(m, |k| rhs[k]);
    let x = lu.solve(&b);
    let condition = norm1 * inverse_one_norm(&lu, m);
    if !condition.is_finite() || (0..m).any(|k| !x[k].is_finite()) {
        return Err(PoissonError::Singular(
            "the LU has a zero pivot: the solution is not finite".into(),
        ));
    }
    if condition > opts.max_condition {
        return Err(PoissonError::IllConditioned {
            condition,
            limit: opts.max_condition,
        });
    }
    let ax: Col<f64> = &a * &x;
    let bmax = rhs.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let rmax = (0..m).fold(0.0f64, |s, k| s.max((ax[k] - rhs[k]).abs()));
    let mut u = g.to_vec();
    for (r, &i) in points_of.iter().enumerate() {
        u[i] = x[r];
    }
    Ok(PoissonSolution {
        u,
        unknowns: m,
        condition,
        residual: if bmax > 0.0 { rmax / bmax } else { rmax },
    })
}

/// `‖A‖₁`, the largest column sum of `|A_ij|`.
fn one_norm(a: &Csr<f64>) -> f64 {
    let mut col = vec![0.0; a.ncols];
    for (&c, &v) in a.indices.iter().zip(&a.values) {
        col[c] += v.abs();
    }
    col.into_iter().fold(0.0, f64::max)
}

/// An estimate (a lower bound) of `‖A⁻¹‖₁` from the LU factors: Hager's algorithm (as in
/// LAPACK's `xLACON`, at most five iterations) and Higham's alternating vector, the larger of
/// the two.
fn inverse_one_norm(lu: &Lu<usize, f64>, m: usize) -> f64 {
    let l1 = |v: &Col<f64>| (0..m).map(|k| v[k].abs()).sum::<f64>();
    let mut x = Col::<f64>::from_fn(m, |_| 1.0 / m as f64);
    let mut est = 0.0;
    let mut last = usize::MAX;
    for _ in 0..5 {
        let y = lu.solve(&x);
        est = l1(&y);
        let xi = Col::<f64>::from_fn(m, |k| if y[k] >= 0.0 { 1.0 } else { -1.0 });
        let z = lu.solve_transpose(&xi);
        let (j, zmax) = (0..m).fold((0, 0.0f64), |(bj, bv), k| {
            if z[k].abs() > bv {
                (k, z[k].abs())
            } else {
                (bj, bv)
            }
        });
        let ztx: f64 = (0..m).map(|k| z[k] * x[k]).sum();
        if zmax <= ztx || j == last {
            break;
        }
        last = j;
        x = Col::<f64>::from_fn(m, |k| if k == j { 1.0 } else { 0.0 });
    }
    // Higham's vector b_k = (−1)^k (1 + k/(m − 1)) catches what the iteration misses.
    let b = Col::<f64>::from_fn(m, |k| {
        let s = if k % 2 == 0 { 1.0 } else { -1.0 };
        s * (1.0 + k as f64 / (m.max(2) - 1) as f64)
    });
    let alt = 2.0 * l1(&lu.solve(&b)) / (3.0 * m as f64);
    est.max(alt)
}

/// A scattered cloud of the unit box `[0, 1]^D` for Dirichlet problems: the jittered lattice of
/// `n^D` points (cell centres moved by up to ±25 % of `Δp = 1/n` per axis, see
/// [`jittered_lattice`]) and, on the boundary, the nodes `k Δp` (`k = 0..=n`) of the lattice
/// that lie on a face. Returns the points, whether each is on the boundary, and `Δp`.
pub fn unit_box_cloud<const D: usize>(n: usize, seed: u64) -> (Vec<[f64; D]>, Vec<bool>, f64) {
    let c = jittered_lattice::<D>(n, 0.25, seed);
    let mut points = c.points;
    let mut boundary = vec![false; points.len()];
    let side = n + 1;
    for k in 0..side.pow(D as u32) {
        let mut idx = k;
        let node: [usize; D] = std::array::from_fn(|_| {
            let c = idx % side;
            idx /= side;
            c
        });
        if node.iter().any(|&c| c == 0 || c == n) {
            points.push(std::array::from_fn(|a| node[a] as f64 * c.dp));
            boundary.push(true);
        }
    }
    (points, boundary, c.dp)
}

/// The errors of one manufactured solve.
#[derive(Clone, Debug, PartialEq)]
pub struct ManufacturedResult {
    /// Space dimension.
    pub dim: usize,
    /// Cells per side.
    pub n: usize,
    /// Mean spacing `Δp = 1/n`.
    pub dp: f64,
    /// The MLS support length `h_mls`.
    pub h: f64,
    /// Points in all (unknowns and Dirichlet points).
    pub points: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Unknowns farther than the kernel's support `SUPPORT · h_mls` from the boundary.
    pub interior: usize,
    /// RMS error at the interior unknowns.
    pub err_l2_interior: f64,
    /// Max error at the interior unknowns.
    pub err_linf_interior: f64,
    /// RMS error at the other unknowns (within the support of the boundary).
    pub err_l2_boundary: f64,
    /// Max error at the other unknowns.
    pub err_linf_boundary: f64,
    /// The estimated condition number `κ₁(A)`.
    pub condition: f64,
    /// The relative residual of the solve.
    pub residual: f64,
    /// Wall time of the stencil, the LU and the solve.
    pub seconds: f64,
}

/// Solves `−∇²u = f` on [`unit_box_cloud`]`(n, seed)` with `f = −∇²u*` and `u = u*` on the
/// boundary points for the manufactured solution `u* = field`, with the order-2 Laplacian of
/// the kernel and solver of `opts` and the support `h_mls = h_mls_over_dp · Δp` (replacing
/// `opts.support`; the study's default is 1.6), and measures the error against `u*`.
pub fn manufactured<const D: usize, const N: usize>(
    n: usize,
    seed: u64,
    field: Field,
    h_mls_over_dp: f64,
    opts: &StencilOptions,
    popts: &PoissonOptions,
) -> Result<ManufacturedResult, PoissonError>
where
    Quadratic: Basis<D, N>,
{
    if !(h_mls_over_dp.is_finite() && h_mls_over_dp > 0.0) {
        return Err(PoissonError::BadInput(format!(
            "h_mls/Δp must be a number > 0, got {h_mls_over_dp}"
        )));
    }
    if n < 2 {
        return Err(PoissonError::BadInput(format!(
            "n = {n} cells per side is too few; give at least 2"
        )));
    }
    let (points, dirichlet, dp) = unit_box_cloud::<D>(n, seed);
    let t0 = Instant::now();
    let opts = StencilOptions {
        support: Some(h_mls_over_dp * dp),
        ..*opts
    };
    let st: MlsStencil<f64, D, N, Quadratic> = build_stencil(&points, &opts)?;
    let exact: Vec<f64> = points.iter().map(|p| field.value(p)).collect();
    let f: Vec<f64> = points.iter().map(|p| -field.laplacian(p)).collect();
    let sol = solve_dirichlet(&st, &dirichlet, &f, &exact, popts)?;
    let seconds = t0.elapsed().as_secs_f64();
    let reach = st.h * opts.kernel.support();
    let (mut si, mut mi, mut ni, mut sb, mut mb, mut nb) = (0.0, 0.0f64, 0usize, 0.0, 0.0f64, 0);
    for (i, p) in points.iter().enumerate() {
        if dirichlet[i] {
            continue;
        }
        let e = (sol.u[i] - exact[i]).abs();
        let d = p
            .iter()
            .map(|&x| x.min(1.0 - x))
            .fold(f64::INFINITY, f64::min);
        if d > reach {
            (si, mi, ni) = (si + e * e, mi.max(e), ni + 1);
        } else {
            (sb, mb, nb) = (sb + e * e, mb.max(e), nb + 1);
        }
    }
    let rms = |s: f64, k: usize| {
        if k > 0 {
            (s / k as f64).sqrt()
        } else {
            f64::NAN
        }
    };
    Ok(ManufacturedResult {
        dim: D,
        n,
        dp,
        h: st.h,
        points: points.len(),
        unknowns: sol.unknowns,
        interior: ni,
        err_l2_interior: rms(si, ni),
        err_linf_interior: if ni > 0 { mi } else { f64::NAN },
        err_l2_boundary: rms(sb, nb),
        err_linf_boundary: if nb > 0 { mb } else { f64::NAN },
        condition: sol.condition,
        residual: sol.residual,
        seconds,
    })
}

/// Runs [`manufactured`] in `dim` dimensions (1, 2 or 3).
pub fn manufactured_dyn(
    dim: usize,
    n: usize,
    seed: u64,
    field: Field,
    h_mls_over_dp: f64,
    opts: &StencilOptions,
    popts: &PoissonOptions,
) -> Result<ManufacturedResult, PoissonError> {
    match dim {
        1 => manufactured::<1, 2>(n, seed, field, h_mls_over_dp, opts, popts),
        2 => manufactured::<2, 5>(n, seed, field, h_mls_over_dp, opts, popts),
        3 => manufactured::<3, 9>(n, seed, field, h_mls_over_dp, opts, popts),
        _ => Err(PoissonError::BadInput(format!(
            "the dimension must be 1, 2 or 3, got {dim}"
        ))),
    }
}
