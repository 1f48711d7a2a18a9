//! Running the study: [`run`] turns the configured kernel and dimension into type parameters
//! and measures the error table, its rates and the sweeps.

use super::evaluation::eval_any;
use super::fits::{fit_rates, rows_of};
use super::level::{Prepared, generated, user};
use super::poisson::run_poisson;
use super::sweeps::{eps_sweep, support_sweep};
use super::{Config, ErrorRow, Level, RateRow, Region, Study};
use crate::basis::{Basis, Linear, Quadratic};
use crate::kernel::{Kernel, KernelVisitor};
use crate::solve::Epsilon;
use std::time::Instant;

/// Runs the study. `progress` is called once per step (see [`Config::steps`]) with a short
/// description of what finished. Errors are configuration problems, with what to change.
pub fn run(cfg: &Config, progress: &(dyn Fn(&str) + Sync)) -> Result<Study, String> {
    cfg.validate()?;
    let t0 = Instant::now();
    let mut study = cfg.kernel.dispatch(RunWith { cfg, progress })?;
    study.seconds = t0.elapsed().as_secs_f64();
    Ok(study)
}

/// [`run_dim`] for the configured kernel (see [`KernelKind::dispatch`](crate::kernel::KernelKind::dispatch))
/// and dimension.
struct RunWith<'a> {
    cfg: &'a Config,
    progress: &'a (dyn Fn(&str) + Sync),
}

impl KernelVisitor for RunWith<'_> {
    type Output = Result<Study, String>;
    fn visit<K: Kernel>(self) -> Result<Study, String> {
        match self.cfg.dim {
            1 => run_dim::<K, 1, 2>(self.cfg, self.progress),
            2 => run_dim::<K, 2, 5>(self.cfg, self.progress),
            _ => run_dim::<K, 3, 9>(self.cfg, self.progress),
        }
    }
}

/// The whole study with kernel `K` in `D` dimensions (`N2 = d_M` of the order-2 basis).
fn run_dim<K: Kernel, const D: usize, const N2: usize>(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Study, String>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    let (errors, rates) = error_table::<K, D, N2>(cfg, progress)?;
    let (eps_rows, spectra) = eps_sweep::<K, D, N2>(cfg, progress)?;
    let sup_rows = support_sweep::<K, D, N2>(cfg, progress)?;
    let poisson = run_poisson(cfg, progress)?;
    Ok(Study {
        config: cfg.clone(),
        errors,
        rates,
        eps_sweep: eps_rows,
        support_sweep: sup_rows,
        spectra,
        poisson,
        seconds: 0.0,
        threads: rayon::current_num_threads(),
    })
}

/// The error table (every cloud kind and level, or the user cloud; every precision) and its
/// fitted rates.
fn error_table<K: Kernel, const D: usize, const N2: usize>(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<(Vec<ErrorRow>, Vec<RateRow>), String>
where
    Linear: Basis<D, D>,
    Quadratic: Basis<D, N2>,
{
    let mut errors = Vec::new();
    let regions = [Region::Interior, Region::Boundary];
    let mut clouds: Vec<Prepared<D>> = Vec::new();
    if let Some(u) = &cfg.user_cloud {
        clouds.push(user::<D>(u)?);
    } else {
        for &kind in &cfg.clouds {
            for &n in &cfg.levels {
                clouds.push(generated::<D>(kind, n, cfg.seed));
            }
        }
    }
    for c in &clouds {
        let lvl = Level::new(c, cfg, &cfg.fields, cfg.h_mls_over_h)?;
        for &p in &cfg.precisions {
            let evals = eval_any::<K, D, N2>(
                p,
                &lvl,
                cfg,
                cfg.h_mls_over_h,
                &cfg.solvers,
                &cfg.operators,
                Epsilon::Paper,
            );
            errors.extend(rows_of(&lvl, &evals, p, &regions));
            progress(&format!(
                "{} n={} ({} points) {}",
                c.name,
                c.level,
                c.points.len(),
                p.name()
            ));
        }
    }
    let rates = fit_rates(&errors);
    Ok((errors, rates))
}
