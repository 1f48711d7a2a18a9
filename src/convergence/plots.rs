//! The study's plots: error against `h` per operator family, precision and solver, the `ε`
//! sweep with the paper's window, LDLᵀ failures against `ε`, and the support sweep.

use super::output::{
    clouds, has_op, main_field, main_precision, main_solver, solver_of, sweep_clouds,
};
use super::{EpsSweep, Operator, Precision, Region, Study, SupportSweep, quadratic_len};
use crate::cloud::Field;
use crate::report::plot::{Band, Legend, LinePlot, Series};
use crate::solve::paper_window;

/// The operator families of the error plots: gradients, Laplacians.
const FAMILIES: [(&str, [Operator; 3]); 2] = [
    (
        "grad",
        [Operator::SphGrad, Operator::Mls1Grad, Operator::Mls2Grad],
    ),
    (
        "lap",
        [Operator::SphLap, Operator::Mls1Lap, Operator::Mls2Lap],
    ),
];

/// Every plot of the study, with its file stem.
pub(super) fn all_plots(study: &Study) -> Vec<(String, LinePlot)> {
    let c = &study.config;
    let mut out = Vec::new();
    let level_count = study
        .errors
        .iter()
        .map(|e| e.h.to_bits())
        .collect::<std::collections::BTreeSet<_>>()
        .len();
    if level_count >= 2 {
        for cloud in &clouds(study) {
            for &f in &c.fields {
                for (fam, ops) in &FAMILIES {
                    let plot = error_plot(study, cloud, f, fam, ops);
                    out.push((format!("errors_{fam}_{cloud}_{}", f.name()), plot));
                }
            }
            out.push((
                format!("errors_precision_{cloud}"),
                precision_plot(study, cloud),
            ));
        }
    }
    if let Some(es) = &c.eps_sweep {
        for &sup in &es.supports {
            let tag = format!("{sup}").replace('.', "p");
            out.push((format!("eps_sweep_hmls{tag}"), eps_plot(study, es, sup)));
            let fp = eps_failures_plot(study, es, sup);
            if !fp.series.is_empty() {
                out.push((format!("eps_failures_hmls{tag}"), fp));
            }
        }
    }
    if let Some(ss) = &c.support_sweep {
        // One plot per cloud, in the order the sweep ran them: `support_sweep` for the first.
        for (k, cloud) in sweep_clouds(study).iter().enumerate() {
            let name = if k == 0 {
                "support_sweep".to_string()
            } else {
                format!("support_sweep_{cloud}")
            };
            out.push((name, support_plot(study, ss, cloud)));
        }
    }
    if let Some(p) = super::poisson::poisson_plot(study) {
        out.push(("poisson".to_string(), p));
    }
    out
}

/// RMS error against `h` of one operator family (`fam`: `grad` or `lap`) for one cloud and
/// field, interior and boundary, with reference slopes 1 and 2.
fn error_plot(study: &Study, cloud: &str, f: Field, fam: &str, ops: &[Operator; 3]) -> LinePlot {
    let (p, s) = (main_precision(study), main_solver(study));
    let mut plot = LinePlot::new(
        format!(
            "{} error, {} field, {cloud} cloud, {}, {s}",
            if fam == "grad" {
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
            let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.h, r.err_l2)).collect();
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
            let mut r = Series::reference_slope(format!("slope {slope:.0}"), hs, (hs.1, y0), slope);
            if slope == 2.0 {
                r.color = Some(9);
            }
            plot.series.push(r);
        }
    }
    plot
}

/// Order 2, interior: RMS error against `h` for every precision and solver, on one cloud.
fn precision_plot(study: &Study, cloud: &str) -> LinePlot {
    let c = &study.config;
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
    plot
}

/// Order 2, all points: RMS error against `ε` at the MLS support `sup · h`, with the paper's
/// window shaded.
fn eps_plot(study: &Study, es: &EpsSweep, sup: f64) -> LinePlot {
    let (lo, hi) = paper_window::<f32>(quadratic_len(study.config.dim));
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
    plot
}

/// LDLᵀ rows failed (pivot below `ε`) against `ε` at the MLS support `sup · h`; no series when
/// LDLᵀ was not swept.
fn eps_failures_plot(study: &Study, es: &EpsSweep, sup: f64) -> LinePlot {
    let (lo, hi) = paper_window::<f32>(quadratic_len(study.config.dim));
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
    fp
}

/// RMS error against `h_mls/h` of every MLS operator and solver on `cloud` (f64, all points),
/// with SPH at its own support as dashed lines.
fn support_plot(study: &Study, ss: &SupportSweep, cloud: &str) -> LinePlot {
    let mut plot = LinePlot::new(
        format!(
            "MLS support sweep ({cloud}, f64, all points); SPH at {}h dashed",
            study.config.kernel.support()
        ),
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
            .find(|r| r.cloud == cloud && r.operator == o && r.region == Region::All)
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
                            r.cloud == cloud
                                && r.operator == o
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
    plot
}
