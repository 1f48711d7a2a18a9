//! What a dam-break run reports: `summary.json` ([`Summary`]), `series.csv` (one row per
//! diagnostic [`Sample`]), `wall_profile.csv` and the per-run `tables.md`.

use super::gauges::{GAUGE_X_OVER_A, Sample, layer_thickness, reference_speed, wall_profile};
use super::validation::{table_rows, tables_markdown};
use crate::Real;
use crate::fluid::backend::Counters;
use crate::fluid::diagnostics::{crossing_time, surface_gauge_at};
use crate::fluid::params::Params;
use crate::fluid::sim::{FluidError, Timings};
use crate::fluid::state::State;
use crate::io::{IoFailure, write_atomic};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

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
    pub fn take<T: Real, const D: usize>(&mut self, state: &State<T, D>, p: &Params, t: f64) {
        let x_ref = GAUGE_X_OVER_A * p.case.column_width;
        let line = super::gauges::gauge_line::<D>(x_ref, p.case.column_width);
        let height = surface_gauge_at(state, &line, p.numerics.h, p.numerics.dp);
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
    /// Timings and fallback counters.
    pub counters: Counters,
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
    let g = params.physics.gravity;
    let a = params.case.column_width;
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
    for &ts in &params.output.snapshot_times {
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
    } = rec.counters.timings;
    let (n, steps, wall) = (rec.n_fluid, rec.steps, rec.wall);
    Summary {
        method: params.numerics.method.name().into(),
        backend: rec.backend.into(),
        adapter: rec.adapter,
        precision: rec.precision.into(),
        n_fluid: n,
        dp: params.numerics.dp,
        h: params.numerics.h,
        t_end: params.case.t_end,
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
        solver: params.mls.solver.name().into(),
        mls_fallbacks: rec.counters.mls_fallbacks,
        sph_fallbacks: rec.counters.sph_fallbacks,
        neighbor_builds: rec.counters.neighbor_builds,
        status: if error.is_some() {
            "failed".into()
        } else {
            "completed".into()
        },
        error: error.map(|e| e.to_string()),
        params: params.clone(),
    }
}

/// Writes `summary.json`, `series.csv` and `tables.md` into `dir`.
pub fn write_outputs(dir: &Path, summary: &Summary, series: &[Sample]) -> Result<(), FluidError> {
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    let p = dir.join("summary.json");
    write_atomic(&p, json.as_bytes()).map_err(|e| FluidError::from(IoFailure::new(&p, e)))?;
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
    write_atomic(&p, csv.as_bytes()).map_err(|e| FluidError::from(IoFailure::new(&p, e)))?;
    let p = dir.join("tables.md");
    write_atomic(&p, tables_markdown(&[summary]).as_bytes())
        .map_err(|e| FluidError::from(IoFailure::new(&p, e)))?;
    Ok(())
}

/// Writes `wall_profile.csv` into `dir`.
pub fn write_wall_profile(dir: &Path, profiles: &WallProfiles) -> Result<(), FluidError> {
    let p = dir.join("wall_profile.csv");
    write_atomic(&p, profiles.csv().as_bytes()).map_err(|e| FluidError::from(IoFailure::new(&p, e)))
}
