//! The study's tables: the CSV headers, one row type per table, and [`Study`], which holds them.

use super::{Config, Operator, PoissonRow, Precision, Region, SpectrumRow};
use crate::cloud::Field;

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
pub const SUPPORT_HEADER: [&str; 14] = [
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
    "stencil_ns_per_point",
];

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
    /// Stencil construction time per point, on the neighbour list of the operator's own
    /// support (as in `errors.csv`).
    pub stencil_ns_per_point: f64,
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
            num(self.stencil_ns_per_point),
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
    /// The Poisson sub-study's levels (empty without [`Config::poisson`]).
    pub poisson: Vec<PoissonRow>,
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
