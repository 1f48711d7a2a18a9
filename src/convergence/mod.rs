//! The convergence study: measured orders of accuracy of the SPH and MLS operators against
//! theory (`cargo run --release --bin convergence`).
//!
//! For each cloud kind (jittered lattice, uniform random) and each resolution (`n` points per
//! side, the spacing halving from level to level, `h = h/Δp · Δp` with `h/Δp` fixed), the study
//! evaluates six operators on analytic fields with exact derivatives ([`Field`]):
//!
//! | operator | formula | order | expected rate with `h/Δp` fixed |
//! |---|---|---|---|
//! | `sph_grad` | Eq. 4, minus form, `Σ_j V_j (u_j − u_i) ∇_i W_ij` | 0 | none (≈ 0) on disordered points; 0 at the edge |
//! | `mls1_grad` | order-1 MLS (Eqs. 9–10) | 1 | 1 |
//! | `mls2_grad` | order-2 MLS (Eq. 16) | 2 | 2 |
//! | `sph_lap` | Morris (Eq. 14) | 0 | none: the error grows like `1/h` (rate −1) |
//! | `mls1_lap` | Morris with the order-1 corrected kernel gradients (Eq. 15) | 1 | none: likewise |
//! | `mls2_lap` | order-2 MLS (Eq. 17) | 2 | 1 (in `f32` down to the round-off floor `ε_M |u|/h²`) |
//!
//! each MLS operator with both solvers (LDLᵀ, Jacobi pseudo-inverse) and in `f64` and `f32`
//! (positions, volumes and values converted to `f32`, errors computed in `f64`). Every point is
//! labelled [`Region::Interior`] (farther than the SPH support radius `2h` from the edge of the
//! domain) or [`Region::Boundary`]. Errors are the RMS and the maximum over a region of
//! `|∇u_h − ∇u|` (Euclidean norm) or `|∇²u_h − ∇²u|`; rates are the least-squares slopes of
//! `log error` against `log h`.
//!
//! Three further studies: an `ε` sweep (order 2, both solvers, `f32` and `f64`, one
//! mid-resolution cloud, two MLS supports), a sweep of the MLS support `h_mls/h` (the paper's
//! claim that MLS needs far fewer neighbours than SPH), and the stencil cost of each solver.
//!
//! The study runs from a [`Config`] ([`Config::standard`], [`Config::quick`], or a smaller one in
//! tests) with [`run`]; [`write_outputs`] writes the CSV files, plots and `summary.md`.
//!
//! Stencils are built row by row with [`stencil_row`] (the building block of
//! [`MlsStencil::build`](crate::mls::MlsStencil::build)), so that a row whose matrix LDLᵀ finds
//! singular is counted as a failure and left out of the errors instead of failing the level.

mod output;

pub use output::{EpsWindow, Written, eps_windows, rate_table, summary_markdown, write_outputs};

use crate::Real;
use crate::basis::{Basis, Linear, Quadratic};
use crate::cloud::{CloudKind, Field};
use crate::kernel::{Kernel, WendlandC2};
use crate::mls::{split_rows_mut, stencil_row};
use crate::neighbors::{NeighborList, cell_list};
use crate::real::dist2;
use crate::solve::{Auto, Epsilon, Jacobi, Ldlt, SolverKind, SymSolver, paper_epsilon};
use crate::sph::{self, GradientForm};
use rayon::prelude::*;
use std::time::Instant;

/// The kernel of the study (the paper's Wendland ψ₃,₁).
type Kern = WendlandC2;

/// Columns of `errors.csv`.
pub const ERRORS_HEADER: [&str; 14] = [
    "operator",
    "order",
    "kernel",
    "solver",
    "precision",
    "cloud",
    "field",
    "region",
    "n_points",
    "h",
    "neighbors_mean",
    "err_l2",
    "err_linf",
    "stencil_ns_per_point",
];

/// Columns of `rates.csv`.
pub const RATES_HEADER: [&str; 11] = [
    "operator",
    "order",
    "kernel",
    "solver",
    "precision",
    "cloud",
    "field",
    "region",
    "rate_l2",
    "rate_linf",
    "err_l2_finest",
];

/// Columns of `eps_sweep.csv`.
pub const EPS_HEADER: [&str; 13] = [
    "operator",
    "solver",
    "precision",
    "cloud",
    "field",
    "region",
    "h_mls_over_h",
    "epsilon",
    "n_points",
    "failures",
    "err_l2",
    "err_linf",
    "stencil_ns_per_point",
];

/// Columns of `support_sweep.csv`.
pub const SUPPORT_HEADER: [&str; 13] = [
    "operator",
    "order",
    "solver",
    "precision",
    "cloud",
    "field",
    "region",
    "h_mls_over_h",
    "neighbors_mean",
    "n_points",
    "failures",
    "err_l2",
    "err_linf",
];

/// The operators of the study.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Operator {
    /// SPH gradient, Eq. 4 minus form.
    SphGrad,
    /// Order-1 MLS gradient.
    Mls1Grad,
    /// Order-2 MLS gradient.
    Mls2Grad,
    /// Morris SPH Laplacian (Eq. 14).
    SphLap,
    /// Morris Laplacian with order-1 corrected kernel gradients (Eq. 15).
    Mls1Lap,
    /// Order-2 MLS Laplacian (Eq. 17).
    Mls2Lap,
}

impl Operator {
    /// All operators, gradients first.
    pub const ALL: [Operator; 6] = [
        Operator::SphGrad,
        Operator::Mls1Grad,
        Operator::Mls2Grad,
        Operator::SphLap,
        Operator::Mls1Lap,
        Operator::Mls2Lap,
    ];
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Operator::SphGrad => "sph_grad",
            Operator::Mls1Grad => "mls1_grad",
            Operator::Mls2Grad => "mls2_grad",
            Operator::SphLap => "sph_lap",
            Operator::Mls1Lap => "mls1_lap",
            Operator::Mls2Lap => "mls2_lap",
        }
    }
    /// The MLS order (0 for plain SPH).
    pub fn order(self) -> usize {
        match self {
            Operator::SphGrad | Operator::SphLap => 0,
            Operator::Mls1Grad | Operator::Mls1Lap => 1,
            Operator::Mls2Grad | Operator::Mls2Lap => 2,
        }
    }
    /// True for the gradients.
    pub fn is_gradient(self) -> bool {
        matches!(
            self,
            Operator::SphGrad | Operator::Mls1Grad | Operator::Mls2Grad
        )
    }
    /// The rate that truncation-error theory predicts with `h/Δp` fixed, on a disordered cloud,
    /// and the reason (`None`: no convergence expected).
    pub fn expected_rate(self) -> (Option<f64>, &'static str) {
        match self {
            Operator::SphGrad => (
                None,
                "the discrete first moment Σ V_j x_ji ⊗ ∇W ≠ I does not improve with h/Δp fixed",
            ),
            Operator::Mls1Grad => (Some(1.0), "exact for linear fields"),
            Operator::Mls2Grad => (Some(2.0), "exact for quadratic fields"),
            Operator::SphLap | Operator::Mls1Lap => (
                None,
                "the Morris form's first-moment term Σ_j V_j F_ij x_ij (x_ij · ∇u) does not \
                 vanish on disordered points: an O(|∇u|/h) error, rate −1",
            ),
            Operator::Mls2Lap => (Some(1.0), "exact for quadratics: O(h³)/h²"),
        }
    }
    /// Parses a name.
    pub fn parse(s: &str) -> Option<Operator> {
        Operator::ALL.into_iter().find(|o| o.name() == s)
    }
}

/// Where a point lies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Region {
    /// Farther than the SPH support radius `2h` from the edge of the domain.
    Interior,
    /// Within `2h` of the edge.
    Boundary,
    /// Every point (sweeps only).
    All,
}

impl Region {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Region::Interior => "interior",
            Region::Boundary => "boundary",
            Region::All => "all",
        }
    }
    fn contains(self, r: Region) -> bool {
        self == Region::All || self == r
    }
}

/// The scalar of a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Precision {
    /// Double precision.
    F64,
    /// Single precision.
    F32,
}

impl Precision {
    /// Name used in reports.
    pub fn name(self) -> &'static str {
        match self {
            Precision::F64 => "f64",
            Precision::F32 => "f32",
        }
    }
}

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
    /// Points per side of the (jittered) cloud.
    pub n: usize,
    /// The ratios `h_mls/h`.
    pub ratios: Vec<f64>,
    /// Solvers.
    pub solvers: Vec<SolverKind>,
}

/// A cloud the user supplies (`--points FILE.csv`): one level; the domain is its bounding box.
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
}

impl Config {
    /// The default study: five or more levels halving the spacing, both cloud kinds, all fields,
    /// operators, solvers and precisions, and the sweeps.
    pub fn standard(dim: usize) -> Config {
        let (levels, sweep_n) = match dim {
            1 => (vec![16, 32, 64, 128, 256, 512, 1024], 128),
            3 => (vec![3, 6, 12, 24, 48], 12),
            _ => (vec![20, 40, 80, 160, 320, 640], 40),
        };
        Config {
            dim,
            levels,
            clouds: vec![CloudKind::Jittered, CloudKind::Random],
            fields: Field::ALL.to_vec(),
            operators: Operator::ALL.to_vec(),
            solvers: vec![SolverKind::Ldlt, SolverKind::Jacobi],
            precisions: vec![Precision::F64, Precision::F32],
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
                n: sweep_n,
                ratios: vec![0.5, 0.6, 0.7, 0.8, 0.9, 1.0],
                solvers: vec![SolverKind::Ldlt, SolverKind::Jacobi],
            }),
            user_cloud: None,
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
            if self.levels.is_empty() || self.levels.contains(&0) {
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

    /// Number of progress steps [`run`] reports.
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
        main + eps + sup
    }
}

/// `d_M` of the order-2 basis in `dim` dimensions.
pub fn quadratic_len(dim: usize) -> usize {
    dim + dim * (dim + 1) / 2
}

/// One row of `errors.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorRow {
    /// The operator.
    pub operator: Operator,
    /// The kernel's name.
    pub kernel: &'static str,
    /// `ldlt`, `jacobi`, `auto`, or `none` for SPH.
    pub solver: &'static str,
    /// The precision.
    pub precision: Precision,
    /// `jittered`, `random`, or the user cloud's name.
    pub cloud: String,
    /// The field.
    pub field: Field,
    /// The region.
    pub region: Region,
    /// Points per side of the level (0 for a user cloud).
    pub level: usize,
    /// Points of the region that were evaluated (failed rows excluded).
    pub n_points: usize,
    /// The SPH smoothing length.
    pub h: f64,
    /// Mean number of neighbours (centre excluded) inside the operator's support, over the
    /// region.
    pub neighbors_mean: f64,
    /// RMS error over the region.
    pub err_l2: f64,
    /// Maximum error over the region.
    pub err_linf: f64,
    /// Stencil construction wall time per point over the whole cloud (all threads).
    pub stencil_ns_per_point: f64,
    /// Rows of the region whose stencil could not be built (LDLᵀ pivot below `ε`).
    pub failures: usize,
}

impl ErrorRow {
    /// The CSV fields, in [`ERRORS_HEADER`] order.
    pub fn csv(&self) -> Vec<String> {
        use crate::report::num;
        vec![
            self.operator.name().into(),
            self.operator.order().to_string(),
            self.kernel.into(),
            self.solver.into(),
            self.precision.name().into(),
            self.cloud.clone(),
            self.field.name().into(),
            self.region.name().into(),
            self.n_points.to_string(),
            num(self.h),
            num(self.neighbors_mean),
            num(self.err_l2),
            num(self.err_linf),
            num(self.stencil_ns_per_point),
        ]
    }
}

/// One row of `rates.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct RateRow {
    /// The operator.
    pub operator: Operator,
    /// The kernel's name.
    pub kernel: &'static str,
    /// The solver's name.
    pub solver: &'static str,
    /// The precision.
    pub precision: Precision,
    /// The cloud.
    pub cloud: String,
    /// The field.
    pub field: Field,
    /// The region.
    pub region: Region,
    /// Least-squares slope of `log err_l2` against `log h` (NaN with fewer than 2 levels).
    pub rate_l2: f64,
    /// The same for `err_linf`.
    pub rate_linf: f64,
    /// `err_l2` at the finest level.
    pub err_l2_finest: f64,
    /// Levels that entered the fit.
    pub levels_fitted: usize,
}

impl RateRow {
    /// The CSV fields, in [`RATES_HEADER`] order.
    pub fn csv(&self) -> Vec<String> {
        use crate::report::num;
        vec![
            self.operator.name().into(),
            self.operator.order().to_string(),
            self.kernel.into(),
            self.solver.into(),
            self.precision.name().into(),
            self.cloud.clone(),
            self.field.name().into(),
            self.region.name().into(),
            num(self.rate_l2),
            num(self.rate_linf),
            num(self.err_l2_finest),
        ]
    }
}

/// One row of `eps_sweep.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct EpsRow {
    /// `mls2_grad` or `mls2_lap`.
    pub operator: Operator,
    /// The solver's name.
    pub solver: &'static str,
    /// The precision.
    pub precision: Precision,
    /// The cloud.
    pub cloud: String,
    /// The field.
    pub field: Field,
    /// The region.
    pub region: Region,
    /// `h_mls/h`.
    pub h_mls_over_h: f64,
    /// The threshold `ε`.
    pub epsilon: f64,
    /// Points evaluated.
    pub n_points: usize,
    /// Rows whose stencil failed (LDLᵀ), left out.
    pub failures: usize,
    /// RMS error.
    pub err_l2: f64,
    /// Max error.
    pub err_linf: f64,
    /// Stencil construction time per point.
    pub stencil_ns_per_point: f64,
}

impl EpsRow {
    /// The CSV fields, in [`EPS_HEADER`] order.
    pub fn csv(&self) -> Vec<String> {
        use crate::report::num;
        vec![
            self.operator.name().into(),
            self.solver.into(),
            self.precision.name().into(),
            self.cloud.clone(),
            self.field.name().into(),
            self.region.name().into(),
            num(self.h_mls_over_h),
            num(self.epsilon),
            self.n_points.to_string(),
            self.failures.to_string(),
            num(self.err_l2),
            num(self.err_linf),
            num(self.stencil_ns_per_point),
        ]
    }
}

/// One row of `support_sweep.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct SupportRow {
    /// The operator.
    pub operator: Operator,
    /// The solver's name (`none` for SPH).
    pub solver: &'static str,
    /// The precision.
    pub precision: Precision,
    /// The cloud.
    pub cloud: String,
    /// The field.
    pub field: Field,
    /// The region.
    pub region: Region,
    /// `h_mls/h` (1 for SPH, whose support is always `2h`).
    pub h_mls_over_h: f64,
    /// Mean neighbours (centre excluded) inside the operator's support.
    pub neighbors_mean: f64,
    /// Points evaluated.
    pub n_points: usize,
    /// Rows whose stencil failed, left out.
    pub failures: usize,
    /// RMS error.
    pub err_l2: f64,
    /// Max error.
    pub err_linf: f64,
}

impl SupportRow {
    /// The CSV fields, in [`SUPPORT_HEADER`] order.
    pub fn csv(&self) -> Vec<String> {
        use crate::report::num;
        vec![
            self.operator.name().into(),
            self.operator.order().to_string(),
            self.solver.into(),
            self.precision.name().into(),
            self.cloud.clone(),
            self.field.name().into(),
            self.region.name().into(),
            num(self.h_mls_over_h),
            num(self.neighbors_mean),
            self.n_points.to_string(),
            self.failures.to_string(),
            num(self.err_l2),
            num(self.err_linf),
        ]
    }
}

/// Everything a run measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Study {
    /// What was run.
    pub config: Config,
    /// The error table.
    pub errors: Vec<ErrorRow>,
    /// The fitted rates.
    pub rates: Vec<RateRow>,
    /// The `ε` sweep.
    pub eps_sweep: Vec<EpsRow>,
    /// The support sweep.
    pub support_sweep: Vec<SupportRow>,
    /// Eigenvalues of the order-2 MLS matrices of the `ε`-sweep cloud (what `ε` is compared
    /// with).
    pub spectra: Vec<SpectrumRow>,
    /// Wall time of the run, seconds.
    pub seconds: f64,
    /// Rayon threads used.
    pub threads: usize,
}

impl Study {
    /// The rate row of a combination, if measured.
    pub fn rate(
        &self,
        operator: Operator,
        solver: &str,
        precision: Precision,
        cloud: &str,
        field: Field,
        region: Region,
    ) -> Option<&RateRow> {
        self.rates.iter().find(|r| {
            r.operator == operator
                && r.solver == solver
                && r.precision == precision
                && r.cloud == cloud
                && r.field == field
                && r.region == region
        })
    }
    /// The error rows of a combination, coarse to fine.
    pub fn errors_of(
        &self,
        operator: Operator,
        solver: &str,
        precision: Precision,
        cloud: &str,
        field: Field,
        region: Region,
    ) -> Vec<&ErrorRow> {
        let mut v: Vec<&ErrorRow> = self
            .errors
            .iter()
            .filter(|r| {
                r.operator == operator
                    && r.solver == solver
                    && r.precision == precision
                    && r.cloud == cloud
                    && r.field == field
                    && r.region == region
            })
            .collect();
        v.sort_by(|a, b| b.h.total_cmp(&a.h));
        v
    }
    /// The name of the solver SPH rows carry.
    pub const SPH_SOLVER: &'static str = "none";
}

/// Runs the study. `progress` is called once per step (see [`Config::steps`]) with a short
/// description of what finished. Errors are configuration problems, with what to change.
pub fn run(cfg: &Config, progress: &(dyn Fn(&str) + Sync)) -> Result<Study, String> {
    cfg.validate()?;
    let t0 = Instant::now();
    let mut study = match cfg.dim {
        1 => run_dim::<1, 2>(cfg, progress)?,
        2 => run_dim::<2, 5>(cfg, progress)?,
        _ => run_dim::<3, 9>(cfg, progress)?,
    };
    study.seconds = t0.elapsed().as_secs_f64();
    Ok(study)
}

/// A cloud ready for evaluation.
struct Prepared<const D: usize> {
    name: String,
    level: usize,
    points: Vec<[f64; D]>,
    volumes: Vec<f64>,
    dp: f64,
    lo: [f64; D],
    hi: [f64; D],
}

fn generated<const D: usize>(kind: CloudKind, n: usize, seed: u64) -> Prepared<D> {
    let salt = match kind {
        CloudKind::Jittered => 0x11,
        CloudKind::Random => 0x22,
    };
    let c = kind.build::<D>(n, seed.wrapping_mul(1_000_003) ^ ((n as u64) << 8) ^ salt);
    Prepared {
        name: kind.name().to_string(),
        level: n,
        points: c.points,
        volumes: c.volumes,
        dp: c.dp,
        lo: [0.0; D],
        hi: [1.0; D],
    }
}

fn user<const D: usize>(u: &UserCloud) -> Result<Prepared<D>, String> {
    let points: Vec<[f64; D]> = u
        .points
        .iter()
        .map(|p| std::array::from_fn(|a| p[a]))
        .collect();
    let mut lo = [f64::INFINITY; D];
    let mut hi = [f64::NEG_INFINITY; D];
    for (k, p) in points.iter().enumerate() {
        for a in 0..D {
            if !p[a].is_finite() {
                return Err(format!(
                    "point {k} of '{}' has a non-finite coordinate; fix or remove it",
                    u.name
                ));
            }
            lo[a] = lo[a].min(p[a]);
            hi[a] = hi[a].max(p[a]);
        }
    }
    let mut vol = 1.0;
    for a in 0..D {
        let ext = hi[a] - lo[a];
        if !(ext > 0.0) {
            return Err(format!(
                "the points of '{}' all have the same coordinate {a}; give a cloud that spans \
                 {D} dimensions or lower --dim",
                u.name
            ));
        }
        vol *= ext;
    }
    let n = points.len();
    Ok(Prepared {
        name: u.name.clone(),
        level: 0,
        volumes: vec![vol / n as f64; n],
        dp: (vol / n as f64).powf(1.0 / D as f64),
        points,
        lo,
        hi,
    })
}

/// Exact values of one field on a cloud.
struct Exact<const D: usize> {
    field: Field,
    u: Vec<f64>,
    grad: Vec<[f64; D]>,
    lap: Vec<f64>,
}

/// One level: a cloud, its neighbour list and labels.
struct Level<'a, const D: usize> {
    cloud: &'a Prepared<D>,
    h: f64,
    nl: NeighborList,
    region: Vec<Region>,
    exact: Vec<Exact<D>>,
}

impl<'a, const D: usize> Level<'a, D> {
    fn new(
        cloud: &'a Prepared<D>,
        cfg: &Config,
        fields: &[Field],
        max_ratio: f64,
    ) -> Result<Self, String> {
        let h = cfg.h_over_dp * cloud.dp;
        let radius = Kern::radius(h) * max_ratio.max(1.0);
        let nl = cell_list(&cloud.points, radius).map_err(|e| {
            format!(
                "cannot build the neighbour list of the {} cloud ({e}); change --h-over-dp or                  the cloud",
                cloud.name
            )
        })?;
        let support = Kern::radius(h);
        let region = cloud
            .points
            .iter()
            .map(|p| {
                let d = (0..D)
                    .map(|a| (p[a] - cloud.lo[a]).min(cloud.hi[a] - p[a]))
                    .fold(f64::INFINITY, f64::min);
                if d > support {
                    Region::Interior
                } else {
                    Region::Boundary
                }
            })
            .collect();
        let exact = fields
            .iter()
            .map(|&field| {
                let ev: Vec<_> = cloud.points.iter().map(|p| field.eval(p)).collect();
                Exact {
                    field,
                    u: ev.iter().map(|e| e.0).collect(),
                    grad: ev.iter().map(|e| e.1).collect(),
                    lap: ev.iter().map(|e| (0..D).map(|a| e.2[a][a]).sum()).collect(),
                }
            })
            .collect();
        Ok(Level {
            cloud,
            h,
            nl,
            region,
            exact,
        })
    }

    fn n(&self) -> usize {
        self.cloud.points.len()
    }

    /// Neighbours (centre excluded) of each point strictly inside `radius`.
    fn counts(&self, radius: f64) -> Vec<usize> {
        let r2 = radius * radius;
        let p = &self.cloud.points;
        (0..self.n())
            .into_par_iter()
            .map(|i| {
                self.nl
                    .neighbors(i)
                    .iter()
                    .filter(|&&j| j as usize != i && dist2(&p[i], &p[j as usize]) < r2)
                    .count()
            })
            .collect()
    }
}

/// Error statistics over a region: `(n, rms, max, failures, mean neighbours)`.
fn stats(
    err: &[f64],
    ok: &[bool],
    region: &[Region],
    which: Region,
    counts: &[usize],
) -> (usize, f64, f64, usize, f64) {
    let (mut n, mut s2, mut mx, mut fail, mut nb, mut all) = (0usize, 0.0, 0.0f64, 0, 0usize, 0);
    for i in 0..err.len() {
        if !which.contains(region[i]) {
            continue;
        }
        all += 1;
        nb += counts[i];
        if !ok[i] {
            fail += 1;
            continue;
        }
        n += 1;
        let e = err[i];
        s2 += e * e;
        // NaN errors propagate into the max on purpose.
        mx = if e.is_nan() || mx.is_nan() {
            f64::NAN
        } else {
            mx.max(e)
        };
    }
    let nbm = if all > 0 {
        nb as f64 / all as f64
    } else {
        f64::NAN
    };
    if n == 0 {
        return (0, f64::NAN, f64::NAN, fail, nbm);
    }
    (n, (s2 / n as f64).sqrt(), mx, fail, nbm)
}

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

fn build_rows<T: Real, const D: usize, const N: usize, B: Basis<D, N>, S: SymSolver>(
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h_mls: T,
    eps: T,
) -> Rows<T, N> {
    let mut alpha = vec![[T::zero(); N]; nl.indices.len()];
    let rows = split_rows_mut(&mut alpha, &nl.offsets);
    let ok = rows
        .into_par_iter()
        .enumerate()
        .map(|(i, row)| {
            stencil_row::<T, D, N, B, Kern, S>(i, nl.neighbors(i), points, volumes, h_mls, eps, row)
                .is_ok()
        })
        .collect();
    Rows { alpha, ok }
}

fn build_with<T: Real, const D: usize, const N: usize, B: Basis<D, N>>(
    solver: SolverKind,
    points: &[[T; D]],
    volumes: &[T],
    nl: &NeighborList,
    h_mls: T,
    eps: T,
) -> Rows<T, N> {
    match solver {
        SolverKind::Ldlt => build_rows::<T, D, N, B, Ldlt>(points, volumes, nl, h_mls, eps),
        SolverKind::Jacobi => build_rows::<T, D, N, B, Jacobi>(points, volumes, nl, h_mls, eps),
        SolverKind::Auto => build_rows::<T, D, N, B, Auto>(points, volumes, nl, h_mls, eps),
    }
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
struct Eval {
    operator: Operator,
    solver: &'static str,
    field_index: usize,
    err: Vec<f64>,
    ok: Vec<bool>,
    seconds: f64,
    h_support: f64,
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
fn eval_level<T: Real, const D: usize, const N2: usize>(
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
    if has(Operator::SphGrad) || has(Operator::SphLap) {
        let (gw, t) = timed(cfg.timing_repeats, || {
            sph::kernel_gradients::<T, D, Kern>(&pts, nl, h)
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
            let (rows, t1) = timed(cfg.timing_repeats, || {
                build_with::<T, D, D, Linear>(solver, &pts, &vol, nl, h_mls, eps)
            });
            let errs = mls_errors::<T, D, D, Linear>(&rows, nl, &us, &lvl.exact);
            let (cg, tcg) = timed(1, || -> Vec<[T; D]> {
                nl.indices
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
                    let l = sph::laplacian_morris(&pts, nl, &cg, &vol, &ones, h, &us[k]);
                    out.push(Eval {
                        operator: Operator::Mls1Lap,
                        solver: solver.name(),
                        field_index: k,
                        err: lap_err(&l, &lvl.exact[k].lap),
                        ok: rows.ok.clone(),
                        seconds: t1 + tcg,
                        // The Morris sum runs over the SPH support; the correction over h_mls.
                        h_support: sph_support.max(mls_support),
                    });
                }
            }
        }
        if has(Operator::Mls2Grad) || has(Operator::Mls2Lap) {
            let eps = epsilon.value::<T>(N2);
            let (rows, t2) = timed(cfg.timing_repeats, || {
                build_with::<T, D, N2, Quadratic>(solver, &pts, &vol, nl, h_mls, eps)
            });
            let errs = mls_errors::<T, D, N2, Quadratic>(&rows, nl, &us, &lvl.exact);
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

/// Eigenvalue statistics of the order-2 MLS matrices `M_i` (offsets scaled by `h_mls`, as the
/// solvers see them) over a region, in `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct SpectrumRow {
    /// `h_mls/h`.
    pub h_mls_over_h: f64,
    /// The region.
    pub region: Region,
    /// Smallest `λ_min` over the region.
    pub lambda_min_min: f64,
    /// 5th percentile of `λ_min`.
    pub lambda_min_p5: f64,
    /// Median `λ_min`.
    pub lambda_min_median: f64,
    /// Median `λ_max`.
    pub lambda_max_median: f64,
}

fn spectrum<const D: usize, const N2: usize>(lvl: &Level<'_, D>, ratio: f64) -> Vec<SpectrumRow>
where
    Quadratic: Basis<D, N2>,
{
    let h = lvl.h * ratio;
    let pts = &lvl.cloud.points;
    let vol = &lvl.cloud.volumes;
    let norm = Kern::sigma(D) / h.powi(D as i32);
    let eig: Vec<(f64, f64)> = (0..lvl.n())
        .into_par_iter()
        .map(|i| {
            let mut m = [[0.0f64; N2]; N2];
            for &j in lvl.nl.neighbors(i) {
                let j = j as usize;
                let y: [f64; D] = std::array::from_fn(|a| (pts[j][a] - pts[i][a]) / h);
                let q = y.iter().map(|v| v * v).sum::<f64>().sqrt();
                if !(q < Kern::SUPPORT) {
                    continue;
                }
                let w = vol[j] * norm * Kern::w(q);
                let p = <Quadratic as Basis<D, N2>>::eval(&y);
                for a in 0..N2 {
                    for b in 0..=a {
                        m[a][b] += w * p[a] * p[b];
                    }
                }
            }
            let (e, _) = crate::solve::jacobi_eigen(&m);
            let lo = e.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = e.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            (lo, hi)
        })
        .collect();
    [Region::All, Region::Interior, Region::Boundary]
        .into_iter()
        .filter_map(|region| {
            let mut lo: Vec<f64> = Vec::new();
            let mut hi: Vec<f64> = Vec::new();
            for (k, e) in eig.iter().enumerate() {
                if region.contains(lvl.region[k]) {
                    lo.push(e.0);
                    hi.push(e.1);
                }
            }
            if lo.is_empty() {
                return None;
            }
            lo.sort_by(f64::total_cmp);
            hi.sort_by(f64::total_cmp);
            let q = |v: &[f64], f: f64| v[((v.len() - 1) as f64 * f).round() as usize];
            Some(SpectrumRow {
                h_mls_over_h: ratio,
                region,
                lambda_min_min: lo[0],
                lambda_min_p5: q(&lo, 0.05),
                lambda_min_median: q(&lo, 0.5),
                lambda_max_median: q(&hi, 0.5),
            })
        })
        .collect()
}

/// Error rows of a level from its evaluations.
fn rows_of<const D: usize>(
    lvl: &Level<'_, D>,
    evals: &[Eval],
    precision: Precision,
    regions: &[Region],
) -> Vec<ErrorRow> {
    let mut counts: Vec<(f64, Vec<usize>)> = Vec::new();
    let mut out = Vec::new();
    for e in evals {
        if !counts.iter().any(|(h, _)| *h == e.h_support) {
            counts.push((e.h_support, lvl.counts(Kern::radius(e.h_support))));
        }
        let c = &counts.iter().find(|(h, _)| *h == e.h_support).unwrap().1;
        for &region in regions {
            let (n, l2, linf, failures, nbm) = stats(&e.err, &e.ok, &lvl.region, region, c);
            out.push(ErrorRow {
                operator: e.operator,
                kernel: Kern::NAME,
                solver: e.solver,
                precision,
                cloud: lvl.cloud.name.clone(),
                field: lvl.exact[e.field_index].field,
                region,
                level: lvl.cloud.level,
                n_points: n,
                h: lvl.h,
                neighbors_mean: nbm,
                err_l2: l2,
                err_linf: linf,
                stencil_ns_per_point: e.seconds * 1e9 / lvl.n() as f64,
                failures,
            });
        }
    }
    out
}

/// Least-squares slope of `ln y` against `ln x` over the finite positive pairs.
pub fn fit_rate(pairs: &[(f64, f64)]) -> (f64, usize) {
    let pts: Vec<(f64, f64)> = pairs
        .iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite() && *x > 0.0 && *y > 0.0)
        .map(|(x, y)| (x.ln(), y.ln()))
        .collect();
    let n = pts.len();
    if n < 2 {
        return (f64::NAN, n);
    }
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    if sxx == 0.0 {
        return (f64::NAN, n);
    }
    (sxy / sxx, n)
}

/// Fits the rates of every combination in the error table.
pub fn fit_rates(errors: &[ErrorRow]) -> Vec<RateRow> {
    let mut keys: Vec<(Operator, &'static str, Precision, String, Field, Region)> = Vec::new();
    for e in errors {
        let k = (
            e.operator,
            e.solver,
            e.precision,
            e.cloud.clone(),
            e.field,
            e.region,
        );
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    keys.into_iter()
        .map(|(operator, solver, precision, cloud, field, region)| {
            let mut rows: Vec<&ErrorRow> = errors
                .iter()
                .filter(|e| {
                    e.operator == operator
                        && e.solver == solver
                        && e.precision == precision
                        && e.cloud == cloud
                        && e.field == field
                        && e.region == region
                })
                .collect();
            rows.sort_by(|a, b| a.h.total_cmp(&b.h));
            let (rate_l2, used) =
                fit_rate(&rows.iter().map(|r| (r.h, r.err_l2)).collect::<Vec<_>>());
            let (rate_linf, _) =
                fit_rate(&rows.iter().map(|r| (r.h, r.err_linf)).collect::<Vec<_>>());
            RateRow {
                operator,
                kernel: Kern::NAME,
                solver,
                precision,
                cloud,
                field,
                region,
                rate_l2,
                rate_linf,
                err_l2_finest: rows.first().map_or(f64::NAN, |r| r.err_l2),
                levels_fitted: used,
            }
        })
        .collect()
}

fn eval_any<const D: usize, const N2: usize>(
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
            eval_level::<f64, D, N2>(lvl, cfg, h_mls_over_h, solvers, operators, epsilon)
        }
        Precision::F32 => {
            eval_level::<f32, D, N2>(lvl, cfg, h_mls_over_h, solvers, operators, epsilon)
        }
    }
}

fn run_dim<const D: usize, const N2: usize>(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Study, String>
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
            let evals = eval_any::<D, N2>(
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

    // The sweeps run on one jittered mid-resolution cloud (or the user's cloud).
    let sweep_cloud = |n: usize| -> Result<Prepared<D>, String> {
        match &cfg.user_cloud {
            Some(u) => user::<D>(u),
            None => Ok(generated::<D>(CloudKind::Jittered, n, cfg.seed)),
        }
    };
    let sweep_fields = [Field::Trig];
    let mut eps_rows = Vec::new();
    let mut spectra = Vec::new();
    if let Some(es) = &cfg.eps_sweep {
        let c = sweep_cloud(es.n)?;
        let max_ratio = es.supports.iter().copied().fold(1.0, f64::max);
        let lvl = Level::new(&c, cfg, &sweep_fields, max_ratio)?;
        for &s in &es.supports {
            spectra.extend(spectrum::<D, N2>(&lvl, s));
        }
        let ops = [Operator::Mls2Grad, Operator::Mls2Lap];
        let sweep_cfg = Config {
            timing_repeats: 1,
            ..cfg.clone()
        };
        for &s in &es.supports {
            for &p in &es.precisions {
                for &solver in &es.solvers {
                    for &eps in &cfg.epsilons() {
                        let evals = eval_any::<D, N2>(
                            p,
                            &lvl,
                            &sweep_cfg,
                            s,
                            &[solver],
                            &ops,
                            Epsilon::Value(eps),
                        );
                        for r in rows_of(
                            &lvl,
                            &evals,
                            p,
                            &[Region::All, Region::Interior, Region::Boundary],
                        ) {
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
    }

    let mut sup_rows = Vec::new();
    if let Some(ss) = &cfg.support_sweep {
        let c = sweep_cloud(ss.n)?;
        let max_ratio = ss.ratios.iter().copied().fold(1.0, f64::max);
        let lvl = Level::new(&c, cfg, &sweep_fields, max_ratio)?;
        let sweep_cfg = Config {
            timing_repeats: 1,
            ..cfg.clone()
        };
        let regions = [Region::All, Region::Interior, Region::Boundary];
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
                });
            }
        };
        let sph_ops = [Operator::SphGrad, Operator::SphLap];
        let evals = eval_any::<D, N2>(
            Precision::F64,
            &lvl,
            &sweep_cfg,
            1.0,
            &[],
            &sph_ops,
            Epsilon::Paper,
        );
        push(rows_of(&lvl, &evals, Precision::F64, &regions), 1.0);
        progress("support sweep: SPH reference");
        let mls_ops = [
            Operator::Mls1Grad,
            Operator::Mls2Grad,
            Operator::Mls1Lap,
            Operator::Mls2Lap,
        ];
        for &s in &ss.ratios {
            for &solver in &ss.solvers {
                let evals = eval_any::<D, N2>(
                    Precision::F64,
                    &lvl,
                    &sweep_cfg,
                    s,
                    &[solver],
                    &mls_ops,
                    Epsilon::Paper,
                );
                push(rows_of(&lvl, &evals, Precision::F64, &regions), s);
                progress(&format!("support sweep h_mls/h={s} {}", solver.name()));
            }
        }
    }

    Ok(Study {
        config: cfg.clone(),
        errors,
        rates,
        eps_sweep: eps_rows,
        support_sweep: sup_rows,
        spectra,
        seconds: 0.0,
        threads: rayon::current_num_threads(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_fit() {
        let p: Vec<(f64, f64)> = [0.1, 0.05, 0.025]
            .iter()
            .map(|&h: &f64| (h, 3.0 * h * h))
            .collect();
        let (r, n) = fit_rate(&p);
        assert!((r - 2.0).abs() < 1e-12 && n == 3);
        assert!(fit_rate(&[(0.1, 1.0), (0.05, f64::NAN)]).0.is_nan());
    }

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
