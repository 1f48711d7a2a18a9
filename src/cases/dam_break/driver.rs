//! The dam-break driver: one loop over any [`Backend`], with its progress bar, diagnostic
//! samples, snapshots and VTU frames.

use super::gauges::{Sample, measure};
use super::snapshots::{write_snapshots, write_vtu_state};
use super::summary::{
    RunRecord, Summary, WallProfiles, summary_of, write_outputs, write_wall_profile,
};
use crate::Real;
use crate::cases::dam_break::geometry::water_column;
use crate::fluid::backend::{Backend, Counters};
use crate::fluid::eos::Tait;
use crate::fluid::params::{Method, Params};
use crate::fluid::sim::MAX_STEPS;
use crate::fluid::sim::{FluidError, Simulation, Timings};
use crate::io::vtk::write_pvd;
use crate::io::{IoFailure, RunFolder, create_dir};
use crate::mls::{Dim, MlsDim};
use crate::neighbors::cell_list;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Where and how to write a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Root output folder (the method's folder is created under it).
    pub out_dir: PathBuf,
    /// Write the VTU series.
    pub vtk: bool,
    /// Draw the density snapshots.
    pub snapshots: bool,
    /// Show a progress bar.
    pub progress: bool,
    /// Advance this run in turn with others in simulated time ([`Pace`]); `None`: alone.
    pub pace: Option<Pace>,
    /// Draw the progress bar in this group (runs side by side, one line each); `None`: alone.
    pub progress_group: Option<indicatif::MultiProgress>,
}

/// Runs advanced in turn in simulated time, each in its own thread (`dam_break --method all
/// --interleave`): before each of its steps a run waits until its simulated time is the
/// smallest of the runs still going (ties go to the lower index), so only one run works at a
/// time and the runs stay within one step of each other. They then share the machine's state
/// minute by minute, and their per-step costs can be compared without the drift between runs
/// made one after the other (10–50 % on shared machines). The results are those of the runs
/// made alone (nothing is shared but the turn); each run's `wall_s` counts its own time, not
/// its waits.
#[derive(Clone, Debug)]
pub struct Pace {
    shared: std::sync::Arc<PaceShared>,
    id: usize,
}

#[derive(Debug)]
struct PaceShared {
    /// The simulated time of each run; `+∞` once a run has finished.
    times: std::sync::Mutex<Vec<f64>>,
    turn: std::sync::Condvar,
}

impl Pace {
    /// One pace for each of `n` runs, sharing their turn.
    pub fn group(n: usize) -> Vec<Pace> {
        let shared = std::sync::Arc::new(PaceShared {
            times: std::sync::Mutex::new(vec![0.0; n]),
            turn: std::sync::Condvar::new(),
        });
        (0..n)
            .map(|id| Pace {
                shared: shared.clone(),
                id,
            })
            .collect()
    }

    /// Records this run's simulated time `t` and blocks until it is this run's turn; returns
    /// the seconds waited.
    pub fn wait_turn(&self, t: f64) -> f64 {
        let t0 = Instant::now();
        let sh = &self.shared;
        let mut times = sh.times.lock().unwrap_or_else(|e| e.into_inner());
        times[self.id] = t;
        sh.turn.notify_all();
        let behind = |times: &[f64]| {
            times
                .iter()
                .enumerate()
                .any(|(k, &u)| k != self.id && (u < t || (u == t && k < self.id)))
        };
        while behind(&times) {
            times = sh.turn.wait(times).unwrap_or_else(|e| e.into_inner());
        }
        t0.elapsed().as_secs_f64()
    }

    /// Marks this run as finished, so that the others no longer wait for it (idempotent).
    pub fn finish(&self) {
        let mut times = self.shared.times.lock().unwrap_or_else(|e| e.into_inner());
        times[self.id] = f64::INFINITY;
        self.shared.turn.notify_all();
    }

    /// A guard that calls [`finish`](Self::finish) when dropped, so that a run that fails
    /// before its loop, returns early or panics cannot keep the others waiting. [`run_with`]
    /// and [`drive`] hold one for the pace in their options; code that paces its own loops
    /// holds one for each.
    pub fn guard(&self) -> PaceGuard<'_> {
        PaceGuard(self)
    }
}

/// See [`Pace::guard`].
#[derive(Debug)]
pub struct PaceGuard<'a>(&'a Pace);

impl Drop for PaceGuard<'_> {
    fn drop(&mut self) {
        self.0.finish();
    }
}

/// What a run produced.
#[derive(Debug)]
pub struct RunResult {
    /// The summary (also written as `summary.json`).
    pub summary: Summary,
    /// The diagnostic series.
    pub series: Vec<Sample>,
    /// The error that stopped the run early, if any (outputs are written all the same).
    pub error: Option<FluidError>,
    /// `(t, step, cumulative timings)` at every diagnostic sample (the CPU's Figure 4).
    pub timing_samples: Vec<(f64, usize, Timings)>,
}

/// Runs the dam break of `params` on the CPU in precision `T` and publishes its outputs as
/// `opts.out_dir/<method>/` (see [`drive`]). Errors in the parameters are returned before
/// anything is written; a run that fails later publishes its outputs and returns them with the
/// error.
pub fn run<T: Real>(params: &Params, opts: &RunOptions) -> Result<RunResult, FluidError> {
    run_with::<T>(params, opts, |_, _| Ok(()))
}

/// [`run`], with `extra` writing more files into the run's folder (its first argument) before
/// it is published (the binary's CPU Figure 4).
pub fn run_with<T: Real>(
    params: &Params,
    opts: &RunOptions,
    extra: impl FnOnce(&Path, &RunResult) -> Result<(), IoFailure>,
) -> Result<RunResult, FluidError> {
    // `run_in` validates (an invalid `dim` takes the 2D branch and is rejected there).
    match params.case.dim {
        3 => run_in::<T, 3>(params, opts, extra),
        _ => run_in::<T, 2>(params, opts, extra),
    }
}

/// [`run_with`] in `D` dimensions.
pub fn run_in<T: Real, const D: usize>(
    params: &Params,
    opts: &RunOptions,
    extra: impl FnOnce(&Path, &RunResult) -> Result<(), IoFailure>,
) -> Result<RunResult, FluidError>
where
    Dim<D>: MlsDim<D>,
{
    // A run refused before its loop must not keep the runs paced with it waiting.
    let _paced = opts.pace.as_ref().map(Pace::guard);
    params.validate()?;
    super::resources::check_memory(params)?;
    let state = water_column::<T, D>(params);
    let mut sim = Simulation::<T, D>::new(params.clone(), state)?;
    drive_with(&mut sim, params, opts, |_, dir, r| extra(dir, r))
}

fn progress_bar(params: &Params, backend: &str) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new((params.case.t_end * 1e4).round() as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix} [{bar:30}] t = {msg} ({elapsed} elapsed, ETA {eta})",
        )
        .unwrap()
        .progress_chars("=> "),
    );
    let suffix = if backend == "cpu" { "" } else { " gpu" };
    b.set_prefix(format!("{:>8}{suffix}", params.numerics.method.name()));
    b
}

/// The diagnostics of the backend's current state (the backend's own neighbour list when it
/// has one, else a fluid-only list reaching `2h`, as [`measure`] needs).
fn sample_of<B: Backend<D>, const D: usize>(b: &B, p: &Params) -> Sample {
    let s = b.state();
    let own;
    let nl = match b.neighbor_list() {
        Some(nl) => nl,
        None => {
            let r = <B::Scalar as Real>::c((2.0 * p.numerics.h).max(1.5 * p.numerics.dp));
            own = cell_list(&s.pos, r).unwrap_or_default();
            &own
        }
    };
    // On the pool, as a step: `measure`'s parallel loops then fork from a worker.
    crate::fluid::sim::on_pool(|| measure(s, nl, p)).at(b.time(), b.steps(), b.last_dt())
}

/// Runs the dam break of `params` on `backend` (built from the same parameters, at `t = 0`) to
/// `t_end` and publishes its outputs as `opts.out_dir/<method>/`: the one driver loop of every
/// backend.
///
/// The outputs are written into a private staging folder and put in place whole at the end
/// ([`RunFolder`]): a reader sees the previous run's folder until then. A second run into the
/// same folder while this one is alive is refused. A run stopped by
/// [`crate::io::interrupt`] publishes what it has with `status: "interrupted"`; one that
/// returns an error (a file that cannot be written) leaves the previous folder as it was.
///
/// A one-step backend is sampled every `diag_every` steps, a batched one after every batch;
/// both are sampled at each snapshot time (the first state at or past it) and at the end. A run
/// that fails on the way (blow-up, singular matrix, a device error) writes its outputs up to
/// the failure and returns them with the error; a file that cannot be written stops the run
/// with [`FluidError::Io`].
pub fn drive<B: Backend<D>, const D: usize>(
    backend: &mut B,
    params: &Params,
    opts: &RunOptions,
) -> Result<RunResult, FluidError> {
    drive_with(backend, params, opts, |_, _, _| Ok(()))
}

/// [`drive`], with `extra` writing the backend's own files into the run's folder (its second
/// argument) before it is published (the GPU's timings and `gpu.json`).
pub fn drive_with<B: Backend<D>, const D: usize>(
    backend: &mut B,
    params: &Params,
    opts: &RunOptions,
    extra: impl FnOnce(&B, &Path, &RunResult) -> Result<(), IoFailure>,
) -> Result<RunResult, FluidError> {
    let folder = RunFolder::begin(
        &opts.out_dir.join(params.numerics.method.name()),
        "summary.json",
    )?;
    let mut result = drive_into(backend, params, opts, folder.path())?;
    result.summary.run_id = folder.run_id().to_string();
    result.summary.commit = folder.commit().to_string();
    super::summary::write_summary(folder.path(), &result.summary)?;
    extra(backend, folder.path(), &result)?;
    folder.publish()?;
    Ok(result)
}

/// The driver loop, writing into `dir` (an existing folder).
fn drive_into<B: Backend<D>, const D: usize>(
    backend: &mut B,
    params: &Params,
    opts: &RunOptions,
    dir: &Path,
) -> Result<RunResult, FluidError> {
    let dir = dir.to_path_buf();
    let mass0 = backend.state().total_mass();
    let batched = backend.batch() > 1;
    let bar = opts.progress.then(|| {
        let b = progress_bar(params, backend.name());
        match &opts.progress_group {
            Some(g) => g.add(b),
            None => b,
        }
    });
    let _paced = opts.pace.as_ref().map(Pace::guard);
    // The seconds spent waiting for the turn (`opts.pace`), left out of the run's wall time.
    let mut waited = 0.0;
    let mut wait_turn = |t: f64| {
        if let Some(p) = &opts.pace {
            waited += p.wait_turn(t);
        }
    };
    let mut series: Vec<Sample> = vec![];
    let mut snaps: Vec<f64> = params
        .output
        .snapshot_times
        .iter()
        .cloned()
        .filter(|&t| t <= params.case.t_end + 1e-12)
        .collect();
    snaps.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut next_snap = 0;
    let tait = Tait {
        rho0: <B::Scalar as Real>::c(params.physics.rho0),
        c0: <B::Scalar as Real>::c(params.sound_speed()),
        gamma: <B::Scalar as Real>::c(params.physics.gamma),
    };
    let mut vtk_frames: Vec<(f64, String)> = vec![];
    let vdir = dir.join("vtk");
    let mut frame = |b: &B| -> Result<(), FluidError> {
        let name = format!("frame_{:05}.vtu", vtk_frames.len());
        create_dir(&vdir)?;
        let path = vdir.join(&name);
        write_vtu_state(&path, b.state(), &tait).map_err(|e| IoFailure::new(&path, e))?;
        vtk_frames.push((b.time(), format!("vtk/{name}")));
        Ok(())
    };
    let mut next_vtk = 0.0;
    let t_start = Instant::now();
    wait_turn(backend.time());
    let cpu_start = crate::resources::cpu_times();
    let mut error = None;
    let mut timing_samples = vec![];
    let mut profiles = WallProfiles::default();
    let diag_s = std::cell::Cell::new(0.0f64);
    // `(t, step, cumulative counters)` at every sample: the timings give Figure 4, the
    // fallback counts the trust check's window.
    let record = |b: &B, series: &mut Vec<Sample>, samples: &mut Vec<(f64, usize, Counters)>| {
        let t0 = Instant::now();
        series.push(sample_of(b, params));
        samples.push((b.time(), b.steps(), b.counters()));
        diag_s.set(diag_s.get() + t0.elapsed().as_secs_f64());
    };
    let tag = if backend.name() == "cpu" {
        String::new()
    } else {
        format!(" ({})", backend.name())
    };
    // The state of step 0 gives the initial sample.
    if let Err(e) = backend.start() {
        error = Some(e);
    } else {
        record(backend, &mut series, &mut timing_samples);
    }
    let end_tol = backend.tolerance(params.case.t_end);
    let mut min_dt = f64::INFINITY;
    while error.is_none() && backend.time() < params.case.t_end - end_tol {
        wait_turn(backend.time());
        if crate::io::interrupt::requested() {
            error = Some(FluidError::Interrupted {
                step: backend.steps(),
                time: backend.time(),
            });
            break;
        }
        if opts.vtk && backend.time() >= next_vtk - backend.tolerance(next_vtk) {
            frame(backend)?;
            next_vtk += params.output.vtk_interval;
        }
        let mut stop = params.case.t_end;
        if let Some(&t) = snaps.get(next_snap) {
            stop = stop.min(t);
        }
        if opts.vtk {
            stop = stop.min(next_vtk);
        }
        let taken = match backend.advance(stop, backend.batch()) {
            Ok(k) => k,
            Err(e) => {
                error = Some(e);
                if batched {
                    record(backend, &mut series, &mut timing_samples);
                }
                break;
            }
        };
        let snap_tol = |t: f64| backend.tolerance(t).max(1e-9);
        let time = backend.time();
        let dt = backend.last_dt();
        if taken > 0 && dt > 0.0 {
            min_dt = min_dt.min(dt);
            // After the first step, and at the limit: would the run need too many steps?
            let needed = backend.steps() as f64 + (params.case.t_end - time).max(0.0) / dt;
            let first = backend.steps() == taken;
            if (first && needed > MAX_STEPS) || backend.steps() as f64 >= MAX_STEPS {
                error = Some(FluidError::StepTooSmall {
                    dt,
                    step: backend.steps(),
                    time,
                    t_end: params.case.t_end,
                    needed,
                    max: MAX_STEPS,
                });
                record(backend, &mut series, &mut timing_samples);
                break;
            }
        }
        let snap_due =
            next_snap < snaps.len() && time >= snaps[next_snap] - snap_tol(snaps[next_snap]);
        let sample_due = if batched {
            taken > 0
        } else {
            backend.steps() % params.output.diag_every == 0
        };
        if sample_due || snap_due {
            record(backend, &mut series, &mut timing_samples);
        }
        let mut took_snap = false;
        // A batched backend whose clock cannot advance to a snapshot time takes it where it is.
        while next_snap < snaps.len()
            && (time >= snaps[next_snap] - snap_tol(snaps[next_snap]) || (batched && taken == 0))
        {
            profiles.take(backend.state(), params, time);
            if opts.snapshots {
                let title = format!("{}{tag} — t = {time:.3} s", params.numerics.method.name());
                write_snapshots(&dir, snaps[next_snap], backend.state(), params, &title)
                    .map_err(|(path, e)| IoFailure::other(&path, e))?;
            }
            next_snap += 1;
            took_snap = true;
        }
        if taken == 0 && !took_snap {
            if opts.vtk && stop == next_vtk {
                // The clock stopped just short of a frame time: write the frame here.
                frame(backend)?;
                next_vtk += params.output.vtk_interval;
                continue;
            }
            // The backend's clock says t_end is reached.
            break;
        }
        if let Some(b) = &bar {
            b.set_position((time * 1e4).round() as u64);
            b.set_message(format!(
                "{time:.4} s, step {}, Δt = {:.2e} s",
                backend.steps(),
                backend.last_dt()
            ));
        }
    }
    if series.last().map(|s| s.step) != Some(backend.steps())
        && matches!(error, None | Some(FluidError::Interrupted { .. }))
    {
        record(backend, &mut series, &mut timing_samples);
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall = t_start.elapsed().as_secs_f64() - waited;
    if opts.vtk {
        if error.is_none() {
            frame(backend)?;
        }
        let path = dir.join("dam_break.pvd");
        write_pvd(&path, &vtk_frames).map_err(|e| IoFailure::new(&path, e))?;
    }
    let rec = RunRecord {
        backend: backend.name(),
        adapter: backend.adapter(),
        precision: backend.precision(),
        n_fluid: backend.state().len(),
        time: backend.time(),
        steps: backend.steps(),
        counters: backend.counters(),
        mass: backend.state().total_mass(),
        mass0,
        wall,
        min_dt: if min_dt.is_finite() { min_dt } else { 0.0 },
        diagnostics: diag_s.get(),
        counters_at: timing_samples.iter().map(|&(t, _, c)| (t, c)).collect(),
        interleaved: opts.pace.is_some(),
        cpu_steal: cpu_start
            .zip(crate::resources::cpu_times())
            .and_then(|(a, b)| crate::resources::steal_fraction(a, b)),
    };
    let mut summary = summary_of(params, rec, &series, error.as_ref());
    summary.wall_layer.clone_from(&profiles.layers);
    write_outputs(&dir, &summary, &series)?;
    write_wall_profile(&dir, &profiles)?;
    Ok(RunResult {
        summary,
        series,
        error,
        timing_samples: timing_samples
            .into_iter()
            .map(|(t, step, c)| (t, step, c.timings))
            .collect(),
    })
}

/// The methods a `--method` value selects (`all` for the three).
pub fn methods_of(arg: &str) -> Result<Vec<Method>, String> {
    if arg == "all" {
        Ok(Method::ALL.to_vec())
    } else {
        Method::parse(arg).map(|m| vec![m])
    }
}
