//! The report generator on a tiny study: every table and figure it names exists, and no number
//! in it is missing or NaN.

use mlsph::cases::dam_break::{RunOptions, run_with};
use mlsph::cloud::{CloudKind, Field};
use mlsph::convergence::{self, Config, Precision};
use mlsph::fluid::{Method, Params};
use mlsph::report::paper::{PaperInputs, generate};
use mlsph::report::timing::{batches_from_samples, write_timings};
use mlsph::solve::SolverKind;

#[test]
fn report_on_a_tiny_study_is_complete() {
    let root = std::env::temp_dir().join(format!("mlsph-paper-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let conv = root.join("convergence");
    let db = root.join("dam_break");
    let out = root.join("paper");

    // A tiny convergence study (3 levels, one cloud, two fields, with plots).
    let mut c = Config::quick(2);
    c.levels = vec![10, 20, 40];
    c.clouds = vec![CloudKind::Jittered];
    c.fields = vec![Field::Trig, Field::Poly2];
    c.solvers = vec![SolverKind::Ldlt];
    c.precisions = vec![Precision::F64];
    let study = convergence::run(&c, &|_| {}).unwrap();
    std::fs::create_dir_all(&conv).unwrap();
    convergence::write_outputs(&study, &conv, true).unwrap();

    // A coarse, short dam break for two methods, with one snapshot each.
    let mut steals = vec![];
    let mut integration = vec![];
    // Per run: (method, forces per step, whole step, whole run), seconds.
    let mut per_step = vec![];
    for method in [Method::Sph, Method::MlsCorr] {
        let p = {
            let mut p = Params::default();
            // The solver settings this test was written with (the default before it became the
            // shipped experiments/dam_break.toml).
            p.mls.solver = mlsph::solve::SolverKind::Ldlt;
            p.mls.epsilon = None;
            p.numerics.method = method;
            p.numerics.dp = 0.05;
            p.numerics.h = 0.08;
            p.case.t_end = 0.02;
            p.mls.epsilon = Some(1e-2);
            p.mls.solver = SolverKind::Auto;
            p.output.snapshot_times = vec![0.01];
            p
        };
        let opts = RunOptions {
            out_dir: db.clone(),
            vtk: false,
            snapshots: true,
            progress: false,
            pace: None,
            progress_group: None,
        };
        // As `dam_break --method M` does: the run's own Figure 4 and timings.csv in its folder.
        let name = method.name();
        let r = run_with::<f64>(&p, &opts, |dir, r| {
            write_timings(
                dir,
                &[(name, &batches_from_samples(&r.timing_samples, 50))],
                "CPU (f64)",
            )
        })
        .unwrap();
        assert!(r.error.is_none());
        let steps = r.summary.steps.max(1) as f64;
        per_step.push((
            name,
            r.summary.timings_s.forces / steps,
            r.summary.wall_s / steps,
            r.summary.wall_s,
        ));
        integration.push((
            name,
            1e3 * r.summary.timings_s.integrate / r.summary.steps.max(1) as f64,
        ));
        // Where the machine's CPU counters can be read (Linux), the run records the share the
        // hypervisor took, a fraction; the counters tick every 10 ms per CPU, so a run of
        // 50 ms or more has moved them.
        if let Some(f) = r.summary.cpu_steal {
            assert!((0.0..=1.0).contains(&f), "CPU steal {f}");
            steals.push(f);
        } else {
            assert!(
                mlsph::resources::cpu_times().is_none() || r.summary.wall_s < 0.05,
                "no CPU steal recorded for a run of {} s",
                r.summary.wall_s
            );
        }
    }

    let inputs = PaperInputs {
        convergence: conv,
        dam_break: db,
        convergence_command: "tiny convergence".into(),
        dam_break_command: "tiny dam break".into(),
        variants: None,
    };
    let rep = generate(&inputs, &out).unwrap();
    let md = std::fs::read_to_string(&rep.readme).unwrap();
    assert_eq!(rep.methods, vec!["sph", "mls-corr"]);
    assert!(!rep.figures.is_empty());
    for f in &rep.figures {
        assert!(out.join(f).is_file(), "figure {f} is missing");
    }
    // Every image link in the Markdown points to a file that exists.
    let mut links = 0;
    for part in md.split("](").skip(1) {
        let target = part.split(')').next().unwrap();
        if target.starts_with("figures/") {
            links += 1;
            assert!(
                out.join(target).is_file(),
                "linked figure {target} is missing"
            );
        }
    }
    assert!(links >= rep.figures.len());
    // The runs were made one method at a time, so Figure 4 is drawn from their timings.csv.
    assert!(
        rep.figures
            .iter()
            .any(|f| f.starts_with("figures/figure4_")),
        "no Figure 4: {:?}",
        rep.figures
    );
    assert!(md.contains("drawn from the runs' own `timings.csv` (`sph`, `mls-corr`)"));
    // Tables and sections it promises.
    for needle in [
        "Table 1",
        "Table 2",
        "Claim 1",
        "Claim 2",
        "Claim 3",
        "Claim 4",
        "per step (ms)",
        "CPU steal",
        "Machine:",
        "commit",
    ] {
        assert!(md.contains(needle), "the report lacks '{needle}'");
    }
    // Claim 4 says when a run's timings were made under more than 2 % of steal, and only then.
    assert_eq!(
        md.contains("The host took more than 2 % of the CPU time"),
        steals.iter().any(|&f| f > 0.02),
        "steals {steals:?}"
    );
    // Claim 4 gauges the drift between the runs by their integration, the same work per step
    // for both methods: each run's ms/step as its summary gives it, and the spread.
    assert!(md.contains("**A gauge of the drift:**"));
    for (m, v) in &integration {
        let item = format!("{v:.3} ms/step for `{m}`");
        assert!(md.contains(&item), "the drift gauge lacks '{item}'");
    }
    let (lo, hi) = (
        integration
            .iter()
            .map(|p| p.1)
            .fold(f64::INFINITY, f64::min),
        integration.iter().map(|p| p.1).fold(0.0, f64::max),
    );
    let spread = format!("{:.0} % slower than the fastest", 100.0 * (hi / lo - 1.0));
    assert!(md.contains(&spread), "the drift gauge lacks '{spread}'");
    // Claim 4 against the paper's Figure 4: the forces' ratio per step, the rest of the step's
    // ratio, and SPH's forces share, each from the two summaries.
    assert!(md.contains("**Against the paper's Figure 4.**"));
    let (_, sf, ss, sw) = per_step[0];
    let (m, mf, ms, mw) = per_step[1];
    let item = format!(
        "`{m}` {:.2}× (the rest of its step {:.2}× SPH's)",
        mf / sf,
        (ms - mf) / (ss - sf)
    );
    assert!(md.contains(&item), "Claim 4 lacks '{item}'");
    let share = format!(
        "the forces are {:.0} % of an SPH step ({:.2} of {:.2} ms)",
        100.0 * sf / ss,
        1e3 * sf,
        1e3 * ss
    );
    assert!(md.contains(&share), "Claim 4 lacks '{share}'");
    // Both runs reached t_end, so the verdict compares their whole runs with the paper's 1.6×.
    let verdict = format!(
        "**Claim 4 for our runs:** the whole run cost {:.2}× (`{m}`) SPH's",
        mw / sw
    );
    assert!(md.contains(&verdict), "Claim 4 lacks '{verdict}'");
    // The paper's own figures: 1 + f (4 − 1) = 158/98 at equal iteration counts.
    assert!(md.contains("needs `f` = 0.20"));
    // No missing or non-finite numbers.
    for token in md.split(|c: char| !c.is_alphanumeric()) {
        assert!(
            !matches!(token, "NaN" | "nan" | "inf" | "Inf" | "null"),
            "the report contains '{token}'"
        );
    }
    let _ = std::fs::remove_dir_all(root);
}
