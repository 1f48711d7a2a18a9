//! The study's files: CSV tables, plots and `summary.md`.

use super::{
    EPS_HEADER, ERRORS_HEADER, EpsRow, Operator, Precision, RATES_HEADER, Region, SUPPORT_HEADER,
    Study,
};
use crate::cloud::Field;
use crate::report::plot::{Band, Legend, LinePlot, Series};
use crate::report::{csv, markdown, sig, write_atomic};
use crate::solve::paper_window;
use std::io;
use std::path::{Path, PathBuf};

/// What [`write_outputs`] wrote.
#[derive(Clone, Debug, Default)]
pub struct Written {
    /// The files written.
    pub files: Vec<PathBuf>,
    /// Plots that could not be drawn (the CSV files and summary are still complete).
    pub warnings: Vec<String>,
}

/// Writes `errors.csv`, `rates.csv`, `eps_sweep.csv`, `support_sweep.csv`, `summary.md` and
/// (with `plots`) the PNG/SVG plots into `dir`, creating it if missing. Every file is written
/// atomically.
pub fn write_outputs(study: &Study, dir: &Path, plots: bool) -> io::Result<Written> {
    std::fs::create_dir_all(dir)?;
    let mut w = Written::default();
    let mut put = |name: &str, header: &[&str], rows: Vec<Vec<String>>| -> io::Result<()> {
        let p = dir.join(name);
        csv::write(&p, header, &rows)?;
        w.files.push(p);
        Ok(())
    };
    put(
        "errors.csv",
        &ERRORS_HEADER,
        study.errors.iter().map(|r| r.csv()).collect(),
    )?;
    put(
        "rates.csv",
        &RATES_HEADER,
        study.rates.iter().map(|r| r.csv()).collect(),
    )?;
    if study.config.eps_sweep.is_some() {
        put(
            "eps_sweep.csv",
            &EPS_HEADER,
            study.eps_sweep.iter().map(|r| r.csv()).collect(),
        )?;
    }
    if study.config.support_sweep.is_some() {
        put(
            "support_sweep.csv",
            &SUPPORT_HEADER,
            study.support_sweep.iter().map(|r| r.csv()).collect(),
        )?;
    }
    if plots {
        for (name, plot) in all_plots(study) {
            match plot.save(&dir.join(&name)) {
                Ok(files) => w.files.extend(files),
                Err(e) => w.warnings.push(format!("plot {name} not drawn: {e}")),
            }
        }
    }
    let s = dir.join("summary.md");
    write_atomic(&s, summary_markdown(study).as_bytes())?;
    w.files.push(s);
    Ok(w)
}

fn clouds(study: &Study) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for e in &study.errors {
        if !v.contains(&e.cloud) {
            v.push(e.cloud.clone());
        }
    }
    v
}

fn has_op(study: &Study, o: Operator) -> bool {
    study.config.operators.contains(&o)
}

fn solver_of(study: &Study, o: Operator, solver: &'static str) -> &'static str {
    let _ = study;
    if o.order() == 0 {
        super::Study::SPH_SOLVER
    } else {
        solver
    }
}

/// The main solver of the tables: LDLᵀ when it was run, else the first.
fn main_solver(study: &Study) -> &'static str {
    use crate::solve::SolverKind;
    if study.config.solvers.contains(&SolverKind::Ldlt) || study.config.solvers.is_empty() {
        "ldlt"
    } else {
        study.config.solvers[0].name()
    }
}

fn main_precision(study: &Study) -> Precision {
    if study.config.precisions.contains(&Precision::F64) {
        Precision::F64
    } else {
        study.config.precisions[0]
    }
}

fn main_field(study: &Study) -> Field {
    if study.config.fields.contains(&Field::Trig) {
        Field::Trig
    } else {
        study.config.fields[0]
    }
}

fn rate_cell(
    study: &Study,
    o: Operator,
    solver: &'static str,
    p: Precision,
    cloud: &str,
    f: Field,
    r: Region,
) -> String {
    study
        .rate(o, solver_of(study, o, solver), p, cloud, f, r)
        .map_or("—".into(), |r| sig_rate(r.rate_l2))
}

fn sig_rate(r: f64) -> String {
    if r.is_finite() {
        format!("{r:.2}")
    } else {
        "—".into()
    }
}

fn finest(
    study: &Study,
    o: Operator,
    solver: &'static str,
    p: Precision,
    cloud: &str,
    f: Field,
    r: Region,
) -> String {
    study
        .rate(o, solver_of(study, o, solver), p, cloud, f, r)
        .map_or("—".into(), |r| sig(r.err_l2_finest, 3))
}

/// The main rate table (Markdown): for the main field (trig), precision (f64) and solver
/// (LDLᵀ), the RMS rate of every operator in the interior and boundary regions of each cloud,
/// with the theoretical rate and the finest-level RMS errors.
pub fn rate_table(study: &Study) -> String {
    let (f, p, s) = (main_field(study), main_precision(study), main_solver(study));
    let cl = clouds(study);
    let mut header: Vec<String> = vec!["operator".into(), "theory".into()];
    for c in &cl {
        header.push(format!("{c} interior"));
        header.push(format!("{c} boundary"));
    }
    for c in &cl {
        header.push(format!("{c} err int. (finest)"));
        header.push(format!("{c} err bnd. (finest)"));
    }
    let rows: Vec<Vec<String>> = Operator::ALL
        .iter()
        .filter(|&&o| has_op(study, o))
        .map(|&o| {
            let mut r = vec![
                o.name().to_string(),
                o.expected_rate()
                    .0
                    .map_or("none".into(), |x| format!("{x:.0}")),
            ];
            for c in &cl {
                r.push(rate_cell(study, o, s, p, c, f, Region::Interior));
                r.push(rate_cell(study, o, s, p, c, f, Region::Boundary));
            }
            for c in &cl {
                r.push(finest(study, o, s, p, c, f, Region::Interior));
                r.push(finest(study, o, s, p, c, f, Region::Boundary));
            }
            r
        })
        .collect();
    let h: Vec<&str> = header.iter().map(String::as_str).collect();
    markdown::table(&h, &rows)
}

/// An `ε` window: the contiguous range of swept values around the best one where both order-2
/// errors stay within a factor 2 of their best and no row fails.
#[derive(Clone, Debug, PartialEq)]
pub struct EpsWindow {
    /// `h_mls/h`.
    pub support: f64,
    /// Precision.
    pub precision: Precision,
    /// Solver.
    pub solver: &'static str,
    /// The best `ε` (smallest combined error).
    pub best: f64,
    /// Lowest and highest good `ε`, and whether each is the sweep's edge.
    pub range: Option<(f64, f64, bool, bool)>,
    /// `mls2_grad` and `mls2_lap` RMS errors at the best `ε`.
    pub best_err: (f64, f64),
    /// Failed rows at the smallest and largest `ε`.
    pub failures_edges: (usize, usize),
}

/// The `ε` windows of the sweep (region `all`).
pub fn eps_windows(study: &Study) -> Vec<EpsWindow> {
    let mut out = Vec::new();
    let Some(es) = &study.config.eps_sweep else {
        return out;
    };
    let eps = study.config.epsilons();
    for &s in &es.supports {
        for &p in &es.precisions {
            for solver in es.solvers.iter().map(|k| k.name()) {
                let get = |o: Operator, e: f64| -> Option<&EpsRow> {
                    study.eps_sweep.iter().find(|r| {
                        r.operator == o
                            && r.h_mls_over_h == s
                            && r.precision == p
                            && r.solver == solver
                            && r.epsilon == e
                            && r.region == Region::All
                    })
                };
                let vals: Vec<(f64, f64, usize)> = eps
                    .iter()
                    .map(|&e| {
                        let g = get(Operator::Mls2Grad, e);
                        let l = get(Operator::Mls2Lap, e);
                        (
                            g.map_or(f64::NAN, |r| r.err_l2),
                            l.map_or(f64::NAN, |r| r.err_l2),
                            g.map_or(0, |r| r.failures),
                        )
                    })
                    .collect();
                let finite = |x: f64| if x.is_finite() { x } else { f64::INFINITY };
                let bg = vals
                    .iter()
                    .filter(|v| v.2 == 0)
                    .map(|v| finite(v.0))
                    .fold(f64::INFINITY, f64::min);
                let bl = vals
                    .iter()
                    .filter(|v| v.2 == 0)
                    .map(|v| finite(v.1))
                    .fold(f64::INFINITY, f64::min);
                let good: Vec<bool> = vals
                    .iter()
                    .map(|v| v.2 == 0 && v.0 <= 2.0 * bg && v.1 <= 2.0 * bl)
                    .collect();
                let score = |v: &(f64, f64, usize)| finite(v.0) / bg + finite(v.1) / bl;
                let (kbest, _) = vals
                    .iter()
                    .enumerate()
                    .map(|(k, v)| (k, if v.2 == 0 { score(v) } else { f64::INFINITY }))
                    .fold((0, f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a });
                let range = good.get(kbest).copied().unwrap_or(false).then(|| {
                    let mut lo = kbest;
                    while lo > 0 && good[lo - 1] {
                        lo -= 1;
                    }
                    let mut hi = kbest;
                    while hi + 1 < good.len() && good[hi + 1] {
                        hi += 1;
                    }
                    (eps[lo], eps[hi], lo == 0, hi + 1 == good.len())
                });
                out.push(EpsWindow {
                    support: s,
                    precision: p,
                    solver,
                    best: eps.get(kbest).copied().unwrap_or(f64::NAN),
                    range,
                    best_err: vals.get(kbest).map_or((f64::NAN, f64::NAN), |v| (v.0, v.1)),
                    failures_edges: (
                        vals.first().map_or(0, |v| v.2),
                        vals.last().map_or(0, |v| v.2),
                    ),
                });
            }
        }
    }
    out
}

/// The whole `summary.md`.
pub fn summary_markdown(study: &Study) -> String {
    let c = &study.config;
    let (f, p, s) = (main_field(study), main_precision(study), main_solver(study));
    let mut md = String::new();
    let levels = if c.user_cloud.is_some() {
        "one (user cloud)".to_string()
    } else {
        format!("{:?} points per side", c.levels)
    };
    md.push_str(&format!(
        "# Convergence study ({}D)\n\n\
         - Levels: {levels}; clouds: {}; `h/Δp = {}`, `h_mls/h = {}`, SPH support `2h`; kernel \
         Wendland C2; seed {}.\n\
         - Interior: farther than `2h` from the domain edge; boundary: the rest.\n\
         - Errors: RMS (`err_l2`) and max (`err_linf`) over a region of `|∇u_h − ∇u|` or \
         `|∇²u_h − ∇²u|`; rates: least-squares slope of log error against log h.\n\
         - Run: {:.1} s on {} thread(s).\n\n",
        c.dim,
        if let Some(u) = &c.user_cloud {
            u.name.clone()
        } else {
            c.clouds
                .iter()
                .map(|k| k.name())
                .collect::<Vec<_>>()
                .join(", ")
        },
        c.h_over_dp,
        c.h_mls_over_h,
        c.seed,
        study.seconds,
        study.threads,
    ));
    md.push_str(&format!(
        "## Rates: {}, {}, {} (RMS error)\n\n",
        f.name(),
        p.name(),
        s
    ));
    md.push_str(&rate_table(study));
    md.push_str("\nTheory with `h/Δp` fixed on disordered points: ");
    for o in Operator::ALL {
        let (r, why) = o.expected_rate();
        md.push_str(&format!(
            "`{}` {} ({why}); ",
            o.name(),
            r.map_or("no convergence".into(), |x| format!("rate {x:.0}"))
        ));
    }
    md.push_str("\n\n");

    // Rates per field, first cloud.
    let cl = clouds(study);
    if let Some(c0) = cl.first() {
        md.push_str(&format!(
            "## Rates and finest RMS errors per field: {c0}, {}, {s}\n\n",
            p.name()
        ));
        let mut header = vec!["operator".to_string()];
        for fl in &c.fields {
            header.push(format!("{} int.", fl.name()));
            header.push(format!("{} bnd.", fl.name()));
        }
        let rows: Vec<Vec<String>> = Operator::ALL
            .iter()
            .filter(|&&o| has_op(study, o))
            .map(|&o| {
                let mut r = vec![o.name().to_string()];
                for &fl in &c.fields {
                    for reg in [Region::Interior, Region::Boundary] {
                        r.push(
                            study
                                .rate(o, solver_of(study, o, s), p, c0, fl, reg)
                                .map_or("—".into(), |x| {
                                    format!("{} ({})", sig_rate(x.rate_l2), sig(x.err_l2_finest, 2))
                                }),
                        );
                    }
                }
                r
            })
            .collect();
        let h: Vec<&str> = header.iter().map(String::as_str).collect();
        md.push_str(&markdown::table(&h, &rows));
        md.push_str(
            "\nA rate next to an error at round-off level (poly2 with order 2) means nothing: \
             the error is round-off and grows as h shrinks.\n\n",
        );

        // Precision and solver.
        md.push_str(&format!(
            "## Precision and solver: rates for {} on {c0}\n\n",
            f.name()
        ));
        let mut header = vec!["operator".to_string()];
        let mut combos = Vec::new();
        for &pr in &c.precisions {
            for sv in &c.solvers {
                combos.push((pr, sv.name()));
                header.push(format!("{} {} int.", pr.name(), sv.name()));
                header.push(format!("{} {} bnd.", pr.name(), sv.name()));
            }
        }
        let rows: Vec<Vec<String>> = Operator::ALL
            .iter()
            .filter(|&&o| has_op(study, o) && o.order() > 0)
            .map(|&o| {
                let mut r = vec![o.name().to_string()];
                for &(pr, sv) in &combos {
                    r.push(rate_cell(study, o, sv, pr, c0, f, Region::Interior));
                    r.push(rate_cell(study, o, sv, pr, c0, f, Region::Boundary));
                }
                r
            })
            .collect();
        let h: Vec<&str> = header.iter().map(String::as_str).collect();
        md.push_str(&markdown::table(&h, &rows));
        let h_min = study
            .errors
            .iter()
            .map(|e| e.h)
            .fold(f64::INFINITY, f64::min);
        if c.precisions.contains(&Precision::F32) && h_min.is_finite() {
            md.push_str(&format!(
                "\nIn f32, round-off in `u_j − u_i` puts a floor of about `ε_M |u| / h²` = {} \
                 (at the finest h = {}, |u| ~ 1) under the order-2 Laplacian and `ε_M |u| / h` = \
                 {} under the gradients, which flattens their f32 rates once the truncation \
                 error reaches it.\n",
                sig(f32::EPSILON as f64 / (h_min * h_min), 2),
                sig(h_min, 2),
                sig(f32::EPSILON as f64 / h_min, 2),
            ));
        }
        md.push('\n');

        // Solver cost at the finest level.
        md.push_str(&format!(
            "## Stencil cost and accuracy at the finest level ({c0}, {})\n\n\
             `stencil_ns_per_point`: wall time to build the stencils of the whole cloud divided \
             by its number of points ({} thread(s); best of {} build(s)). For `mls1_lap` it \
             includes the corrected kernel gradients; for SPH, the kernel gradients.\n\n",
            f.name(),
            study.threads,
            c.timing_repeats.max(1)
        ));
        let finest_h = study
            .errors
            .iter()
            .filter(|e| &e.cloud == c0)
            .map(|e| e.h)
            .fold(f64::INFINITY, f64::min);
        let mut rows = Vec::new();
        for &o in Operator::ALL.iter().filter(|&&o| has_op(study, o)) {
            for &pr in &c.precisions {
                let solvers: Vec<&'static str> = if o.order() == 0 {
                    vec![Study::SPH_SOLVER]
                } else {
                    c.solvers.iter().map(|k| k.name()).collect()
                };
                for sv in solvers {
                    let get = |reg| {
                        study.errors.iter().find(|e| {
                            e.operator == o
                                && e.precision == pr
                                && e.solver == sv
                                && &e.cloud == c0
                                && e.field == f
                                && e.region == reg
                                && e.h == finest_h
                        })
                    };
                    if let (Some(i), Some(b)) = (get(Region::Interior), get(Region::Boundary)) {
                        rows.push(vec![
                            o.name().to_string(),
                            pr.name().to_string(),
                            sv.to_string(),
                            (i.n_points + b.n_points + i.failures + b.failures).to_string(),
                            sig(i.neighbors_mean, 3),
                            format!("{:.0}", i.stencil_ns_per_point),
                            sig(i.err_l2, 3),
                            sig(b.err_l2, 3),
                            (i.failures + b.failures).to_string(),
                        ]);
                    }
                }
            }
        }
        md.push_str(&markdown::table(
            &[
                "operator",
                "precision",
                "solver",
                "points",
                "neighbours (int.)",
                "stencil ns/point",
                "err int.",
                "err bnd.",
                "failed rows",
            ],
            &rows,
        ));
        md.push('\n');
    }

    let failures: usize = study.errors.iter().map(|e| e.failures).sum();
    if failures > 0 {
        md.push_str(&format!(
            "**Failed stencil rows** (LDLᵀ pivot below ε; left out of the errors): {failures} \
             row-evaluations in all, see the `n_points` column of `errors.csv`.\n\n"
        ));
        let mut rows = Vec::new();
        for e in study
            .errors
            .iter()
            .filter(|e| e.failures > 0 && e.field == f)
        {
            rows.push(vec![
                e.operator.name().to_string(),
                e.solver.to_string(),
                e.precision.name().to_string(),
                e.cloud.clone(),
                e.level.to_string(),
                e.region.name().to_string(),
                e.failures.to_string(),
            ]);
        }
        md.push_str(&markdown::table(
            &[
                "operator",
                "solver",
                "precision",
                "cloud",
                "n",
                "region",
                "failed rows",
            ],
            &rows,
        ));
        md.push('\n');
    }

    // ε sweep.
    if let Some(es) = &c.eps_sweep {
        let (lo, hi) = paper_window::<f32>(super::quadratic_len(c.dim));
        md.push_str(&format!(
            "## ε sweep (order 2, {} on a jittered {}-per-side cloud)\n\n\
             The paper's single-precision window `d_M ε_M/2 ≤ ε ≤ 2 d_M ε_M` is \
             [{}, {}] for `d_M = {}`. A good ε keeps both `mls2_grad` and `mls2_lap` RMS \
             errors (all points) within a factor 2 of their best over the sweep with no failed \
             row; the window is the contiguous run of good values around the best one \
             (`≤`/`≥`: it reaches the end of the sweep, {}–{}).\n\n",
            f.name(),
            es.n,
            sig(lo as f64, 3),
            sig(hi as f64, 3),
            super::quadratic_len(c.dim),
            sig(10f64.powf(es.log10_range.0), 1),
            sig(10f64.powf(es.log10_range.1), 1),
        ));
        let rows: Vec<Vec<String>> = eps_windows(study)
            .iter()
            .map(|w| {
                vec![
                    format!("{}", w.support),
                    w.precision.name().to_string(),
                    w.solver.to_string(),
                    w.range.map_or("none".into(), |(a, b, ea, eb)| {
                        format!(
                            "{}{} … {}{}",
                            if ea { "≤ " } else { "" },
                            sig(a, 2),
                            if eb { "≥ " } else { "" },
                            sig(b, 2)
                        )
                    }),
                    sig(w.best, 2),
                    sig(w.best_err.0, 3),
                    sig(w.best_err.1, 3),
                    w.failures_edges.0.to_string(),
                    w.failures_edges.1.to_string(),
                ]
            })
            .collect();
        md.push_str(&markdown::table(
            &[
                "h_mls/h",
                "precision",
                "solver",
                "good ε window",
                "best ε",
                "mls2_grad err",
                "mls2_lap err",
                "failed rows at smallest ε",
                "at largest ε",
            ],
            &rows,
        ));
        md.push('\n');
    }

    if !study.spectra.is_empty() {
        md.push_str(
            "Eigenvalues of the order-2 matrices `M_i` of that cloud (offsets scaled by `h_mls`, \
             f64), which `ε` is compared with: Jacobi drops eigenvalues below `ε`, LDLᵀ fails on \
             a pivot below `ε` (pivots are bounded below by `λ_min`).\n\n",
        );
        let rows: Vec<Vec<String>> = study
            .spectra
            .iter()
            .map(|r| {
                vec![
                    format!("{}", r.h_mls_over_h),
                    r.region.name().to_string(),
                    sig(r.lambda_min_min, 2),
                    sig(r.lambda_min_p5, 2),
                    sig(r.lambda_min_median, 2),
                    sig(r.lambda_max_median, 2),
                ]
            })
            .collect();
        md.push_str(&markdown::table(
            &[
                "h_mls/h",
                "region",
                "min λ_min",
                "5 % λ_min",
                "median λ_min",
                "median λ_max",
            ],
            &rows,
        ));
        md.push('\n');
    }

    // Support sweep.
    if let Some(ss) = &c.support_sweep {
        md.push_str(&format!(
            "## MLS support sweep ({} on a jittered {}-per-side cloud, f64, all points)\n\n\
             Neighbours: mean count inside the MLS support `2 h_mls` (centre excluded). SPH \
             always uses `2h`.\n\n",
            f.name(),
            ss.n
        ));
        let mut rows = Vec::new();
        let get = |o: Operator, sv: &str, ratio: f64| {
            study.support_sweep.iter().find(|r| {
                r.operator == o
                    && r.solver == sv
                    && r.h_mls_over_h == ratio
                    && r.region == Region::All
            })
        };
        for o in [Operator::SphGrad, Operator::SphLap] {
            if let Some(r) = get(o, Study::SPH_SOLVER, 1.0) {
                rows.push(vec![
                    o.name().to_string(),
                    "none".to_string(),
                    "1 (2h)".to_string(),
                    sig(r.neighbors_mean, 3),
                    sig(r.err_l2, 3),
                    sig(r.err_linf, 3),
                    r.failures.to_string(),
                ]);
            }
        }
        for o in [
            Operator::Mls1Grad,
            Operator::Mls2Grad,
            Operator::Mls1Lap,
            Operator::Mls2Lap,
        ] {
            for sv in ss.solvers.iter().map(|k| k.name()) {
                for &ratio in &ss.ratios {
                    if let Some(r) = get(o, sv, ratio) {
                        rows.push(vec![
                            o.name().to_string(),
                            sv.to_string(),
                            format!("{ratio}"),
                            sig(r.neighbors_mean, 3),
                            sig(r.err_l2, 3),
                            sig(r.err_linf, 3),
                            r.failures.to_string(),
                        ]);
                    }
                }
            }
        }
        md.push_str(&markdown::table(
            &[
                "operator",
                "solver",
                "h_mls/h",
                "neighbours",
                "err_l2",
                "err_linf",
                "failed rows",
            ],
            &rows,
        ));
        md.push('\n');
    }

    md.push_str(
        "## Files\n\n\
         - `errors.csv`: one row per operator, solver, precision, cloud, field, region and level.\n\
         - `rates.csv`: the fitted rates.\n\
         - `eps_sweep.csv`, `support_sweep.csv`: the sweeps.\n\
         - `errors_grad_*`, `errors_lap_*` (PNG, SVG): error against h, interior (solid) and \
         boundary (dashed), reference slopes in grey; `errors_precision_*`: f32/f64 × \
         LDLᵀ/Jacobi; `eps_sweep_*`: error against ε with the paper's window shaded; \
         `support_sweep`: error against h_mls/h.\n",
    );
    md
}

/// Every plot of the study, with its file stem.
fn all_plots(study: &Study) -> Vec<(String, LinePlot)> {
    let c = &study.config;
    let mut out = Vec::new();
    let (p, s) = (main_precision(study), main_solver(study));
    let cl = clouds(study);
    let families: [(&str, [Operator; 3]); 2] = [
        (
            "grad",
            [Operator::SphGrad, Operator::Mls1Grad, Operator::Mls2Grad],
        ),
        (
            "lap",
            [Operator::SphLap, Operator::Mls1Lap, Operator::Mls2Lap],
        ),
    ];
    let level_count = study
        .errors
        .iter()
        .map(|e| e.h.to_bits())
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    if level_count >= 2 {
        for cloud in &cl {
            for &f in &c.fields {
                for (fam, ops) in &families {
                    let mut plot = LinePlot::new(
                        format!(
                            "{} error, {} field, {cloud} cloud, {}, {s}",
                            if *fam == "grad" {
                                "gradient"
                            } else {
                                "Laplacian"
                            },
                            f.name(),
                            p.name()
                        ),
                        "h",
                        "RMS error",
                    )
                    .log_log();
                    plot.legend = Legend::LowerRight;
                    let mut hs = (f64::INFINITY, 0.0f64);
                    let mut anchor = f64::INFINITY;
                    for (k, &o) in ops.iter().enumerate() {
                        if !has_op(study, o) {
                            continue;
                        }
                        for (reg, dashed) in [(Region::Interior, false), (Region::Boundary, true)] {
                            let rows = study.errors_of(o, solver_of(study, o, s), p, cloud, f, reg);
                            let pts: Vec<(f64, f64)> =
                                rows.iter().map(|r| (r.h, r.err_l2)).collect();
                            for &(h, e) in &pts {
                                hs = (hs.0.min(h), hs.1.max(h));
                                if h == rows[0].h && e.is_finite() && e > 0.0 {
                                    anchor = anchor.min(e);
                                }
                            }
                            let label = format!("{} {}", o.name(), reg.name());
                            let ser = if dashed {
                                Series::dashed(label, pts)
                            } else {
                                Series::markers(label, pts)
                            };
                            plot.series.push(ser.with_color(k));
                        }
                    }
                    if anchor.is_finite() && hs.0 < hs.1 {
                        let y0 = anchor * 0.5;
                        for slope in [1.0, 2.0] {
                            let mut r = Series::reference_slope(
                                format!("slope {slope:.0}"),
                                hs,
                                (hs.1, y0),
                                slope,
                            );
                            if slope == 2.0 {
                                r.color = Some(9);
                            }
                            plot.series.push(r);
                        }
                    }
                    out.push((format!("errors_{fam}_{cloud}_{}", f.name()), plot));
                }
            }
            // Precision × solver, order 2.
            let f = main_field(study);
            let mut plot = LinePlot::new(
                format!(
                    "order 2, {} field, {cloud} cloud, interior: precision and solver",
                    f.name()
                ),
                "h",
                "RMS error",
            )
            .log_log();
            plot.legend = Legend::LowerRight;
            let mut k = 0;
            for o in [Operator::Mls2Grad, Operator::Mls2Lap] {
                for &pr in &c.precisions {
                    for sv in &c.solvers {
                        let rows = study.errors_of(o, sv.name(), pr, cloud, f, Region::Interior);
                        let pts = rows.iter().map(|r| (r.h, r.err_l2)).collect();
                        let label = format!("{} {} {}", o.name(), pr.name(), sv.name());
                        let ser = if sv.name() == "ldlt" {
                            Series::markers(label, pts)
                        } else {
                            Series::dashed(label, pts)
                        };
                        plot.series.push(ser.with_color(k));
                        k += 1;
                    }
                }
            }
            out.push((format!("errors_precision_{cloud}"), plot));
        }
    }

    if let Some(es) = &c.eps_sweep {
        let (lo, hi) = paper_window::<f32>(super::quadratic_len(c.dim));
        for &sup in &es.supports {
            let mut plot = LinePlot::new(
                format!("order 2, ε sweep, h_mls/h = {sup}, all points"),
                "ε",
                "RMS error",
            )
            .log_log();
            plot.legend = Legend::UpperLeft;
            plot.bands.push(Band {
                x0: lo as f64,
                x1: hi as f64,
                label: "paper's f32 window".into(),
            });
            let mut k = 0;
            for o in [Operator::Mls2Grad, Operator::Mls2Lap] {
                for &pr in &es.precisions {
                    for sv in &es.solvers {
                        let pts = study
                            .eps_sweep
                            .iter()
                            .filter(|r| {
                                r.operator == o
                                    && r.precision == pr
                                    && r.solver == sv.name()
                                    && r.h_mls_over_h == sup
                                    && r.region == Region::All
                            })
                            .map(|r| (r.epsilon, r.err_l2))
                            .collect();
                        let mut label = format!("{} {} {}", o.name(), pr.name(), sv.name());
                        if sv.name() == "ldlt" {
                            label.push_str(" (failed rows left out)");
                        }
                        let ser = if pr == Precision::F32 {
                            Series::markers(label, pts)
                        } else {
                            Series::dashed(label, pts)
                        };
                        plot.series.push(ser.with_color(k));
                        k += 1;
                    }
                }
            }
            let tag = format!("{sup}").replace('.', "p");
            out.push((format!("eps_sweep_hmls{tag}"), plot));
            // LDLᵀ failures against ε.
            let mut fp = LinePlot::new(
                format!("order 2, LDLᵀ rows failed (pivot < ε), h_mls/h = {sup}"),
                "ε",
                "failed rows (of all points)",
            );
            fp.log_x = true;
            fp.bands.push(Band {
                x0: lo as f64,
                x1: hi as f64,
                label: "paper's f32 window".into(),
            });
            for (k, &pr) in es.precisions.iter().enumerate() {
                let pts: Vec<(f64, f64)> = study
                    .eps_sweep
                    .iter()
                    .filter(|r| {
                        r.operator == Operator::Mls2Grad
                            && r.precision == pr
                            && r.solver == "ldlt"
                            && r.h_mls_over_h == sup
                            && r.region == Region::All
                    })
                    .map(|r| (r.epsilon, r.failures as f64))
                    .collect();
                if !pts.is_empty() {
                    fp.series
                        .push(Series::markers(format!("ldlt {}", pr.name()), pts).with_color(k));
                }
            }
            if !fp.series.is_empty() {
                out.push((format!("eps_failures_hmls{tag}"), fp));
            }
        }
    }

    if let Some(ss) = &c.support_sweep {
        let mut plot = LinePlot::new(
            "MLS support sweep (f64, all points); SPH at 2h dashed",
            "h_mls / h",
            "RMS error",
        );
        plot.log_y = true;
        plot.legend = Legend::UpperRight;
        let (x0, x1) = ss
            .ratios
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &r| {
                (a.0.min(r), a.1.max(r))
            });
        let mut k = 0;
        for o in [Operator::SphGrad, Operator::SphLap] {
            if let Some(r) = study
                .support_sweep
                .iter()
                .find(|r| r.operator == o && r.region == Region::All)
            {
                plot.series.push(
                    Series::dashed(
                        format!("{} ({:.0} neighbours)", o.name(), r.neighbors_mean),
                        vec![(x0, r.err_l2), (x1, r.err_l2)],
                    )
                    .with_color(k),
                );
            }
            k += 1;
        }
        for o in [
            Operator::Mls1Grad,
            Operator::Mls2Grad,
            Operator::Mls1Lap,
            Operator::Mls2Lap,
        ] {
            for sv in &ss.solvers {
                let pts = ss
                    .ratios
                    .iter()
                    .filter_map(|&ratio| {
                        study
                            .support_sweep
                            .iter()
                            .find(|r| {
                                r.operator == o
                                    && r.solver == sv.name()
                                    && r.h_mls_over_h == ratio
                                    && r.region == Region::All
                            })
                            .map(|r| (ratio, r.err_l2))
                    })
                    .collect();
                let label = format!("{} {}", o.name(), sv.name());
                let ser = if sv.name() == "ldlt" {
                    Series::markers(label, pts)
                } else {
                    Series::dashed(label, pts)
                };
                plot.series.push(ser.with_color(k));
            }
            k += 1;
        }
        out.push(("support_sweep".to_string(), plot));
    }
    out
}
