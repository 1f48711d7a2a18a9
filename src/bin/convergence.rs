//! `cargo run --release --bin convergence`: the convergence study of the SPH and MLS operators
//! (see the `mlsph::convergence` module). Writes CSV files, plots and `summary.md` under
//! `results/convergence/` (or `--out DIR`) and prints the rate table. The folder is written in a
//! staging folder beside it and replaces the previous one whole when the study is done
//! ([`mlsph::io::RunFolder`]); an interrupted or failed study leaves the previous one as it was.

use clap::Parser;
use indicatif::{ProgressBar, ProgressStyle};
use mlsph::convergence::{self, Config, PoissonStudy, UserCloud};
use mlsph::io::{RunFolder, interrupt};
use mlsph::kernel::KernelKind;
use mlsph::report::csv;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Convergence study of the SPH and MLS gradient and Laplacian operators (Bilotta et al. 2011).
#[derive(Parser, Debug)]
#[command(version, about)]
struct Args {
    /// Run the reduced study (four levels, coarse sweeps; under a minute).
    #[arg(long)]
    quick: bool,
    /// Space dimension: 1, 2 or 3 (default 2; with --points, taken from the file's columns).
    #[arg(long)]
    dim: Option<String>,
    /// Output folder (created if missing).
    #[arg(long, default_value = "results/convergence")]
    out: PathBuf,
    /// Run the study, one level, on this cloud instead: a CSV file with a header `x`, `x,y` or
    /// `x,y,z`.
    #[arg(long, value_name = "FILE.csv")]
    points: Option<PathBuf>,
    /// Smoothing length over particle spacing, h/Δp.
    #[arg(long, default_value_t = 1.6)]
    h_over_dp: f64,
    /// MLS support over SPH smoothing length, h_mls/h, for the error table.
    #[arg(long, default_value_t = 1.0)]
    h_mls_over_h: f64,
    /// Points per side of each level, comma separated (overrides the default levels): whole
    /// numbers from 2 up to the largest n with n^dim ≤ 2^32 − 1 (65535 in 2D, 1625 in 3D).
    #[arg(long, value_delimiter = ',', value_name = "N,N,...")]
    levels: Option<Vec<String>>,
    /// Base seed of the generated clouds [default: 2011].
    #[arg(long)]
    seed: Option<u64>,
    /// Smoothing kernel of SPH and of the MLS weights: wendland-c2 (the paper's, the default),
    /// cubic-spline, wendland-c4 or quintic-spline.
    #[arg(long, value_name = "NAME", value_parser = KernelKind::parse)]
    kernel: Option<KernelKind>,
    /// Skip the plots (CSV files and summary only).
    #[arg(long)]
    no_plots: bool,
    /// Add the implicit Poisson solve (−∇²u = f, order-2 MLS Laplacian, sparse LU) at levels
    /// halving the spacing: poisson.csv, a plot and a section of summary.md.
    #[arg(long)]
    poisson: bool,
    /// Only the Poisson solve (implies --poisson): skips the operator table and the sweeps.
    #[arg(long)]
    poisson_only: bool,
}

/// A bad input: a one-sentence message naming what to change; exit code 2.
struct Usage(String);

fn parse_dim(s: &str) -> Result<usize, Usage> {
    match s.trim() {
        "1" => Ok(1),
        "2" => Ok(2),
        "3" => Ok(3),
        _ => Err(Usage(format!("--dim must be 1, 2 or 3, not '{s}'"))),
    }
}

fn read_points(path: &Path, dim: Option<usize>) -> Result<(usize, UserCloud), Usage> {
    let shown = path.display();
    let t = csv::read(path).map_err(|e| Usage(format!("cannot read --points {shown}: {e}")))?;
    let want: [&[&str]; 3] = [&["x"], &["x", "y"], &["x", "y", "z"]];
    let header: Vec<String> = t.header.iter().map(|h| h.to_ascii_lowercase()).collect();
    let found = want
        .iter()
        .position(|w| header.iter().map(String::as_str).eq(w.iter().copied()));
    let file_dim = match found {
        Some(k) => k + 1,
        None => {
            return Err(Usage(format!(
                "--points {shown} has the columns '{}'; give a header row 'x', 'x,y' or 'x,y,z'",
                t.header.join(",")
            )));
        }
    };
    if let Some(d) = dim
        && d != file_dim
    {
        return Err(Usage(format!(
            "--points {shown} has {file_dim} coordinate column(s) but --dim is {d}; make them agree"
        )));
    }
    let mut points = Vec::with_capacity(t.rows.len());
    for (row, line) in t.rows.iter().zip(&t.lines) {
        let mut p = Vec::with_capacity(file_dim);
        for (k, v) in row.iter().enumerate() {
            match v.parse::<f64>() {
                Ok(x) if x.is_finite() => p.push(x),
                _ => {
                    return Err(Usage(format!(
                        "--points {shown} line {line}: column '{}' holds '{v}', which is not a \
                         finite number; fix that value",
                        t.header[k]
                    )));
                }
            }
        }
        points.push(p);
    }
    if points.len() < 10 {
        return Err(Usage(format!(
            "--points {shown} has {} point(s); give at least 10",
            points.len()
        )));
    }
    let name = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "user".into());
    let cloud = UserCloud { name, points };
    // Duplicates and flat clouds, with the points named by their line in the file.
    let g = cloud.geometry(file_dim).map_err(|p| {
        Usage(format!(
            "--points {shown}: {}",
            p.message(&|k| format!("line {}", t.lines[k]))
        ))
    })?;
    if g.map.scale() != 1.0 || g.map.offset.iter().any(|&o| o != 0.0) {
        let o: Vec<String> = g.map.offset.iter().map(|o| format!("{o:e}")).collect();
        eprintln!(
            "note: --points {shown} is moved and scaled into the unit box, where the analytic \
             fields are defined: x' = (x - ({})) * {:e} (summary.md says so too)",
            o.join(", "),
            g.map.scale()
        );
    }
    Ok((file_dim, cloud))
}

/// The largest points per side of a level in `dim` dimensions: `n^dim` points must fit the
/// neighbour lists' `u32` indices.
fn max_level(dim: usize) -> u64 {
    let mut n: u64 = 1;
    while (n + 1)
        .checked_pow(dim as u32)
        .is_some_and(|p| p <= u32::MAX as u64)
    {
        n = if dim == 1 { u32::MAX as u64 } else { n + 1 };
    }
    n
}

/// The `--levels` values, range-checked before any arithmetic on them, coarse to fine.
fn parse_levels(values: &[String], dim: usize) -> Result<Vec<usize>, Usage> {
    let max = max_level(dim);
    let range = format!(
        "give whole numbers of points per side from 2 to {max} in {dim}D (n^{dim} points must \
         fit u32 indices)"
    );
    values
        .iter()
        .map(|v| match v.trim().parse::<u64>() {
            Ok(n) if (2..=max).contains(&n) => Ok(n as usize),
            Ok(n) => Err(Usage(format!("--levels {n} is out of range; {range}"))),
            Err(_) => Err(Usage(format!(
                "--levels '{v}' is not a whole number; {range}"
            ))),
        })
        .collect::<Result<Vec<usize>, Usage>>()
        .and_then(|levels| {
            // A rate is fitted across the levels: each must be finer than the one before.
            match levels.windows(2).find(|w| w[1] <= w[0]) {
                Some(w) => Err(Usage(format!(
                    "--levels must increase, coarse to fine, each level once: {} comes after {}",
                    w[1], w[0]
                ))),
                None => Ok(levels),
            }
        })
}

/// A flag that must be a finite number > 0.
fn positive(flag: &str, x: f64) -> Result<f64, Usage> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(Usage(format!(
            "{flag} must be a finite number > 0, not {x}"
        )))
    }
}

/// Flags that a combination ignores: an error where the user asked for something that would
/// not happen, a warning on stderr where nothing is lost.
fn check_combinations(args: &Args) -> Result<(), Usage> {
    if args.points.is_some() && args.levels.is_some() {
        return Err(Usage(
            "--levels sets the generated levels, but --points runs one level on the given \
             cloud; drop --levels or --points"
                .into(),
        ));
    }
    if args.poisson_only && args.levels.is_some() {
        return Err(Usage(
            "--levels sets the levels of the operator study, which --poisson-only skips (the \
             Poisson levels are fixed); drop --levels or --poisson-only"
                .into(),
        ));
    }
    if args.points.is_some() && args.seed.is_some() {
        eprintln!("warning: --seed has no effect with --points: no cloud is generated");
    }
    Ok(())
}

fn config(args: &Args) -> Result<Config, Usage> {
    check_combinations(args)?;
    positive("--h-over-dp", args.h_over_dp)?;
    positive("--h-mls-over-h", args.h_mls_over_h)?;
    let dim_arg = args.dim.as_deref().map(parse_dim).transpose()?;
    let (dim, user) = match &args.points {
        Some(p) => {
            let (d, u) = read_points(p, dim_arg)?;
            (d, Some(u))
        }
        None => (dim_arg.unwrap_or(2), None),
    };
    let mut cfg = if args.quick {
        Config::quick(dim)
    } else {
        Config::standard(dim)
    };
    cfg.h_over_dp = args.h_over_dp;
    cfg.h_mls_over_h = args.h_mls_over_h;
    if let Some(seed) = args.seed {
        cfg.seed = seed;
    }
    if let Some(k) = args.kernel {
        cfg.kernel = k;
    }
    if let Some(l) = &args.levels {
        cfg.levels = parse_levels(l, dim)?;
    }
    cfg.user_cloud = user;
    if args.poisson || args.poisson_only {
        if cfg.user_cloud.is_some() {
            return Err(Usage(
                "--poisson solves on its own unit-box clouds; drop --points".into(),
            ));
        }
        cfg.poisson = Some(PoissonStudy::new(dim, args.quick));
    }
    if args.poisson_only {
        cfg.levels = Vec::new();
        cfg.eps_sweep = None;
        cfg.support_sweep = None;
    }
    cfg.validate().map_err(|e| Usage(format!("{e}.")))?;
    // Before anything the size of a level is allocated.
    convergence::check_memory_here(&cfg).map_err(|e| Usage(format!("{e}.")))?;
    Ok(cfg)
}

fn main() -> ExitCode {
    let args = Args::parse();
    let cfg = match config(&args) {
        Ok(c) => c,
        Err(Usage(m)) => {
            eprintln!("error: {m}");
            return ExitCode::from(2);
        }
    };
    // The handler comes first: a signal while the folder is being taken must still clean up.
    if let Err(e) = interrupt::install(interrupt::OnSignal::Exit) {
        eprintln!("warning: {e}");
    }
    // The output folder is taken (locked, checked writable, staged) before the study runs, so
    // that a bad --out is reported at once; it is published whole at the end, and an
    // interruption leaves the previous folder as it was.
    let folder = match RunFolder::begin(&args.out, "summary.md") {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let bar = ProgressBar::new(cfg.steps() as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    let progress = |m: &str| {
        bar.set_message(m.to_string());
        bar.inc(1);
    };
    let study = match convergence::run(&cfg, &progress) {
        Ok(s) => s,
        Err(m) => {
            bar.abandon();
            eprintln!("error: {m}");
            return ExitCode::from(2);
        }
    };
    bar.finish_and_clear();
    let written = match convergence::write_outputs(&study, folder.path(), !args.no_plots) {
        Ok(w) => w,
        Err(e) => {
            eprintln!(
                "error: cannot write to {}: {e}; check the disk, or choose another --out folder \
                 (the previous outputs are left as they were)",
                args.out.display()
            );
            return ExitCode::from(1);
        }
    };
    if let Err(e) = folder.publish() {
        eprintln!("error: {e}");
        return ExitCode::from(1);
    }
    for w in &written.warnings {
        eprintln!("warning: {w}");
    }
    let heading = if study.errors.is_empty() {
        ""
    } else {
        " Rates (RMS error):\n"
    };
    println!(
        "Convergence study, {}D, {:.1} s.{heading}",
        cfg.dim, study.seconds
    );
    if !study.errors.is_empty() {
        println!("{}", convergence::rate_table(&study));
    }
    if !study.poisson.is_empty() {
        let (ri, rb, _, _, k) = convergence::poisson_rates(&study.poisson);
        println!(
            "Poisson solve, {} levels: RMS error rate {ri:.2} interior, {rb:.2} boundary \
             (finest RMS errors {:.3e}, {:.3e}).\n",
            k,
            study.poisson.last().map_or(f64::NAN, |r| r.err_l2_interior),
            study.poisson.last().map_or(f64::NAN, |r| r.err_l2_boundary),
        );
    }
    println!(
        "Wrote {} files and manifest.json to {} (start with summary.md).",
        written.files.len(),
        args.out.display()
    );
    ExitCode::SUCCESS
}
