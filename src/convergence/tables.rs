//! The Markdown tables other modules share: the main rate table (also printed by the binary)
//! and the `ε` windows of the sweep.

use super::output::{clouds, has_op, main_field, main_precision, main_solver, sig_rate, solver_of};
use super::{EpsRow, Operator, Precision, Region, Study};
use crate::cloud::Field;
use crate::report::{markdown, sig};

/// The RMS rate of a combination, or `—`.
pub(super) fn rate_cell(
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

/// The finest-level RMS error of a combination, or `—`.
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
