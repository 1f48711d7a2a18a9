//! The Poisson sub-study (`convergence --poisson`): the implicit solve of
//! [`poisson`](crate::poisson) (`−∇²u = f`, Dirichlet data on the boundary points, order-2 MLS
//! Laplacian, sparse LU) at levels halving the spacing, its errors (`poisson.csv`), their rates,
//! a plot and a section of `summary.md`.

use super::{Config, Study, fit_rate};
use crate::cloud::Field;
use crate::report::plot::{Legend, LinePlot, Series};
use crate::report::{markdown, num, sig};

/// What the Poisson sub-study runs.
#[derive(Clone, Debug, PartialEq)]
pub struct PoissonStudy {
    /// Cells per side of each level (coarse to fine); the cloud is
    /// [`unit_box_cloud`](crate::poisson::unit_box_cloud).
    pub levels: Vec<usize>,
    /// The manufactured solution.
    pub field: Field,
}

impl PoissonStudy {
    /// The levels of the standard (`quick = false`) or reduced study in `dim` dimensions.
    pub fn new(dim: usize, quick: bool) -> PoissonStudy {
        let levels = match (dim, quick) {
            (1, false) => vec![32, 64, 128, 256, 512],
            (1, true) => vec![32, 64, 128],
            (3, false) => vec![12, 16, 20, 24, 32],
            (3, true) => vec![12, 16, 20],
            (_, false) => vec![20, 40, 80, 160, 320],
            (_, true) => vec![20, 40, 80],
        };
        PoissonStudy {
            levels,
            field: Field::Trig,
        }
    }
}

/// Columns of `poisson.csv`.
pub const POISSON_HEADER: [&str; 16] = [
    "dim",
    "kernel",
    "field",
    "n",
    "points",
    "unknowns",
    "interior_unknowns",
    "dp",
    "h_mls",
    "err_l2_interior",
    "err_linf_interior",
    "err_l2_boundary",
    "err_linf_boundary",
    "condition_1norm",
    "residual",
    "seconds",
];

/// One level of the Poisson sub-study (a row of `poisson.csv`).
#[derive(Clone, Debug, PartialEq)]
pub struct PoissonRow {
    /// Space dimension.
    pub dim: usize,
    /// The kernel's name.
    pub kernel: &'static str,
    /// The manufactured solution.
    pub field: Field,
    /// Cells per side.
    pub n: usize,
    /// Points (unknowns and Dirichlet points).
    pub points: usize,
    /// Unknowns.
    pub unknowns: usize,
    /// Unknowns farther than the kernel support from the boundary.
    pub interior: usize,
    /// Mean spacing.
    pub dp: f64,
    /// MLS support length.
    pub h_mls: f64,
    /// RMS error, interior unknowns.
    pub err_l2_interior: f64,
    /// Max error, interior unknowns.
    pub err_linf_interior: f64,
    /// RMS error, unknowns within the support of the boundary.
    pub err_l2_boundary: f64,
    /// Max error, unknowns within the support of the boundary.
    pub err_linf_boundary: f64,
    /// Estimated `κ₁` of the system matrix.
    pub condition: f64,
    /// Relative residual of the solve.
    pub residual: f64,
    /// Wall time (stencil, LU, solve).
    pub seconds: f64,
}

impl PoissonRow {
    /// The CSV fields, in [`POISSON_HEADER`] order.
    pub fn csv(&self) -> Vec<String> {
        vec![
            self.dim.to_string(),
            self.kernel.into(),
            self.field.name().into(),
            self.n.to_string(),
            self.points.to_string(),
            self.unknowns.to_string(),
            self.interior.to_string(),
            num(self.dp),
            num(self.h_mls),
            num(self.err_l2_interior),
            num(self.err_linf_interior),
            num(self.err_l2_boundary),
            num(self.err_linf_boundary),
            num(self.condition),
            num(self.residual),
            num(self.seconds),
        ]
    }
}

/// The fitted rates of the Poisson rows: `(rms interior, rms boundary, max interior, max
/// boundary, levels fitted)`, least-squares slopes of log error against log `h_mls`.
pub fn poisson_rates(rows: &[PoissonRow]) -> (f64, f64, f64, f64, usize) {
    let fit = |f: fn(&PoissonRow) -> f64| {
        fit_rate(&rows.iter().map(|r| (r.h_mls, f(r))).collect::<Vec<_>>())
    };
    let (a, k) = fit(|r| r.err_l2_interior);
    let (b, _) = fit(|r| r.err_l2_boundary);
    let (c, _) = fit(|r| r.err_linf_interior);
    let (d, _) = fit(|r| r.err_linf_boundary);
    (a, b, c, d, k)
}

/// Runs the sub-study (empty without [`Config::poisson`]).
pub(super) fn run_poisson(
    cfg: &Config,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Vec<PoissonRow>, String> {
    let Some(ps) = &cfg.poisson else {
        return Ok(Vec::new());
    };
    solve_levels(cfg, ps, progress)
}

#[cfg(feature = "sparse")]
fn solve_levels(
    cfg: &Config,
    ps: &PoissonStudy,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Vec<PoissonRow>, String> {
    use crate::operators::StencilOptions;
    use crate::poisson::{PoissonOptions, manufactured_dyn};
    let opts = StencilOptions {
        kernel: cfg.kernel,
        ..StencilOptions::default()
    };
    let mut rows = Vec::new();
    for &n in &ps.levels {
        let r = manufactured_dyn(
            cfg.dim,
            n,
            cfg.seed,
            ps.field,
            cfg.h_over_dp * cfg.h_mls_over_h,
            &opts,
            &PoissonOptions::default(),
        )
        .map_err(|e| format!("Poisson solve at n = {n}: {e}"))?;
        progress(&format!("Poisson n={n} ({} unknowns)", r.unknowns));
        rows.push(PoissonRow {
            dim: r.dim,
            kernel: cfg.kernel.report_name(),
            field: ps.field,
            n: r.n,
            points: r.points,
            unknowns: r.unknowns,
            interior: r.interior,
            dp: r.dp,
            h_mls: r.h,
            err_l2_interior: r.err_l2_interior,
            err_linf_interior: r.err_linf_interior,
            err_l2_boundary: r.err_l2_boundary,
            err_linf_boundary: r.err_linf_boundary,
            condition: r.condition,
            residual: r.residual,
            seconds: r.seconds,
        });
    }
    Ok(rows)
}

#[cfg(not(feature = "sparse"))]
fn solve_levels(
    _cfg: &Config,
    _ps: &PoissonStudy,
    _progress: &(dyn Fn(&str) + Sync),
) -> Result<Vec<PoissonRow>, String> {
    Err("the Poisson study needs the sparse LU: build with the `sparse` feature".into())
}

/// The plot `poisson`: RMS and max error against `h_mls`, interior and boundary, with
/// reference slopes 1 and 2 (`None` with fewer than two levels).
pub(super) fn poisson_plot(study: &Study) -> Option<LinePlot> {
    let rows = &study.poisson;
    if rows.len() < 2 {
        return None;
    }
    let mut plot = LinePlot::new(
        format!(
            "Poisson −∇²u = f, {}D, {} solution, order-2 MLS Laplacian, sparse LU",
            study.config.dim,
            rows[0].field.name()
        ),
        "h_mls",
        "error",
    )
    .log_log();
    plot.legend = Legend::LowerRight;
    type Get = fn(&PoissonRow) -> f64;
    let series: [(&str, Get, bool, usize); 4] = [
        ("RMS interior", |r| r.err_l2_interior, false, 0),
        ("RMS boundary", |r| r.err_l2_boundary, false, 1),
        ("max interior", |r| r.err_linf_interior, true, 0),
        ("max boundary", |r| r.err_linf_boundary, true, 1),
    ];
    for (label, get, dashed, color) in series {
        let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.h_mls, get(r))).collect();
        let s = if dashed {
            Series::dashed(label, pts)
        } else {
            Series::markers(label, pts)
        };
        plot.series.push(s.with_color(color));
    }
    let hs = rows.iter().fold((f64::INFINITY, 0.0f64), |(a, b), r| {
        (a.min(r.h_mls), b.max(r.h_mls))
    });
    let anchor = rows
        .iter()
        .find(|r| r.h_mls == hs.1)
        .map(|r| r.err_l2_interior.min(r.err_l2_boundary) * 0.5)
        .filter(|y| y.is_finite() && *y > 0.0);
    if let Some(y0) = anchor {
        for slope in [1.0, 2.0] {
            let mut r = Series::reference_slope(format!("slope {slope:.0}"), hs, (hs.1, y0), slope);
            if slope == 2.0 {
                r.color = Some(9);
            }
            plot.series.push(r);
        }
    }
    Some(plot)
}

/// The section of `summary.md` (empty without Poisson rows).
pub(super) fn poisson_summary(study: &Study) -> String {
    let rows = &study.poisson;
    if rows.is_empty() {
        return String::new();
    }
    let mut md = format!(
        "## Poisson solve: −∇²u = f, Dirichlet data on the boundary points\n\n\
         Unit {} with a jittered cloud (`n^D` points, ±25 % of `Δp = 1/n`) and the lattice \
         nodes on its faces as Dirichlet points; manufactured solution `{}`; the order-2 MLS \
         Laplacian with `h_mls = {} Δp`, kernel {}, LDLᵀ; faer's sparse LU. Interior: unknowns \
         farther than the kernel support from the boundary; boundary: the other unknowns. \
         `κ₁`: estimated 1-norm condition number of the system matrix.\n\n",
        if study.config.dim == 3 {
            "cube"
        } else if study.config.dim == 2 {
            "square"
        } else {
            "interval"
        },
        rows[0].field.name(),
        study.config.h_over_dp * study.config.h_mls_over_h,
        study.config.kernel.title(),
    );
    let table: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            vec![
                r.n.to_string(),
                r.unknowns.to_string(),
                sig(r.h_mls, 3),
                sig(r.err_l2_interior, 3),
                sig(r.err_linf_interior, 3),
                sig(r.err_l2_boundary, 3),
                sig(r.err_linf_boundary, 3),
                sig(r.condition, 3),
                sig(r.seconds, 3),
            ]
        })
        .collect();
    md.push_str(&markdown::table(
        &[
            "n",
            "unknowns",
            "h_mls",
            "RMS interior",
            "max interior",
            "RMS boundary",
            "max boundary",
            "κ₁",
            "seconds",
        ],
        &table,
    ));
    let (ri, rb, mi, mb, k) = poisson_rates(rows);
    md.push_str(&format!(
        "\n**Rates** (least squares over {k} levels, against `h_mls`): RMS interior **{}**, \
         RMS boundary **{}**; max interior {}, max boundary {}.\n\n\
         Theory: the order-2 MLS Laplacian is O(h) on irregular points (exact for quadratics), \
         so a stable solve converges at least at rate 1; a higher rate means the irregular O(h) \
         truncation errors cancel in the solve. `κ₁` should grow like `h⁻²`, as for any \
         discrete Laplacian.\n\n",
        super::output::sig_rate(ri),
        super::output::sig_rate(rb),
        super::output::sig_rate(mi),
        super::output::sig_rate(mb),
    ));
    md
}
