//! Fault injection: the binaries run in temporary folders as a hostile user would run them —
//! two runs into one folder, a run killed half-way (SIGTERM and SIGKILL), a disk that refuses
//! writes (a file-size limit, `RLIMIT_FSIZE`, which fails writes with `EFBIG` exactly as a full
//! disk fails them with `ENOSPC`), settings whose results cannot be trusted, flags that a
//! combination ignores, and a report fed a folder that was tampered with.
//!
//! Every test checks the promise of `README.md`'s "What happens when things go wrong": the
//! output folder holds one whole run (the previous one, or the new one with its `status`), no
//! staging folder, lock or temporary file survives, and the exit code says what happened
//! (0 done, 1 failed or I/O, 2 bad input, 130 interrupted).
#![cfg(unix)]

#[path = "faults/convergence.rs"]
mod convergence;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

const DAM: &str = env!("CARGO_BIN_EXE_dam_break");
const CONV: &str = env!("CARGO_BIN_EXE_convergence");
const REPORT: &str = env!("CARGO_BIN_EXE_paper_report");

/// A fresh scratch folder for one test.
fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlsph-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run(bin: &str, args: &[&str]) -> Output {
    Command::new(bin)
        .args(args)
        .arg("--no-progress")
        .output()
        .unwrap()
}

fn run_conv(args: &[&str]) -> Output {
    Command::new(CONV).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn summary(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// Every leftover a run may leave: staging or old folders, locks, temporaries.
fn leftovers(root: &Path) -> Vec<PathBuf> {
    let mut out = vec![];
    let mut stack = vec![root.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            if name.contains(".staging-")
                || name.contains(".old-")
                || name.ends_with(".lock")
                || name.contains(".tmp")
            {
                out.push(e.path());
            }
            if e.file_type().unwrap().is_dir() {
                stack.push(e.path());
            }
        }
    }
    out
}

/// Waits (at most 60 s) until `cond` holds.
fn wait_for(what: &str, cond: impl Fn() -> bool) {
    let t = Instant::now();
    while !cond() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "timed out waiting for {what}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn has_staging(parent: &Path, name: &str) -> bool {
    std::fs::read_dir(parent).unwrap().flatten().any(|e| {
        e.file_name()
            .to_string_lossy()
            .starts_with(&format!(".{name}.staging-"))
    })
}

fn spawn(bin: &str, args: &[&str]) -> Child {
    Command::new(bin)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn signal(child: &Child, sig: &str) {
    let ok = Command::new("kill")
        .args([sig, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(ok.success());
}

/// A short complete run (2D quick case to t = 0.02 s) into `out`.
fn short_run(out: &Path) -> Value {
    let o = run(
        DAM,
        &["--quick", "--t-end", "0.02", "--out", out.to_str().unwrap()],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    summary(&out.join("sph"))
}

/// The reduced 1D convergence study (a fraction of a second) into `out`; returns its
/// manifest.
fn short_study(out: &Path) -> String {
    let o = run_conv(&["--quick", "--dim", "1", "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    std::fs::read_to_string(out.join("manifest.json")).unwrap()
}

#[test]
fn a_second_run_into_a_live_folder_is_refused_and_sigterm_publishes_an_interrupted_run() {
    let d = scratch("concurrent");
    let out = d.join("out");
    let first = short_run(&out);
    let mut a = spawn(
        DAM,
        &["--quick", "--out", out.to_str().unwrap(), "--no-progress"],
    );
    wait_for("the first run's staging folder", || {
        has_staging(&out, "sph")
    });
    let b = run(DAM, &["--quick", "--out", out.to_str().unwrap()]);
    assert_eq!(b.status.code(), Some(1), "{}", stderr(&b));
    assert!(
        stderr(&b).contains(&format!("another run (process {})", a.id())),
        "{}",
        stderr(&b)
    );
    // Until the live run ends, the folder is the short run's, whole.
    assert_eq!(summary(&out.join("sph"))["run_id"], first["run_id"]);
    std::thread::sleep(Duration::from_millis(300));
    signal(&a, "-TERM");
    let status = a.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    let s = summary(&out.join("sph"));
    assert_eq!(s["status"], "interrupted");
    assert_eq!(s["trusted"], false);
    assert_ne!(s["run_id"], first["run_id"]);
    assert!(s["t_reached"].as_f64().unwrap() < 0.7);
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn sigkill_leaves_the_previous_run_whole_and_the_next_run_cleans_up() {
    let d = scratch("kill");
    let out = d.join("out");
    let first = short_run(&out);
    let mut a = spawn(
        DAM,
        &["--quick", "--out", out.to_str().unwrap(), "--no-progress"],
    );
    wait_for("the staging folder", || has_staging(&out, "sph"));
    std::thread::sleep(Duration::from_millis(300));
    signal(&a, "-KILL");
    a.wait().unwrap();
    let s = summary(&out.join("sph"));
    assert_eq!(
        s["run_id"], first["run_id"],
        "the previous run is untouched"
    );
    assert_eq!(s["status"], "completed");
    assert!(
        !leftovers(&d).is_empty(),
        "SIGKILL cannot clean up after itself"
    );
    let again = short_run(&out);
    assert_ne!(again["run_id"], first["run_id"]);
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// Runs `bin` with writes limited to `limit` bytes per file (SIGXFSZ ignored, so that an
/// oversized write fails with EFBIG instead of killing the process).
#[cfg(target_os = "linux")]
fn run_with_file_limit(bin: &str, args: &[&str], limit: u64) -> Output {
    use std::os::unix::process::CommandExt;
    let mut c = Command::new(bin);
    c.args(args);
    // SAFETY: between fork and exec the closure only calls the async-signal-safe `signal` and
    // `setrlimit`.
    unsafe {
        c.pre_exec(move || {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            let lim = libc::rlimit {
                rlim_cur: limit,
                rlim_max: limit,
            };
            if libc::setrlimit(libc::RLIMIT_FSIZE, &lim) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
    c.output().unwrap()
}

#[test]
#[cfg(target_os = "linux")]
fn a_write_error_fails_with_exit_1_and_keeps_the_previous_run() {
    let d = scratch("disk");
    let out = d.join("out");
    let first = short_run(&out);
    // The snapshots (about 110 kB each) no longer fit; summary.json (4 kB) would.
    let o = run_with_file_limit(
        DAM,
        &[
            "--quick",
            "--t-end",
            "0.02",
            "--out",
            out.to_str().unwrap(),
            "--no-progress",
        ],
        60_000,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("cannot write"), "{}", stderr(&o));
    let s = summary(&out.join("sph"));
    assert_eq!(
        s["run_id"], first["run_id"],
        "the previous run is untouched"
    );
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    // The same for the convergence study's plots.
    let conv = d.join("conv");
    let before = short_study(&conv);
    let o = run_with_file_limit(
        CONV,
        &["--quick", "--dim", "1", "--out", conv.to_str().unwrap()],
        20_000,
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(conv.join("manifest.json")).unwrap(),
        before
    );
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_interrupted_convergence_study_leaves_the_previous_folder() {
    let d = scratch("conv-int");
    let out = d.join("conv");
    let before = short_study(&out);
    let mut c = spawn(CONV, &["--no-plots", "--out", out.to_str().unwrap()]);
    wait_for("the study's staging folder", || has_staging(&d, "conv"));
    signal(&c, "-INT");
    assert_eq!(c.wait().unwrap().code(), Some(130));
    assert_eq!(
        std::fs::read_to_string(out.join("manifest.json")).unwrap(),
        before
    );
    assert!(leftovers(&d).is_empty(), "{:?}", leftovers(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_shorter_run_leaves_no_stale_files() {
    let d = scratch("stale");
    let out = d.join("out");
    let cfg = d.join("snaps.toml");
    std::fs::write(&cfg, "[output]\nsnapshot_times = [0.01, 0.03]\n").unwrap();
    let c = cfg.to_str().unwrap();
    let o = Command::new(DAM)
        .args([
            "--config",
            c,
            "--quick",
            "--t-end",
            "0.035",
            "--no-progress",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("sph/density_t0.03.png").exists());
    let o = Command::new(DAM)
        .args([
            "--config",
            c,
            "--quick",
            "--t-end",
            "0.02",
            "--no-progress",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("sph/density_t0.01.png").exists());
    assert!(
        !out.join("sph/density_t0.03.png").exists(),
        "the longer run's snapshot is gone with it"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn results_nothing_should_trust_are_flagged() {
    let d = scratch("trust");
    let out = d.join("out");
    let o = run(
        DAM,
        &[
            "--quick",
            "--method",
            "mls-corr",
            "--epsilon",
            "1e300",
            "--t-end",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("not to be trusted"), "{}", stderr(&o));
    let s = summary(&out.join("mls-corr"));
    assert_eq!(s["status"], "completed");
    assert_eq!(s["trusted"], false);
    let w = s["warnings"].to_string();
    assert!(w.contains("pseudo-inverse"), "{w}");

    // Every particle below min_mls_neighbors: the run is plain SPH under another name.
    let cfg = d.join("half.toml");
    std::fs::write(&cfg, "[mls]\nh_mls_ratio = 0.5\n").unwrap();
    let o = run(
        DAM,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--quick",
            "--method",
            "mls-corr",
            "--t-end",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&out.join("mls-corr"));
    assert_eq!(s["trusted"], false);
    assert!(
        s["warnings"].to_string().contains("plain SPH"),
        "{}",
        s["warnings"]
    );

    // A speed of sound of 5 m/s (the shipped 62.6 m/s): the column compresses by 20 %.
    let cfg = d.join("soft.toml");
    std::fs::write(&cfg, "[physics]\nsound_speed = 5.0\n").unwrap();
    let o = run(
        DAM,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--quick",
            "--t-end",
            "0.1",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let s = summary(&out.join("sph"));
    assert_eq!(s["status"], "completed");
    assert_eq!(s["trusted"], false);
    assert!(
        s["warnings"].to_string().contains("mean |ρ/ρ₀ − 1|"),
        "{}",
        s["warnings"]
    );

    // The shipped settings stay trusted.
    let s = short_run(&out);
    assert_eq!(s["trusted"], true, "{}", s["warnings"]);
    assert_eq!(s["warnings"].as_array().unwrap().len(), 0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_time_step_that_would_never_reach_t_end_fails_at_once() {
    let d = scratch("dt");
    let out = d.join("out");
    let cfg = d.join("lj.toml");
    // A wall force reaching 20 Δp: the first step is about 1e-11 s.
    std::fs::write(&cfg, "[boundary]\nlj_r0 = 20.0\n").unwrap();
    let o = run(
        DAM,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--quick",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("more than the limit of 1e8"),
        "{}",
        stderr(&o)
    );
    let s = summary(&out.join("sph"));
    assert_eq!(s["status"], "failed");
    assert!(s["steps"].as_u64().unwrap() <= 1);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn flags_a_combination_ignores_are_refused_or_warned() {
    let d = scratch("flags");
    let out = d.join("out");
    let o = run(
        DAM,
        &[
            "--gpu",
            "--precision",
            "f64",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("f32 only"), "{}", stderr(&o));
    let o = run(
        DAM,
        &[
            "--gpu",
            "--gpu-batch",
            "1000",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--gpu-batch must be 1 to 256"),
        "{}",
        stderr(&o)
    );
    let cfg = d.join("c.toml");
    std::fs::write(&cfg, "[numerics]\ndp = 0.05\nh = 0.08\n").unwrap();
    let o = run(
        DAM,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--quick",
            "--gpu-batch",
            "8",
            "--t-end",
            "0.01",
            "--out",
            out.to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(
        e.contains("warning: --quick replaces the config file's dp"),
        "{e}"
    );
    assert!(
        e.contains("warning: --gpu-batch has no effect without --gpu"),
        "{e}"
    );
    // An output folder that cannot be created is an I/O error (exit 1) naming the path, and
    // the convergence study reports it before it computes anything.
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let bad = file.join("out");
    let o = run(
        DAM,
        &["--quick", "--t-end", "0.01", "--out", bad.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("cannot write") && stderr(&o).contains("a-file"),
        "{}",
        stderr(&o)
    );
    let o = run_conv(&["--out", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("a-file"), "{}", stderr(&o));
    // The full study takes minutes and prints its rates when done: nothing was computed.
    assert!(
        o.stdout.is_empty(),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    // A folder that is not a run's is never replaced.
    let foreign = d.join("thesis");
    std::fs::create_dir_all(foreign.join("sph")).unwrap();
    std::fs::write(foreign.join("sph/chapter1.tex"), "precious").unwrap();
    let o = run(
        DAM,
        &[
            "--quick",
            "--t-end",
            "0.01",
            "--out",
            foreign.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not a run's output folder"),
        "{}",
        stderr(&o)
    );
    assert!(foreign.join("sph/chapter1.tex").exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_report_refuses_a_mixed_or_truncated_folder() {
    let d = scratch("report");
    let dam = d.join("dam");
    short_run(&dam);
    let conv = d.join("conv");
    short_study(&conv);
    let report = |paper: &Path| {
        Command::new(REPORT)
            .args(["--convergence", conv.to_str().unwrap()])
            .args(["--dam-break", dam.to_str().unwrap()])
            .args(["--variants", d.join("none").to_str().unwrap()])
            .args(["--out", paper.to_str().unwrap()])
            .output()
            .unwrap()
    };
    let o = report(&d.join("paper1"));
    assert!(o.status.success(), "{}", stderr(&o));
    let md = std::fs::read_to_string(d.join("paper1/README.md")).unwrap();
    assert!(
        md.contains("trusted: no bound of the trust checks broken"),
        "{md}"
    );
    // A file of another run dropped into the folder.
    std::fs::write(dam.join("sph/density_t0.80.png"), b"not this run's").unwrap();
    let o = report(&d.join("paper2"));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("density_t0.80.png is not in the manifest"),
        "{}",
        stderr(&o)
    );
    std::fs::remove_file(dam.join("sph/density_t0.80.png")).unwrap();
    // A truncated image under its own name.
    let png = dam.join("sph/density_t0.01.png");
    let bytes = std::fs::read(&png).unwrap();
    std::fs::write(&png, &bytes[..bytes.len() / 2]).unwrap();
    let o = report(&d.join("paper3"));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("density_t0.01.png"), "{}", stderr(&o));
    // An empty summary.md of the convergence study.
    std::fs::write(&png, &bytes).unwrap();
    std::fs::write(conv.join("summary.md"), "").unwrap();
    let o = report(&d.join("paper4"));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("summary.md is empty"), "{}", stderr(&o));
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_poisson_solve_alone_writes_no_empty_tables() {
    let d = scratch("poisson-only");
    let out = d.join("conv");
    let o = run_conv(&[
        "--poisson-only",
        "--quick",
        "--no-plots",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("poisson.csv").is_file());
    for absent in ["errors.csv", "rates.csv"] {
        assert!(!out.join(absent).exists(), "{absent} written empty");
    }
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    assert!(!summary.contains("errors.csv"), "{summary}");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!stdout.contains("Rates (RMS error)"), "{stdout}");
    std::fs::remove_dir_all(&d).unwrap();
}
