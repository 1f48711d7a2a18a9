//! Moving least-squares stencils (the paper's Sections 2–3).
//!
//! About a centre `i`, MLS finds the local derivative vector `c_i` minimising
//! `Σ_j w_ij (u_ji − p(x_ji) · c_i)²` with weights `w_ij = V_j W(r_ij, h_mls)` and
//! `x_ji = x_j − x_i`, `u_ji = u_j − u_i`. The normal equations (Eqs. 9, 16) are
//!
//! ```text
//! M_i c_i = Σ_j w_ij u_ji p(x_ji),      M_i = Σ_j w_ij p(x_ji) p(x_ji)ᵀ,
//! ```
//!
//! so `c_i = Σ_j α_ij u_ji` with the *stencil* `α_ij = M_i⁻¹ p(x_ji) w_ij`: computed once per
//! particle, it differentiates any number of fields. With the [`Linear`](crate::basis::Linear)
//! basis `c = ∇u` (exact for linear fields); with [`Quadratic`](crate::basis::Quadratic) `c` also
//! holds the second derivatives (exact for quadratics), whose pure part sums to the Laplacian
//! (Eq. 17). Both stay exact next to a free surface or the cloud's edge, where SPH loses its
//! surface integral.
//!
//! The corrected kernel gradient of Eqs. 11 and 18 is `∇̃_i W_ij = [M_i⁻¹ p(x_ji)]_{1..D} W_ij`
//! (= the gradient rows of `α_ij` divided by `V_j`); it satisfies `Σ_j V_j x_ji ⊗ ∇̃_i W_ij = I`.
//!
//! **Scaling** (our choice, not the paper's): offsets are divided by `h_mls` before assembly so
//! that the entries of `M` are O(1), which makes the solvers' absolute `ε` meaningful; the
//! components are rescaled by `h^{-|α|}` afterwards. The support length `h_mls` is independent of
//! the SPH smoothing length.
//!
//! **Neighbour lists** are the crate's CSR lists ([`NeighborList`]); neighbours outside the MLS
//! support (`r ≥ SUPPORT · h_mls`) get zero weight, so one list built for the largest radius
//! serves every `h_mls ≤ h`.

use crate::Real;
use crate::basis::Basis;
use crate::kernel::Kernel;
use crate::neighbors::NeighborList;
use crate::real::dist2;
use crate::solve::{Epsilon, SolveError, SymSolver};
use rayon::prelude::*;
use std::marker::PhantomData;

/// Why a stencil could not be built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StencilError {
    /// The MLS matrix of a particle is singular for LDLᵀ.
    #[error(
        "the MLS matrix of particle {particle} is singular ({source}); it has {in_support} \
         neighbour(s) inside the MLS support and the basis has {basis_len} terms, which need at \
         least as many neighbours not on one line or plane: enlarge h_mls, or use the jacobi or \
         auto solver"
    )]
    Singular {
        /// Index of the centre particle.
        particle: usize,
        /// Neighbours (other than itself) with non-zero weight.
        in_support: usize,
        /// Number of basis terms `d_M`.
        basis_len: usize,
        /// The solver's error.
        source: SolveError,
    },
    /// An input value is unusable.
    #[error("particle {particle}: {what}")]
    BadInput {
        /// Index of the offending particle.
        particle: usize,
        /// What is wrong, and what to change.
        what: String,
    },
    /// A parameter is unusable.
    #[error("{0}")]
    BadParameter(String),
}

/// What building one row produced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RowInfo {
    /// Neighbours (other than the centre) inside the MLS support.
    pub in_support: usize,
    /// True when [`Auto`](crate::solve::Auto) fell back to the pseudo-inverse.
    pub fell_back: bool,
}

/// Neighbours per block of the assembly: independent partial sums the compiler can keep in
/// vector registers (2 lanes of f64 per SSE2 register, 4 with AVX2). `f32` uses the same 4,
/// half a register: blocks of 8 for `f32` (the same bytes per block) were measured slower, the
/// order-2 2D stencil rows at 0.84–0.89 of `f64`'s time against 0.82–0.85 with 4 (one thread,
/// AVX2, a 300 × 300 jittered cloud, four alternated runs of each build; December 2026). Nor
/// did summing each repeated product of `M` once (12 of the 15 in 2D, 31 of 45 in 3D; the
/// others are powers of 2 times them) measurably help: the same 2D stencil time (best of 8
/// alternated runs within 1 %), and in 3D no faster (medians of 6, 5.3 against 5.0 µs per
/// point, on a noisy machine). The products are not what bounds the assembly.
const LANES: usize = 4;

/// Assembles `M_i` for centre `i` and writes `w_ij p(y_ji)` (`y = x_ji / h`) into `pw`.
///
/// The neighbours are taken in blocks of [`LANES`]: their scaled offsets are gathered into
/// lane-innermost arrays, then the weights, the basis and the partial sums of `M` (one per
/// lane, only the lower triangle, which is all the solvers read) run as straight-line lane
/// loops; the lanes are summed in order at the end (a fixed order, the same bits for any thread
/// count). A neighbour outside the support, or a padding lane of the last block, has `w = 0`.
/// The whole blocks run with a fixed lane count (straight-line vector code); the last, partial
/// block is padded with the centre, whose lanes get `q² = ∞`.
///
/// `pw[j]` holds neighbour `j`'s `w p(y)`, except with `BLOCKED`, where each whole block of
/// `LANES` entries holds the block lane-innermost ([`put_block`], read back by [`get_block`]),
/// for a projection that runs on a block at once; the partial block is per neighbour either way.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn assemble<T, const D: usize, const N: usize, B, K, const BLOCKED: bool>(
    i: usize,
    nbrs: &[u32],
    points: &[[T; D]],
    volumes: &[T],
    h: T,
    pw: &mut [[T; N]],
) -> ([[T; N]; N], usize)
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
{
    debug_assert!(pw.len() >= nbrs.len());
    let inv_h = T::one() / h;
    let c = BlockConsts {
        i,
        xi: points[i],
        inv_h,
        // W(r, h) = σ_D w(q) / h^D with q = |y|: one normaliser per row.
        norm: T::c(K::sigma(D)) * inv_h.powi(D as i32),
        q2max: T::c(K::SUPPORT * K::SUPPORT),
    };
    let mut acc = [[[T::zero(); LANES]; N]; N];
    let mut in_support = 0;
    // Whole blocks first (a fixed lane count: straight-line code), then the last, padded one.
    let full = nbrs.len() - nbrs.len() % LANES;
    let (head, tail) = nbrs.split_at(full);
    let (pw_head, pw_tail) = pw.split_at_mut(full);
    for (js, o) in head
        .chunks_exact(LANES)
        .zip(pw_head.chunks_exact_mut(LANES))
    {
        let js: &[u32; LANES] = js.try_into().expect("a whole block");
        in_support +=
            assemble_block::<T, D, N, B, K, BLOCKED>(&c, js, LANES, points, volumes, &mut acc, o);
    }
    if !tail.is_empty() {
        let mut js = [i as u32; LANES];
        js[..tail.len()].copy_from_slice(tail);
        let o = &mut pw_tail[..tail.len()];
        in_support += assemble_block::<T, D, N, B, K, BLOCKED>(
            &c,
            &js,
            tail.len(),
            points,
            volumes,
            &mut acc,
            o,
        );
    }
    let mut m = [[T::zero(); N]; N];
    for a in 0..N {
        for b in 0..=a {
            let mut s = acc[a][b][0];
            for l in 1..LANES {
                s += acc[a][b][l];
            }
            m[a][b] = s;
        }
    }
    (m, in_support)
}

/// The per-row constants of [`assemble`].
struct BlockConsts<T, const D: usize> {
    i: usize,
    xi: [T; D],
    inv_h: T,
    norm: T,
    q2max: T,
}

/// One block of [`assemble`]: the neighbours `js[..valid]` (the lanes from `valid` on are
/// padding, with `q² = ∞` and so `w = 0`); adds their products to `acc`, writes their
/// `w p(y)` into `out` and returns how many lie in the support.
#[inline(always)]
fn assemble_block<T, const D: usize, const N: usize, B, K, const BLOCKED: bool>(
    c: &BlockConsts<T, D>,
    js: &[u32; LANES],
    valid: usize,
    points: &[[T; D]],
    volumes: &[T],
    acc: &mut [[[T; LANES]; N]; N],
    out: &mut [[T; N]],
) -> usize
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
{
    // Gather: scaled offsets and volumes, lane-innermost.
    let mut y = [[T::zero(); LANES]; D];
    let mut vol = [T::zero(); LANES];
    for l in 0..LANES {
        let j = js[l] as usize;
        for k in 0..D {
            y[k][l] = (points[j][k] - c.xi[k]) * c.inv_h;
        }
        vol[l] = volumes[j];
    }
    let mut q2 = [T::zero(); LANES];
    let mut in_support = 0;
    for l in 0..LANES {
        let mut s = y[0][l] * y[0][l];
        for yk in &y[1..] {
            s = yk[l].mul_add(yk[l], s);
        }
        q2[l] = if l < valid { s } else { T::infinity() };
        in_support += (q2[l] < c.q2max && js[l] as usize != c.i) as usize;
    }
    // Square roots of all lanes at once (padding: √∞ = ∞, whose weight is discarded), then
    // the kernel, selected without branches: q² < SUPPORT² gives q ≤ SUPPORT, where
    // `w_inside` equals `w` (both 0 at SUPPORT).
    let q: [T; LANES] = crate::real::arr(|l| q2[l].sqrt());
    let mut w = [T::zero(); LANES];
    for l in 0..LANES {
        let wl = vol[l] * c.norm * K::w_inside(q[l]);
        w[l] = if q2[l] < c.q2max { wl } else { T::zero() };
    }
    let mut p = [[T::zero(); LANES]; N];
    for l in 0..LANES {
        let yl: [T; D] = crate::real::arr(|k| y[k][l]);
        let pl = B::eval(&yl);
        for a in 0..N {
            p[a][l] = pl[a];
        }
    }
    let mut wp = [[T::zero(); LANES]; N];
    for a in 0..N {
        for l in 0..LANES {
            wp[a][l] = w[l] * p[a][l];
        }
    }
    for a in 0..N {
        for b in 0..=a {
            for l in 0..LANES {
                acc[a][b][l] = wp[a][l].mul_add(p[b][l], acc[a][b][l]);
            }
        }
    }
    if BLOCKED && valid == LANES {
        put_block(out.try_into().expect("a whole block"), &wp);
    } else {
        for (l, o) in out.iter_mut().enumerate() {
            for a in 0..N {
                o[a] = wp[a][l];
            }
        }
    }
    in_support
}

/// Stores a lane-innermost block `[[T; LANES]; N]` in `LANES` entries `[T; N]` of a scratch,
/// as they lie in memory (entry `l`, component `a` holds element `(l N + a) / LANES`,
/// `(l N + a) % LANES`: a plain copy), for [`get_block`].
#[inline(always)]
fn put_block<T: Real, const N: usize>(dst: &mut [[T; N]; LANES], src: &[[T; LANES]; N]) {
    for a in 0..N {
        for l in 0..LANES {
            let f = a * LANES + l;
            dst[f / N][f % N] = src[a][l];
        }
    }
}

/// The block [`put_block`] stored in `src`.
#[inline(always)]
fn get_block<T: Real, const N: usize>(src: &[[T; N]; LANES]) -> [[T; LANES]; N] {
    let mut b = [[T::zero(); LANES]; N];
    for (a, row) in b.iter_mut().enumerate() {
        for (l, v) in row.iter_mut().enumerate() {
            let f = a * LANES + l;
            *v = src[f / N][f % N];
        }
    }
    b
}

/// `P = R · diag(h^{-|α_k|}) · M⁻¹`: the rows `R` of the solution, in physical units. As `M⁻¹` is
/// symmetric, row `r` of `P` is `M⁻¹ (diag(h^{-|α|}) R_r)`: one solve per row of `R` (three
/// for the fluid's gradient and Laplacian rows, against five for the explicit inverse).
#[inline(always)]
fn projected_inverse<T: Real, const D: usize, const N: usize, const R: usize, B: Basis<D, N>>(
    factor: &crate::solve::Factor<T, N>,
    proj: &[[T; N]; R],
    h: T,
) -> [[T; N]; R] {
    let inv_h = T::one() / h;
    let mut scale = [T::one(); N];
    for (k, s) in scale.iter_mut().enumerate() {
        *s = inv_h.powi(B::degree(k) as i32);
    }
    let mut rhs = *proj;
    for row in rhs.iter_mut() {
        for (v, s) in row.iter_mut().zip(&scale) {
            *v *= *s;
        }
    }
    factor.solve_many(&rhs)
}

/// Computes the stencil row `α_ij` of centre `i` over its neighbours `nbrs` into `out`
/// (`out.len() == nbrs.len()`), in physical units (`c_i[k] = Σ_j out[j][k] u_ji`).
///
/// This is the building block that [`MlsStencil::build`] runs for every particle. It runs in
/// the copy compiled for AVX2 and FMA where the CPU has them ([`crate::wide::run`]; the same
/// bits as the portable copy).
#[allow(clippy::too_many_arguments)]
pub fn stencil_row<T, const D: usize, const N: usize, B, K, S>(
    i: usize,
    nbrs: &[u32],
    points: &[[T; D]],
    volumes: &[T],
    h: T,
    eps: T,
    out: &mut [[T; N]],
) -> Result<RowInfo, SolveError>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    crate::wide::run(StencilRow::<T, D, N, B, K, S> {
        i,
        nb: nbrs,
        points,
        volumes,
        h,
        eps,
        row: out,
        _m: PhantomData,
    })
}

/// [`stencil_row`] as a [`crate::wide::Task`]: its `call` is the row's code, inlined into the
/// copy that runs it.
struct StencilRow<'a, T, const D: usize, const N: usize, B, K, S> {
    i: usize,
    nb: &'a [u32],
    points: &'a [[T; D]],
    volumes: &'a [T],
    h: T,
    eps: T,
    row: &'a mut [[T; N]],
    _m: PhantomData<(B, K, S)>,
}

/// Every stencil row of a cloud into `alpha` (resized to the neighbour list, so that a buffer
/// kept between builds is reused), in parallel, each row in the copy compiled for AVX2 where
/// the CPU has it (`crate::wide`: the same bits); each row's outcome, in row order. The loop of
/// [`MlsStencil::build`] and of the convergence study.
pub(crate) fn build_rows_into<T, const D: usize, const N: usize, B, K, S>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h: T,
    eps: T,
    alpha: &mut Vec<[T; N]>,
) -> Vec<Result<RowInfo, SolveError>>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    let len = nl.indices.len();
    if alpha.capacity() < len {
        // A new buffer from the allocator's zeroed pages (`vec!` of zeros), not one written
        // once by `resize` in this thread before the rows write it again: its pages are
        // first touched by the rows, in parallel. Every entry is written by its own row
        // (`assemble` writes `w p(y)` before anything reads it).
        *alpha = vec![[T::zero(); N]; len];
    } else {
        alpha.resize(len, [T::zero(); N]);
    }
    split_rows_mut(alpha, &nl.offsets)
        .into_par_iter()
        .enumerate()
        .map(|(i, row)| {
            crate::wide::run(StencilRow::<T, D, N, B, K, S> {
                i,
                nb: nl.neighbors(i),
                points,
                volumes,
                h,
                eps,
                row,
                _m: PhantomData,
            })
        })
        .collect()
}

impl<T, const D: usize, const N: usize, B, K, S> crate::wide::Task
    for StencilRow<'_, T, D, N, B, K, S>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    type Output = Result<RowInfo, SolveError>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        let StencilRow {
            i,
            nb: nbrs,
            points,
            volumes,
            h,
            eps,
            row: out,
            _m,
        } = self;
        // As in `stencil_row_projected`: whole blocks lane-innermost, projected 4 at once (in
        // place: a block is read whole before it is overwritten).
        let (m, in_support) = assemble::<T, D, N, B, K, true>(i, nbrs, points, volumes, h, out);
        let factor = S::factor(&m, eps)?;
        let identity: [[T; N]; N] =
            crate::real::arr(|r| crate::real::arr(|c| if r == c { T::one() } else { T::zero() }));
        let p = projected_inverse::<T, D, N, N, B>(&factor, &identity, h);
        let n = nbrs.len();
        let full = n - n % LANES;
        for o in out[..full].chunks_exact_mut(LANES) {
            let o: &mut [[T; N]; LANES] = o.try_into().expect("a whole block");
            let wp = get_block(o);
            project_block(&p, &wp, o);
        }
        for o in &mut out[full..n] {
            *o = mat_vec_rows(&p, o);
        }
        Ok(RowInfo {
            in_support,
            fell_back: factor.fell_back(),
        })
    }
}

/// Like [`stencil_row`], but only the `R` combinations `proj · c_i` of the solution components
/// (for instance the gradient and the Laplacian, see [`grad_lap_projection`]): `out[j] =
/// proj · α_ij`. `scratch` needs `nbrs.len()` entries. Cheaper than the full stencil when
/// `R < N`; the fluid schemes run the same code inside their own particle loop
/// ([`MlsDim::grad_lap_rows`]). Like [`stencil_row`], it runs in the AVX2 copy where the CPU
/// has it.
#[allow(clippy::too_many_arguments)]
pub fn stencil_row_projected<T, const D: usize, const N: usize, const R: usize, B, K, S>(
    i: usize,
    nbrs: &[u32],
    points: &[[T; D]],
    volumes: &[T],
    h: T,
    eps: T,
    proj: &[[T; N]; R],
    scratch: &mut [[T; N]],
    out: &mut [[T; R]],
) -> Result<RowInfo, SolveError>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    crate::wide::run(ProjectedRow::<T, D, N, R, B, K, S> {
        i,
        nb: nbrs,
        points,
        volumes,
        h,
        eps,
        proj,
        scratch,
        out,
        _m: PhantomData,
    })
}

/// [`stencil_row_projected`] as a [`crate::wide::Task`]: its `call` is the row's code, inlined
/// into the copy that runs it (the fluid schemes' particle loops call it directly).
struct ProjectedRow<'a, T, const D: usize, const N: usize, const R: usize, B, K, S> {
    i: usize,
    nb: &'a [u32],
    points: &'a [[T; D]],
    volumes: &'a [T],
    h: T,
    eps: T,
    proj: &'a [[T; N]; R],
    scratch: &'a mut [[T; N]],
    out: &'a mut [[T; R]],
    _m: PhantomData<(B, K, S)>,
}

impl<T, const D: usize, const N: usize, const R: usize, B, K, S> crate::wide::Task
    for ProjectedRow<'_, T, D, N, R, B, K, S>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    type Output = Result<RowInfo, SolveError>;
    #[inline(always)]
    fn call(self) -> Self::Output {
        let ProjectedRow {
            i,
            nb: nbrs,
            points,
            volumes,
            h,
            eps,
            proj,
            scratch,
            out,
            _m,
        } = self;
        // The whole blocks of `w p(y)` are kept lane-innermost, so that the projection below runs
        // on `LANES` neighbours at once; the last, partial block is kept per neighbour.
        let (m, in_support) = assemble::<T, D, N, B, K, true>(i, nbrs, points, volumes, h, scratch);
        let factor = S::factor(&m, eps)?;
        let p = projected_inverse::<T, D, N, R, B>(&factor, proj, h);
        let n = nbrs.len();
        let full = n - n % LANES;
        for (o, pw) in out[..full]
            .chunks_exact_mut(LANES)
            .zip(scratch[..full].chunks_exact(LANES))
        {
            let o: &mut [[T; R]; LANES] = o.try_into().expect("a whole block");
            project_block(&p, &get_block(pw.try_into().expect("a whole block")), o);
        }
        for (o, pw) in out[full..n].iter_mut().zip(&scratch[full..n]) {
            *o = mat_vec_rows(&p, pw);
        }
        Ok(RowInfo {
            in_support,
            fell_back: factor.fell_back(),
        })
    }
}

/// `out[l] = p · wp[·][l]` for a block of neighbours given lane-innermost: lane by lane the
/// sums of [`mat_vec_rows`].
#[inline(always)]
fn project_block<T: Real, const N: usize, const R: usize>(
    p: &[[T; N]; R],
    wp: &[[T; LANES]; N],
    out: &mut [[T; R]; LANES],
) {
    let mut s = [[T::zero(); LANES]; R];
    for r in 0..R {
        for a in 0..N {
            for l in 0..LANES {
                s[r][l] = p[r][a].mul_add(wp[a][l], s[r][l]);
            }
        }
    }
    for (l, o) in out.iter_mut().enumerate() {
        for r in 0..R {
            o[r] = s[r][l];
        }
    }
}

#[inline(always)]
fn mat_vec_rows<T: Real, const N: usize, const R: usize>(p: &[[T; N]; R], v: &[T; N]) -> [T; R] {
    let mut o = [T::zero(); R];
    for r in 0..R {
        let mut s = T::zero();
        for a in 0..N {
            s = p[r][a].mul_add(v[a], s);
        }
        o[r] = s;
    }
    o
}

/// The projection onto `(∂u/∂x_1, …, ∂u/∂x_D, ∇²u)` for an order-2 basis (`R = D + 1`), for
/// [`stencil_row_projected`].
pub fn grad_lap_projection<T: Real, const D: usize, const N: usize, const R: usize, B>()
-> [[T; N]; R]
where
    B: Basis<D, N>,
{
    assert!(
        R == D + 1 && B::ORDER >= 2,
        "grad_lap_projection needs R = D + 1 and order 2"
    );
    let mut p = [[T::zero(); N]; R];
    for a in 0..D {
        p[a][B::gradient_index(a).unwrap()] = T::one();
        p[D][B::hessian_index(a, a).unwrap()] = T::one();
    }
    p
}

/// Splits `data` into the CSR rows given by `offsets`.
pub(crate) fn split_rows_mut<'a, X>(mut data: &'a mut [X], offsets: &[usize]) -> Vec<&'a mut [X]> {
    let mut rows = Vec::with_capacity(offsets.len().saturating_sub(1));
    for w in offsets.windows(2) {
        let (head, tail) = data.split_at_mut(w[1] - w[0]);
        rows.push(head);
        data = tail;
    }
    rows
}

/// Checks the common inputs of the stencil builders.
pub(crate) fn check_inputs<T: Real, const D: usize>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h: T,
) -> Result<(), StencilError> {
    if !(h > T::zero() && h.is_finite()) {
        return Err(StencilError::BadParameter(format!(
            "the MLS support length h_mls must be a finite number > 0, got {h}"
        )));
    }
    if volumes.len() != points.len() {
        return Err(StencilError::BadParameter(format!(
            "{} volumes given for {} points",
            volumes.len(),
            points.len()
        )));
    }
    if nl.len() != points.len() {
        return Err(StencilError::BadParameter(format!(
            "the neighbour list has {} rows for {} points",
            nl.len(),
            points.len()
        )));
    }
    for (i, (x, v)) in points.iter().zip(volumes).enumerate() {
        if x.iter().any(|c| !c.is_finite()) {
            return Err(StencilError::BadInput {
                particle: i,
                what: format!("position {x:?} is not finite"),
            });
        }
        if !(*v > T::zero() && v.is_finite()) {
            return Err(StencilError::BadInput {
                particle: i,
                what: format!("volume {v} must be finite and > 0"),
            });
        }
    }
    Ok(())
}

/// Why a row of [`MlsStencil::build_lenient`] needs another look.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Unbuilt {
    /// The solver failed; the row's entries are unusable.
    Failed(SolveError),
    /// [`Auto`](crate::solve::Auto) took the row to the pseudo-inverse.
    FellBack,
    /// The solver built the row, but from no more neighbours in the support than the basis
    /// has terms: an interpolation, not a least-squares fit, whose error only the points'
    /// geometry bounds.
    Thin,
}

/// A row of [`MlsStencil::enlarge_rows`] rebuilt with its own support `h`.
struct GrownRow<T, const N: usize> {
    nb: Vec<u32>,
    alpha: Vec<[T; N]>,
    h: T,
}

/// The first row of `unbuilt` that the solver failed on, and its error.
fn first_failure(unbuilt: &[(usize, Unbuilt)]) -> Option<(usize, SolveError)> {
    unbuilt.iter().find_map(|&(i, why)| match why {
        Unbuilt::Failed(e) => Some((i, e)),
        _ => None,
    })
}

/// MLS stencils `α_ij` for every particle of a cloud, with the basis `B` (its `N` components
/// are the derivatives named by [`Basis::multi_index`]).
#[derive(Clone, Debug)]
pub struct MlsStencil<T: Real, const D: usize, const N: usize, B: Basis<D, N>> {
    /// The MLS support length `h_mls`.
    pub h: T,
    /// CSR row offsets (as the neighbour list's).
    pub offsets: Vec<usize>,
    /// CSR neighbour indices (as the neighbour list's, the centre included).
    pub indices: Vec<u32>,
    /// `α_ij`, one per (centre, neighbour) pair, in physical units.
    pub alpha: Vec<[T; N]>,
    /// How many rows [`Auto`](crate::solve::Auto) solved by the pseudo-inverse.
    pub fallbacks: usize,
    /// The rows built with a support larger than [`h`](Self::h), in row order, each with its
    /// own `h_mls`: the points whose neighbourhood within the default support of
    /// [`build_stencil`](crate::operators::build_stencil) could not determine the basis (see
    /// [`crate::operators`], "Points the default support cannot fit"). Empty for every other
    /// build.
    pub enlarged: Vec<(usize, T)>,
    grad_idx: [usize; D],
    _basis: PhantomData<B>,
}

impl<T: Real, const D: usize, const N: usize, B: Basis<D, N>> MlsStencil<T, D, N, B> {
    /// Builds the stencils of all particles, in parallel, with kernel `K` and solver `S`.
    ///
    /// `volumes` are the `V_j = m_j/ρ_j` of the weights `w_ij = V_j W(r_ij, h)`; any positive
    /// constant gives the same stencil (weight-scaling invariance) up to the `ε` test.
    /// Errors name the first particle whose matrix is singular (LDLᵀ) or whose input is bad.
    pub fn build<K: Kernel, S: SymSolver>(
        points: &[[T; D]],
        volumes: &[T],
        nl: &NeighborList,
        h: T,
        epsilon: Epsilon,
    ) -> Result<Self, StencilError> {
        Self::build_from::<K, S>(points, volumes, std::borrow::Cow::Borrowed(nl), h, epsilon)
    }

    /// [`build`](Self::build) from a list it may own: an owned list's rows become the
    /// stencil's, without the copy a borrowed one needs ([`crate::operators::build_stencil`]
    /// hands over the list it built).
    pub(crate) fn build_from<K: Kernel, S: SymSolver>(
        points: &[[T; D]],
        volumes: &[T],
        nl: std::borrow::Cow<'_, NeighborList>,
        h: T,
        epsilon: Epsilon,
    ) -> Result<Self, StencilError> {
        let (st, unbuilt) = Self::build_lenient::<K, S>(points, volumes, nl, h, epsilon)?;
        match first_failure(&unbuilt) {
            Some((i, source)) => Err(st.singular::<K>(points, i, source)),
            None => Ok(st),
        }
    }

    /// [`build_from`](Self::build_from), but a row the solver cannot build does not stop
    /// the build: the stencil comes back with the rows that need another look ([`Unbuilt`]),
    /// in row order.
    pub(crate) fn build_lenient<K: Kernel, S: SymSolver>(
        points: &[[T; D]],
        volumes: &[T],
        nl: std::borrow::Cow<'_, NeighborList>,
        h: T,
        epsilon: Epsilon,
    ) -> Result<(Self, Vec<(usize, Unbuilt)>), StencilError> {
        let list: &NeighborList = &nl;
        check_inputs(points, volumes, list, h)?;
        epsilon.validate().map_err(StencilError::BadParameter)?;
        let eps = epsilon.value::<T>(N);
        let mut alpha = Vec::new();
        let results =
            build_rows_into::<T, D, N, B, K, S>(points, volumes, list, h, eps, &mut alpha);
        let mut fallbacks = 0;
        let mut unbuilt = Vec::new();
        for (i, r) in results.into_iter().enumerate() {
            match r {
                Ok(info) if info.fell_back => {
                    fallbacks += 1;
                    unbuilt.push((i, Unbuilt::FellBack));
                }
                Ok(info) if info.in_support <= N => unbuilt.push((i, Unbuilt::Thin)),
                Ok(_) => {}
                Err(e) => unbuilt.push((i, Unbuilt::Failed(e))),
            }
        }
        let (offsets, indices) = match nl {
            std::borrow::Cow::Borrowed(l) => (l.offsets.clone(), l.indices.clone()),
            std::borrow::Cow::Owned(l) => (l.offsets, l.indices),
        };
        let st = MlsStencil {
            h,
            offsets,
            indices,
            alpha,
            fallbacks,
            enlarged: Vec::new(),
            grad_idx: std::array::from_fn(|a| {
                B::gradient_index(a).expect("every basis of this crate has the first derivatives")
            }),
            _basis: PhantomData,
        };
        Ok((st, unbuilt))
    }

    /// The error of row `i`, which the solver could not build at the support `h`.
    fn singular<K: Kernel>(&self, points: &[[T; D]], i: usize, source: SolveError) -> StencilError {
        let r2max = K::radius(self.h) * K::radius(self.h);
        let in_support = self
            .row(i)
            .0
            .iter()
            .filter(|&&j| j as usize != i && dist2(&points[j as usize], &points[i]) < r2max)
            .count();
        StencilError::Singular {
            particle: i,
            in_support,
            basis_len: N,
            source,
        }
    }

    /// Rebuilds the rows `unbuilt` (from [`build_lenient`](Self::build_lenient)) with their
    /// own supports, `h · factor^k` for `k = 1..=steps`, each over the neighbours within its
    /// support (found with a kd-tree): the first that the solver factors without the
    /// pseudo-inverse, with more than `N` neighbours in it, replaces the row, and is listed in
    /// [`enlarged`](Self::enlarged). A row that none of them builds stays as it was (a thin
    /// row, or a pseudo-inverse row of `Auto`); if it is one the solver failed on, the build
    /// fails with the plain build's error ([`build_from`](Self::build_from)'s: its first
    /// failing row, at the support `h`). With more than `max_rows` rows to rebuild, none is:
    /// the support is too small for the cloud as a whole, or the cloud is degenerate
    /// (collinear, coplanar), and the same error stands.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn enlarge_rows<K: Kernel, S: SymSolver>(
        &mut self,
        points: &[[T; D]],
        volumes: &[T],
        unbuilt: Vec<(usize, Unbuilt)>,
        epsilon: Epsilon,
        factor: f64,
        steps: usize,
        max_rows: usize,
    ) -> Result<(), StencilError> {
        let first_error = first_failure(&unbuilt);
        if unbuilt.is_empty() {
            return Ok(());
        }
        let give_up = |st: &Self| match first_error {
            Some((i, e)) => Err(st.singular::<K>(points, i, e)),
            None => Ok(()),
        };
        if unbuilt.len() > max_rows {
            return give_up(self);
        }
        let tree = crate::neighbors::PointTree::new(points)
            .map_err(|e| StencilError::BadParameter(format!("cannot enlarge a support: {e}")))?;
        let eps = epsilon.value::<T>(N);
        let h0 = self.h;
        let grown: Vec<Option<GrownRow<T, N>>> = unbuilt
            .par_iter()
            .map(|&(i, _)| {
                let mut hk = h0;
                for _ in 0..steps {
                    hk *= T::c(factor);
                    let nb = tree.within(points, i, K::radius(hk));
                    let mut out = vec![[T::zero(); N]; nb.len()];
                    let built =
                        stencil_row::<T, D, N, B, K, S>(i, &nb, points, volumes, hk, eps, &mut out);
                    if matches!(built, Ok(info) if !info.fell_back && info.in_support > N) {
                        return Some(GrownRow {
                            nb,
                            alpha: out,
                            h: hk,
                        });
                    }
                }
                None
            })
            .collect();
        for (&(_, why), g) in unbuilt.iter().zip(&grown) {
            if matches!(why, Unbuilt::Failed(_)) && g.is_none() {
                return give_up(self);
            }
        }
        if grown.iter().all(Option::is_none) {
            return Ok(());
        }
        // The new CSR arrays, the rebuilt rows spliced in.
        let n = self.len();
        let mut by_row: Vec<Option<&GrownRow<T, N>>> = vec![None; n];
        for (&(i, _), g) in unbuilt.iter().zip(&grown) {
            by_row[i] = g.as_ref();
        }
        let extra: usize = grown.iter().flatten().map(|g| g.nb.len()).sum();
        let mut offsets = Vec::with_capacity(n + 1);
        let mut indices = Vec::with_capacity(self.indices.len() + extra);
        let mut alpha = Vec::with_capacity(self.alpha.len() + extra);
        offsets.push(0);
        for (i, g) in by_row.iter().enumerate() {
            match g {
                Some(g) => {
                    indices.extend_from_slice(&g.nb);
                    alpha.extend_from_slice(&g.alpha);
                    self.enlarged.push((i, g.h));
                }
                None => {
                    let r = self.offsets[i]..self.offsets[i + 1];
                    indices.extend_from_slice(&self.indices[r.clone()]);
                    alpha.extend_from_slice(&self.alpha[r]);
                }
            }
            offsets.push(indices.len());
        }
        for (&(_, why), g) in unbuilt.iter().zip(&grown) {
            if matches!(why, Unbuilt::FellBack) && g.is_some() {
                self.fallbacks -= 1;
            }
        }
        self.offsets = offsets;
        self.indices = indices;
        self.alpha = alpha;
        Ok(())
    }

    /// Number of centres.
    pub fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    /// True when there are no centres.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The neighbours of centre `i` and their stencil coefficients.
    pub fn row(&self, i: usize) -> (&[u32], &[[T; N]]) {
        let r = self.offsets[i]..self.offsets[i + 1];
        (&self.indices[r.clone()], &self.alpha[r])
    }

    /// All `N` components `c_i = Σ_j α_ij (u_j − u_i)` of a scalar field at centre `i`.
    pub fn apply(&self, i: usize, u: &[T]) -> [T; N] {
        let (nb, al) = self.row(i);
        let ui = u[i];
        let mut c = [T::zero(); N];
        for (&j, a) in nb.iter().zip(al) {
            let d = u[j as usize] - ui;
            for k in 0..N {
                c[k] += a[k] * d;
            }
        }
        c
    }

    /// The gradient `∇u` at centre `i`.
    pub fn gradient(&self, i: usize, u: &[T]) -> [T; D] {
        let c = self.apply(i, u);
        std::array::from_fn(|a| c[self.grad_idx[a]])
    }

    /// The Hessian `∂²u/∂x_a∂x_b` at centre `i`; `None` for an order-1 basis.
    pub fn hessian(&self, i: usize, u: &[T]) -> Option<[[T; D]; D]> {
        if B::ORDER < 2 {
            return None;
        }
        let c = self.apply(i, u);
        let mut hm = [[T::zero(); D]; D];
        for a in 0..D {
            for b in 0..D {
                hm[a][b] = c[B::hessian_index(a, b)?];
            }
        }
        Some(hm)
    }

    /// The Laplacian `Σ_a ∂²u/∂x_a²` at centre `i` (Eq. 17); `None` for an order-1 basis.
    pub fn laplacian(&self, i: usize, u: &[T]) -> Option<T> {
        if B::ORDER < 2 {
            return None;
        }
        let c = self.apply(i, u);
        let mut s = T::zero();
        for a in 0..D {
            s += c[B::hessian_index(a, a)?];
        }
        Some(s)
    }

    /// The divergence `Σ_a ∂v_a/∂x_a` of a vector field at centre `i`.
    pub fn divergence(&self, i: usize, v: &[[T; D]]) -> T {
        let (nb, al) = self.row(i);
        let vi = v[i];
        let mut s = T::zero();
        for (&j, a) in nb.iter().zip(al) {
            let vj = v[j as usize];
            for d in 0..D {
                s += a[self.grad_idx[d]] * (vj[d] - vi[d]);
            }
        }
        s
    }

    /// The corrected kernel gradients `∇̃_i W_ij` (Eqs. 11, 18) of all pairs, aligned with the
    /// CSR indices: `α_ij[grad] / V_j`. They replace `∇_i W_ij = x_ij F_ij` in SPH formulas.
    pub fn corrected_kernel_gradients(&self, volumes: &[T]) -> Vec<[T; D]> {
        self.indices
            .iter()
            .zip(&self.alpha)
            .map(|(&j, a)| {
                let inv_v = T::one() / volumes[j as usize];
                std::array::from_fn(|d| a[self.grad_idx[d]] * inv_v)
            })
            .collect()
    }
}

/// The first-order kernel correction (Eq. 7): with `q(x) = (1, x)`,
/// `A_i = Σ_j V_j W_ij q(x_ji) q(x_ji)ᵀ`, `b_i = A_i⁻¹ e_1` and
/// `W̃_ij = (b_0 + b_{1..D} · x_ji) W_ij`, so that `Σ_j V_j W̃_ij u_j` reproduces linear fields.
/// Returns `W̃_ij` aligned with the neighbour list's CSR indices (the centre included).
/// `N` must be `D + 1` ([`Affine`](crate::basis::Affine)).
pub fn kernel_correction<T: Real, const D: usize, const N: usize, K: Kernel, S: SymSolver>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h: T,
    epsilon: Epsilon,
) -> Result<Vec<T>, StencilError>
where
    crate::basis::Affine: Basis<D, N>,
{
    let st = MlsStencil::<T, D, N, crate::basis::Affine>::build::<K, S>(
        points, volumes, nl, h, epsilon,
    )?;
    // α_ij[0] = b_i · q(x_ji) V_j W_ij, hence W̃_ij = α_ij[0] / V_j.
    Ok(st
        .indices
        .iter()
        .zip(&st.alpha)
        .map(|(&j, a)| a[0] / volumes[j as usize])
        .collect())
}

/// The MLS density filter built on the kernel correction: `ρ_i ← Σ_j m_j W̃_ij`, with
/// `V_j = m_j / ρ_j` in the correction's moments. `N` must be `D + 1`.
pub fn density_filter<T: Real, const D: usize, const N: usize, K: Kernel, S: SymSolver>(
    points: &[[T; D]],
    masses: &[T],
    densities: &[T],
    nl: &NeighborList,
    h: T,
    epsilon: Epsilon,
) -> Result<Vec<T>, StencilError>
where
    crate::basis::Affine: Basis<D, N>,
{
    if masses.len() != points.len() || densities.len() != points.len() {
        return Err(StencilError::BadParameter(format!(
            "{} masses and {} densities given for {} points",
            masses.len(),
            densities.len(),
            points.len()
        )));
    }
    let volumes: Vec<T> = masses.iter().zip(densities).map(|(&m, &r)| m / r).collect();
    let wt = kernel_correction::<T, D, N, K, S>(points, &volumes, nl, h, epsilon)?;
    Ok((0..points.len())
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            nl.indices[r.clone()]
                .iter()
                .zip(&wt[r])
                .map(|(&j, &w)| masses[j as usize] * w)
                .sum()
        })
        .collect())
}

/// The dimension as a type: `Dim<D>` carries the sizes of the MLS bases in `D` dimensions (the
/// one place where `D → N` is spelled out, used by the fluid and by the convergence study) and
/// the order-2 gradient-and-Laplacian rows a particle loop needs, for `D = 1, 2, 3`.
#[derive(Clone, Copy, Debug, Default)]
pub struct Dim<const D: usize>;

/// What a dimension provides to code generic in `D` (implemented by [`Dim<1>`], [`Dim<2>`],
/// [`Dim<3>`]).
pub trait MlsDim<const D: usize>: Send + Sync + 'static {
    /// Size of the order-1 basis (`D`).
    const LINEAR: usize;
    /// Size of the order-2 basis, `D + D(D + 1)/2` (2, 5, 9).
    const QUADRATIC: usize;
    /// Per-neighbour scratch of an order-2 row (`[T; QUADRATIC]`).
    type Scratch<T: Real>: Copy + Send;
    /// One neighbour's gradient-and-Laplacian row (`[T; D + 1]`): the gradient weights at
    /// `0..D`, the Laplacian weight at `D`.
    type Row<T: Real>: Copy + Send + Sync + std::ops::Index<usize, Output = T>;
    /// A zero scratch entry.
    fn zero_scratch<T: Real>() -> Self::Scratch<T>;
    /// A zero row.
    fn zero_row<T: Real>() -> Self::Row<T>;
    /// The order-2 MLS gradient and Laplacian rows of centre `i`: [`stencil_row_projected`]
    /// with [`grad_lap_projection`] and the [`Quadratic`](crate::basis::Quadratic) basis, so
    /// `out[j] = (α^∇_ij, α^Δ_ij)` for each neighbour `j` of `nbrs`. `scratch` needs
    /// `nbrs.len()` entries. Inlined into its caller, for a particle loop that runs in a
    /// [`crate::wide`] copy (the fluid schemes do); called elsewhere it runs in the portable
    /// copy, whose fused multiply-adds are library calls without FMA, several times slower.
    /// [`stencil_row_projected`] picks the copy itself.
    #[allow(clippy::too_many_arguments)]
    fn grad_lap_rows<T: Real, K: Kernel, S: SymSolver>(
        i: usize,
        nbrs: &[u32],
        points: &[[T; D]],
        volumes: &[T],
        h: T,
        eps: T,
        scratch: &mut [Self::Scratch<T>],
        out: &mut [Self::Row<T>],
    ) -> Result<RowInfo, SolveError>;
}

macro_rules! mls_dim {
    ($d:literal, $n:literal) => {
        impl MlsDim<$d> for Dim<$d> {
            const LINEAR: usize = $d;
            const QUADRATIC: usize = $n;
            type Scratch<T: Real> = [T; $n];
            type Row<T: Real> = [T; $d + 1];
            #[inline(always)]
            fn zero_scratch<T: Real>() -> [T; $n] {
                [T::zero(); $n]
            }
            #[inline(always)]
            fn zero_row<T: Real>() -> [T; $d + 1] {
                [T::zero(); $d + 1]
            }
            #[inline(always)]
            fn grad_lap_rows<T: Real, K: Kernel, S: SymSolver>(
                i: usize,
                nbrs: &[u32],
                points: &[[T; $d]],
                volumes: &[T],
                h: T,
                eps: T,
                scratch: &mut [[T; $n]],
                out: &mut [[T; $d + 1]],
            ) -> Result<RowInfo, SolveError> {
                let proj = grad_lap_projection::<T, $d, $n, { $d + 1 }, crate::basis::Quadratic>();
                // Inlined (`Task::call`, not `wide::run`): the caller runs in a `wide` copy.
                crate::wide::Task::call(ProjectedRow::<
                    T,
                    $d,
                    $n,
                    { $d + 1 },
                    crate::basis::Quadratic,
                    K,
                    S,
                > {
                    i,
                    nb: nbrs,
                    points,
                    volumes,
                    h,
                    eps,
                    proj: &proj,
                    scratch,
                    out,
                    _m: PhantomData,
                })
            }
        }
    };
}
mls_dim!(1, 2);
mls_dim!(2, 5);
mls_dim!(3, 9);
