//! The sweeps: the `ε` sweep on one mid-resolution cloud (order 2, with the spectra of the
//! matrices `M_i` it is compared with), and the sweep of the MLS support `h_mls/h` on a finer
//! cloud of each kind (or the user's cloud), timed.

use super::evaluation::eval_any;
use super::fits::rows_of;
use super::level::{Prepared, generated, user};
use super::spectra::spectrum;
use super::{
    Config, EpsRow, ErrorRow, Level, Operator, Precision, Region, SpectrumRow, SupportRow,
};
use crate::basis::{Basis, Linear, Quadratic};
use crate::cloud::{CloudKind, Field};
use crate::kernel::Kernel;
use crate::solve::Epsilon;

/// The field of the sweeps.
const SWEEP_FIELDS: [Field; 1] = [Field::Trig];

/// The regions of the sweeps' rows.
const SWEEP_REGIONS: [Region; 3] = [Region::All, Region::Interior, Region::Boundary];

/// The cloud of the sweeps: a jittered one with `n` points per side, or the user's cloud.
fn sweep_cloud<const D: usize>(cfg: &Config, n: usize) -> Result<Prepared<D>, String> {
    match &cfg.user_cloud {
        Some(u) => user::<D>(u),
        None => Ok(generated::<D>(CloudKind::Jittered, n, cfg.seed)),
    }
}

/// The configuration of the sweeps: the study's, each stencil built (and timed) once.
fn sweep_config(cfg: &Config) -> Config {
    Config {
        timing_repeats: 1,
        ..cfg.clone()
    }
}

/// The `ε` sweep's rows and the spectra of its cloud (both empty without an `ε` sweep).
pub(super) fn eps_sweep<K: Kernel, const D: usize, const N2: usize>(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<(Vec<EpsRow>, Vec<SpectrumRow>), String>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    let mut eps_rows = Vec::new();
    let mut spectra = Vec::new();
    let Some(es) = &cfg.eps_sweep else {
        return Ok((eps_rows, spectra));
    };
    let c = sweep_cloud::<D>(cfg, es.n)?;
    let max_ratio = es.supports.iter().copied().fold(1.0, f64::max);
    let lvl = Level::new(&c, cfg, &SWEEP_FIELDS, max_ratio)?;
    for &s in &es.supports {
        spectra.extend(spectrum::<K, D, N2>(&lvl, s));
    }
    let ops = [Operator::Mls2Grad, Operator::Mls2Lap];
    let sweep_cfg = sweep_config(cfg);
    for &s in &es.supports {
        for &p in &es.precisions {
            for &solver in &es.solvers {
                for &eps in &cfg.epsilons() {
                    let evals = eval_any::<K, D, N2>(
                        p,
                        &lvl,
                        &sweep_cfg,
                        s,
                        &[solver],
                        &ops,
                        Epsilon::Value(eps),
                    );
                    for r in rows_of(&lvl, &evals, p, &SWEEP_REGIONS) {
                        eps_rows.push(EpsRow {
                            operator: r.operator,
                            solver: r.solver,
                            precision: p,
                            cloud: r.cloud,
                            field: r.field,
                            region: r.region,
                            h_mls_over_h: s,
                            epsilon: eps,
                            n_points: r.n_points,
                            failures: r.failures,
                            err_l2: r.err_l2,
                            err_linf: r.err_linf,
                            stencil_ns_per_point: r.stencil_ns_per_point,
                        });
                    }
                }
                progress(&format!(
                    "ε sweep h_mls/h={s} {} {}",
                    p.name(),
                    solver.name()
                ));
            }
        }
    }
    Ok((eps_rows, spectra))
}

/// The support sweep's rows: for each of the study's cloud kinds (or the user's cloud), SPH at
/// `2h` as the reference, then every MLS operator at each ratio `h_mls/h` with each solver, in
/// `f64`, each on the neighbour list of its own support and timed as the study's levels are
/// (the best of `timing_repeats` builds; empty without a support sweep).
pub(super) fn support_sweep<K: Kernel, const D: usize, const N2: usize>(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Vec<SupportRow>, String>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    let mut sup_rows = Vec::new();
    let Some(ss) = &cfg.support_sweep else {
        return Ok(sup_rows);
    };
    let clouds: Vec<Prepared<D>> = match &cfg.user_cloud {
        Some(u) => vec![user::<D>(u)?],
        None => cfg
            .clouds
            .iter()
            .map(|&k| generated::<D>(k, ss.n, cfg.seed))
            .collect(),
    };
    let max_ratio = ss.ratios.iter().copied().fold(1.0, f64::max);
    for c in &clouds {
        let lvl = Level::new(c, cfg, &SWEEP_FIELDS, max_ratio)?;
        let mut push = |rows: Vec<ErrorRow>, s: f64| {
            for r in rows {
                sup_rows.push(SupportRow {
                    operator: r.operator,
                    solver: r.solver,
                    precision: r.precision,
                    cloud: r.cloud,
                    field: r.field,
                    region: r.region,
                    h_mls_over_h: s,
                    neighbors_mean: r.neighbors_mean,
                    n_points: r.n_points,
                    failures: r.failures,
                    err_l2: r.err_l2,
                    err_linf: r.err_linf,
                    stencil_ns_per_point: r.stencil_ns_per_point,
                });
            }
        };
        let sph_ops = [Operator::SphGrad, Operator::SphLap];
        let evals = eval_any::<K, D, N2>(
            Precision::F64,
            &lvl,
            cfg,
            1.0,
            &[],
            &sph_ops,
            Epsilon::Paper,
        );
        push(rows_of(&lvl, &evals, Precision::F64, &SWEEP_REGIONS), 1.0);
        progress(&format!("support sweep ({}): SPH reference", c.name));
        let mls_ops = [
            Operator::Mls1Grad,
            Operator::Mls2Grad,
            Operator::Mls1Lap,
            Operator::Mls2Lap,
        ];
        for &s in &ss.ratios {
            for &solver in &ss.solvers {
                let evals = eval_any::<K, D, N2>(
                    Precision::F64,
                    &lvl,
                    cfg,
                    s,
                    &[solver],
                    &mls_ops,
                    Epsilon::Paper,
                );
                push(rows_of(&lvl, &evals, Precision::F64, &SWEEP_REGIONS), s);
                progress(&format!(
                    "support sweep ({}) h_mls/h={s} {}",
                    c.name,
                    solver.name()
                ));
            }
        }
    }
    Ok(sup_rows)
}
