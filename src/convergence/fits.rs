//! From per-point errors to the tables: error statistics over a region, the rows of
//! `errors.csv`, and the least-squares rates of `rates.csv`.

use super::evaluation::Eval;
use super::{ErrorRow, Level, Operator, Precision, RateRow, Region};
use crate::cloud::Field;

/// Error statistics over a region: `(n, rms, max, failures, mean neighbours)`.
pub(super) fn stats(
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

/// Error rows of a level from its evaluations.
pub(super) fn rows_of<const D: usize>(
    lvl: &Level<'_, D>,
    evals: &[Eval],
    precision: Precision,
    regions: &[Region],
) -> Vec<ErrorRow> {
    let mut counts: Vec<(f64, Vec<usize>)> = Vec::new();
    let mut out = Vec::new();
    for e in evals {
        if !counts.iter().any(|(h, _)| *h == e.h_support) {
            counts.push((e.h_support, lvl.counts(lvl.kernel.support() * e.h_support)));
        }
        let c = &counts.iter().find(|(h, _)| *h == e.h_support).unwrap().1;
        for &region in regions {
            let (n, l2, linf, failures, nbm) = stats(&e.err, &e.ok, &lvl.region, region, c);
            out.push(ErrorRow {
                operator: e.operator,
                kernel: lvl.kernel.report_name(),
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

/// Fits the rates of every combination (operator, kernel, solver, precision, cloud, field,
/// region) in the error table, in the order of first appearance.
pub fn fit_rates(errors: &[ErrorRow]) -> Vec<RateRow> {
    type Key = (
        Operator,
        &'static str,
        &'static str,
        Precision,
        String,
        Field,
        Region,
    );
    let mut keys: Vec<Key> = Vec::new();
    for e in errors {
        let k = (
            e.operator,
            e.kernel,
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
        .map(
            |(operator, kernel, solver, precision, cloud, field, region)| {
                let mut rows: Vec<&ErrorRow> = errors
                    .iter()
                    .filter(|e| {
                        e.operator == operator
                            && e.kernel == kernel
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
                    kernel,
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
            },
        )
        .collect()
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
}
