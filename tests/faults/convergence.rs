//! Hostile input to the `convergence` binary: every guard refuses with exit code 2 and a
//! one-line message naming what to change (no panic, no abort, no allocation the size of the
//! study), and a user cloud's scale does not change its errors. Each run uses a tiny cloud or
//! stops at a guard, so the file runs in a few seconds.

use mlsph::cloud::CloudKind;
use std::path::{Path, PathBuf};
use std::process::Command;

/// A scratch folder for one test, removed when dropped.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Scratch {
        let dir =
            std::env::temp_dir().join(format!("mlsph-faults-conv-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }

    fn path(&self, name: &str) -> PathBuf {
        self.0.join(name)
    }

    /// Writes a CSV cloud (header `x,y`) and returns its path.
    fn cloud(&self, name: &str, points: &[[f64; 2]]) -> PathBuf {
        let mut text = String::from("x,y\n");
        for p in points {
            text.push_str(&format!("{:e},{:e}\n", p[0], p[1]));
        }
        let p = self.path(name);
        std::fs::write(&p, text).unwrap();
        p
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the binary with `args`; returns (exit code, stderr). A run killed by a signal (an
/// abort) has no code and reads as -1.
fn run(args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_convergence"))
        .args(args)
        .output()
        .expect("the convergence binary starts");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Asserts a refusal: exit code exactly 2, no panic, one line of error naming every `needle`.
fn assert_refused(args: &[&str], needles: &[&str]) -> String {
    let (code, err) = run(args);
    assert_eq!(code, 2, "{args:?}: {err}");
    assert!(!err.contains("panicked"), "{args:?}: {err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error: "))
        .unwrap_or_else(|| panic!("{args:?}: no error line in {err}"));
    for n in needles {
        assert!(line.contains(n), "{args:?}: '{n}' not in {line}");
    }
    line.to_string()
}

fn out_arg(s: &Scratch) -> String {
    s.path("out").to_str().unwrap().to_string()
}

#[test]
fn overflowing_levels_are_refused_with_the_allowed_range() {
    let s = Scratch::new("levels");
    let out = out_arg(&s);
    // n^2 wraps u64 (2^32 squared), overflows u32 indices (100 000), does not parse as u64,
    // is negative, is zero; and in 3D, one past the largest n with n^3 < 2^32.
    for (levels, dim, range) in [
        ("4294967296", "2", "from 2 to 65535 in 2D"),
        ("20,100000", "2", "from 2 to 65535 in 2D"),
        ("99999999999999999999999", "2", "from 2 to 65535 in 2D"),
        ("-3", "2", "from 2 to 65535 in 2D"),
        ("0", "1", "from 2 to 4294967295 in 1D"),
        ("1626", "3", "from 2 to 1625 in 3D"),
    ] {
        let arg = format!("--levels={levels}");
        assert_refused(
            &["--dim", dim, &arg, "--no-plots", "--out", &out],
            &["--levels", range],
        );
    }
    // Out of order or repeated: a rate fitted across them would mean nothing.
    for levels in ["32,16", "16,16"] {
        assert_refused(
            &["--levels", levels, "--no-plots", "--out", &out],
            &["--levels must increase", "16 comes after"],
        );
    }
    // In range, but 65535² points do not fit in memory: refused by the estimate, not by an
    // abort (skipped where the available memory cannot be read).
    if mlsph::resources::available_memory_bytes().is_some() {
        assert_refused(
            &["--levels", "65535", "--no-plots", "--out", &out],
            &["4294836225 points", "available"],
        );
    }
    assert!(!Path::new(&out).exists(), "a refused run wrote {out}");
}

#[test]
fn a_huge_support_is_refused_with_an_estimate() {
    if mlsph::resources::available_memory_bytes().is_none() {
        eprintln!("skipped: MemAvailable cannot be read here, so the guard is off");
        return;
    }
    let s = Scratch::new("support");
    let out = out_arg(&s);
    // The standard study with h/Δp = 1000: every point of the n = 640 level is a neighbour of
    // every other, 409600² pairs, some 15 TiB; no machine holds that.
    let line = assert_refused(
        &["--h-over-dp", "1000", "--no-plots", "--out", &out],
        &["would need about", "TiB", "available", "--h-over-dp"],
    );
    assert!(line.contains("409600 points"), "{line}");
    assert_refused(
        &["--h-mls-over-h", "1000", "--no-plots", "--out", &out],
        &["would need about", "TiB", "--h-mls-over-h, now 1000"],
    );
    assert_refused(
        &["--poisson-only", "--h-over-dp", "1000", "--out", &out],
        &["would need about", "Poisson level n = 320"],
    );
}

/// `n` points along the diagonal of the square, in `rows` rows one spacing apart.
fn diagonal_strip(n: usize, rows: usize) -> Vec<[f64; 2]> {
    let a = 1.0 / n as f64;
    let s = std::f64::consts::FRAC_1_SQRT_2;
    (0..n * rows)
        .map(|k| {
            let (along, across) = ((k % n) as f64 * a, (k / n) as f64 * a);
            [(along - across) * s, (along + across) * s]
        })
        .collect()
}

#[test]
fn a_collinear_cloud_is_refused_and_a_thin_one_gets_a_sane_h() {
    let s = Scratch::new("collinear");
    let out = out_arg(&s);
    // 300 points on the diagonal: no 2D operator exists there.
    let line = s.cloud("line.csv", &diagonal_strip(300, 1));
    assert_refused(
        &[
            "--quick",
            "--no-plots",
            "--points",
            line.to_str().unwrap(),
            "--out",
            &out,
        ],
        &["--points", "lie on a line", "spans 2 dimensions"],
    );
    // Three rows along the diagonal: a 2D cloud, h from its spacing 1/300 (not from its
    // bounding box, which made h seven times larger and gave each point ~130 neighbours).
    let strip = s.cloud("strip.csv", &diagonal_strip(300, 3));
    let (code, err) = run(&[
        "--quick",
        "--no-plots",
        "--points",
        strip.to_str().unwrap(),
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    let errors = std::fs::read_to_string(s.path("out/errors.csv")).unwrap();
    let mut lines = errors.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (nb, h) = (col("neighbors_mean"), col("h"));
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let neighbors: f64 = f[nb].parse().unwrap();
        // Within 2h = 3.2 Δp of a point of a 3-row strip: at most 3 rows × 7 points.
        assert!(neighbors.is_nan() || neighbors <= 21.0, "{l}");
        // h = 1.6 Δp, Δp = (1/300) / L with L the strip's bounding box side, ≈ 1/√2: rounded
        // to the printed digits, 1e-3 relative.
        let hv: f64 = f[h].parse().unwrap();
        let side = (299.0 / 300.0 + 2.0 / 300.0) * std::f64::consts::FRAC_1_SQRT_2;
        let expected = 1.6 / 300.0 / side;
        assert!(
            (hv / expected - 1.0).abs() < 1e-3,
            "h {hv} vs {expected}: {l}"
        );
    }
}

#[test]
fn duplicate_points_are_refused_with_their_lines() {
    let s = Scratch::new("duplicates");
    let out = out_arg(&s);
    let mut pts: Vec<[f64; 2]> = (0..100)
        .map(|k| [(k % 10) as f64 * 0.1, (k / 10) as f64 * 0.1])
        .collect();
    // Point 3 (line 5: the header is line 1) again as point 100 (line 102), and point 40
    // (line 42) moved by 1e-12 of the spacing as point 101 (line 103).
    pts.push(pts[3]);
    pts.push([pts[40][0] + 1e-13, pts[40][1]]);
    let file = s.cloud("dup.csv", &pts);
    assert_refused(
        &[
            "--quick",
            "--no-plots",
            "--points",
            file.to_str().unwrap(),
            "--out",
            &out,
        ],
        &[
            "duplicate points",
            "line 5 and line 102",
            "line 42 and line 103",
        ],
    );
}

/// The `errors.csv` rows of a run on `file`, without the timing column.
fn error_rows(s: &Scratch, file: &Path, tag: &str) -> (Vec<String>, Vec<Vec<String>>, String) {
    let out = s.path(tag);
    let (code, err) = run(&[
        "--quick",
        "--no-plots",
        "--points",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let text = std::fs::read_to_string(out.join("errors.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    let summary = std::fs::read_to_string(out.join("summary.md")).unwrap();
    (header, rows, summary)
}

#[test]
fn a_scaled_cloud_gives_the_errors_of_the_unscaled_one() {
    let s = Scratch::new("scaled");
    let c = CloudKind::Jittered.build::<2>(14, 7);
    let base: Vec<[f64; 2]> = c.points.iter().map(|p| [p[0], p[1]]).collect();
    let tiny: Vec<[f64; 2]> = base.iter().map(|p| [p[0] * 1e-12, p[1] * 1e-12]).collect();
    let huge: Vec<[f64; 2]> = base
        .iter()
        .map(|p| [p[0] * 1e12 - 3e11, p[1] * 1e12])
        .collect();
    let (header, reference, _) = error_rows(&s, &s.cloud("base.csv", &base), "base");
    // Timings differ from run to run, and the cloud column holds the file's name.
    let skipped: Vec<usize> = ["stencil_ns_per_point", "cloud"]
        .iter()
        .map(|c| header.iter().position(|h| h == c).unwrap())
        .collect();
    for (name, pts) in [("tiny", &tiny), ("huge", &huge)] {
        let file = s.cloud(&format!("{name}.csv"), pts);
        let (_, rows, summary) = error_rows(&s, &file, name);
        assert_eq!(rows.len(), reference.len(), "{name}");
        // The scaled clouds map onto the unit-box points of the unscaled one to a few ulps
        // (the scaling and the map round once each), so the errors agree to rounding: 3e-10
        // relative at most, measured (f32 rows; the f32 points may differ by an ulp). 1e-6
        // relative leaves room, with an absolute 1e-9 for the errors at round-off level
        // (order 2 on poly2: ~1e-15, which rounding changes entirely); the errors of a cloud
        // not rescaled (fields evaluated near the origin, or at 1e12) differ by orders of
        // magnitude. Non-numeric columns and counts agree exactly.
        for (a, b) in reference.iter().zip(&rows) {
            for (k, (x, y)) in a.iter().zip(b).enumerate() {
                if skipped.contains(&k) {
                    continue;
                }
                match (x.parse::<f64>(), y.parse::<f64>()) {
                    (Ok(u), Ok(v)) if u.is_nan() || v.is_nan() => {
                        assert!(u.is_nan() && v.is_nan(), "{name} {}: {x} vs {y}", header[k])
                    }
                    (Ok(u), Ok(v)) => assert!(
                        (u - v).abs() <= 1e-6 * u.abs().max(v.abs()) + 1e-9,
                        "{name} {}: {x} vs {y} in {a:?}",
                        header[k]
                    ),
                    _ => assert_eq!(x, y, "{name} {}", header[k]),
                }
            }
        }
        assert!(
            summary.contains("moved and scaled into the unit box"),
            "{summary}"
        );
    }
}

#[test]
fn flags_a_combination_ignores_are_refused_or_warned() {
    let s = Scratch::new("ignored");
    let out = out_arg(&s);
    let c = CloudKind::Jittered.build::<2>(12, 3);
    let pts: Vec<[f64; 2]> = c.points.iter().map(|p| [p[0], p[1]]).collect();
    let file = s.cloud("cloud.csv", &pts);
    let file = file.to_str().unwrap();
    assert_refused(
        &["--points", file, "--levels", "20,40", "--out", &out],
        &["--levels", "--points"],
    );
    assert_refused(
        &["--poisson-only", "--levels", "20,40", "--out", &out],
        &["--levels", "--poisson-only"],
    );
    assert!(!Path::new(&out).exists(), "a refused run wrote {out}");
    // --seed only seeds generated clouds: a warning, and the run goes on.
    let (code, err) = run(&[
        "--quick",
        "--no-plots",
        "--points",
        file,
        "--seed",
        "5",
        "--out",
        &out,
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning: --seed") && l.contains("--points")),
        "{err}"
    );
}
