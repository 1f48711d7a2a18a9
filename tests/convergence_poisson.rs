//! `convergence --poisson`: the Poisson sub-study writes `poisson.csv`, its plot and a section
//! of `summary.md` with the fitted rate, which meets theory's floor (≥ 0.9; see
//! `tests/poisson.rs` for the measured values).

use mlsph::convergence::{self, Config, POISSON_HEADER, PoissonStudy};
use mlsph::report::csv;

#[test]
fn poisson_substudy_writes_csv_plot_and_summary() {
    let mut cfg = Config::quick(2);
    cfg.levels = Vec::new();
    cfg.eps_sweep = None;
    cfg.support_sweep = None;
    cfg.poisson = Some(PoissonStudy {
        levels: vec![16, 32, 64],
        ..PoissonStudy::new(2, true)
    });
    cfg.validate().unwrap();
    let study = convergence::run(&cfg, &|_| {}).unwrap();
    assert_eq!(study.poisson.len(), 3);
    let (ri, rb, _, _, k) = convergence::poisson_rates(&study.poisson);
    assert_eq!(k, 3);
    assert!(ri >= 0.9 && rb >= 0.9, "rates {ri} {rb}");

    let dir = std::env::temp_dir().join(format!("mlsph_poisson_{}", std::process::id()));
    let w = convergence::write_outputs(&study, &dir, true).unwrap();
    assert!(w.warnings.is_empty(), "{:?}", w.warnings);
    let t = csv::read(&dir.join("poisson.csv")).unwrap();
    assert_eq!(t.header, POISSON_HEADER.map(String::from).to_vec());
    assert_eq!(t.rows.len(), 3);
    assert!(dir.join("poisson.png").exists() && dir.join("poisson.svg").exists());
    let md = std::fs::read_to_string(dir.join("summary.md")).unwrap();
    assert!(md.contains("## Poisson solve"), "{md}");
    assert!(
        md.contains(&format!("RMS interior **{ri:.2}**")),
        "the summary shows the fitted rate: {md}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn poisson_levels_are_checked() {
    let mut cfg = Config::quick(2);
    cfg.poisson = Some(PoissonStudy {
        levels: vec![1],
        ..PoissonStudy::new(2, true)
    });
    let e = cfg.validate().unwrap_err();
    assert!(e.contains("at least 2 cells"), "{e}");
}
