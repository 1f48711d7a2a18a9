//! Small symmetric positive semi-definite solvers (the paper's Section 5).
//!
//! The MLS matrices `M` are symmetric positive semi-definite, of size `d_M = N` (2 to 9). Two
//! factorisations are offered, both generic over the scalar (`f32`, `f64`) and the size:
//!
//! - [`Ldlt`]: the "non-radical" Cholesky factorisation `M = L D Lᵀ` with `L` unit lower
//!   triangular and `D` diagonal; a pivot `D_kk < ε` is a failure ([`SolveError::ZeroPivot`]).
//! - [`Jacobi`]: the eigen-decomposition `M = Gᵀ E G` by cyclic Jacobi rotations (products of
//!   Givens rotations) and the pseudo-inverse `M⁺ = Gᵀ E⁺ G` with `E⁺_kk = 1/E_kk` if
//!   `|E_kk| ≥ ε`, else `0`. Always succeeds on finite input and gives the least-norm solution.
//! - [`Auto`]: LDLᵀ, falling back to Jacobi when a pivot fails; [`Factor::fell_back`] tells.
//!
//! The solvers are zero-sized types chosen by a generic parameter (`S: SymSolver`); the run-time
//! choice [`SolverKind`] becomes that parameter in one place, [`SolverKind::dispatch`], which
//! calls a [`SolverVisitor`]'s `visit::<S>()`.
//!
//! The threshold `ε` ([`Epsilon`]) is absolute, applied to matrix entries, as in the paper. The
//! paper's single-precision finding is that `d_M ε_M / 2 ≤ ε ≤ 2 d_M ε_M` works best, with
//! `ε_M` the machine epsilon; [`Epsilon::Paper`] is `d_M ε_M`, the window's geometric centre.
//! Because the test is absolute, the MLS code scales offsets by `h` before assembling `M` so that
//! its entries are O(1) whatever `h` is (see "Scaling" in [`crate::mls`]).

use crate::Real;

/// Why a factorisation failed.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// An LDLᵀ pivot fell below `ε`: the matrix is singular (or numerically indefinite).
    #[error("LDLᵀ pivot {index} is {value:e}, below ε = {epsilon:e} (singular matrix)")]
    ZeroPivot {
        /// 0-based index of the failing pivot, i.e. of the basis component that is not determined.
        index: usize,
        /// The pivot's value.
        value: f64,
        /// The threshold it was tested against.
        epsilon: f64,
    },
    /// The matrix has a NaN or infinite entry.
    #[error("the matrix has a non-finite entry at ({row}, {col})")]
    NonFinite {
        /// Row of the first non-finite entry.
        row: usize,
        /// Column of the first non-finite entry.
        col: usize,
    },
}

/// The zero threshold `ε` of both solvers.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Epsilon {
    /// The paper's rule: `ε = d_M · ε_M` for a `d_M × d_M` matrix in the working precision.
    #[default]
    Paper,
    /// An explicit value (must be finite and ≥ 0).
    Value(f64),
}

impl Epsilon {
    /// The threshold for a `d_m × d_m` system in precision `T`.
    pub fn value<T: Real>(self, d_m: usize) -> T {
        match self {
            Epsilon::Paper => paper_epsilon::<T>(d_m),
            Epsilon::Value(v) => T::c(v),
        }
    }
    /// Checks that an explicit value is usable.
    pub fn validate(self) -> Result<(), String> {
        match self {
            Epsilon::Value(v) if !(v.is_finite() && v >= 0.0) => {
                Err(format!("epsilon must be a finite number ≥ 0, got {v}"))
            }
            _ => Ok(()),
        }
    }
}

/// The paper's default threshold `d_M · ε_M`.
pub fn paper_epsilon<T: Real>(d_m: usize) -> T {
    T::c(d_m as f64) * T::MACHINE_EPSILON
}

/// The paper's recommended window `[d_M ε_M / 2, 2 d_M ε_M]` (found in single precision).
pub fn paper_window<T: Real>(d_m: usize) -> (T, T) {
    let e = paper_epsilon::<T>(d_m);
    (e * T::c(0.5), e * T::c(2.0))
}

/// A factorisation ready to solve `M x = b` (or apply `M⁺`).
#[derive(Clone, Copy, Debug)]
pub enum Factor<T: Real, const N: usize> {
    /// `M = L D Lᵀ`; `l[i][j]` for `j < i`, `d_inv[k] = 1 / D_kk`.
    Ldlt {
        /// Strictly lower part of the unit lower-triangular factor.
        l: [[T; N]; N],
        /// Reciprocal pivots.
        d_inv: [T; N],
    },
    /// The pseudo-inverse `M⁺` (explicit, symmetric).
    Pinv {
        /// `M⁺`.
        m_plus: [[T; N]; N],
        /// Number of eigenvalues treated as zero (`N − rank`).
        dropped: usize,
        /// True when this came from [`Auto`]'s fallback after an LDLᵀ failure.
        fallback: bool,
    },
}

impl<T: Real, const N: usize> Factor<T, N> {
    /// Solves `M x = b` (or `x = M⁺ b`).
    #[inline(always)]
    pub fn solve(&self, b: &[T; N]) -> [T; N] {
        match self {
            Factor::Ldlt { l, d_inv } => {
                let mut x = *b;
                for i in 0..N {
                    let mut s = x[i];
                    for k in 0..i {
                        s -= l[i][k] * x[k];
                    }
                    x[i] = s;
                }
                for i in 0..N {
                    x[i] *= d_inv[i];
                }
                for i in (0..N).rev() {
                    let mut s = x[i];
                    for k in i + 1..N {
                        s -= l[k][i] * x[k];
                    }
                    x[i] = s;
                }
                x
            }
            Factor::Pinv { m_plus, .. } => mat_vec(m_plus, b),
        }
    }
    /// Solves `M x_r = b_r` for the `R` right-hand sides at once: the same operations, in the
    /// same order, as `R` calls of [`solve`](Self::solve) (the same bits), interleaved so that
    /// the `R` independent chains overlap.
    #[inline(always)]
    pub fn solve_many<const R: usize>(&self, b: &[[T; N]; R]) -> [[T; N]; R] {
        match self {
            Factor::Ldlt { l, d_inv } => {
                let mut x = *b;
                for i in 0..N {
                    for xr in x.iter_mut() {
                        let mut s = xr[i];
                        for k in 0..i {
                            s -= l[i][k] * xr[k];
                        }
                        xr[i] = s;
                    }
                }
                for xr in x.iter_mut() {
                    for i in 0..N {
                        xr[i] *= d_inv[i];
                    }
                }
                for i in (0..N).rev() {
                    for xr in x.iter_mut() {
                        let mut s = xr[i];
                        for k in i + 1..N {
                            s -= l[k][i] * xr[k];
                        }
                        xr[i] = s;
                    }
                }
                x
            }
            Factor::Pinv { m_plus, .. } => {
                let mut x = [[T::zero(); N]; R];
                for (xr, br) in x.iter_mut().zip(b) {
                    *xr = mat_vec(m_plus, br);
                }
                x
            }
        }
    }
    /// The (pseudo-)inverse as an explicit symmetric matrix.
    pub fn inverse(&self) -> [[T; N]; N] {
        match self {
            Factor::Pinv { m_plus, .. } => *m_plus,
            Factor::Ldlt { .. } => {
                let mut inv = [[T::zero(); N]; N];
                for c in 0..N {
                    let mut e = [T::zero(); N];
                    e[c] = T::one();
                    let col = self.solve(&e);
                    for r in 0..N {
                        inv[r][c] = col[r];
                    }
                }
                // Symmetrise away rounding so that rows and columns agree exactly.
                for r in 0..N {
                    for c in r + 1..N {
                        let a = (inv[r][c] + inv[c][r]) * T::c(0.5);
                        inv[r][c] = a;
                        inv[c][r] = a;
                    }
                }
                inv
            }
        }
    }
    /// True when [`Auto`] fell back from LDLᵀ to the Jacobi pseudo-inverse.
    pub fn fell_back(&self) -> bool {
        matches!(self, Factor::Pinv { fallback: true, .. })
    }
}

#[inline(always)]
fn mat_vec<T: Real, const N: usize>(m: &[[T; N]; N], b: &[T; N]) -> [T; N] {
    let mut x = [T::zero(); N];
    for i in 0..N {
        let mut s = T::zero();
        for k in 0..N {
            s += m[i][k] * b[k];
        }
        x[i] = s;
    }
    x
}

#[inline(always)]
fn check_finite<T: Real, const N: usize>(m: &[[T; N]; N]) -> Result<(), SolveError> {
    // One test of the whole matrix without branches, then the search only on failure.
    let mut ok = true;
    for r in m {
        for v in r {
            ok &= v.is_finite();
        }
    }
    if ok {
        return Ok(());
    }
    for (row, r) in m.iter().enumerate() {
        for (col, v) in r.iter().enumerate() {
            if !v.is_finite() {
                return Err(SolveError::NonFinite { row, col });
            }
        }
    }
    Ok(())
}

/// LDLᵀ of a symmetric matrix (only the lower triangle of `m` is read). Fails when a pivot is
/// below `eps` (this includes negative pivots). Inlined into its callers, so that the MLS
/// rows run it in their vector copy (`crate::wide`) and interleave it with the solves.
///
/// The factorisation runs to the end whatever its pivots, and the first pivot below `eps` is
/// reported afterwards; up to `N` = 10 it is written column by column, each column a function
/// of its constant index, so that every loop in it has constant bounds. A successful factor is
/// the same, operation for operation, as with a stop at the failing pivot; after a failed one,
/// the rest is discarded. With the stop inside one loop over the columns (before December
/// 2026) the compiler kept that loop, tested the inner trip counts at run time, and searched
/// the matrix for non-finite entries with a branch per entry (now one branch-free pass, and
/// the search only on failure). Measured against it (2-core AMD EPYC, alternated builds, the
/// same bits in the dam break, 2D and 3D):
///
/// | | before | no stop in the loop | and the columns unrolled |
/// |---|---|---|---|
/// | `cargo bench --bench stencils`, `order2_gradlap_ldlt_f64` (µs) | 305–318 | 281–295 | 268–272 |
/// | the same, `order2_ldlt_f64_33nb` (µs) | 399–407 | 382–398 | 373–383 |
/// | `examples/phase_timing -- 300 mls-corr`, interactions (ms, best of repeats) | 3.07–3.21 | 2.81–3.01 | 2.76–2.81 |
/// | `examples/step_ratio -- 300 300`, `mls-corr` × `sph` (medians) | 2.77–2.83 | 2.57–2.76 | |
/// | the same, `mls` × `sph` | 3.09–3.16 | 2.81–3.01 | |
///
/// (Each column is three to five pairs of the two builds next to it; in two pairs the machine
/// was busy, and the middle build's 3.73 ms and 375 µs are left out. The 3D order-2 stencil,
/// `N` = 9, moved within the noise.)
#[inline(always)]
pub fn ldlt<T: Real, const N: usize>(m: &[[T; N]; N], eps: T) -> Result<Factor<T, N>, SolveError> {
    check_finite(m)?;
    let mut f = Columns {
        l: [[T::zero(); N]; N],
        d: [T::zero(); N],
        d_inv: [T::zero(); N],
        failed: N,
    };
    // Column by column, each a function of its constant index, so that every loop inside has
    // constant bounds and is unrolled whole (as one loop over `j`, the compiler kept it a loop
    // with the inner trip counts tested at run time).
    macro_rules! columns {
        ($($j:literal)*) => {
            $(if $j < N {
                f.column::<$j>(m, eps);
            })*
        };
    }
    if N <= 10 {
        columns!(0 1 2 3 4 5 6 7 8 9);
    } else {
        for j in 0..N {
            f.column_at(j, m, eps);
        }
    }
    let Columns {
        l,
        d,
        d_inv,
        failed,
    } = f;
    if failed < N {
        return Err(SolveError::ZeroPivot {
            index: failed,
            value: d[failed].f64(),
            epsilon: eps.f64(),
        });
    }
    Ok(Factor::Ldlt { l, d_inv })
}

/// The factor of [`ldlt`] as it is built, and its first failed pivot (`N`: none yet).
struct Columns<T: Real, const N: usize> {
    l: [[T; N]; N],
    d: [T; N],
    d_inv: [T; N],
    failed: usize,
}

impl<T: Real, const N: usize> Columns<T, N> {
    /// Column `J` (pivot `J` and the entries of `l` below it).
    #[inline(always)]
    fn column<const J: usize>(&mut self, m: &[[T; N]; N], eps: T) {
        self.column_at(J, m, eps);
    }

    /// Column `j`: `D_jj = m_jj − Σ_{k<j} l_jk² D_kk`, then `l_ij = (m_ij − Σ_{k<j} l_ik l_jk
    /// D_kk) / D_jj` for `i > j`. A pivot below `eps` (or NaN: `!(d ≥ eps)`) is recorded if it
    /// is the first, and the column is finished anyway.
    #[inline(always)]
    fn column_at(&mut self, j: usize, m: &[[T; N]; N], eps: T) {
        let (l, d, d_inv) = (&mut self.l, &mut self.d, &mut self.d_inv);
        let mut dj = m[j][j];
        for k in 0..j {
            dj -= l[j][k] * l[j][k] * d[k];
        }
        if self.failed == N && !(dj >= eps) {
            self.failed = j;
        }
        d[j] = dj;
        d_inv[j] = T::one() / dj;
        for i in j + 1..N {
            let mut s = m[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k] * d[k];
            }
            l[i][j] = s * d_inv[j];
        }
    }
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations: returns the eigenvalues
/// `e` and the orthogonal `v` with `M = V diag(e) Vᵀ` (columns of `v` are eigenvectors; the
/// paper's `G` is `Vᵀ`).
///
/// Each sweep visits every pair `(p, q)` once, in the round-robin ("parallel") ordering: the
/// `N − 1` rounds (`N` rounded up to even) of a tournament by the circle method, each a set of
/// disjoint pairs. A rotation in the plane `(p, q)` changes only rows and columns `p` and `q`,
/// so the rotations of one round do not change each other's `a_pp`, `a_qq`, `a_pq`: their
/// angles are computed together from the same matrix, and the processor overlaps those chains
/// of divisions and square roots, which dominate the cost of a small matrix. Measured on the
/// 5×5 MLS matrices that fall back to the pseudo-inverse in the paper's dam break (direct MLS;
/// 239 of 12 800 at t = 0.03 s, 619 at t = 0.96 s; one thread): 1 014–1 059 → 748–786 and
/// 1 326–1 419 → 1 025–1 094 ns per eigen-decomposition against the row-by-row cyclic ordering
/// (22–28 % less, four runs; a fifth, on a busier machine, 13 and 21 %), with pseudo-inverses equal
/// to 4·10⁻¹⁵ (relative) and the same ranks (`cargo run --release --example solver_timing`,
/// December 2026). Both orderings converge quadratically (Forsythe & Henrici 1960; Brent &
/// Luk 1985 for the parallel one).
///
/// A rotation updates only what it changes: the off-diagonal entries of rows and columns `p`
/// and `q` (written to both triangles), and `a_pp − t a_pq`, `a_qq + t a_pq` for the diagonal
/// (Rutishauser's form), instead of both whole rows and columns; and an `a_pq` already at the
/// rounding of the diagonal (`|a_pq| ≤ ε_M √|a_pp a_qq|`) is set to zero without a rotation,
/// which spares the converging sweeps most of their divisions and square roots. Measured with
/// `solver_timing` (one run before and one after, the cyclic reference copy unchanged in
/// between as the yardstick; December 2026): 933 → 674 ns per eigen-decomposition after 300
/// steps, 0.72 → 0.56 of the cyclic copy's time, and 1 550 → 836 ns after 12 000 steps,
/// 0.92 → 0.55 (there on the matrices of runs that had drifted apart by rounding: t = 0.972
/// and 0.990 s, 473 and 492 fallbacks); pseudo-inverses within 3.6·10⁻¹⁵ (relative) of the
/// cyclic copy's, with the same ranks.
///
/// This sweep was first landed, then reverted (December 2026), because the default `mls` run
/// of the paper's case, whose fallbacks go through it, blew up at t = 1.592 s (step 21 968, a
/// density gone negative) where the run with the full-row update completed. The blow-up was a
/// splash droplet collapsed onto itself, which the MLS schemes now send to plain SPH
/// (`min_mls_offset`, see "Collapsed neighbourhoods" in [`crate::fluid::schemes`]); with that
/// rule the run with this sweep completes (21 460 steps), and the sweep was re-landed.
/// Measured again then, alternated with the build before it (commit `82759ed`, 2 threads):
/// `mls-corr --solver jacobi` forces 17.4–19.5 → 13.5–14.8 ms per step (`dam_break --t-end
/// 0.05`, three pairs); the convergence study's order-2 Jacobi stencils at the finest level
/// (`convergence --levels 640`, four pairs) 695–782 → 557–662 ns per point in `f64` and
/// 506–567 → 393–455 in `f32`, LDLᵀ's unchanged; the default `mls` forces, whose 1.9 % of
/// matrices go through it, within the noise (7.9–9.3 against 8.3–9.9 ms per step).
pub fn jacobi_eigen<T: Real, const N: usize>(m: &[[T; N]; N]) -> ([T; N], [[T; N]; N]) {
    let mut a = *m;
    // Work on the symmetric part (lower triangle mirrored) so that asymmetric rounding in the
    // caller's assembly cannot matter.
    for i in 0..N {
        for j in 0..i {
            a[j][i] = a[i][j];
        }
    }
    let mut v = [[T::zero(); N]; N];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = T::one();
    }
    let tiny = T::MACHINE_EPSILON * T::MACHINE_EPSILON;
    // Players of the tournament: N, plus a bye when N is odd.
    let np = N + N % 2;
    for _sweep in 0..60 {
        let mut off = T::zero();
        let mut diag = T::zero();
        for i in 0..N {
            diag += a[i][i] * a[i][i];
            for j in 0..i {
                off += a[i][j] * a[i][j];
            }
        }
        if off <= tiny * diag || off == T::zero() {
            break;
        }
        for round in 0..np.saturating_sub(1) {
            // The round's rotations `(p, q, c, s, t)`: player np − 1 meets `round`, the others
            // pair off symmetrically about it on the circle of the remaining np − 1.
            let mut rot = [(0usize, 0usize, T::zero(), T::zero(), T::zero()); N];
            let mut n_rot = 0;
            for k in 0..np / 2 {
                let (x, y) = if k == 0 {
                    (round, np - 1)
                } else {
                    ((round + k) % (np - 1), (round + np - 1 - k) % (np - 1))
                };
                let (p, q) = (x.min(y), x.max(y));
                if q >= N {
                    continue;
                }
                let apq = a[p][q];
                // No rotation for an a_pq already at the rounding of the diagonal
                // (`|a_pq| ≤ ε_M √|a_pp a_qq|`, the classic threshold): it is set to zero, a
                // change of M within its rounding (of its eigenvalues by at most |a_pq|).
                if apq * apq <= tiny * (a[p][p] * a[q][q]).abs() {
                    a[p][q] = T::zero();
                    a[q][p] = T::zero();
                    continue;
                }
                // Rutishauser's stable rotation: t = tan θ with |θ| ≤ π/4.
                let theta = (a[q][q] - a[p][p]) / (T::c(2.0) * apq);
                let t = if theta.is_infinite() {
                    T::zero()
                } else {
                    let s = if theta >= T::zero() {
                        T::one()
                    } else {
                        -T::one()
                    };
                    s / (theta.abs() + (theta * theta + T::one()).sqrt())
                };
                if t == T::zero() {
                    a[p][q] = T::zero();
                    a[q][p] = T::zero();
                    continue;
                }
                let c = T::one() / (t * t + T::one()).sqrt();
                rot[n_rot] = (p, q, c, t * c, t);
                n_rot += 1;
            }
            for &(p, q, c, s, t) in &rot[..n_rot] {
                // A ← Jᵀ A J with J the rotation in the (p, q) plane, on the entries it
                // changes: rows and columns p and q off the diagonal (kept symmetric), and
                // a_pp, a_qq from the angle (Rutishauser: a_pp − t a_pq, a_qq + t a_pq).
                let apq = a[p][q];
                for k in 0..N {
                    if k == p || k == q {
                        continue;
                    }
                    let akp = a[k][p];
                    let akq = a[k][q];
                    let (kp, kq) = (c * akp - s * akq, s * akp + c * akq);
                    a[k][p] = kp;
                    a[p][k] = kp;
                    a[k][q] = kq;
                    a[q][k] = kq;
                }
                a[p][p] -= t * apq;
                a[q][q] += t * apq;
                a[p][q] = T::zero();
                a[q][p] = T::zero();
                for row in v.iter_mut() {
                    let vkp = row[p];
                    let vkq = row[q];
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    let mut e = [T::zero(); N];
    for i in 0..N {
        e[i] = a[i][i];
    }
    (e, v)
}

/// The Jacobi pseudo-inverse `M⁺ = V E⁺ Vᵀ`, dropping eigenvalues with `|E_kk| < eps`.
pub fn jacobi_pinv<T: Real, const N: usize>(
    m: &[[T; N]; N],
    eps: T,
) -> Result<Factor<T, N>, SolveError> {
    check_finite(m)?;
    let (e, v) = jacobi_eigen(m);
    let mut e_plus = [T::zero(); N];
    let mut dropped = 0;
    for k in 0..N {
        if e[k].abs() >= eps && e[k] != T::zero() {
            e_plus[k] = T::one() / e[k];
        } else {
            dropped += 1;
        }
    }
    let mut m_plus = [[T::zero(); N]; N];
    for i in 0..N {
        for j in 0..=i {
            let mut s = T::zero();
            for k in 0..N {
                s += v[i][k] * e_plus[k] * v[j][k];
            }
            m_plus[i][j] = s;
            m_plus[j][i] = s;
        }
    }
    Ok(Factor::Pinv {
        m_plus,
        dropped,
        fallback: false,
    })
}

/// A solver for the small MLS systems, as a zero-sized type chosen by a generic parameter.
pub trait SymSolver: Copy + Default + Send + Sync + std::fmt::Debug + 'static {
    /// Name used in reports (`ldlt`, `jacobi`, `auto`).
    const NAME: &'static str;
    /// Factorises the symmetric PSD matrix `m` with zero threshold `eps`.
    fn factor<T: Real, const N: usize>(m: &[[T; N]; N], eps: T)
    -> Result<Factor<T, N>, SolveError>;
}

/// The non-radical Cholesky factorisation `M = L D Lᵀ` (fails on singular matrices).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Ldlt;

/// The Jacobi-rotation pseudo-inverse (never fails on finite input).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Jacobi;

/// LDLᵀ with a fallback to the Jacobi pseudo-inverse when a pivot fails.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Auto;

impl SymSolver for Ldlt {
    const NAME: &'static str = "ldlt";
    #[inline(always)]
    fn factor<T: Real, const N: usize>(
        m: &[[T; N]; N],
        eps: T,
    ) -> Result<Factor<T, N>, SolveError> {
        ldlt(m, eps)
    }
}

impl SymSolver for Jacobi {
    const NAME: &'static str = "jacobi";
    #[inline]
    fn factor<T: Real, const N: usize>(
        m: &[[T; N]; N],
        eps: T,
    ) -> Result<Factor<T, N>, SolveError> {
        jacobi_pinv(m, eps)
    }
}

impl SymSolver for Auto {
    const NAME: &'static str = "auto";
    #[inline(always)]
    fn factor<T: Real, const N: usize>(
        m: &[[T; N]; N],
        eps: T,
    ) -> Result<Factor<T, N>, SolveError> {
        match ldlt(m, eps) {
            Ok(f) => Ok(f),
            Err(SolveError::ZeroPivot { .. }) => match jacobi_pinv(m, eps)? {
                Factor::Pinv {
                    m_plus, dropped, ..
                } => Ok(Factor::Pinv {
                    m_plus,
                    dropped,
                    fallback: true,
                }),
                f => Ok(f),
            },
            Err(e) => Err(e),
        }
    }
}

/// The solver chosen at run time (command-line flags map onto the zero-sized types here).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolverKind {
    /// [`Ldlt`].
    #[default]
    Ldlt,
    /// [`Jacobi`].
    Jacobi,
    /// [`Auto`].
    Auto,
}

impl SolverKind {
    /// Every solver, in the order of the command line's help.
    pub const ALL: [SolverKind; 3] = [SolverKind::Ldlt, SolverKind::Jacobi, SolverKind::Auto];

    /// Runs `visitor` with the zero-sized solver type of this kind: [`Ldlt`], [`Jacobi`] or
    /// [`Auto`]. This is the one place where a run-time choice of solver becomes a type
    /// parameter; code generic over `S: SymSolver` implements [`SolverVisitor`] and is
    /// monomorphised once per solver.
    #[inline]
    pub fn dispatch<V: SolverVisitor>(self, visitor: V) -> V::Output {
        match self {
            SolverKind::Ldlt => visitor.visit::<Ldlt>(),
            SolverKind::Jacobi => visitor.visit::<Jacobi>(),
            SolverKind::Auto => visitor.visit::<Auto>(),
        }
    }
    /// The name used in reports and on the command line ([`SymSolver::NAME`]).
    pub fn name(self) -> &'static str {
        struct Name;
        impl SolverVisitor for Name {
            type Output = &'static str;
            fn visit<S: SymSolver>(self) -> &'static str {
                S::NAME
            }
        }
        self.dispatch(Name)
    }
    /// Parses `ldlt`, `jacobi` or `auto`.
    pub fn parse(s: &str) -> Result<Self, String> {
        SolverKind::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| format!("unknown solver '{s}': use ldlt, jacobi or auto"))
    }
    /// Factorises with the chosen solver.
    pub fn factor<T: Real, const N: usize>(
        self,
        m: &[[T; N]; N],
        eps: T,
    ) -> Result<Factor<T, N>, SolveError> {
        struct FactorWith<'a, T: Real, const N: usize> {
            m: &'a [[T; N]; N],
            eps: T,
        }
        impl<T: Real, const N: usize> SolverVisitor for FactorWith<'_, T, N> {
            type Output = Result<Factor<T, N>, SolveError>;
            #[inline]
            fn visit<S: SymSolver>(self) -> Self::Output {
                S::factor(self.m, self.eps)
            }
        }
        self.dispatch(FactorWith { m, eps })
    }
}

/// Code generic over the solver type, to run for a [`SolverKind`] chosen at run time with
/// [`SolverKind::dispatch`]: the visitor carries the arguments, `visit::<S>()` does the work.
///
/// ```
/// use mlsph::solve::{SolverKind, SolverVisitor, SymSolver};
///
/// struct Name;
/// impl SolverVisitor for Name {
///     type Output = &'static str;
///     fn visit<S: SymSolver>(self) -> &'static str {
///         S::NAME
///     }
/// }
/// assert_eq!(SolverKind::Jacobi.dispatch(Name), "jacobi");
/// ```
pub trait SolverVisitor {
    /// What the visit returns.
    type Output;
    /// Runs the generic code with the solver `S`.
    fn visit<S: SymSolver>(self) -> Self::Output;
}
