//! Evaluation of the operators at one level: the SPH kernel gradients and the MLS stencils are
//! built (and timed), applied to the exact fields, and compared with the exact derivatives,
//! point by point.

use super::level::Exact;
use super::{Config, Level, Operator, Precision, Study};
use crate::Real;
use crate::basis::{Basis, Linear, Quadratic};
use crate::kernel::Kernel;
use crate::mls::build_rows_into;
use crate::neighbors::NeighborList;
use crate::solve::{Epsilon, SolverKind, SolverVisitor, SymSolver};
use crate::sph::{self, GradientForm};
use rayon::prelude::*;
use std::marker::PhantomData;
use std::time::Instant;

/// Calls `f` `repeats` times (at least once) and returns the last result and the fastest time.
fn timed<R>(repeats: usize, mut f: impl FnMut() -> R) -> (R, f64) {
    let mut best = f64::INFINITY;
    let mut out = None;
    for _ in 0..repeats.max(1) {
        let t = Instant::now();
        let r = f();
        best = best.min(t.elapsed().as_secs_f64());
        out = Some(r);
    }
    (out.unwrap(), best)
}

/// Stencil rows of a whole cloud, aligned with the neighbour list, with per-row success.
struct Rows<T, const N: usize> {
    alpha: Vec<[T; N]>,
    ok: Vec<bool>,
}

/// Builds every stencil row of a cloud with the basis `B`, kernel `K` and solver `S` into
/// `alpha` with the library's loop ([`build_rows_into`], as
/// [`MlsStencil::build`](crate::mls::MlsStencil::build) runs it); the allocation is kept
/// between the timed repeats, so that only the first pays the page faults of fresh memory.
/// Returns each row's success.
fn build_rows<T, const D: usize, const N: usize, B, K, S>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h_mls: T,
    eps: T,
    alpha: &mut Vec<[T; N]>,
) -> Vec<bool>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
    S: SymSolver,
{
    build_rows_into::<T, D, N, B, K, S>(points, volumes, nl, h_mls, eps, alpha)
        .iter()
        .map(Result::is_ok)
        .collect()
}

/// [`build_rows`] for a solver chosen at run time (see [`SolverKind::dispatch`]).
struct BuildRows<'a, T, const D: usize, const N: usize, B, K> {
    points: &'a [[T; D]],
    volumes: &'a [T],
    nl: &'a NeighborList,
    h_mls: T,
    eps: T,
    alpha: &'a mut Vec<[T; N]>,
    types: PhantomData<(B, K)>,
}

impl<T, const D: usize, const N: usize, B, K> SolverVisitor for BuildRows<'_, T, D, N, B, K>
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
{
    type Output = Vec<bool>;
    fn visit<S: SymSolver>(self) -> Vec<bool> {
        build_rows::<T, D, N, B, K, S>(
            self.points,
            self.volumes,
            self.nl,
            self.h_mls,
            self.eps,
            self.alpha,
        )
    }
}

/// The stencil rows of a whole cloud for a solver chosen at run time, timed: the best of
/// `repeats` builds into one buffer, and the rows.
fn build_with<T, const D: usize, const N: usize, B, K>(
    repeats: usize,
    solver: SolverKind,
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h_mls: T,
    eps: T,
) -> (Rows<T, N>, f64)
where
    T: Real,
    B: Basis<D, N>,
    K: Kernel,
{
    let mut alpha = Vec::new();
    let (ok, t) = timed(repeats, || {
        solver.dispatch(BuildRows::<T, D, N, B, K> {
            points,
            volumes,
            nl,
            h_mls,
            eps,
            alpha: &mut alpha,
            types: PhantomData,
        })
    });
    (Rows { alpha, ok }, t)
}

/// `c_i = Σ_j α_ij (u_j − u_i)`, then `pick(c)` at every centre.
fn apply_rows<T: Real, const N: usize, R: Send>(
    rows: &Rows<T, N>,
    nl: &NeighborList,
    u: &[T],
    pick: impl Fn(&[T; N]) -> R + Sync,
) -> Vec<R> {
    (0..nl.len())
        .into_par_iter()
        .map(|i| {
            let r = nl.offsets[i]..nl.offsets[i + 1];
            let mut c = [T::zero(); N];
            for (&j, a) in nl.indices[r.clone()].iter().zip(&rows.alpha[r]) {
                let d = u[j as usize] - u[i];
                for k in 0..N {
                    c[k] += a[k] * d;
                }
            }
            pick(&c)
        })
        .collect()
}

fn grad_err<T: Real, const D: usize>(g: &[[T; D]], exact: &[[f64; D]]) -> Vec<f64> {
    g.iter()
        .zip(exact)
        .map(|(g, e)| {
            (0..D)
                .map(|a| (g[a].f64() - e[a]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

fn lap_err<T: Real>(l: &[T], exact: &[f64]) -> Vec<f64> {
    l.iter()
        .zip(exact)
        .map(|(l, e)| (l.f64() - e).abs())
        .collect()
}

/// The MLS gradient / Laplacian errors of one stencil for every field.
fn mls_errors<T: Real, const D: usize, const N: usize, B: Basis<D, N>>(
    rows: &Rows<T, N>,
    nl: &NeighborList,
    us: &[Vec<T>],
    exact: &[Exact<D>],
) -> Vec<(Vec<f64>, Option<Vec<f64>>)> {
    let gi: [usize; D] = std::array::from_fn(|a| B::gradient_index(a).unwrap());
    let li: Option<[usize; D]> =
        (B::ORDER >= 2).then(|| std::array::from_fn(|a| B::hessian_index(a, a).unwrap()));
    us.iter()
        .zip(exact)
        .map(|(u, ex)| {
            let g = apply_rows(rows, nl, u, |c| -> [T; D] {
                std::array::from_fn(|a| c[gi[a]])
            });
            let ge = grad_err(&g, &ex.grad);
            let le = li.map(|li| {
                let l = apply_rows(rows, nl, u, |c| li.iter().map(|&k| c[k]).sum::<T>());
                lap_err(&l, &ex.lap)
            });
            (ge, le)
        })
        .collect()
}

/// What each (operator, field) evaluation produced: per-point errors, success, timing.
pub(super) struct Eval {
    /// The operator.
    pub(super) operator: Operator,
    /// The solver's name ([`Study::SPH_SOLVER`] for SPH).
    pub(super) solver: &'static str,
    /// Index of the field in the level's exact fields.
    pub(super) field_index: usize,
    /// The error at every point.
    pub(super) err: Vec<f64>,
    /// Whether the stencil row of every point was built.
    pub(super) ok: Vec<bool>,
    /// Stencil construction time of the whole cloud, seconds.
    pub(super) seconds: f64,
    /// The smoothing length that sets the operator's support (`SUPPORT · h_support`).
    pub(super) h_support: f64,
}

fn cast<T: Real, const D: usize>(p: &[[f64; D]]) -> Vec<[T; D]> {
    p.iter()
        .map(|x| std::array::from_fn(|a| T::c(x[a])))
        .collect()
}

fn cast1<T: Real>(v: &[f64]) -> Vec<T> {
    v.iter().map(|&x| T::c(x)).collect()
}

/// Evaluates the configured operators at one level and precision.
fn eval_level<T: Real, K: Kernel, const D: usize, const N2: usize>(
    lvl: &Level<'_, D>,
    cfg: &Config,
    h_mls_over_h: f64,
    solvers: &[SolverKind],
    operators: &[Operator],
    epsilon: Epsilon,
) -> Vec<Eval>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    let pts: Vec<[T; D]> = cast(&lvl.cloud.points);
    let vol: Vec<T> = cast1(&lvl.cloud.volumes);
    let ones = vec![T::one(); pts.len()];
    let us: Vec<Vec<T>> = lvl.exact.iter().map(|e| cast1(&e.u)).collect();
    let h = T::c(lvl.h);
    let h_mls = T::c(lvl.h * h_mls_over_h);
    let nl = &lvl.nl;
    let all_ok = vec![true; pts.len()];
    let has = |o: Operator| operators.contains(&o);
    let mut out = Vec::new();
    let sph_support = lvl.h;
    let mls_support = lvl.h * h_mls_over_h;
    // The MLS stencils on the list of their own support (`Level::list_within`): built on a
    // larger list, they would pay for its neighbours beyond the support too.
    let nl_mls = lvl.list_within(mls_support * lvl.kernel.support());
    let nlm: &NeighborList = &nl_mls;
    if has(Operator::SphGrad) || has(Operator::SphLap) {
        // Into one buffer, as the MLS rows (`build_with`): only the first repeat pays the
        // page faults of fresh memory.
        let mut gw = Vec::new();
        let ((), t) = timed(cfg.timing_repeats, || {
            sph::kernel_gradients_into::<T, D, K>(&pts, nl, h, &mut gw)
        });
        for (k, (u, ex)) in us.iter().zip(&lvl.exact).enumerate() {
            if has(Operator::SphGrad) {
                let g = sph::gradient(GradientForm::Minus, nl, &gw, &vol, &ones, u);
                out.push(Eval {
                    operator: Operator::SphGrad,
                    solver: Study::SPH_SOLVER,
                    field_index: k,
                    err: grad_err(&g, &ex.grad),
                    ok: all_ok.clone(),
                    seconds: t,
                    h_support: sph_support,
                });
            }
            if has(Operator::SphLap) {
                let l = sph::laplacian_morris(&pts, nl, &gw, &vol, &ones, h, u);
                out.push(Eval {
                    operator: Operator::SphLap,
                    solver: Study::SPH_SOLVER,
                    field_index: k,
                    err: lap_err(&l, &ex.lap),
                    ok: all_ok.clone(),
                    seconds: t,
                    h_support: sph_support,
                });
            }
        }
    }
    for &solver in solvers {
        if has(Operator::Mls1Grad) || has(Operator::Mls1Lap) {
            let eps = epsilon.value::<T>(D);
            let (rows, t1) = build_with::<T, D, D, Linear, K>(
                cfg.timing_repeats,
                solver,
                &pts,
                &vol,
                nlm,
                h_mls,
                eps,
            );
            let errs = mls_errors::<T, D, D, Linear>(&rows, nlm, &us, &lvl.exact);
            let (cg, tcg) = timed(1, || -> Vec<[T; D]> {
                nlm.indices
                    .par_iter()
                    .zip(&rows.alpha)
                    .map(|(&j, a)| {
                        let iv = T::one() / vol[j as usize];
                        std::array::from_fn(|d| a[d] * iv)
                    })
                    .collect()
            });
            for (k, (ge, _)) in errs.into_iter().enumerate() {
                if has(Operator::Mls1Grad) {
                    out.push(Eval {
                        operator: Operator::Mls1Grad,
                        solver: solver.name(),
                        field_index: k,
                        err: ge,
                        ok: rows.ok.clone(),
                        seconds: t1,
                        h_support: mls_support,
                    });
                }
                if has(Operator::Mls1Lap) {
                    let l = sph::laplacian_morris(&pts, nlm, &cg, &vol, &ones, h, &us[k]);
                    out.push(Eval {
                        operator: Operator::Mls1Lap,
                        solver: solver.name(),
                        field_index: k,
                        err: lap_err(&l, &lvl.exact[k].lap),
                        ok: rows.ok.clone(),
                        seconds: t1 + tcg,
                        // The Morris sum's terms are the corrected kernel gradients, which vanish
                        // beyond the MLS support: its neighbours are those of `2 h_mls`.
                        h_support: mls_support,
                    });
                }
            }
        }
        if has(Operator::Mls2Grad) || has(Operator::Mls2Lap) {
            let eps = epsilon.value::<T>(N2);
            let (rows, t2) = build_with::<T, D, N2, Quadratic, K>(
                cfg.timing_repeats,
                solver,
                &pts,
                &vol,
                nlm,
                h_mls,
                eps,
            );
            let errs = mls_errors::<T, D, N2, Quadratic>(&rows, nlm, &us, &lvl.exact);
            for (k, (ge, le)) in errs.into_iter().enumerate() {
                if has(Operator::Mls2Grad) {
                    out.push(Eval {
                        operator: Operator::Mls2Grad,
                        solver: solver.name(),
                        field_index: k,
                        err: ge,
                        ok: rows.ok.clone(),
                        seconds: t2,
                        h_support: mls_support,
                    });
                }
                if has(Operator::Mls2Lap) {
                    out.push(Eval {
                        operator: Operator::Mls2Lap,
                        solver: solver.name(),
                        field_index: k,
                        err: le.expect("order 2 has a Laplacian"),
                        ok: rows.ok.clone(),
                        seconds: t2,
                        h_support: mls_support,
                    });
                }
            }
        }
    }
    out
}

/// [`eval_level`] in the precision of a run: the configured operators with kernel `K` at one
/// level, each MLS operator with each of `solvers` and the threshold `epsilon`.
pub(super) fn eval_any<K: Kernel, const D: usize, const N2: usize>(
    precision: Precision,
    lvl: &Level<'_, D>,
    cfg: &Config,
    h_mls_over_h: f64,
    solvers: &[SolverKind],
    operators: &[Operator],
    epsilon: Epsilon,
) -> Vec<Eval>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    match precision {
        Precision::F64 => {
            eval_level::<f64, K, D, N2>(lvl, cfg, h_mls_over_h, solvers, operators, epsilon)
        }
        Precision::F32 => {
            eval_level::<f32, K, D, N2>(lvl, cfg, h_mls_over_h, solvers, operators, epsilon)
        }
    }
}
