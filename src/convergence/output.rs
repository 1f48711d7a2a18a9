//! The study's files: CSV tables, plots and `summary.md` ([`write_outputs`]), and the choices
//! the tables and plots share (the main solver, precision and field).

use super::plots::all_plots;
use super::{
    EPS_HEADER, ERRORS_HEADER, Operator, POISSON_HEADER, Precision, RATES_HEADER, SUPPORT_HEADER,
    Study, summary_markdown,
};
use crate::cloud::Field;
use crate::report::{csv, write_atomic};
use crate::solve::SolverKind;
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

/// Writes `errors.csv` and `rates.csv` (with the operator study), `eps_sweep.csv`, `support_sweep.csv`, `poisson.csv` (with
/// the Poisson sub-study), `summary.md` and (with `plots`) the PNG/SVG plots into `dir`,
/// creating it if missing. Every file is written atomically.
pub fn write_outputs(study: &Study, dir: &Path, plots: bool) -> io::Result<Written> {
    std::fs::create_dir_all(dir)?;
    let mut w = Written::default();
    let mut put = |name: &str, header: &[&str], rows: Vec<Vec<String>>| -> io::Result<()> {
        let p = dir.join(name);
        csv::write(&p, header, &rows)?;
        w.files.push(p);
        Ok(())
    };
    // The operator study's tables (absent with the Poisson solve alone, which has no levels).
    if !study.config.levels.is_empty() || study.config.user_cloud.is_some() {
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
    }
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
    if study.config.poisson.is_some() {
        put(
            "poisson.csv",
            &POISSON_HEADER,
            study.poisson.iter().map(|r| r.csv()).collect(),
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

/// The clouds of the error table, in order of first appearance.
pub(super) fn clouds(study: &Study) -> Vec<String> {
    distinct(study.errors.iter().map(|e| e.cloud.as_str()))
}

/// The clouds of the support sweep, in the order it ran them.
pub(super) fn sweep_clouds(study: &Study) -> Vec<String> {
    distinct(study.support_sweep.iter().map(|r| r.cloud.as_str()))
}

/// The distinct names, in the order of their first appearance.
fn distinct<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    for n in names {
        if !v.iter().any(|x| x == n) {
            v.push(n.to_string());
        }
    }
    v
}

/// True when the operator was run.
pub(super) fn has_op(study: &Study, o: Operator) -> bool {
    study.config.operators.contains(&o)
}

/// The solver name the rows of `o` carry: [`Study::SPH_SOLVER`] for SPH, else `solver`.
pub(super) fn solver_of(study: &Study, o: Operator, solver: &'static str) -> &'static str {
    let _ = study;
    if o.order() == 0 {
        Study::SPH_SOLVER
    } else {
        solver
    }
}

/// The main solver of the tables: LDLᵀ when it was run, else the first.
pub(super) fn main_solver(study: &Study) -> &'static str {
    if study.config.solvers.contains(&SolverKind::Ldlt) || study.config.solvers.is_empty() {
        "ldlt"
    } else {
        study.config.solvers[0].name()
    }
}

/// The main precision of the tables: f64 when it was run, else the first.
pub(super) fn main_precision(study: &Study) -> Precision {
    if study.config.precisions.contains(&Precision::F64) {
        Precision::F64
    } else {
        study.config.precisions[0]
    }
}

/// The main field of the tables: trig when it was run, else the first.
pub(super) fn main_field(study: &Study) -> Field {
    if study.config.fields.contains(&Field::Trig) {
        Field::Trig
    } else {
        study.config.fields[0]
    }
}

/// A rate with two decimals, or `—` when not finite.
pub(super) fn sig_rate(r: f64) -> String {
    if r.is_finite() {
        format!("{r:.2}")
    } else {
        "—".into()
    }
}
