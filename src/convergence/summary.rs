//! `summary.md`: one function per section, in the order of the file.

use super::output::{
    clouds, has_op, main_field, main_precision, main_solver, sig_rate, solver_of, sweep_clouds,
};
use super::tables::rate_cell;
use super::{Operator, Precision, Region, Study, eps_windows, quadratic_len, rate_table};
use crate::report::{markdown, sig};
use crate::solve::paper_window;

/// The whole `summary.md`.
pub fn summary_markdown(study: &Study) -> String {
    let mut md = header(study);
    if !study.errors.is_empty() {
        md.push_str(&main_rates(study));
    }
    if let Some(c0) = clouds(study).first() {
        md.push_str(&rates_per_field(study, c0));
        md.push_str(&precision_and_solver(study, c0));
        md.push_str(&stencil_cost(study, c0));
    }
    md.push_str(&failed_rows(study));
    md.push_str(&eps_sweep(study));
    md.push_str(&spectra(study));
    md.push_str(&support_sweep(study));
    md.push_str(&super::poisson::poisson_summary(study));
    md.push_str(&files(study));
    md
}

/// The kernel's support radius in units of its smoothing length, as the summary prints it
/// (`2` for a support `2h`).
fn support(study: &Study) -> f64 {
    study.config.kernel.support()
}

/// The title and what was run.
fn header(study: &Study) -> String {
    let c = &study.config;
    let mut md = String::new();
    let sup = support(study);
    let levels = if c.user_cloud.is_some() {
        "one (user cloud)".to_string()
    } else {
        format!("{:?} points per side", c.levels)
    };
    md.push_str(&format!(
        "# Convergence study ({}D)\n\n\
         - Levels: {levels}; clouds: {}; `h/Δp = {}`, `h_mls/h = {}`, SPH support `{sup}h`; \
         kernel {}; seed {}.\n\
         - Interior: farther than `{sup}h` from the domain edge; boundary: the rest.\n\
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
        c.kernel.title(),
        c.seed,
        study.seconds,
        study.threads,
    ));
    let user = user_cloud_line(study);
    if !user.is_empty() {
        md.pop(); // the line joins the list above
        md.push_str(&user);
    }
    md
}

/// How the user cloud was moved into the unit box and its spacing (empty without one).
fn user_cloud_line(study: &Study) -> String {
    let c = &study.config;
    let Some(u) = &c.user_cloud else {
        return String::new();
    };
    let Ok(g) = u.geometry(c.dim) else {
        return String::new();
    };
    let offset: Vec<String> = g.map.offset.iter().map(|&o| sig(o, 6)).collect();
    format!(
        "- User cloud `{}` ({} points), moved and scaled into the unit box, where the analytic \
         fields are defined: `x' = (x − o) · s` with `o = ({})` and `s = {}` (one factor, the \
         aspect ratio kept); its spacing `Δp` (the median nearest-neighbour distance) is {} \
         there, so `h = {}`.\n\n",
        u.name,
        g.points.len(),
        offset.join(", "),
        sig(g.map.scale(), 6),
        sig(g.spacing, 4),
        sig(g.spacing * c.h_over_dp, 4),
    )
}

/// The main rate table with the theory.
fn main_rates(study: &Study) -> String {
    let (f, p, s) = (main_field(study), main_precision(study), main_solver(study));
    let mut md = String::new();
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
    md
}

/// Rates and finest errors per field on the first cloud `c0`.
fn rates_per_field(study: &Study, c0: &str) -> String {
    let c = &study.config;
    let (p, s) = (main_precision(study), main_solver(study));
    let mut md = String::new();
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
    md
}

/// Rates per precision and solver on the first cloud `c0`.
fn precision_and_solver(study: &Study, c0: &str) -> String {
    let c = &study.config;
    let f = main_field(study);
    let mut md = String::new();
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
    md
}

/// Stencil cost and accuracy at the finest level of the first cloud `c0`.
fn stencil_cost(study: &Study, c0: &str) -> String {
    let c = &study.config;
    let f = main_field(study);
    let mut md = String::new();
    md.push_str(&format!(
        "## Stencil cost and accuracy at the finest level ({c0}, {})\n\n\
         `stencil_ns_per_point`: wall time to build the stencils of the whole cloud divided \
         by its number of points ({} thread(s); best of {} build(s) into one output buffer, \
         so that with more than one build the first-touch page faults of a fresh allocation \
         are not counted, as in a time-stepping code that rebuilds its stencils in place). \
         For `mls1_lap` it includes the corrected kernel gradients; for SPH, the kernel \
         gradients.\n\n",
        f.name(),
        study.threads,
        c.timing_repeats.max(1)
    ));
    let finest_h = study
        .errors
        .iter()
        .filter(|e| e.cloud == c0)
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
                            && e.cloud == c0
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
    md
}

/// The failed stencil rows of the error table (empty when none failed).
fn failed_rows(study: &Study) -> String {
    let f = main_field(study);
    let mut md = String::new();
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
    md
}

/// The `ε` sweep's windows (empty without an `ε` sweep).
fn eps_sweep(study: &Study) -> String {
    let c = &study.config;
    let f = main_field(study);
    let mut md = String::new();
    if let Some(es) = &c.eps_sweep {
        let (lo, hi) = paper_window::<f32>(quadratic_len(c.dim));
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
            quadratic_len(c.dim),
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
    md
}

/// The spectra of the `ε`-sweep cloud (empty without spectra).
fn spectra(study: &Study) -> String {
    let mut md = String::new();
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
    md
}

/// The support sweep (empty without a support sweep): one row per operator and ratio, with the
/// first of the sweep's solvers (the others are in `support_sweep.csv`), one group of columns
/// per cloud.
fn support_sweep(study: &Study) -> String {
    let sup = support(study);
    let c = &study.config;
    let f = main_field(study);
    let mut md = String::new();
    let Some(ss) = &c.support_sweep else {
        return md;
    };
    // Without MLS solvers, the SPH reference rows only.
    let solver = ss.solvers.first().map(|k| k.name());
    // The clouds in the order the sweep ran them.
    let clouds = sweep_clouds(study);
    if clouds.is_empty() {
        return md;
    }
    let n_points = study
        .support_sweep
        .iter()
        .find(|r| r.region == Region::All)
        .map_or(0, |r| r.n_points);
    md.push_str(&format!(
        "## MLS support sweep ({} on {}, {} points each, f64, all points)\n\n\
         Neighbours: mean count inside the MLS support `{sup} h_mls` on the first cloud \
         (centre excluded); SPH always uses `{sup}h`. Each stencil is built on the neighbour list of its own support \
         and timed as the levels above are (ns per point, {} thread(s)). Solver {} (the \
         others in `support_sweep.csv`); failed rows (pivot below ε) are left out of the \
         errors.\n\n",
        f.name(),
        clouds.join(" and "),
        n_points,
        study.threads,
        solver.unwrap_or("none"),
    ));
    let get = |cloud: &str, o: Operator, sv: &str, ratio: f64| {
        study.support_sweep.iter().find(|r| {
            r.cloud == cloud
                && r.operator == o
                && r.solver == sv
                && r.h_mls_over_h == ratio
                && r.region == Region::All
        })
    };
    let row = |o: Operator, sv: &str, ratio: f64, label: String| -> Option<Vec<String>> {
        let first = get(&clouds[0], o, sv, ratio)?;
        let mut cells = vec![o.name().to_string(), label, sig(first.neighbors_mean, 3)];
        for cl in &clouds {
            match get(cl, o, sv, ratio) {
                Some(r) => cells.extend([
                    sig(r.err_l2, 3),
                    sig(r.err_linf, 3),
                    r.failures.to_string(),
                    format!("{:.0}", r.stencil_ns_per_point),
                ]),
                None => cells.extend(["—".to_string(), "—".into(), "—".into(), "—".into()]),
            }
        }
        Some(cells)
    };
    let mut rows = Vec::new();
    for o in [Operator::SphGrad, Operator::SphLap] {
        rows.extend(row(o, Study::SPH_SOLVER, 1.0, format!("1 ({sup}h)")));
    }
    for o in [
        Operator::Mls1Grad,
        Operator::Mls2Grad,
        Operator::Mls1Lap,
        Operator::Mls2Lap,
    ] {
        for &ratio in &ss.ratios {
            if let Some(sv) = solver {
                rows.extend(row(o, sv, ratio, format!("{ratio}")));
            }
        }
    }
    let mut header = vec![
        "operator".to_string(),
        "h_mls/h".to_string(),
        "neighbours".to_string(),
    ];
    for cl in &clouds {
        header.extend([
            format!("{cl} err_l2"),
            format!("{cl} err_linf"),
            format!("{cl} failed"),
            format!("{cl} ns/point"),
        ]);
    }
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    md.push_str(&markdown::table(&header, &rows));
    md.push('\n');
    md
}

/// The list of the files this study wrote (the plots unless `--no-plots`).
fn files(study: &Study) -> String {
    let c = &study.config;
    let mut md = String::from("## Files\n\n");
    if !c.levels.is_empty() || c.user_cloud.is_some() {
        md.push_str(
            "- `errors.csv`: one row per operator, solver, precision, cloud, field, region and \
             level.\n\
             - `rates.csv`: the fitted rates.\n\
             - `errors_grad_*`, `errors_lap_*` (PNG, SVG): error against h, interior (solid) and \
             boundary (dashed), reference slopes in grey; `errors_precision_*`: f32/f64 × \
             LDLᵀ/Jacobi.\n",
        );
    }
    if c.eps_sweep.is_some() || c.support_sweep.is_some() {
        md.push_str(
            "- `eps_sweep.csv`, `support_sweep.csv`: the sweeps; `eps_sweep_*`: error against ε \
             with the paper's window shaded; `support_sweep` (the first cloud), `support_sweep_*` \
             (the others): error against h_mls/h.\n",
        );
    }
    if c.poisson.is_some() {
        md.push_str(
            "- `poisson.csv` (one row per level) and `poisson` (PNG, SVG): the Poisson solve's \
             error against h_mls.\n",
        );
    }
    md.push_str("- `manifest.json`: the run's id, commit, and every file with its size.\n");
    md
}
