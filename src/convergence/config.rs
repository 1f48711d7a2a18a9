//! What to run: the study's [`Config`] with its sweeps and an optional user cloud.

use super::{Operator, PoissonStudy, Precision};
use crate::cloud::{CloudKind, Field};
use crate::kernel::KernelKind;
use crate::solve::{SolverKind, paper_epsilon};

/// The `ε` sweep (order 2).
#[derive(Clone, Debug, PartialEq)]
pub struct EpsSweep {
    /// Points per side of the (jittered) cloud.
    pub n: usize,
    /// `log10 ε` of the first and last values.
    pub log10_range: (f64, f64),
    /// Values per decade (log spaced); the paper's `f32` value `d_M ε_M` is added.
    pub per_decade: usize,
    /// MLS supports `h_mls/h` to sweep at.
    pub supports: Vec<f64>,
    /// Solvers.
    pub solvers: Vec<SolverKind>,
    /// Precisions.
    pub precisions: Vec<Precision>,
}

/// The MLS support sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SupportSweep {
    /// Points per side of the generated clouds: one of each of the study's cloud kinds
    /// (`clouds`), or the user's cloud instead.
    pub n: usize,
    /// The ratios `h_mls/h`.
    pub ratios: Vec<f64>,
    /// Solvers.
    pub solvers: Vec<SolverKind>,
}

/// A cloud the user supplies (`--points FILE.csv`): one level, run after it is moved and scaled
/// into the unit box (the domain is then its mapped bounding box) with `Δp` its median
/// nearest-neighbour distance; see [`UserCloud::geometry`] and the
/// [module docs](crate::convergence#user-clouds).
#[derive(Clone, Debug, PartialEq)]
pub struct UserCloud {
    /// Name used in reports (the file's stem).
    pub name: String,
    /// The points, each with `dim` coordinates.
    pub points: Vec<Vec<f64>>,
}

/// What to run.
#[derive(Clone, Debug, PartialEq)]
pub struct Config {
    /// Space dimension, 1 to 3.
    pub dim: usize,
    /// Points per side of each level (coarse to fine).
    pub levels: Vec<usize>,
    /// Cloud kinds.
    pub clouds: Vec<CloudKind>,
    /// Fields.
    pub fields: Vec<Field>,
    /// Operators.
    pub operators: Vec<Operator>,
    /// Solvers of the MLS operators.
    pub solvers: Vec<SolverKind>,
    /// Precisions.
    pub precisions: Vec<Precision>,
    /// The smoothing kernel of SPH and of the MLS weights (the paper's
    /// [`KernelKind::WendlandC2`] in [`Config::standard`]).
    pub kernel: KernelKind,
    /// `h/Δp`.
    pub h_over_dp: f64,
    /// `h_mls/h` of the error table.
    pub h_mls_over_h: f64,
    /// Base seed of the clouds.
    pub seed: u64,
    /// Stencil builds timed per level (the minimum is reported).
    pub timing_repeats: usize,
    /// The `ε` sweep, if any.
    pub eps_sweep: Option<EpsSweep>,
    /// The support sweep, if any.
    pub support_sweep: Option<SupportSweep>,
    /// A user cloud replacing the generated ones.
    pub user_cloud: Option<UserCloud>,
    /// The Poisson sub-study, if any (`--poisson`; needs the `sparse` feature).
    pub poisson: Option<PoissonStudy>,
}

impl Config {
    /// The default study: five or more levels halving the spacing, both cloud kinds, all fields,
    /// operators, solvers and precisions, and the sweeps.
    pub fn standard(dim: usize) -> Config {
        // The support sweep's clouds are finer than the ε sweep's: it times the stencils,
        // which needs enough points for the time of a build to be the stencils' own.
        let (levels, sweep_n, support_n) = match dim {
            1 => (vec![16, 32, 64, 128, 256, 512, 1024], 128, 1024),
            3 => (vec![3, 6, 12, 24, 48], 12, 24),
            _ => (vec![20, 40, 80, 160, 320, 640], 40, 160),
        };
        Config {
            dim,
            levels,
            clouds: vec![CloudKind::Jittered, CloudKind::Random],
            fields: Field::ALL.to_vec(),
            operators: Operator::ALL.to_vec(),
            solvers: vec![SolverKind::Ldlt, SolverKind::Jacobi],
            precisions: vec![Precision::F64, Precision::F32],
            kernel: KernelKind::WendlandC2,
            h_over_dp: 1.6,
            h_mls_over_h: 1.0,
            seed: 2011,
            timing_repeats: 3,
            eps_sweep: Some(EpsSweep {
                n: sweep_n,
                log10_range: (-10.0, 0.0),
                per_decade: 4,
                supports: vec![1.0, 0.5],
                solvers: vec![SolverKind::Jacobi, SolverKind::Ldlt],
                precisions: vec![Precision::F32, Precision::F64],
            }),
            support_sweep: Some(SupportSweep {
                n: support_n,
                ratios: vec![0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
                solvers: vec![SolverKind::Ldlt, SolverKind::Jacobi],
            }),
            user_cloud: None,
            poisson: None,
        }
    }

    /// A reduced study (four levels, coarser sweeps) that runs in well under a minute.
    pub fn quick(dim: usize) -> Config {
        let mut c = Config::standard(dim);
        c.levels = match dim {
            1 => vec![16, 32, 64, 128],
            3 => vec![3, 6, 12, 24],
            _ => vec![20, 40, 80, 160],
        };
        c.timing_repeats = 1;
        if let Some(e) = &mut c.eps_sweep {
            e.per_decade = 2;
        }
        if let Some(s) = &mut c.support_sweep {
            s.n = match dim {
                1 => 128,
                3 => 12,
                _ => 40,
            };
            s.ratios = vec![0.5, 0.75, 1.0];
        }
        c
    }

    /// Checks the configuration; the message names what to change.
    pub fn validate(&self) -> Result<(), String> {
        if !(1..=3).contains(&self.dim) {
            return Err(format!("the dimension must be 1, 2 or 3, got {}", self.dim));
        }
        if !(self.h_over_dp.is_finite() && self.h_over_dp > 0.0) {
            return Err(format!("h/Δp must be a number > 0, got {}", self.h_over_dp));
        }
        if !(self.h_mls_over_h.is_finite() && self.h_mls_over_h > 0.0) {
            return Err(format!(
                "h_mls/h must be a number > 0, got {}",
                self.h_mls_over_h
            ));
        }
        if let Some(u) = &self.user_cloud {
            if u.points.len() < 2 {
                return Err(format!(
                    "the cloud '{}' has {} point(s); give at least 2",
                    u.name,
                    u.points.len()
                ));
            }
            if let Some((k, p)) = u
                .points
                .iter()
                .enumerate()
                .find(|(_, p)| p.len() != self.dim)
            {
                return Err(format!(
                    "point {k} of '{}' has {} coordinate(s) but the dimension is {}",
                    u.name,
                    p.len(),
                    self.dim
                ));
            }
        } else {
            if (self.levels.is_empty() && self.poisson.is_none()) || self.levels.contains(&0) {
                return Err("give at least one level, each with at least 1 point per side".into());
            }
            if self.clouds.is_empty() {
                return Err("give at least one cloud kind".into());
            }
        }
        if self.fields.is_empty() || self.operators.is_empty() || self.precisions.is_empty() {
            return Err("give at least one field, operator and precision".into());
        }
        if self.solvers.is_empty() && self.operators.iter().any(|o| o.order() > 0) {
            return Err("the MLS operators need at least one solver".into());
        }
        if let Some(s) = &self.support_sweep
            && s.ratios.iter().any(|r| !(r.is_finite() && *r > 0.0))
        {
            return Err("support ratios h_mls/h must be numbers > 0".into());
        }
        if let Some(p) = &self.poisson {
            if !cfg!(feature = "sparse") {
                return Err(
                    "the Poisson study needs the sparse LU: build with the `sparse` feature".into(),
                );
            }
            if p.levels.is_empty() || p.levels.iter().any(|&n| n < 2) {
                return Err("give the Poisson study levels of at least 2 cells per side".into());
            }
        }
        Ok(())
    }

    /// The `ε` values of the sweep, ascending (the paper's `f32` value included).
    pub fn epsilons(&self) -> Vec<f64> {
        let Some(e) = &self.eps_sweep else {
            return Vec::new();
        };
        let (a, b) = e.log10_range;
        let steps = ((b - a) * e.per_decade as f64).round().max(0.0) as usize;
        let mut v: Vec<f64> = (0..=steps)
            .map(|k| 10f64.powf(a + k as f64 / e.per_decade.max(1) as f64))
            .collect();
        v.push(paper_epsilon::<f32>(quadratic_len(self.dim)) as f64);
        v.sort_by(f64::total_cmp);
        v.dedup_by(|x, y| (*x / *y - 1.0).abs() < 1e-9);
        v
    }

    /// Number of progress steps [`run`](super::run) reports.
    pub fn steps(&self) -> usize {
        let levels = if self.user_cloud.is_some() {
            1
        } else {
            self.clouds.len() * self.levels.len()
        };
        let main = levels * self.precisions.len();
        let eps = self.eps_sweep.as_ref().map_or(0, |e| {
            e.supports.len() * e.precisions.len() * e.solvers.len()
        });
        let sup = self
            .support_sweep
            .as_ref()
            .map_or(0, |s| s.ratios.len() * s.solvers.len() + 1);
        let poisson = self.poisson.as_ref().map_or(0, |p| p.levels.len());
        main + eps + sup + poisson
    }
}

/// `d_M` of the order-2 basis in `dim` dimensions.
pub fn quadratic_len(dim: usize) -> usize {
    dim + dim * (dim + 1) / 2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epsilons_include_paper_value() {
        let c = Config::standard(2);
        let e = c.epsilons();
        assert!(e.windows(2).all(|w| w[0] < w[1]));
        assert!(
            e.iter()
                .any(|&x| (x - 5.0 * f32::EPSILON as f64).abs() < 1e-15)
        );
        assert!((e[0] - 1e-10).abs() < 1e-21 && (e.last().unwrap() - 1.0).abs() < 1e-12);
    }
}
