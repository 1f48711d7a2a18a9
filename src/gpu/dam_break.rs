//! The `--gpu` dam-break driver: the same outputs as [`crate::fluid::dam_break::run`]
//! (`summary.json` with `backend: "gpu"` and the adapter's name, `series.csv`, snapshots,
//! `tables.md`), plus `timings.csv` and the paper's Figure 4 (`timings.png`), and `gpu.json`
//! (adapter, compute time without the host's diagnostics, per-batch timings).
//!
//! The device takes batches of up to `batch` steps per submission; diagnostics are sampled at
//! the end of each batch (so `series.csv` has a row every `batch` steps, not `diag_every`), and
//! a batch stops at each snapshot time so the snapshot shows the state just past it, as on the
//! CPU. With VTK on, batches also stop every `vtk_interval` for a VTU frame (`vtk/`, indexed by
//! `dam_break.pvd`), as on the CPU.

use super::device::{GpuContext, GpuError};
use super::sim::{GpuSimulation, GpuTimings};
use crate::fluid::dam_break::{
    RunOptions, RunRecord, RunResult, Summary, WallProfiles, summary_of, write_atomic,
    write_outputs, write_pvd, write_snapshots, write_vtu_state, write_wall_profile,
};
use crate::fluid::diagnostics::{Sample, measure};
use crate::fluid::eos::Tait;
use crate::fluid::params::Params;
use crate::fluid::sim::{FluidError, Timings};
use crate::fluid::state::{State, water_column};
use crate::neighbors::cell_list;
use std::fmt::Write as _;
use std::path::Path;
use std::time::Instant;

/// Default steps per submission (and per diagnostic sample).
pub const DEFAULT_BATCH: u32 = 50;

/// A GPU run: the CPU driver's result and the per-batch timings.
#[derive(Debug)]
pub struct GpuRun {
    /// Summary, series, final state and error, as on the CPU.
    pub result: RunResult,
    /// Timings of every batch (Figure 4).
    pub batches: Vec<GpuTimings>,
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> GpuError {
    GpuError::Fluid(FluidError::Config(crate::fluid::params::ConfigError {
        key: "--out".into(),
        message: format!(
            "cannot write {}: {e}; choose a writable output folder",
            path.display()
        ),
    }))
}

/// The CPU's diagnostics of a state read back from the device (a fluid-only list reaching
/// `2h`, as [`measure`] needs for the density noise).
fn sample_of(state: &State<f32>, p: &Params, t: f64, step: usize, dt: f64) -> Sample {
    let r = (2.0 * p.h).max(1.5 * p.dp) as f32;
    let nl = cell_list(&state.pos, r).unwrap_or_default();
    measure(state, &nl, p).at(t, step, dt)
}

/// Runs the dam break of `params` on the device of `ctx` and writes its outputs under
/// `opts.out_dir/<method>/`. A run that fails on the way (blow-up, singular matrix) writes its
/// outputs and returns them with the error, as the CPU driver does.
pub fn run(
    ctx: &GpuContext,
    params: &Params,
    opts: &RunOptions,
    batch: u32,
) -> Result<GpuRun, GpuError> {
    params
        .validate()
        .map_err(|e| GpuError::Fluid(FluidError::Config(e)))?;
    let state0 = water_column::<f32>(params);
    let mass0 = state0.total_mass();
    let mut gpu = GpuSimulation::new(ctx, params, &state0)?;
    let dir = opts.out_dir.join(params.method.name());
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    let bar = opts.progress.then(|| {
        let b = indicatif::ProgressBar::new((params.t_end * 1e4).round() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] t = {msg} ({elapsed} elapsed, ETA {eta})",
            )
            .unwrap()
            .progress_chars("=> "),
        );
        b.set_prefix(format!("{:>8} gpu", params.method.name()));
        b
    });
    let mut snaps: Vec<f64> = params
        .snapshot_times
        .iter()
        .cloned()
        .filter(|&t| t <= params.t_end + 1e-12)
        .collect();
    snaps.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let reached = |t: f64, target: f64| t >= target - 1e-6 * target.max(1.0);
    let mut next_snap = 0;
    let tait = Tait {
        rho0: params.rho0 as f32,
        c0: params.sound_speed() as f32,
        gamma: params.gamma as f32,
    };
    let mut vtk_frames: Vec<(f64, String)> = vec![];
    let vdir = dir.join("vtk");
    let mut frame = |state: &State<f32>, t: f64| -> Result<(), GpuError> {
        let name = format!("frame_{:05}.vtu", vtk_frames.len());
        std::fs::create_dir_all(&vdir).map_err(|e| io_err(&vdir, e))?;
        write_vtu_state(&vdir.join(&name), state, &tait).map_err(|e| io_err(&vdir, e))?;
        vtk_frames.push((t, format!("vtk/{name}")));
        Ok(())
    };
    let mut next_vtk = f64::INFINITY;
    if opts.vtk {
        frame(&state0, 0.0)?;
        next_vtk = params.vtk_interval;
    }
    let mut series = vec![sample_of(&state0, params, 0.0, 0, 0.0)];
    let mut state = state0;
    let mut profiles = WallProfiles::default();
    let mut error = None;
    let t_start = Instant::now();
    while !reached(gpu.time, params.t_end) {
        let stop = snaps
            .get(next_snap)
            .copied()
            .unwrap_or(params.t_end)
            .min(next_vtk)
            .min(params.t_end);
        let k = gpu.steps_to(stop, batch);
        let taken = match gpu.run_batch_with_state(k, stop) {
            Ok(k) => k,
            Err(GpuError::Fluid(e)) => {
                error = Some(e);
                0
            }
            Err(e) => return Err(e),
        };
        state = match gpu.last_state.take() {
            Some(s) => s,
            None => gpu.read_state()?,
        };
        if taken > 0 || error.is_some() {
            series.push(sample_of(&state, params, gpu.time, gpu.step, gpu.last_dt));
        }
        if error.is_some() {
            break;
        }
        let mut took_snap = false;
        while next_snap < snaps.len() && (reached(gpu.time, snaps[next_snap]) || taken == 0) {
            profiles.take(&state, params, gpu.time);
            if opts.snapshots {
                let title = format!("{} (gpu) — t = {:.3} s", params.method.name(), gpu.time);
                write_snapshots(&dir, snaps[next_snap], &state, params, &title)
                    .map_err(|(path, e)| io_err(&path, e))?;
            }
            next_snap += 1;
            took_snap = true;
        }
        let mut took_frame = false;
        if reached(gpu.time, next_vtk) || (taken == 0 && stop == next_vtk) {
            frame(&state, gpu.time)?;
            while next_vtk <= stop || reached(gpu.time, next_vtk) {
                next_vtk += params.vtk_interval;
            }
            took_frame = true;
        }
        if taken == 0 && !took_snap && !took_frame {
            // The device's clock says t_end is reached.
            break;
        }
        if let Some(b) = &bar {
            b.set_position((gpu.time * 1e4).round() as u64);
            b.set_message(format!(
                "{:.4} s, step {}, Δt = {:.2e} s",
                gpu.time, gpu.step, gpu.last_dt
            ));
        }
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall = t_start.elapsed().as_secs_f64();
    if opts.vtk {
        if error.is_none() {
            frame(&state, gpu.time)?;
        }
        write_pvd(&dir.join("dam_break.pvd"), &vtk_frames).map_err(|e| io_err(&dir, e))?;
    }
    let mut summary = summarize(params, &gpu, &state, &series, wall, mass0, error.as_ref());
    summary.wall_layer.clone_from(&profiles.layers);
    write_outputs(&dir, &summary, &series).map_err(GpuError::Fluid)?;
    write_wall_profile(&dir, &profiles).map_err(GpuError::Fluid)?;
    let device = format!("{} (GPU, f32)", gpu.adapter_name());
    write_timings(&dir, &[(params.method.name(), &gpu.batches)], &device)?;
    let p = dir.join("gpu.json");
    let compute: f64 = gpu.batches.iter().map(|b| b.wall).sum();
    let info = serde_json::json!({
        "adapter": gpu.adapter_name(),
        "device_type": format!("{:?}", ctx.device_type),
        "timestamps": ctx.timestamps,
        "n_fluid": gpu.len(),
        "steps": gpu.step,
        "batch": batch,
        "wall_s": wall,
        "compute_s": compute,
        "particle_steps_per_s_compute": if compute > 0.0 { gpu.len() as f64 * gpu.step as f64 / compute } else { 0.0 },
        "timings_s": gpu.timings,
        "batches": gpu.batches,
    });
    write_atomic(&p, serde_json::to_string_pretty(&info).unwrap().as_bytes())
        .map_err(|e| io_err(&p, e))?;
    Ok(GpuRun {
        result: RunResult {
            summary,
            series,
            state: state.cast::<f64>(),
            error,
            timing_samples: vec![],
        },
        batches: gpu.batches.clone(),
    })
}

fn summarize(
    params: &Params,
    gpu: &GpuSimulation,
    state: &State<f32>,
    series: &[Sample],
    wall: f64,
    mass0: f64,
    error: Option<&FluidError>,
) -> Summary {
    let rec = RunRecord {
        backend: "gpu",
        adapter: Some(gpu.adapter_name().to_string()),
        precision: "f32",
        n_fluid: gpu.len(),
        time: gpu.time,
        steps: gpu.step,
        timings: gpu.timings,
        mls_fallbacks: gpu.fallbacks,
        sph_fallbacks: gpu.sph_fallbacks,
        neighbor_builds: gpu.builds,
        mass: state.total_mass(),
        mass0,
        wall,
    };
    summary_of(params, rec, series, error)
}

/// Per-interval timings from cumulative CPU samples `(t, step, timings)` (as
/// `fluid::dam_break::RunResult::timing_samples`), merging samples until an interval has at
/// least `every` steps, so that the CPU's Figure 4 has the GPU's shape.
pub fn batches_from_samples(samples: &[(f64, usize, Timings)], every: usize) -> Vec<GpuTimings> {
    let mut out = vec![];
    let Some(&(_, mut s0, mut c0)) = samples.first() else {
        return out;
    };
    for (k, &(t, step, c)) in samples.iter().enumerate().skip(1) {
        if step - s0 >= every.max(1) || k + 1 == samples.len() {
            if step > s0 {
                let d = |a: f64, b: f64| (a - b).max(0.0);
                out.push(GpuTimings {
                    t,
                    steps: step - s0,
                    neighbors: d(c.neighbors, c0.neighbors),
                    forces: d(c.forces, c0.forces),
                    integrate: d(c.integrate, c0.integrate),
                    wall: d(
                        c.neighbors + c.forces + c.integrate,
                        c0.neighbors + c0.forces + c0.integrate,
                    ),
                });
            }
            s0 = step;
            c0 = c;
        }
    }
    out
}

/// Writes `timings.csv` and `timings.png` (Figure 4) of one or more runs into `dir`.
pub fn write_timings(
    dir: &Path,
    runs: &[(&str, &[GpuTimings])],
    device: &str,
) -> Result<(), GpuError> {
    let p = dir.join("timings.csv");
    write_atomic(&p, timings_csv(runs).as_bytes()).map_err(|e| io_err(&p, e))?;
    let p = dir.join("timings.png");
    timings_png(&p, runs, device).map_err(|e| io_err(&p, e))
}

/// Bins of simulated time for Figure 4: `(t_mid, steps, neighbours, forces, integration)` with
/// the times per iteration (s) averaged over the bin, and the cumulative step count at its end.
pub fn binned(batches: &[GpuTimings], bins: usize) -> Vec<(f64, usize, f64, f64, f64)> {
    let t_max = batches.last().map(|b| b.t).unwrap_or(0.0);
    if t_max <= 0.0 || bins == 0 {
        return vec![];
    }
    let mut acc = vec![(0usize, 0.0, 0.0, 0.0); bins];
    let mut cumulative = vec![0usize; bins];
    let mut total = 0;
    for b in batches {
        let k = (((b.t / t_max) * bins as f64).ceil() as usize).clamp(1, bins) - 1;
        acc[k].0 += b.steps;
        acc[k].1 += b.neighbors;
        acc[k].2 += b.forces;
        acc[k].3 += b.integrate;
        total += b.steps;
        cumulative[k] = total;
    }
    let mut out = vec![];
    let mut last = 0;
    for k in 0..bins {
        let (s, n, f, i) = acc[k];
        if cumulative[k] > 0 {
            last = cumulative[k];
        }
        if s > 0 {
            let d = s as f64;
            out.push((
                (k as f64 + 0.5) * t_max / bins as f64,
                last,
                n / d,
                f / d,
                i / d,
            ));
        }
    }
    out
}

/// `timings.csv`: per batch, the simulated time, steps, cumulative steps and the time per
/// iteration of each phase (s), for one or more runs.
pub fn timings_csv(runs: &[(&str, &[GpuTimings])]) -> String {
    let mut s = String::from(
        "method,t,steps,cumulative_steps,neighbors_per_step_s,forces_per_step_s,integrate_per_step_s,wall_per_step_s\n",
    );
    for (m, batches) in runs {
        let mut total = 0;
        for b in batches.iter() {
            if b.steps == 0 {
                continue;
            }
            total += b.steps;
            let d = b.steps as f64;
            let _ = writeln!(
                s,
                "{m},{:.6},{},{},{:.6e},{:.6e},{:.6e},{:.6e}",
                b.t,
                b.steps,
                total,
                b.neighbors / d,
                b.forces / d,
                b.integrate / d,
                b.wall / d
            );
        }
    }
    s
}

/// The paper's Figure 4: for each run (side by side), the average time per iteration of the
/// neighbour list, forces and integration against simulated time (top), and the iteration
/// count (bottom).
pub fn timings_png(
    path: &Path,
    runs: &[(&str, &[GpuTimings])],
    device: &str,
) -> Result<(), String> {
    use plotters::prelude::*;
    let cols = runs.len().max(1);
    let root = BitMapBackend::new(path, (520 * cols as u32, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let (title, body) = root.split_vertically(52);
    for (k, line) in [
        "Figure 4: time per iteration and iterations against simulated time".to_string(),
        device.to_string(),
    ]
    .iter()
    .enumerate()
    {
        title
            .draw(&Text::new(
                line.clone(),
                (10, 6 + 22 * k as i32),
                ("sans-serif", 17),
            ))
            .map_err(|e| e.to_string())?;
    }
    let panels = body.split_evenly((2, cols));
    for (c, (name, batches)) in runs.iter().enumerate() {
        let bins = binned(batches, 40);
        let t_max = batches.last().map(|b| b.t).unwrap_or(1.0).max(1e-9);
        let y_max = bins
            .iter()
            .map(|b| b.2.max(b.3).max(b.4))
            .fold(0.0f64, f64::max)
            .max(1e-9)
            * 1e3
            * 1.15;
        let mut ch = ChartBuilder::on(&panels[c])
            .caption(format!("{name}: time per iteration"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t_max, 0.0..y_max)
            .map_err(|e| e.to_string())?;
        ch.configure_mesh()
            .x_desc("t (s)")
            .y_desc("ms / iteration")
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, (label, color)) in [
            ("neighbour list", BLUE),
            ("forces", RED),
            ("integration", GREEN),
        ]
        .into_iter()
        .enumerate()
        {
            let pts: Vec<(f64, f64)> = bins
                .iter()
                .map(|b| (b.0, 1e3 * [b.2, b.3, b.4][k]))
                .collect();
            ch.draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color));
        }
        ch.configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        let total = bins.last().map(|b| b.1).unwrap_or(0).max(1) as f64;
        let mut ch = ChartBuilder::on(&panels[cols + c])
            .caption(format!("{name}: iterations"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(0.0..t_max, 0.0..total * 1.1)
            .map_err(|e| e.to_string())?;
        ch.configure_mesh()
            .x_desc("t (s)")
            .y_desc("iterations")
            .draw()
            .map_err(|e| e.to_string())?;
        let mut pts = vec![(0.0, 0.0)];
        let mut cum = 0usize;
        for b in batches.iter() {
            cum += b.steps;
            pts.push((b.t, cum as f64));
        }
        ch.draw_series(LineSeries::new(pts, BLACK.stroke_width(2)))
            .map_err(|e| e.to_string())?;
    }
    root.present().map_err(|e| e.to_string())
}
