//! `dam_break`: the paper's dam break (Section 4) with standard SPH, MLS-corrected SPH and
//! direct MLS. Defaults come from `experiments/dam_break.toml` (the paper's case).

use clap::Parser;
use mlsph::cases::dam_break::{Pace, RunOptions, RunResult, methods_of, run_with, tables_markdown};
use mlsph::fluid::{FluidError, Method, Params};
use mlsph::io::write_atomic;
use mlsph::report::timing::{batches_from_samples, write_timings};
use mlsph::solve::SolverKind;
use std::path::PathBuf;
use std::process::ExitCode;

/// The default configuration: the paper's parameters.
const DEFAULT_CONFIG: &str = mlsph::fluid::params::SHIPPED_TOML;

#[derive(Parser, Debug)]
#[command(
    name = "dam_break",
    about = "The dam break of Bilotta et al. (2011), Section 4: SPH, MLS-corrected SPH and direct MLS"
)]
struct Cli {
    /// sph | mls-corr | mls | all.
    #[arg(long, default_value = "sph")]
    method: String,
    /// Particle spacing Δp (m); default 0.0125.
    #[arg(long)]
    dp: Option<f64>,
    /// Smoothing length h (m); default 0.02 (with --dp alone: 1.6 dp).
    #[arg(long)]
    h: Option<f64>,
    /// Simulated time (s); default 1.6.
    #[arg(long = "t-end")]
    t_end: Option<f64>,
    /// MLS solver: ldlt | jacobi | auto.
    #[arg(long)]
    solver: Option<String>,
    /// Zero threshold ε of the MLS solvers (default d_M ε_M).
    #[arg(long)]
    epsilon: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "results/dam_break")]
    out: PathBuf,
    /// A TOML configuration replacing experiments/dam_break.toml.
    #[arg(long)]
    config: Option<PathBuf>,
    /// A coarse case: Δp = 0.025, h = 0.04, to t = 0.7 s (with --dim 3: Δp = 0.05, h = 0.08).
    #[arg(long)]
    quick: bool,
    /// Dimension: 2 (the paper) or 3 (the column extruded across a walled channel as wide as the
    /// column; CPU only).
    #[arg(long)]
    dim: Option<usize>,
    /// Write a VTU series with a .pvd index (ParaView).
    #[arg(long)]
    vtk: bool,
    /// Working precision on the CPU: f64 | f32 (default f64).
    #[arg(long)]
    precision: Option<String>,
    /// No progress bar.
    #[arg(long)]
    no_progress: bool,
    /// With several methods (`--method all`): advance them in turn in simulated time, each
    /// stepping when it is the furthest behind, so that they share the machine's state and
    /// their per-step figures carry no drift between runs (CPU only). Each run's wall_s counts
    /// its own time, not its waits; the results are those of the runs made one by one.
    #[arg(long)]
    interleave: bool,
    /// Run on the GPU (wgpu, f32): the whole step on the device.
    #[arg(long)]
    gpu: bool,
    /// GPU: steps per submission (and per diagnostic sample), 1 to 256 (default 50).
    #[arg(long)]
    gpu_batch: Option<u32>,
    /// Print the adapter --gpu would use (`key: value` lines: adapter, backend, device_type,
    /// driver, shader_f64, timestamp_query, limits, software yes/no) and exit: 0 with an
    /// adapter, 1 without.
    #[arg(long)]
    gpu_info: bool,
}

/// The flags that a combination ignores or contradicts: an error (returned) for a flag that
/// would be silently dropped, a warning (printed) for one that replaces what a config set.
fn check_combinations(cli: &Cli) -> Result<Vec<String>, String> {
    let mut warnings = vec![];
    if cli.gpu
        && let Some(p) = cli.precision.as_deref().filter(|p| *p != "f32")
    {
        return Err(format!(
            "the GPU runs in f32 only: drop --precision {p} or --gpu"
        ));
    }
    if !(1..=256).contains(&cli.batch()) {
        return Err(format!(
            "--gpu-batch must be 1 to 256 steps per submission, got {}",
            cli.batch()
        ));
    }
    if cli.interleave && cli.gpu {
        return Err(
            "--interleave runs the methods side by side on the CPU: drop --interleave or --gpu"
                .to_string(),
        );
    }
    if cli.interleave && cli.method != "all" {
        warnings.push(format!(
            "--interleave has no effect with one method (--method {})",
            cli.method
        ));
    }
    if !cli.gpu && cli.gpu_batch.is_some() {
        warnings.push("--gpu-batch has no effect without --gpu".to_string());
    }
    if cli.quick && cli.config.is_some() {
        warnings.push(
            "--quick replaces the config file's dp, h and t_end (Δp = 0.025, h = 0.04, t_end = 0.7 s)"
                .to_string(),
        );
    }
    if cli.method == "sph" && (cli.solver.is_some() || cli.epsilon.is_some()) {
        warnings.push(
            "--solver and --epsilon set the MLS solver; --method sph does not use it".to_string(),
        );
    }
    Ok(warnings)
}

impl Cli {
    /// `--precision` (f64 when not given).
    fn precision(&self) -> &str {
        self.precision.as_deref().unwrap_or("f64")
    }
    /// `--gpu-batch` (the default when not given).
    fn batch(&self) -> u32 {
        self.gpu_batch
            .unwrap_or(mlsph::gpu::dam_break::DEFAULT_BATCH)
    }
}

fn params_of(cli: &Cli) -> Result<Params, String> {
    let text = match &cli.config {
        Some(p) => std::fs::read_to_string(p)
            .map_err(|e| format!("cannot read the config file {}: {e}", p.display()))?,
        None => DEFAULT_CONFIG.to_string(),
    };
    let mut p = Params::from_toml(&text).map_err(|e| e.to_string())?;
    if let Some(d) = cli.dim {
        p.case.dim = d;
    }
    if cli.quick {
        let coarse = if p.case.dim == 3 { 2.0 } else { 1.0 };
        p.numerics.dp = 0.025 * coarse;
        p.numerics.h = 0.04 * coarse;
        p.case.t_end = 0.7;
    }
    if cli.gpu && p.case.dim != 2 {
        return Err(format!(
            "the GPU runs the 2D case only (dim = {}): drop --gpu, or use --dim 2",
            p.case.dim
        ));
    }
    if let Some(dp) = cli.dp {
        p.numerics.dp = dp;
        if cli.h.is_none() {
            p.numerics.h = 1.6 * dp;
        }
    }
    if let Some(h) = cli.h {
        p.numerics.h = h;
    }
    if let Some(t) = cli.t_end {
        p.case.t_end = t;
    }
    if let Some(s) = &cli.solver {
        p.mls.solver = SolverKind::parse(s)?;
    }
    if let Some(e) = cli.epsilon {
        p.mls.epsilon = Some(e);
    }
    p.validate().map_err(|e| e.to_string())?;
    Ok(p)
}

/// One method's run on the CPU in `precision`, with the CPU's Figure 4 written into the run's
/// folder before it is published (the GPU driver writes its own).
fn run_cpu(precision: &str, p: &Params, opts: &RunOptions) -> Result<RunResult, FluidError> {
    let dev = format!("CPU ({precision})");
    let name = p.numerics.method.name();
    let figure = |dir: &std::path::Path, r: &RunResult| {
        write_timings(
            dir,
            &[(name, &batches_from_samples(&r.timing_samples, 50))],
            &dev,
        )
    };
    if precision == "f32" {
        run_with::<f32>(p, opts, figure)
    } else {
        run_with::<f64>(p, opts, figure)
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.gpu_info {
        return match mlsph::gpu::device::AdapterReport::probe() {
            Ok(r) => {
                print!("{}", r.to_text());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e}");
                ExitCode::FAILURE
            }
        };
    }
    let warnings = match check_combinations(&cli) {
        Ok(w) => w,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    for w in &warnings {
        eprintln!("warning: {w}");
    }
    let base = match params_of(&cli) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    let methods = match methods_of(&cli.method) {
        Ok(m) => m,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if cli.precision() != "f64" && cli.precision() != "f32" {
        eprintln!(
            "error: --precision must be f64 or f32, got '{}'",
            cli.precision()
        );
        return ExitCode::from(2);
    }
    if let Err(e) = mlsph::io::interrupt::install(mlsph::io::interrupt::OnSignal::Finish) {
        eprintln!("warning: {e}; an interrupted run will leave no outputs");
    }
    let opts = RunOptions {
        out_dir: cli.out.clone(),
        vtk: cli.vtk,
        snapshots: true,
        progress: !cli.no_progress,
        pace: None,
        progress_group: None,
    };
    let gpu = if cli.gpu {
        match mlsph::gpu::GpuContext::new() {
            Ok(c) => Some(c),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    } else {
        None
    };
    let mut gpu_timings = vec![];
    let mut summaries = vec![];
    let mut failed = false;
    let mut interrupted = false;
    let params_for = |m: Method| {
        let mut p = base.clone();
        p.numerics.method = m;
        p
    };
    let announce = |p: &Params| {
        eprintln!(
            "{}: {} fluid particles ({}D), dp = {} m, h = {} m, to t = {} s ({})",
            p.numerics.method.name(),
            (p.case.column_width / p.numerics.dp)
                .round()
                .powi(p.case.dim as i32 - 1)
                * (p.case.column_height / p.numerics.dp).round(),
            p.case.dim,
            p.numerics.dp,
            p.numerics.h,
            p.case.t_end,
            match &gpu {
                Some(c) => format!("f32 on the GPU '{}'", c.adapter_name),
                None => format!("{} on the CPU", cli.precision()),
            }
        )
    };
    let interleave = cli.interleave && methods.len() > 1;
    if interleave {
        let ps: Vec<Params> = methods.iter().map(|&m| params_for(m)).collect();
        if let Err(e) = mlsph::cases::dam_break::resources::check_memory_together(
            &ps,
            mlsph::resources::available_memory_bytes(),
        ) {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    }
    // `--interleave`: every method's run in its own thread, in turn in simulated time.
    let mut interleaved: Option<Vec<Option<Result<RunResult, FluidError>>>> =
        interleave.then(|| {
            for &m in &methods {
                announce(&params_for(m));
            }
            eprintln!(
                "interleaved: the {} runs advance in turn in simulated time",
                methods.len()
            );
            let group = opts.progress.then(indicatif::MultiProgress::new);
            let precision = cli.precision();
            std::thread::scope(|sc| {
                let handles: Vec<_> = methods
                    .iter()
                    .zip(Pace::group(methods.len()))
                    .map(|(&m, pace)| {
                        let p = params_for(m);
                        let o = RunOptions {
                            pace: Some(pace),
                            progress_group: group.clone(),
                            ..opts.clone()
                        };
                        // `run_with` releases the pace however the run ends.
                        sc.spawn(move || run_cpu(precision, &p, &o))
                    })
                    .collect();
                handles
                    .into_iter()
                    .map(|h| Some(h.join().unwrap_or_else(|e| std::panic::resume_unwind(e))))
                    .collect()
            })
        });
    for (k, m) in methods.iter().copied().enumerate() {
        let p = params_for(m);
        let pre = interleaved.as_mut().and_then(|rs| rs[k].take());
        if pre.is_none() {
            announce(&p);
        }
        let r = if let Some(r) = pre {
            r
        } else if let Some(ctx) = &gpu {
            match mlsph::gpu::dam_break::run(ctx, &p, &opts, cli.batch()) {
                Ok(g) => {
                    gpu_timings.push((m.name(), g.batches));
                    Ok(g.result)
                }
                Err(mlsph::gpu::GpuError::Fluid(e)) => Err(e),
                Err(e) => {
                    eprintln!("error: {e}");
                    return ExitCode::FAILURE;
                }
            }
        } else {
            run_cpu(cli.precision(), &p, &opts)
        };
        match r {
            Ok(r) => {
                if gpu.is_none() {
                    gpu_timings.push((m.name(), batches_from_samples(&r.timing_samples, 50)));
                }
                let s = &r.summary;
                if let Some(e @ FluidError::Interrupted { .. }) = &r.error {
                    eprintln!(
                        "{e}: the outputs up to then are in {} (status \"interrupted\")",
                        cli.out.join(m.name()).display()
                    );
                    interrupted = true;
                } else if let Some(e) = &r.error {
                    eprintln!(
                        "error: {e}\n  outputs up to the failure are in {}",
                        cli.out.join(m.name()).display()
                    );
                    failed = true;
                } else {
                    eprintln!(
                        "{}: {} steps in {:.1} s, {:.3e} particle-steps/s (neighbours {:.1} s, forces {:.1} s, integration {:.1} s, diagnostics {:.1} s){}",
                        s.method,
                        s.steps,
                        s.wall_s,
                        s.particle_steps_per_s,
                        s.timings_s.neighbors,
                        s.timings_s.forces,
                        s.timings_s.integrate,
                        s.timings_s.diagnostics,
                        s.cpu_steal
                            .map(|f| format!("; CPU steal {:.1} %", 100.0 * f))
                            .unwrap_or_default()
                    );
                }
                if !s.warnings.is_empty() {
                    eprintln!("warning: {} results are not to be trusted:", s.method);
                    for w in &s.warnings {
                        eprintln!("  - {w}");
                    }
                }
                for n in &s.notes {
                    eprintln!("note: {}: {n}", s.method);
                }
                summaries.push(r.summary);
                // Interleaved runs have all stopped at the signal, and published: report each.
                if interrupted && interleaved.is_none() {
                    break;
                }
            }
            Err(e @ FluidError::Config(_)) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::FAILURE;
            }
        }
    }
    let refs: Vec<_> = summaries.iter().collect();
    let tables = tables_markdown(&refs);
    println!("{tables}");
    if methods.len() > 1 {
        let p = cli.out.join("tables.md");
        if let Err(e) = write_atomic(&p, tables.as_bytes()) {
            eprintln!("error: cannot write {}: {e}", p.display());
            return ExitCode::FAILURE;
        }
    }
    // Figure 4 of all the methods run, side by side.
    let device = match &gpu {
        Some(c) => format!("{} (GPU, f32)", c.adapter_name),
        None => format!("CPU ({})", cli.precision()),
    };
    if gpu_timings.len() > 1 {
        let runs: Vec<_> = gpu_timings
            .iter()
            .map(|(m, b)| (*m, b.as_slice()))
            .collect();
        if let Err(e) = write_timings(&cli.out, &runs, &device) {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    }
    println!("outputs: {}", cli.out.display());
    if interrupted {
        ExitCode::from(130)
    } else if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
