//! The convergence study on a reduced 2D configuration: the measured rates agree with theory,
//! order 2 is exact for quadratics, and the output files keep their contract.

use mlsph::cloud::{CloudKind, Field};
use mlsph::convergence::{
    self, Config, ERRORS_HEADER, Operator, Precision, RATES_HEADER, Region, Study, UserCloud,
};
use mlsph::kernel::KernelKind;
use mlsph::solve::SolverKind;
use std::sync::OnceLock;

/// Four levels, jittered cloud, f64, LDLᵀ, trig and poly2, no sweeps: a few seconds.
fn reduced() -> Config {
    let mut c = Config::quick(2);
    c.levels = vec![20, 40, 80, 160];
    c.clouds = vec![CloudKind::Jittered];
    c.fields = vec![Field::Trig, Field::Poly2];
    c.solvers = vec![SolverKind::Ldlt];
    c.precisions = vec![Precision::F64];
    c.eps_sweep = None;
    c.support_sweep = None;
    c
}

fn study() -> &'static Study {
    static S: OnceLock<Study> = OnceLock::new();
    S.get_or_init(|| convergence::run(&reduced(), &|_| {}).expect("the reduced study runs"))
}

fn rate(op: Operator, region: Region) -> f64 {
    let solver = if op.order() == 0 {
        Study::SPH_SOLVER
    } else {
        "ldlt"
    };
    let r = study()
        .rate(op, solver, Precision::F64, "jittered", Field::Trig, region)
        .unwrap_or_else(|| panic!("no rate for {} {}", op.name(), region.name()));
    assert_eq!(r.levels_fitted, 4, "{} {}", op.name(), region.name());
    r.rate_l2
}

#[test]
fn interior_rates_match_theory() {
    let (r1, r2, l2) = (
        rate(Operator::Mls1Grad, Region::Interior),
        rate(Operator::Mls2Grad, Region::Interior),
        rate(Operator::Mls2Lap, Region::Interior),
    );
    assert!(r1 >= 0.9, "mls1_grad interior rate {r1}");
    assert!(r2 >= 1.8, "mls2_grad interior rate {r2}");
    assert!(l2 >= 0.8, "mls2_lap interior rate {l2}");
}

#[test]
fn boundary_rates_mls_converges_sph_does_not() {
    let r2 = rate(Operator::Mls2Grad, Region::Boundary);
    let rs = rate(Operator::SphGrad, Region::Boundary);
    assert!(r2 >= 1.5, "mls2_grad boundary rate {r2}");
    assert!(
        rs <= 0.5,
        "sph_grad boundary rate {rs}: it should not converge"
    );
}

#[test]
fn order_two_is_exact_for_quadratics() {
    let rows: Vec<_> = study()
        .errors
        .iter()
        .filter(|e| {
            e.field == Field::Poly2 && matches!(e.operator, Operator::Mls2Grad | Operator::Mls2Lap)
        })
        .collect();
    assert_eq!(rows.len(), 2 * 2 * 4);
    for e in rows {
        assert!(e.n_points > 0 && e.failures == 0);
        assert!(
            e.err_l2 <= 1e-9 && e.err_linf <= 1e-9,
            "{} {} n={}: {} {}",
            e.operator.name(),
            e.region.name(),
            e.level,
            e.err_l2,
            e.err_linf
        );
    }
}

/// The other kernels through the whole study (`Config::kernel`): the order-2 MLS gradient is
/// still exact for a quadratic field. The fit reproduces any field in the span of its basis
/// whatever the (positive) weights, and the kernel only sets the weights, so what is left is
/// round-off: about `ε_M |u| / h` times the conditioning of the scaled matrices `M_i` (max
/// errors of 3e-14 to 5e-14 measured for these kernels at h = 1.6/40); 1e-9 leaves a wide margin
/// and is the tolerance of `order_two_is_exact_for_quadratics`. The rows carry the kernel's name and the summary names
/// the kernel and its support radius.
#[test]
fn order_two_gradient_is_exact_for_quadratics_with_other_kernels() {
    for kernel in KernelKind::ALL {
        if kernel == Config::quick(2).kernel {
            continue;
        }
        let mut c = Config::quick(2);
        c.kernel = kernel;
        c.levels = vec![20, 40];
        c.clouds = vec![CloudKind::Jittered];
        c.fields = vec![Field::Poly2];
        c.operators = vec![Operator::Mls2Grad, Operator::Mls2Lap];
        c.solvers = vec![SolverKind::Ldlt, SolverKind::Jacobi];
        c.precisions = vec![Precision::F64];
        c.eps_sweep = None;
        c.support_sweep = None;
        let s = convergence::run(&c, &|_| {}).unwrap();
        // 2 operators × 2 solvers × 2 levels × 2 regions.
        assert_eq!(s.errors.len(), 16, "{}", kernel.name());
        for e in &s.errors {
            assert_eq!(e.kernel, kernel.report_name());
            assert!(e.n_points > 0 && e.failures == 0, "{}", kernel.name());
            if e.operator == Operator::Mls2Grad {
                assert!(
                    e.err_l2 <= 1e-9 && e.err_linf <= 1e-9,
                    "{} {} {} n={}: {} {}",
                    kernel.name(),
                    e.solver,
                    e.region.name(),
                    e.level,
                    e.err_l2,
                    e.err_linf
                );
            }
        }
        assert!(s.rates.iter().all(|r| r.kernel == kernel.report_name()));
        let summary = convergence::summary_markdown(&s);
        let support = format!(
            "SPH support `{}h`; kernel {};",
            kernel.support(),
            kernel.title()
        );
        assert!(summary.contains(&support), "{support}");
    }
}

#[test]
fn regions_partition_the_cloud_and_neighbours_are_sph_like() {
    for e in study()
        .errors
        .iter()
        .filter(|e| e.region == Region::Interior)
    {
        let b = study()
            .errors
            .iter()
            .find(|b| {
                b.region == Region::Boundary
                    && b.operator == e.operator
                    && b.field == e.field
                    && b.level == e.level
            })
            .unwrap();
        assert_eq!(
            e.n_points + e.failures + b.n_points + b.failures,
            e.level * e.level
        );
        // h = 1.6 Δp, support 2h: about π (3.2)² ≈ 32 neighbours in the interior.
        if e.operator == Operator::Mls2Grad && e.level >= 40 {
            assert!(
                (28.0..36.0).contains(&e.neighbors_mean),
                "{}",
                e.neighbors_mean
            );
        }
    }
}

#[test]
fn csv_headers_are_the_contract() {
    assert_eq!(
        ERRORS_HEADER.join(","),
        "operator,order,kernel,solver,precision,cloud,field,region,n_points,h,neighbors_mean,\
         err_l2,err_linf,stencil_ns_per_point"
    );
    assert_eq!(
        RATES_HEADER.join(","),
        "operator,order,kernel,solver,precision,cloud,field,region,rate_l2,rate_linf,\
         err_l2_finest"
    );
    let dir = std::env::temp_dir().join(format!("mlsph-conv-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let w = convergence::write_outputs(study(), &dir.join("nested"), false).unwrap();
    assert!(w.warnings.is_empty());
    let errors = std::fs::read_to_string(dir.join("nested/errors.csv")).unwrap();
    let rates = std::fs::read_to_string(dir.join("nested/rates.csv")).unwrap();
    assert_eq!(errors.lines().next().unwrap(), ERRORS_HEADER.join(","));
    assert_eq!(rates.lines().next().unwrap(), RATES_HEADER.join(","));
    assert_eq!(errors.lines().count(), 1 + study().errors.len());
    assert_eq!(rates.lines().count(), 1 + study().rates.len());
    for line in errors.lines().skip(1) {
        assert_eq!(line.split(',').count(), ERRORS_HEADER.len(), "{line}");
    }
    let summary = std::fs::read_to_string(dir.join("nested/summary.md")).unwrap();
    assert!(summary.contains("| mls2_grad"));
    // No temporary file is left behind.
    for f in std::fs::read_dir(dir.join("nested")).unwrap() {
        let name = f.unwrap().file_name().into_string().unwrap();
        assert!(!name.contains(".tmp"), "{name}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn user_cloud_runs_one_level_with_sweeps() {
    // A 30 × 30 jittered cloud on [2, 4] × [−1, 1] as a user would supply it.
    let c = CloudKind::Jittered.build::<2>(30, 5);
    let points = c
        .points
        .iter()
        .map(|p| vec![2.0 + 2.0 * p[0], -1.0 + 2.0 * p[1]])
        .collect();
    let mut cfg = Config::quick(2);
    cfg.precisions = vec![Precision::F64];
    cfg.fields = vec![Field::Poly2];
    cfg.user_cloud = Some(UserCloud {
        name: "mine".into(),
        points,
    });
    if let Some(e) = &mut cfg.eps_sweep {
        e.supports = vec![1.0];
        e.per_decade = 1;
    }
    let s = convergence::run(&cfg, &|_| {}).unwrap();
    assert!(s.errors.iter().all(|e| e.cloud == "mine" && e.level == 0));
    assert!(s.rates.iter().all(|r| r.rate_l2.is_nan()));
    let e = s
        .errors
        .iter()
        .find(|e| {
            e.operator == Operator::Mls2Lap && e.region == Region::Boundary && e.solver == "ldlt"
        })
        .unwrap();
    assert!(e.err_linf < 1e-8, "{}", e.err_linf);
    assert!(!s.eps_sweep.is_empty() && !s.support_sweep.is_empty());
    // Mismatched dimension is a configuration error, not a panic.
    let mut bad = cfg.clone();
    bad.dim = 3;
    assert!(convergence::run(&bad, &|_| {}).is_err());
}

/// Runs the CLI; returns (exit code, stderr).
fn cli(args: &[&str]) -> (i32, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_convergence"))
        .args(args)
        .output()
        .expect("the convergence binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_rejects_bad_input_with_exit_code_2() {
    let dir = std::env::temp_dir().join(format!("mlsph-conv-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("out");
    let out = out.to_str().unwrap();
    let (code, err) = cli(&["--dim", "4", "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("--dim must be 1, 2 or 3"), "{err}");
    let (code, err) = cli(&["--points", "/nonexistent/cloud.csv", "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot read --points"), "{err}");
    let wrong = dir.join("wrong.csv");
    std::fs::write(&wrong, "a,b\n0.1,0.2\n").unwrap();
    let (code, err) = cli(&["--points", wrong.to_str().unwrap(), "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("'x,y'"), "{err}");
    let bad_value = dir.join("bad_value.csv");
    std::fs::write(&bad_value, "x,y\n0.1,0.2\n0.3,abc\n").unwrap();
    let (code, err) = cli(&["--points", bad_value.to_str().unwrap(), "--out", out]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("line 3"), "{err}");
    let mismatch = dir.join("three.csv");
    std::fs::write(&mismatch, "x,y,z\n0.1,0.2,0.3\n").unwrap();
    let (code, err) = cli(&["--points", mismatch.to_str().unwrap(), "--dim", "2"]);
    assert_eq!(code, 2, "{err}");
    assert!(
        err.contains("--dim is 2") && !err.contains("panicked"),
        "{err}"
    );
    assert!(!std::path::Path::new(out).exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn cli_runs_on_a_user_cloud() {
    let dir = std::env::temp_dir().join(format!("mlsph-conv-user-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let c = CloudKind::Jittered.build::<2>(24, 9);
    let mut text = String::from("x,y\n");
    for p in &c.points {
        text.push_str(&format!("{},{}\n", p[0], p[1]));
    }
    let file = dir.join("cloud.csv");
    std::fs::write(&file, text).unwrap();
    let out = dir.join("out");
    let (code, err) = cli(&[
        "--quick",
        "--no-plots",
        "--points",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let errors = std::fs::read_to_string(out.join("errors.csv")).unwrap();
    assert!(errors.lines().skip(1).all(|l| l.contains(",cloud,")));
    assert!(out.join("summary.md").exists() && out.join("eps_sweep.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The support sweep runs on each cloud kind, each stencil on the list of its own support:
/// a smaller support has fewer neighbours (for `mls1_lap` too, whose Morris sum's corrected
/// gradients vanish beyond the MLS support), every MLS row is timed, and the summary has one
/// group of columns per cloud. Without MLS solvers it still shows the SPH reference.
#[test]
fn the_support_sweep_covers_each_cloud_on_its_own_support() {
    let mut cfg = reduced();
    cfg.levels = vec![20];
    cfg.clouds = vec![CloudKind::Jittered, CloudKind::Random];
    cfg.support_sweep = Some(convergence::SupportSweep {
        n: 24,
        ratios: vec![0.8, 1.0],
        solvers: vec![SolverKind::Ldlt],
    });
    let s = convergence::run(&cfg, &|_| {}).unwrap();
    let get = |cloud: &str, op: Operator, ratio: f64| {
        s.support_sweep
            .iter()
            .find(|r| {
                r.cloud == cloud
                    && r.operator == op
                    && r.h_mls_over_h == ratio
                    && r.region == Region::All
            })
            .unwrap_or_else(|| panic!("no row {cloud} {} {ratio}", op.name()))
    };
    for cloud in ["jittered", "random"] {
        for op in [Operator::Mls2Grad, Operator::Mls1Lap] {
            let (small, full) = (get(cloud, op, 0.8), get(cloud, op, 1.0));
            // Neighbours scale as the support squared: 0.64 of the full support's, within the
            // clouds' spread.
            let q = small.neighbors_mean / full.neighbors_mean;
            assert!((0.5..0.8).contains(&q), "{cloud} {}: {q}", op.name());
            assert!(small.stencil_ns_per_point > 0.0 && full.stencil_ns_per_point > 0.0);
        }
        assert_eq!(
            get(cloud, Operator::Mls1Lap, 0.8).neighbors_mean,
            get(cloud, Operator::Mls2Grad, 0.8).neighbors_mean
        );
    }
    let md = convergence::summary_markdown(&s);
    assert!(
        md.contains("jittered err_l2") && md.contains("random err_l2"),
        "{md}"
    );
    let mut none = s.clone();
    if let Some(ss) = &mut none.config.support_sweep {
        ss.solvers.clear();
    }
    let md = convergence::summary_markdown(&none);
    assert!(
        md.contains("## MLS support sweep") && md.contains("| sph_grad "),
        "{md}"
    );
    none.support_sweep.clear();
    assert!(!convergence::summary_markdown(&none).contains("## MLS support sweep"));
}
