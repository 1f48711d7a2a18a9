//! The dam-break driver: runs one method to `t_end` and writes its outputs.
//!
//! Under `<out>/<method>/`:
//! - `summary.json`: method, backend, precision, sizes, steps, timings, the Table 1–2 crossing
//!   times, mass drift, largest density ratio, and `status` (`"completed"` or `"failed"` with the
//!   error);
//! - `series.csv`: `t,step,dt,front_z,column_h,kinetic_energy,max_density_ratio,column_near,`
//!   `column_wall,density_noise` every `diag_every` steps and at the snapshot times
//!   (`front_z` = `Z/a`; `column_h`, `column_near`, `column_wall` = `H/H_0` from the gauge at
//!   `0.2 a`, the gauge at `2h` and the wall particle, see [`super::diagnostics`]);
//! - `density_t*.png`: density-coloured snapshots (fixed colour scale shared by all methods);
//! - `density_dev_t*.png`: the same snapshots coloured by `ρ − ρ_H`, the departure from the
//!   hydrostatic density below the local free surface ([`hydrostatic_deviation`]), on a
//!   symmetric scale shared by all methods ([`DEVIATION_SCALE`]);
//! - `wall_profile.csv`: `t,x,v_y,count`, the vertical velocity next to the left wall at the
//!   snapshot times ([`super::diagnostics::wall_profile`]); its layer thickness is
//!   `summary.json`'s `wall_layer`;
//! - `tables.md`: Tables 1 and 2 with the experiment's range, the paper's value and ours;
//! - with VTK on, `vtk/frame_*.vtu` and `dam_break.pvd` (ParaView).
//!
//! Every file is written to a temporary name and renamed, so a failed run leaves valid files.

use super::diagnostics::{Sample, crossing_time, measure};
use super::eos::Tait;
use super::params::{Method, Params};
use super::sim::{FluidError, Simulation, Timings};
use super::state::{State, water_column};
use crate::Real;
use serde::Serialize;
use std::fmt::Write as _;
use std::io;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The paper's Tables 1 and 2 (`experiments/martin_moyce_tables.csv`).
pub const TABLES_CSV: &str = include_str!("../../experiments/martin_moyce_tables.csv");

/// One row of Tables 1–2.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableRow {
    /// `front` (Table 1, `Z/a`) or `column` (Table 2, `H/H_0`).
    pub front: bool,
    /// The value reached.
    pub value: f64,
    /// Experimental range of `T`.
    pub exp: (f64, f64),
    /// The paper's `T` for sph, mls-corr, mls.
    pub paper: [f64; 3],
}

impl TableRow {
    /// The run's `T` for this row (`None` if never reached); Table 2 from the gauge at `0.2 a`.
    pub fn time_in(&self, s: &Summary) -> Option<f64> {
        let list = if self.front { &s.front } else { &s.column };
        Self::find(list, self.value)
    }

    /// The run's `T` for a Table 2 row from another column measure (`near`: the gauge at `2h`;
    /// else the highest particle at the wall); `None` for Table 1 rows.
    pub fn column_time_in(&self, s: &Summary, near: bool) -> Option<f64> {
        if self.front {
            return None;
        }
        Self::find(
            if near { &s.column_near } else { &s.column_wall },
            self.value,
        )
    }

    fn find(list: &[Crossing], value: f64) -> Option<f64> {
        list.iter()
            .find(|c| (c.value - value).abs() < 1e-9)
            .and_then(|c| c.t_nd)
    }

    /// How far `t` lies outside the experimental range: negative below it, positive above,
    /// 0 inside.
    pub fn outside(&self, t: f64) -> f64 {
        if t < self.exp.0 {
            t - self.exp.0
        } else {
            (t - self.exp.1).max(0.0)
        }
    }
}

/// Parses [`TABLES_CSV`].
pub fn table_rows() -> Vec<TableRow> {
    TABLES_CSV
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("quantity") && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let n = |k: usize| f[k].trim().parse::<f64>().expect("table value");
            TableRow {
                front: f[0] == "front",
                value: n(1),
                exp: (n(2), n(3)),
                paper: [n(4), n(5), n(6)],
            }
        })
        .collect()
}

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
}

/// A crossing time of Tables 1–2.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Crossing {
    /// The value of `Z/a` or `H/H_0`.
    pub value: f64,
    /// Time (s) at which it is first reached (None: never).
    #[serde(default)]
    pub t: Option<f64>,
    /// Non-dimensional time at which it is first reached (None: never).
    pub t_nd: Option<f64>,
}

/// The wall's held-back layer at one snapshot (`summary.json`'s `wall_layer`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct LayerPoint {
    /// Time (s).
    pub t: f64,
    /// Where `|v_y|` reaches 90 % of its value at `0.2 a` (m); None without a profile.
    pub thickness: Option<f64>,
    /// `|v_y|` at `0.2 a` (m/s).
    pub v_ref: f64,
}

/// Wall profiles `(t, x, v_y, count)` taken at the snapshot times, and their layer thickness.
#[derive(Clone, Debug, Default)]
pub struct WallProfiles {
    /// The rows of `wall_profile.csv`.
    pub rows: Vec<(f64, f64, f64, usize)>,
    /// One point per snapshot.
    pub layers: Vec<LayerPoint>,
}

impl WallProfiles {
    /// Takes the profile of `state` at time `t` (the column height from the gauge).
    pub fn take<T: Real>(&mut self, state: &State<T>, p: &Params, t: f64) {
        use super::diagnostics::{
            GAUGE_X_OVER_A, layer_thickness, reference_speed, surface_gauge, wall_profile,
        };
        let x_ref = GAUGE_X_OVER_A * p.column_width;
        let height = surface_gauge(state, x_ref, p.h, p.dp);
        let prof = wall_profile(state, p, height);
        let v_ref = reference_speed(&prof, x_ref).unwrap_or(0.0);
        self.layers.push(LayerPoint {
            t,
            thickness: layer_thickness(&prof, x_ref),
            v_ref,
        });
        self.rows
            .extend(prof.into_iter().map(|(x, v, n)| (t, x, v, n)));
    }

    /// `wall_profile.csv`: `t,x,v_y,count`.
    pub fn csv(&self) -> String {
        let mut s = String::from("t,x,v_y,count\n");
        for (t, x, v, n) in &self.rows {
            let _ = writeln!(s, "{t:.6},{x:.6},{v:.6e},{n}");
        }
        s
    }
}

/// The density noise at one instant (`summary.json`'s `density_noise`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct NoisePoint {
    /// Time (s).
    pub t: f64,
    /// RMS of `(ρ_i − ρ̄_i)/ρ_0` over the main body.
    pub rms: f64,
}

/// Phase timings in `summary.json`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct TimingsJson {
    /// Ghosts, sorting, neighbour lists (s).
    pub neighbors: f64,
    /// Force evaluations (s).
    pub forces: f64,
    /// Integration and checks (s).
    pub integrate: f64,
}

/// `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Summary {
    /// `sph`, `mls-corr` or `mls`.
    pub method: String,
    /// `cpu` or `gpu`.
    pub backend: String,
    /// GPU adapter name (GPU runs only).
    pub adapter: Option<String>,
    /// `f64` or `f32`.
    pub precision: String,
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// Particle spacing (m).
    pub dp: f64,
    /// Smoothing length (m).
    pub h: f64,
    /// Requested end time (s).
    pub t_end: f64,
    /// Time reached (s).
    pub t_reached: f64,
    /// Steps taken.
    pub steps: usize,
    /// Wall-clock time of the run (s).
    pub wall_s: f64,
    /// `n_fluid · steps / wall_s`.
    pub particle_steps_per_s: f64,
    /// Wall-clock time per step (s).
    pub step_s: f64,
    /// Timings per phase (s).
    pub timings_s: TimingsJson,
    /// Table 1: times at which `Z/a` reaches each value, `T = t √(2g/a)`.
    pub front: Vec<Crossing>,
    /// Table 2: times at which `H/H_0` (the free-surface gauge at `0.2 a`) falls to each value,
    /// `T = t √(g/a)`.
    pub column: Vec<Crossing>,
    /// Table 2 from the gauge at `2h` (inside the wall's boundary layer).
    #[serde(default)]
    pub column_near: Vec<Crossing>,
    /// Table 2 from the highest main-body particle within `Δp` of the wall (the film).
    #[serde(default)]
    pub column_wall: Vec<Crossing>,
    /// Density noise at each snapshot time and at the end.
    #[serde(default)]
    pub density_noise: Vec<NoisePoint>,
    /// The thickness of the layer the left wall holds back, at each snapshot time.
    #[serde(default)]
    pub wall_layer: Vec<LayerPoint>,
    /// Relative change of the total mass.
    pub mass_drift: f64,
    /// Largest `ρ/ρ_0` seen at any diagnostic sample.
    pub max_density_ratio: f64,
    /// MLS solver.
    pub solver: String,
    /// Rows solved by the pseudo-inverse after an LDLᵀ failure.
    pub mls_fallbacks: usize,
    /// Neighbour-list builds.
    pub neighbor_builds: usize,
    /// Particle evaluations that used plain SPH (fewer than `min_mls_neighbors` neighbours).
    #[serde(default)]
    pub sph_fallbacks: usize,
    /// `completed` or `failed`.
    pub status: String,
    /// The error that stopped a failed run.
    pub error: Option<String>,
    /// The parameters of the run.
    pub params: Params,
}

/// Writes `contents` to `path` atomically (temporary name, then rename).
pub use crate::report::write_atomic;

fn tmp_name(path: &Path) -> PathBuf {
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    crate::report::tmp_path(path, &ext)
}

/// What a run produced.
#[derive(Debug)]
pub struct RunResult {
    /// The summary (also written as `summary.json`).
    pub summary: Summary,
    /// The diagnostic series.
    pub series: Vec<Sample>,
    /// The final state.
    pub state: State<f64>,
    /// The error that stopped the run early, if any (outputs are written all the same).
    pub error: Option<FluidError>,
    /// `(t, step, cumulative timings)` at every diagnostic sample (the CPU's Figure 4).
    pub timing_samples: Vec<(f64, usize, Timings)>,
}

/// Runs the dam break of `params` in precision `T` and writes its outputs under
/// `opts.out_dir/<method>/`. Errors in the parameters are returned before anything is written;
/// a run that fails later writes its outputs and returns them with the error.
pub fn run<T: Real>(params: &Params, opts: &RunOptions) -> Result<RunResult, FluidError> {
    params.validate()?;
    let state = water_column::<T>(params);
    let mut sim = Simulation::new(params.clone(), state)?;
    let dir = opts.out_dir.join(params.method.name());
    std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    let mass0 = sim.state.total_mass();

    let bar = if opts.progress {
        let b = indicatif::ProgressBar::new((params.t_end * 1e4).round() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{prefix} [{bar:30}] t = {msg} ({elapsed} elapsed, ETA {eta})",
            )
            .unwrap()
            .progress_chars("=> "),
        );
        b.set_prefix(format!("{:>8}", params.method.name()));
        Some(b)
    } else {
        None
    };

    let mut series: Vec<Sample> = vec![];
    let mut snaps: Vec<f64> = params
        .snapshot_times
        .iter()
        .cloned()
        .filter(|&t| t <= params.t_end + 1e-12)
        .collect();
    snaps.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let mut next_snap = 0;
    let mut vtk_frames: Vec<(f64, String)> = vec![];
    let mut next_vtk = 0.0;
    let t_start = Instant::now();
    let mut error = None;
    let mut timing_samples = vec![];
    let mut profiles = WallProfiles::default();
    let record = |sim: &Simulation<T>, series: &mut Vec<Sample>| {
        series.push(measure(&sim.state, &sim.nl, params).at(sim.time, sim.step, sim.last_dt));
    };
    // The list of step 0 gives the initial sample.
    if let Err(e) = sim.prepare() {
        error = Some(e);
    } else {
        record(&sim, &mut series);
        timing_samples.push((sim.time, sim.step, sim.timings));
    }
    while error.is_none() && sim.time < params.t_end - 1e-12 {
        if opts.vtk && sim.time >= next_vtk - 1e-12 {
            let name = format!("frame_{:05}.vtu", vtk_frames.len());
            let vdir = dir.join("vtk");
            std::fs::create_dir_all(&vdir).map_err(|e| io_err(&vdir, e))?;
            write_vtu(&vdir.join(&name), &sim).map_err(|e| io_err(&vdir, e))?;
            vtk_frames.push((sim.time, format!("vtk/{name}")));
            next_vtk += params.vtk_interval;
        }
        match sim.step() {
            Ok(_) => {}
            Err(e) => {
                error = Some(e);
                break;
            }
        }
        let snap_due = next_snap < snaps.len() && sim.time >= snaps[next_snap] - 1e-9;
        if sim.step % params.diag_every == 0 || snap_due {
            record(&sim, &mut series);
            timing_samples.push((sim.time, sim.step, sim.timings));
        }
        while next_snap < snaps.len() && sim.time >= snaps[next_snap] - 1e-9 {
            profiles.take(&sim.state, params, sim.time);
            if opts.snapshots {
                let title = format!("{} — t = {:.3} s", params.method.name(), sim.time);
                write_snapshots(&dir, snaps[next_snap], &sim.state, params, &title)
                    .map_err(|(path, e)| io_err(&path, io::Error::other(e)))?;
            }
            next_snap += 1;
        }
        if let Some(b) = &bar {
            b.set_position((sim.time * 1e4).round() as u64);
            b.set_message(format!(
                "{:.4} s, step {}, Δt = {:.2e} s",
                sim.time, sim.step, sim.last_dt
            ));
        }
    }
    if error.is_none() && series.last().map(|s| s.step) != Some(sim.step) {
        record(&sim, &mut series);
        timing_samples.push((sim.time, sim.step, sim.timings));
    }
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    let wall = t_start.elapsed().as_secs_f64();
    if opts.vtk && error.is_none() {
        let name = format!("frame_{:05}.vtu", vtk_frames.len());
        write_vtu(&dir.join("vtk").join(&name), &sim).map_err(|e| io_err(&dir, e))?;
        vtk_frames.push((sim.time, format!("vtk/{name}")));
    }
    if opts.vtk {
        write_pvd(&dir.join("dam_break.pvd"), &vtk_frames).map_err(|e| io_err(&dir, e))?;
    }

    let mut summary = summarize(params, &sim, &series, wall, mass0, T::NAME, error.as_ref());
    summary.wall_layer.clone_from(&profiles.layers);
    write_outputs(&dir, &summary, &series)?;
    write_wall_profile(&dir, &profiles)?;
    Ok(RunResult {
        summary,
        series,
        state: sim.state.cast::<f64>(),
        error,
        timing_samples,
    })
}

fn io_err(path: &Path, e: io::Error) -> FluidError {
    FluidError::Config(super::params::ConfigError {
        key: "--out".into(),
        message: format!(
            "cannot write {}: {e}; choose a writable output folder",
            path.display()
        ),
    })
}

/// What a backend reports about a finished (or failed) run, for [`summary_of`].
#[derive(Clone, Debug)]
pub struct RunRecord<'a> {
    /// `cpu` or `gpu`.
    pub backend: &'a str,
    /// The GPU adapter's name.
    pub adapter: Option<String>,
    /// `f64` or `f32`.
    pub precision: &'a str,
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// Time reached (s).
    pub time: f64,
    /// Steps taken.
    pub steps: usize,
    /// Cumulative phase timings (s).
    pub timings: Timings,
    /// Pseudo-inverse fallbacks.
    pub mls_fallbacks: usize,
    /// Plain-SPH fallbacks.
    pub sph_fallbacks: usize,
    /// Neighbour-list builds.
    pub neighbor_builds: usize,
    /// Total mass at the end.
    pub mass: f64,
    /// Total mass at the start.
    pub mass0: f64,
    /// Wall-clock time (s).
    pub wall: f64,
}

/// Builds `summary.json` from a backend's record and the diagnostic series (both backends).
pub fn summary_of(
    params: &Params,
    rec: RunRecord<'_>,
    series: &[Sample],
    error: Option<&FluidError>,
) -> Summary {
    let g = params.gravity;
    let a = params.column_width;
    let front_series: Vec<(f64, f64)> = series
        .iter()
        .map(|s| (s.t * (2.0 * g / a).sqrt(), s.front))
        .collect();
    let rows = table_rows();
    let col_scale = (g / a).sqrt();
    let column_of = |f: fn(&Sample) -> f64| -> Vec<(f64, f64)> {
        series.iter().map(|s| (s.t * col_scale, f(s))).collect()
    };
    let (column_series, near_series, wall_series) = (
        column_of(|s| s.column),
        column_of(|s| s.column_near),
        column_of(|s| s.column_wall),
    );
    let crossings = |front: bool, series: &[(f64, f64)]| -> Vec<Crossing> {
        let scale = if front {
            (2.0 * g / a).sqrt()
        } else {
            col_scale
        };
        rows.iter()
            .filter(|r| r.front == front)
            .map(|r| {
                let t_nd = crossing_time(series, r.value, front);
                Crossing {
                    value: r.value,
                    t: t_nd.filter(|_| scale > 0.0).map(|t| t / scale),
                    t_nd,
                }
            })
            .collect()
    };
    // The density noise at each snapshot time (the first sample at or after it) and at the end.
    let mut density_noise: Vec<NoisePoint> = vec![];
    let mut noise_at = |s: &Sample| {
        if density_noise.last().is_none_or(|p| p.t < s.t) {
            density_noise.push(NoisePoint {
                t: s.t,
                rms: s.density_noise,
            });
        }
    };
    for &ts in &params.snapshot_times {
        if let Some(s) = series.iter().find(|s| s.t >= ts - 1e-9) {
            noise_at(s);
        }
    }
    if let Some(s) = series.last() {
        noise_at(s);
    }
    let Timings {
        neighbors,
        forces,
        integrate,
    } = rec.timings;
    let (n, steps, wall) = (rec.n_fluid, rec.steps, rec.wall);
    Summary {
        method: params.method.name().into(),
        backend: rec.backend.into(),
        adapter: rec.adapter,
        precision: rec.precision.into(),
        n_fluid: n,
        dp: params.dp,
        h: params.h,
        t_end: params.t_end,
        t_reached: rec.time,
        steps,
        wall_s: wall,
        particle_steps_per_s: if wall > 0.0 {
            n as f64 * steps as f64 / wall
        } else {
            0.0
        },
        step_s: if steps > 0 { wall / steps as f64 } else { 0.0 },
        timings_s: TimingsJson {
            neighbors,
            forces,
            integrate,
        },
        front: crossings(true, &front_series),
        column: crossings(false, &column_series),
        column_near: crossings(false, &near_series),
        column_wall: crossings(false, &wall_series),
        density_noise,
        wall_layer: vec![],
        mass_drift: (rec.mass - rec.mass0) / rec.mass0,
        max_density_ratio: series
            .iter()
            .fold(0.0f64, |m, s| m.max(s.max_density_ratio)),
        solver: params.solver.name().into(),
        mls_fallbacks: rec.mls_fallbacks,
        sph_fallbacks: rec.sph_fallbacks,
        neighbor_builds: rec.neighbor_builds,
        status: if error.is_some() {
            "failed".into()
        } else {
            "completed".into()
        },
        error: error.map(|e| e.to_string()),
        params: params.clone(),
    }
}

/// Builds the summary of a CPU run.
pub fn summarize<T: Real>(
    params: &Params,
    sim: &Simulation<T>,
    series: &[Sample],
    wall: f64,
    mass0: f64,
    precision: &str,
    error: Option<&FluidError>,
) -> Summary {
    let rec = RunRecord {
        backend: "cpu",
        adapter: None,
        precision,
        n_fluid: sim.state.len(),
        time: sim.time,
        steps: sim.step,
        timings: sim.timings,
        mls_fallbacks: sim.fallbacks,
        sph_fallbacks: sim.sph_fallbacks,
        neighbor_builds: sim.builds,
        mass: sim.state.total_mass(),
        mass0,
        wall,
    };
    summary_of(params, rec, series, error)
}

/// Writes `summary.json`, `series.csv` and `tables.md` into `dir`.
pub fn write_outputs(dir: &Path, summary: &Summary, series: &[Sample]) -> Result<(), FluidError> {
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    let p = dir.join("summary.json");
    write_atomic(&p, json.as_bytes()).map_err(|e| io_err(&p, e))?;
    let mut csv = String::from(
        "t,step,dt,front_z,column_h,kinetic_energy,max_density_ratio,column_near,column_wall,density_noise\n",
    );
    for s in series {
        let _ = writeln!(
            csv,
            "{:.6},{},{:.6e},{:.6},{:.6},{:.6e},{:.6},{:.6},{:.6},{:.6e}",
            s.t,
            s.step,
            s.dt,
            s.front,
            s.column,
            s.kinetic_energy,
            s.max_density_ratio,
            s.column_near,
            s.column_wall,
            s.density_noise
        );
    }
    let p = dir.join("series.csv");
    write_atomic(&p, csv.as_bytes()).map_err(|e| io_err(&p, e))?;
    let p = dir.join("tables.md");
    write_atomic(&p, tables_markdown(&[summary]).as_bytes()).map_err(|e| io_err(&p, e))?;
    Ok(())
}

/// Writes `wall_profile.csv` into `dir`.
pub fn write_wall_profile(dir: &Path, profiles: &WallProfiles) -> Result<(), FluidError> {
    let p = dir.join("wall_profile.csv");
    write_atomic(&p, profiles.csv().as_bytes()).map_err(|e| io_err(&p, e))
}

fn fmt_t(t: Option<f64>) -> String {
    t.map(|v| format!("{v:.2}")).unwrap_or_else(|| "—".into())
}

/// Tables 1 and 2 in Markdown for one or more runs (one column of ours per run).
pub fn tables_markdown(runs: &[&Summary]) -> String {
    let rows = table_rows();
    let mut s = String::new();
    for (front, title, q, scale) in [
        (true, "Table 1 — surge front", "Z/a", "T = t √(2g/a)"),
        (false, "Table 2 — residual column", "H/H₀", "T = t √(g/a)"),
    ] {
        let _ = writeln!(s, "### {title} ({scale})\n");
        let mut head = format!("| {q} | experiment |");
        let mut rule = String::from("|---|---|");
        for r in runs {
            let _ = write!(
                head,
                " paper {} | ours {} | Δ to range |",
                r.method, r.method
            );
            rule.push_str("---|---|---|");
            if !front {
                let _ = write!(head, " at 2h | at the wall |");
                rule.push_str("---|---|");
            }
        }
        let _ = writeln!(s, "{head}\n{rule}");
        for row in rows.iter().filter(|r| r.front == front) {
            let mut line = format!("| {:.2} | {:.2} – {:.2} |", row.value, row.exp.0, row.exp.1);
            for r in runs {
                let k = match r.method.as_str() {
                    "sph" => 0,
                    "mls-corr" => 1,
                    _ => 2,
                };
                let ours = row.time_in(r);
                let delta = ours.map(|t| format!("{:+.2}", row.outside(t)));
                let _ = write!(
                    line,
                    " {:.2} | {} | {} |",
                    row.paper[k],
                    fmt_t(ours),
                    delta.unwrap_or_else(|| "—".into())
                );
                if !front {
                    let _ = write!(
                        line,
                        " {} | {} |",
                        fmt_t(row.column_time_in(r, true)),
                        fmt_t(row.column_time_in(r, false))
                    );
                }
            }
            let _ = writeln!(s, "{line}");
        }
        s.push('\n');
    }
    s.push_str(
        "Δ to range: how far our T lies outside the experimental range (0.00 inside it). Table 2 \
         takes H from the free-surface gauge at x = 0.2 a; \"at 2h\" is the same gauge at x = 2h, \
         inside the wall's boundary layer, and \"at the wall\" the highest particle within Δp of \
         the wall (the film that clings to it).\n",
    );
    s
}

/// The fixed density colour scale of all snapshots (kg/m³).
pub const DENSITY_SCALE: (f64, f64) = (990.0, 1020.0);

/// The fixed, symmetric colour scale of the `ρ − ρ_H` snapshots (kg/m³), chosen once for all
/// methods.
pub const DEVIATION_SCALE: f64 = 5.0;

/// `ρ_i − ρ_H(x_i, y_i)` for every particle, with `ρ_H` the Tait density of the hydrostatic
/// pressure `ρ_0 g (η(x) − y)` below the local free surface `η(x)`: the highest particle plus
/// `Δp/2` in vertical strips of width `2h` (a particle above every other in its strip, a drop or
/// the crest of a wave, has `ρ_H` of the depth `Δp/2`). At rest in a tank this is the density
/// error; in the dam break it also holds the dynamic pressure of the flow, smooth on the scale of
/// the column, while particle noise shows as a speckle.
pub fn hydrostatic_deviation<T: Real>(state: &State<T>, p: &Params) -> Vec<f64> {
    let w = 2.0 * p.h;
    let nx = (p.box_width / w).ceil().max(1.0) as usize;
    let strip = |x: f64| ((x / w).floor().max(0.0) as usize).min(nx - 1);
    let mut eta = vec![f64::NEG_INFINITY; nx];
    for x in &state.pos {
        let k = strip(x[0].f64());
        eta[k] = eta[k].max(x[1].f64() + 0.5 * p.dp);
    }
    let tait = Tait {
        rho0: p.rho0,
        c0: p.sound_speed(),
        gamma: p.gamma,
    };
    state
        .pos
        .iter()
        .zip(&state.rho)
        .map(|(x, r)| {
            let depth = (eta[strip(x[0].f64())] - x[1].f64()).max(0.0);
            r.f64() - tait.density(p.rho0 * p.gravity * depth)
        })
        .collect()
}

/// Writes `density_t{ts}.png` and `density_dev_t{ts}.png` of `state` into `dir`; on failure
/// returns the path and the error.
pub fn write_snapshots<T: Real>(
    dir: &Path,
    ts: f64,
    state: &State<T>,
    params: &Params,
    title: &str,
) -> Result<(), (PathBuf, String)> {
    let path = dir.join(format!("density_t{ts:.2}.png"));
    snapshot_png(&path, state, params, title).map_err(|e| (path.clone(), e))?;
    let path = dir.join(format!("density_dev_t{ts:.2}.png"));
    let dev = hydrostatic_deviation(state, params);
    let title = format!("{title}, ρ − ρ_H");
    field_png(
        &path,
        state,
        params,
        &title,
        &dev,
        (-DEVIATION_SCALE, DEVIATION_SCALE),
        "ρ − ρ_H (kg/m³)",
        diverging,
    )
    .map_err(|e| (path.clone(), e))
}

/// A diverging blue–white–red ramp for a symmetric scale (0.5 is white).
fn diverging(v: f64) -> plotters::style::RGBColor {
    let v = v.clamp(0.0, 1.0);
    let (lo, mid, hi) = (
        [33.0, 102.0, 172.0],
        [247.0, 247.0, 247.0],
        [178.0, 24.0, 43.0],
    );
    let (a, b, s) = if v < 0.5 {
        (lo, mid, v / 0.5)
    } else {
        (mid, hi, (v - 0.5) / 0.5)
    };
    let c = |k: usize| (a[k] + s * (b[k] - a[k])).round() as u8;
    plotters::style::RGBColor(c(0), c(1), c(2))
}

fn colormap(v: f64) -> plotters::style::RGBColor {
    // A perceptually ordered blue–green–yellow ramp (viridis-like control points).
    const STOPS: [(f64, [f64; 3]); 5] = [
        (0.0, [68.0, 1.0, 84.0]),
        (0.25, [59.0, 82.0, 139.0]),
        (0.5, [33.0, 145.0, 140.0]),
        (0.75, [94.0, 201.0, 98.0]),
        (1.0, [253.0, 231.0, 37.0]),
    ];
    let v = v.clamp(0.0, 1.0);
    for w in STOPS.windows(2) {
        let ((a, ca), (b, cb)) = (w[0], w[1]);
        if v <= b {
            let s = (v - a) / (b - a);
            let c = |k: usize| (ca[k] + s * (cb[k] - ca[k])).round() as u8;
            return plotters::style::RGBColor(c(0), c(1), c(2));
        }
    }
    plotters::style::RGBColor(253, 231, 37)
}

/// Draws the particles of `state` coloured by density on the fixed scale, with the box outline,
/// a colour bar and `title`, as a PNG at `path`.
pub fn snapshot_png<T: Real>(
    path: &Path,
    state: &State<T>,
    p: &Params,
    title: &str,
) -> Result<(), String> {
    let rho: Vec<f64> = state.rho.iter().map(|r| r.f64()).collect();
    field_png(
        path,
        state,
        p,
        title,
        &rho,
        DENSITY_SCALE,
        "ρ (kg/m³)",
        colormap,
    )
}

/// Draws the particles of `state` coloured by `values` on the scale `(lo, hi)` with `map`, the
/// box outline, a colour bar labelled `label` and `title`, as a PNG at `path`.
fn field_png<T: Real>(
    path: &Path,
    state: &State<T>,
    p: &Params,
    title: &str,
    values: &[f64],
    scale: (f64, f64),
    label: &str,
    map: fn(f64) -> plotters::style::RGBColor,
) -> Result<(), String> {
    use plotters::prelude::*;
    let tmp = tmp_name(path);
    {
        let root = BitMapBackend::new(&tmp, (900, 820)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (main, bar) = root.split_horizontally(800);
        let mut chart = ChartBuilder::on(&main)
            .caption(title, ("sans-serif", 22))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..p.box_width, 0.0..p.box_height)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .draw()
            .map_err(|e| e.to_string())?;
        let (lo, hi) = scale;
        let px_per_m = 740.0 / p.box_width;
        let radius = ((0.5 * p.dp * px_per_m).round() as i32).max(1);
        chart
            .draw_series(state.pos.iter().zip(values).map(|(x, r)| {
                let c = map((r - lo) / (hi - lo));
                Circle::new((x[0].f64(), x[1].f64()), radius, c.filled())
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![
                    (0.0, 0.0),
                    (p.box_width, 0.0),
                    (p.box_width, p.box_height),
                    (0.0, p.box_height),
                    (0.0, 0.0),
                ],
                BLACK.stroke_width(2),
            )))
            .map_err(|e| e.to_string())?;
        // Colour bar.
        let steps = 100;
        let (top, bottom) = (60, 760);
        for k in 0..steps {
            let y0 = bottom - (k + 1) * (bottom - top) / steps;
            let y1 = bottom - k * (bottom - top) / steps;
            bar.draw(&Rectangle::new(
                [(15, y0), (40, y1)],
                map(k as f64 / (steps - 1) as f64).filled(),
            ))
            .map_err(|e| e.to_string())?;
        }
        for k in 0..=3 {
            let v = lo + (hi - lo) * k as f64 / 3.0;
            let y = bottom - k * (bottom - top) / 3;
            bar.draw(&Text::new(
                if hi - lo < 20.0 {
                    format!("{v:.1}")
                } else {
                    format!("{v:.0}")
                },
                (44, y - 7),
                ("sans-serif", 14),
            ))
            .map_err(|e| e.to_string())?;
        }
        bar.draw(&Text::new(label.to_string(), (5, 35), ("sans-serif", 14)))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    std::fs::rename(&tmp, path).map_err(|e| e.to_string())
}

/// Writes one VTU frame (ASCII): positions, velocity, density, pressure.
pub fn write_vtu<T: Real>(path: &Path, sim: &Simulation<T>) -> io::Result<()> {
    write_vtu_state(path, &sim.state, &sim.fp.tait)
}

/// Writes one VTU frame of `s` (positions, velocity, density, pressure from `tait`, id).
pub fn write_vtu_state<T: Real>(path: &Path, s: &State<T>, tait: &Tait<T>) -> io::Result<()> {
    let n = s.len();
    let mut x = String::with_capacity(n * 100);
    x.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(x, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    x.push_str(
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n",
    );
    for p in &s.pos {
        let _ = writeln!(x, "{:e} {:e} 0", p[0].f64(), p[1].f64());
    }
    x.push_str("</DataArray>\n</Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(x, "{k} ");
    }
    x.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for k in 0..n {
        let _ = write!(x, "{} ", k + 1);
    }
    x.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        x.push_str("1 ");
    }
    x.push_str("\n</DataArray>\n</Cells>\n<PointData Scalars=\"density\" Vectors=\"velocity\">\n");
    x.push_str("<DataArray type=\"Float64\" Name=\"velocity\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for v in &s.vel {
        let _ = writeln!(x, "{:e} {:e} 0", v[0].f64(), v[1].f64());
    }
    x.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"density\" format=\"ascii\">\n");
    for r in &s.rho {
        let _ = writeln!(x, "{:e}", r.f64());
    }
    x.push_str("</DataArray>\n<DataArray type=\"Float64\" Name=\"pressure\" format=\"ascii\">\n");
    for r in &s.rho {
        let _ = writeln!(x, "{:e}", tait.pressure(*r).f64());
    }
    x.push_str("</DataArray>\n<DataArray type=\"UInt32\" Name=\"id\" format=\"ascii\">\n");
    for i in &s.id {
        let _ = write!(x, "{i} ");
    }
    x.push_str("\n</DataArray>\n</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    write_atomic(path, x.as_bytes())
}

/// Writes the `.pvd` index of a VTU series.
pub fn write_pvd(path: &Path, frames: &[(f64, String)]) -> io::Result<()> {
    let mut x = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in frames {
        let _ = writeln!(
            x,
            "<DataSet timestep=\"{t}\" group=\"\" part=\"0\" file=\"{f}\"/>"
        );
    }
    x.push_str("</Collection>\n</VTKFile>\n");
    write_atomic(path, x.as_bytes())
}

/// The methods a `--method` value selects (`all` for the three).
pub fn methods_of(arg: &str) -> Result<Vec<Method>, String> {
    if arg == "all" {
        Ok(Method::ALL.to_vec())
    } else {
        Method::parse(arg).map(|m| vec![m])
    }
}
