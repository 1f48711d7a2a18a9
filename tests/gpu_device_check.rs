//! `experiments/gpu_device_check.sh --smoke` end to end, with the binaries cargo built for this
//! test run (`CARGO_BIN_EXE_*`, and the GPU test binary next to this one when cargo built it):
//! every stage passes and every file it promises exists and parses. Without an adapter it prints
//! why and passes, unless `MLSPH_REQUIRE_GPU=1` (as `tests/gpu.rs`). About 15 s on llvmpipe.

use mlsph::gpu::device::{is_software, test_context};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::Instant;

const SCRIPT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/experiments/gpu_device_check.sh"
);

/// The newest `gpu-<hash>` executable beside this test's own (cargo's build of `tests/gpu.rs`
/// in the same profile), if there is one.
fn gpu_test_binary() -> Option<PathBuf> {
    let me = std::env::current_exe().ok()?;
    let deps = me.parent()?;
    std::fs::read_dir(deps)
        .ok()?
        .filter_map(|e| e.ok())
        .filter(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix("gpu-")
                .is_some_and(|h| h.len() == 16 && h.chars().all(|c| c.is_ascii_hexdigit()))
        })
        .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
        .max()
        .map(|(_, p)| p)
}

fn check(args: &[&str], out: &Path, gpu_tests: Option<&Path>) -> Output {
    let mut cmd = Command::new("bash");
    cmd.arg(SCRIPT)
        .args(args)
        .arg("--no-carry")
        .arg("--out")
        .arg(out)
        .env("MLSPH_DAM_BREAK", env!("CARGO_BIN_EXE_dam_break"))
        .env("MLSPH_PAPER_REPORT", env!("CARGO_BIN_EXE_paper_report"))
        .env("MLSPH_CONVERGENCE", env!("CARGO_BIN_EXE_convergence"))
        .env_remove("MLSPH_GPU_TESTS");
    if let Some(g) = gpu_tests {
        cmd.env("MLSPH_GPU_TESTS", g);
    }
    cmd.output().expect("bash runs the script")
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn files(dir: &Path, acc: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files(&p, acc);
        } else {
            acc.push(p);
        }
    }
}

#[test]
fn smoke_check_passes_and_writes_every_file() {
    let Some(ctx) = test_context() else { return };
    drop(ctx);
    let out = std::env::temp_dir().join(format!("mlsph-gpu-check-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let gpu_tests = gpu_test_binary();
    match &gpu_tests {
        Some(g) => eprintln!("GPU test binary: {}", g.display()),
        None => eprintln!(
            "no GPU test binary beside this test (cargo built only this one): the script's tests \
             stage is skipped; `cargo test --release` builds it"
        ),
    }
    let t0 = Instant::now();
    let o = check(&["--smoke"], &out, gpu_tests.as_deref());
    let secs = t0.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&o.stderr);
    eprintln!("{stderr}\nsmoke check: {secs:.1} s");
    assert!(o.status.success(), "the smoke check failed: {:?}", o.status);

    let adapter = std::fs::read_to_string(out.join("adapter.txt")).unwrap();
    for key in [
        "adapter: ",
        "backend: ",
        "device_type: ",
        "timestamp_query: ",
        "software: ",
    ] {
        assert!(
            adapter.contains(key),
            "adapter.txt lacks {key:?}:\n{adapter}"
        );
    }

    let stages = std::fs::read_to_string(out.join("stages.tsv")).unwrap();
    for stage in [
        "adapter",
        "tests",
        "paper-sph",
        "paper-mls-corr",
        "paper-mls",
        "large-sph",
        "report",
    ] {
        let row = stages
            .lines()
            .find(|l| l.split('\t').next() == Some(stage))
            .unwrap_or_else(|| panic!("no stage {stage} in stages.tsv:\n{stages}"));
        let status = row.split('\t').nth(3).unwrap();
        let want = if stage == "tests" && gpu_tests.is_none() {
            "skipped"
        } else {
            "ok"
        };
        assert_eq!(status, want, "stage {stage}: {row}");
        let secs: f64 = row.split('\t').nth(1).unwrap().parse().unwrap();
        assert!(secs >= 0.0);
    }

    let log = std::fs::read_to_string(out.join("gpu_tests.log")).unwrap();
    if gpu_tests.is_some() {
        let result = log
            .lines()
            .find(|l| l.starts_with("test result: "))
            .unwrap_or_else(|| panic!("no test result in gpu_tests.log:\n{log}"));
        assert!(
            result.starts_with("test result: ok.") && result.contains(" 0 failed"),
            "{result}"
        );
        let passed: usize = result
            .split(". ")
            .nth(1)
            .and_then(|s| s.split(' ').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or(0);
        assert!(passed >= 1, "{result}");
    }

    for (case, method) in [
        ("paper", "sph"),
        ("paper", "mls-corr"),
        ("paper", "mls"),
        ("large", "sph"),
    ] {
        let dir = out.join("runs").join(case).join(method);
        let s = json(&dir.join("summary.json"));
        assert_eq!(s["status"], "completed", "{case}/{method}");
        assert_eq!(s["backend"], "gpu", "{case}/{method}");
        let g = json(&dir.join("gpu.json"));
        let steps = g["steps"].as_u64().unwrap();
        assert!(steps > 0, "{case}/{method}: no steps");
        if case == "large" {
            // About --steps 20 (the t_end of 20 acoustic steps).
            assert!((18..=24).contains(&steps), "large case: {steps} steps");
            assert_eq!(g["n_fluid"], 3200);
        }
        assert!(dir.join("series.csv").is_file() && dir.join("timings.csv").is_file());
    }
    let report = std::fs::read_to_string(out.join("report/README.md")).unwrap();
    assert!(report.contains("gpu"), "the report names no GPU backend");
    assert!(out.join("check.md").is_file() && out.join("environment.txt").is_file());

    let mut all = vec![];
    files(&out, &mut all);
    for f in &all {
        let len = f.metadata().unwrap().len();
        assert!(len < 16 << 20, "{} is {len} bytes", f.display());
        assert!(f.extension().is_none_or(|e| e != "vtu"), "{}", f.display());
    }
    eprintln!("{} files", all.len());
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn full_check_refuses_a_software_adapter() {
    let Some(ctx) = test_context() else { return };
    if !is_software(&ctx.adapter_name, ctx.device_type) {
        eprintln!(
            "skipping: '{}' is not a software adapter (the full check would run)",
            ctx.adapter_name
        );
        return;
    }
    drop(ctx);
    let out = std::env::temp_dir().join(format!("mlsph-gpu-refuse-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    // The full check wants a GPU test binary before it starts; it never runs it here (the
    // refusal comes first), so this test's own executable stands in.
    let me = std::env::current_exe().unwrap();
    let o = check(&[], &out, Some(&me));
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{stderr}");
    assert!(
        stderr.contains("software rasteriser") && stderr.contains("--smoke"),
        "{stderr}"
    );
    assert!(
        !out.join("runs").exists(),
        "nothing but the adapter stage should run"
    );
    let _ = std::fs::remove_dir_all(&out);
}
