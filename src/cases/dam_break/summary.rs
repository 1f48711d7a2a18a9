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
    /// Ghosts, sorting, neighbour lists (s). On the CPU ([`crate::fluid::sim::Timings`]): the
    /// builds, and at each step the start-of-step particles (the state copied in with its
    /// derived quantities, in one pass with the skin test) and both sets of ghost images; on
    /// the GPU ([`crate::gpu::GpuTimings`]): the cell sorts.
    pub neighbors: f64,
    /// Force evaluations, two per step (s).
    pub forces: f64,
    /// Integration and checks (s): on the CPU the predictor's pass (with its particles'
    /// derived quantities and skin test), the corrector and the state's checks.
    pub integrate: f64,
    /// The diagnostic samples of `series.csv` (front, gauges, main body, density noise),
    /// taken by the driver between steps (s); 0 in summaries older than this field.
    #[serde(default)]
    pub diagnostics: f64,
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
    /// The time of the sample with the largest `ρ/ρ_0` (s; 0 in older summaries).
    #[serde(default)]
    pub max_density_t: f64,
    /// The largest Mach number `|v|/c_s` of a fluid particle at any diagnostic sample (0 in
    /// older summaries). Weak compressibility makes density errors of order `M²`: `c_s` is
    /// sized for `M ≈ 0.1` at the flow's expected speed, and jets and spray that outrun it
    /// are where the largest densities appear (see [`bounds::DENSITY_RATIO`]).
    #[serde(default)]
    pub max_mach: f64,
    /// The time of the sample with the largest Mach number (s).
    #[serde(default)]
    pub max_mach_t: f64,
    /// MLS solver.
    pub solver: String,
    /// Rows solved by the pseudo-inverse after an LDLᵀ failure.
    pub mls_fallbacks: usize,
    /// Neighbour-list builds at the start of a step.
    pub neighbor_builds: usize,
    /// Extra builds within a step for the predictor's positions (CPU).
    #[serde(default)]
    pub predictor_builds: usize,
    /// Particle evaluations that used plain SPH (fewer than `min_mls_neighbors` neighbours at
    /// `min_mls_offset · h_mls` or more).
    #[serde(default)]
    pub sph_fallbacks: usize,
    /// Particle evaluations of the forces (the denominator of the fallback fractions).
    #[serde(default)]
    pub evaluations: usize,
    /// The smallest time step taken (s; on a batched backend, the smallest last step of a
    /// batch).
    #[serde(default)]
    pub min_dt: f64,
    /// The largest mean `|ρ/ρ_0 − 1|` over the fluid at any diagnostic sample.
    #[serde(default)]
    pub max_mean_density_dev: f64,
    /// `completed`, `failed` or `interrupted`.
    pub status: String,
    /// The error that stopped a failed or interrupted run.
    pub error: Option<String>,
    /// Why the results should not be trusted, one sentence each (see [`trust_warnings`]);
    /// empty for a trusted run.
    #[serde(default)]
    pub warnings: Vec<String>,
    /// What the trust checks noticed that does not make the run untrusted, one sentence each
    /// (see [`fallback_note`]).
    #[serde(default)]
    pub notes: Vec<String>,
    /// True when the run completed and [`trust_warnings`] found nothing. (False in the
    /// summaries of runs older than these checks, which have no `run_id`.)
    #[serde(default)]
    pub trusted: bool,
    /// The fraction of the machine's CPU time that the hypervisor took while the run ran
    /// (Linux's `steal`, [`crate::resources::steal_fraction`]); `None` where it cannot be read
    /// (and in older summaries). On a shared virtual machine, timings made under more than a
    /// few percent of steal are the host's as much as the code's: compare such runs' timings
    /// with care, or not at all.
    #[serde(default)]
    pub cpu_steal: Option<f64>,
    /// True when the run advanced in turn with others in simulated time
    /// ([`crate::cases::dam_break::Pace`], `dam_break --interleave`): its `wall_s` counts its
    /// own time, and its per-step costs compare with theirs free of the machine's drift
    /// between runs. (False in older summaries.)
    #[serde(default)]
    pub interleaved: bool,
    /// The run's id (`<pid>-<unix ns>`), the same as in the folder's `manifest.json`.
    #[serde(default)]
    pub run_id: String,
    /// The commit the running binary was built from (`crate::io::commit`; `unknown` when built
    /// outside a checkout).
    #[serde(default)]
    pub commit: String,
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
    /// The smallest step taken (s).
    pub min_dt: f64,
    /// Wall-clock time of the diagnostic samples (s).
    pub diagnostics: f64,
    /// `(t, cumulative counters)` at every diagnostic sample (empty: only the totals of
    /// `counters` are known).
    pub counters_at: Vec<(f64, Counters)>,
    /// The share of the machine's CPU time stolen by the hypervisor during the run.
    pub cpu_steal: Option<f64>,
    /// The run advanced in turn with others ([`crate::cases::dam_break::Pace`]).
    pub interleaved: bool,
}

/// The bounds of [`trust_warnings`].
pub mod bounds {
    /// Most particle evaluations that may fall back to plain SPH (too few MLS neighbours): 1 %,
    /// counted up to the last of Tables 1–2's times when the run reaches them all (the span
    /// the Tables are measured in; [`super::TablesWindow`]), else over the whole run. The
    /// fallbacks are the particles that splashes, droplets and thin sheets leave with fewer
    /// than `min_mls_neighbors` neighbours, so they grow after the impact on the far wall.
    /// Measured with `examples/fallback_profile` on the paper-resolution `mls` run (December
    /// 2026, per 0.05 s interval): at most 0.12 % up to t = 0.55 s (the Tables end at
    /// t = 0.518 s, with 0.04 % of the evaluations up to there), 0.21 % by 0.7 s, 1 % by
    /// 1.0 s, 3.2 % by 1.55 s, 1.1 % over the whole run; of the particles
    /// with too few neighbours at each sample (up to 416 of 12 800) at most 6 belonged to the
    /// main body: the late fallbacks are detached spray. `mls-corr`: 0.32 % over the whole run. Beyond 1 % while the Tables are
    /// measured, a run is no longer the method it is named after; beyond it only later, the
    /// run stays trusted with a note ([`super::fallback_note`]).
    pub const SPH_FALLBACKS: f64 = 0.01;
    /// Most particle evaluations that may fall back from LDLᵀ to the Jacobi pseudo-inverse:
    /// 10 %. With the shipped `solver = "auto"` and `ε = 1e-2`, LDLᵀ hands the ill-conditioned
    /// neighbourhoods of the free surface and its corners to the pseudo-inverse by design (the
    /// paper's remedy for singular matrices): 3.4–3.8 % of evaluations, at the paper's
    /// resolution and at `--quick`'s alike, so a 1 % bound would flag the paper's own runs;
    /// 10 % is well above them and far below what a broken setting gives (`--epsilon 1e300`:
    /// 100 %).
    pub const PINV_FALLBACKS: f64 = 0.10;
    /// Largest mean `|ρ/ρ_0 − 1|` over the fluid: 5 %. Weak compressibility is built for about
    /// 1 %; the paper's runs stay near 0.3 % (the hydrostatic column), with peaks in the wall
    /// impacts.
    pub const MEAN_DENSITY_DEV: f64 = 0.05;
    /// Largest `ρ/ρ_0` anywhere: 2. The paper-resolution runs peak at 1.25–1.37 (1.53 in one
    /// direct-MLS run, 1.28 in the next after a rounding-level change) in single particles at
    /// the wall impacts; a fluid compressed to twice its density is no longer weakly
    /// compressible. Traced in the SPH run (December 2026; SPH's trajectory is deterministic):
    /// its peak, 1.250 at t = 0.733 s, is one particle in the root of the jet that runs up the
    /// far wall, at its floor corner (x = 3.99 m, y = 0.10–0.12 m), moving up at 18–28 m/s, a
    /// Mach number of 0.3–0.45 against `c_s` = 62.6 m/s, ten times `√(2 g H₀)` = 6.3 m/s. It had
    /// 13–14 neighbours within 2h (4–5 of them ghosts), whose median density stayed at
    /// 1.00–1.02 ρ₀; its own stayed above 1.2 ρ₀ for 19 steps (0.75 ms). A second particle
    /// 3 cm above it peaked at 1.239 with its nearest neighbour closing to 0.05 h. So
    /// the peaks are the weakly compressible model's compressibility where the impact's
    /// jet outruns the speed the sound speed was sized for, not an instability.
    pub const DENSITY_RATIO: f64 = 2.0;
    /// The smallest step, as a fraction of the acoustic step `k h / c_s`: 1 %. The
    /// paper-resolution runs go down to about 9–17 % of it in the wall impacts (direct MLS
    /// the lowest); a step a hundred times smaller means that the wall force or a velocity far
    /// beyond `c_s` sets it.
    pub const DT_FLOOR: f64 = 0.01;
}

/// The span of a run that Tables 1–2 are measured in: up to `t`, the last of their times,
/// when the run reached every one of them; the counters there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TablesWindow {
    /// The last of the Tables' times (s).
    pub t: f64,
    /// Particle evaluations up to the first diagnostic sample at or after `t`.
    pub evaluations: usize,
    /// Of them, fallbacks to plain SPH.
    pub sph_fallbacks: usize,
}

impl TablesWindow {
    /// The window of a run whose Tables' crossing times are `times` (`None` where a value was
    /// not reached) and whose counters at the diagnostic samples are `counters_at`: `None`
    /// when there are no times, a time is missing or no sample reaches the last.
    pub fn of(times: &[Option<f64>], counters_at: &[(f64, Counters)]) -> Option<Self> {
        if times.is_empty() {
            return None;
        }
        let t = times
            .iter()
            .try_fold(f64::NEG_INFINITY, |m, t| t.map(|t| m.max(t)))?;
        let (_, c) = counters_at.iter().find(|(ts, _)| *ts >= t)?;
        Some(TablesWindow {
            t,
            evaluations: c.evaluations,
            sph_fallbacks: c.sph_fallbacks,
        })
    }

    fn fraction(&self) -> f64 {
        self.sph_fallbacks as f64 / self.evaluations.max(1) as f64
    }
}

/// Why a run's results should not be trusted: a sentence for each bound of [`bounds`] it
/// breaks (fallback fractions, density, the smallest step). Empty: nothing found. The SPH
/// fallbacks are counted in `tables` when given (see [`bounds::SPH_FALLBACKS`]), else over
/// the whole run.
pub fn trust_warnings(
    params: &Params,
    counters: &Counters,
    tables: Option<TablesWindow>,
    max_density_ratio: f64,
    max_mean_density_dev: f64,
    min_dt: f64,
) -> Vec<String> {
    let mut w = vec![];
    let evals = counters.evaluations.max(1) as f64;
    let (sph, span) = match tables {
        Some(tw) => (
            tw.fraction(),
            format!(" up to t = {:.3} s (the last of Tables 1–2's times)", tw.t),
        ),
        None => (counters.sph_fallbacks as f64 / evals, String::new()),
    };
    if counters.evaluations > 0 && sph > bounds::SPH_FALLBACKS {
        w.push(format!(
            "{:.1} % of particle evaluations{span} fell back to plain SPH (fewer than \
             min_mls_neighbors = {} MLS neighbours; the bound is {:.0} %): those particles are \
             plain SPH, not {}; check h_mls_ratio and min_mls_neighbors",
            100.0 * sph,
            params.mls.min_mls_neighbors,
            100.0 * bounds::SPH_FALLBACKS,
            params.numerics.method.name()
        ));
    }
    let pinv = counters.mls_fallbacks as f64 / evals;
    if counters.evaluations > 0 && pinv > bounds::PINV_FALLBACKS {
        w.push(format!(
            "{:.1} % of particle evaluations fell back from LDLᵀ to the pseudo-inverse (the bound \
             is {:.0} %): the MLS corrections are mostly truncated; check epsilon",
            100.0 * pinv,
            100.0 * bounds::PINV_FALLBACKS
        ));
    }
    if max_mean_density_dev > bounds::MEAN_DENSITY_DEV {
        w.push(format!(
            "the mean |ρ/ρ₀ − 1| reached {:.1} % (the bound is {:.0} %; weak compressibility \
             assumes about 1 %): raise sound_speed",
            100.0 * max_mean_density_dev,
            100.0 * bounds::MEAN_DENSITY_DEV
        ));
    }
    if max_density_ratio > bounds::DENSITY_RATIO {
        w.push(format!(
            "ρ/ρ₀ reached {max_density_ratio:.3} (the bound is {}): the fluid is not weakly \
             compressible there; raise sound_speed or refine",
            bounds::DENSITY_RATIO
        ));
    }
    let acoustic = params.numerics.cfl * params.numerics.h / params.sound_speed();
    if min_dt.is_finite() && min_dt > 0.0 && min_dt < bounds::DT_FLOOR * acoustic {
        w.push(format!(
            "the time step fell to {min_dt:.3e} s, below {:.0} % of the acoustic step k h / c_s = \
             {acoustic:.3e} s: a force (the wall's Lennard-Jones term, or velocities far beyond \
             c_s) sets it; check lj_r0 and lj_strength",
            100.0 * bounds::DT_FLOOR
        ));
    }
    w
}

/// The note on a run whose SPH fallbacks break [`bounds::SPH_FALLBACKS`] over the whole run
/// but not in `tables`, where the bound applies: how many fell back, and when.
pub fn fallback_note(counters: &Counters, tables: Option<TablesWindow>) -> Option<String> {
    let tw = tables?;
    let whole = counters.sph_fallbacks as f64 / counters.evaluations.max(1) as f64;
    let after = (counters.sph_fallbacks - tw.sph_fallbacks) as f64
        / counters.evaluations.saturating_sub(tw.evaluations).max(1) as f64;
    (whole > bounds::SPH_FALLBACKS && tw.fraction() <= bounds::SPH_FALLBACKS).then(|| {
        format!(
            "{:.1} % of particle evaluations over the whole run fell back to plain SPH (too few \
             MLS neighbours: splashes, droplets, thin sheets), above the {:.0} % bound, but \
             {:.2} % up to t = {:.3} s, the last of Tables 1–2's times, where the bound \
             applies; {:.1} % after it, so later snapshots show those particles computed by \
             plain SPH",
            100.0 * whole,
            100.0 * bounds::SPH_FALLBACKS,
            100.0 * tw.fraction(),
            tw.t,
            100.0 * after
        )
    })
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
    // The first sample holding each largest value, and the value.
    let peak = |f: fn(&Sample) -> f64| {
        series.iter().fold((0.0f64, 0.0f64), |(m, t), s| {
            if f(s) > m { (f(s), s.t) } else { (m, t) }
        })
    };
    let (max_density_ratio, max_density_t) = peak(|s| s.max_density_ratio);
    let (max_speed, max_mach_t) = peak(|s| s.max_speed);
    let max_mach = max_speed / params.sound_speed();
    let max_mean_density_dev = series.iter().fold(0.0f64, |m, s| m.max(s.mean_density_dev));
    let (front, column) = (
        crossings(true, &front_series),
        crossings(false, &column_series),
    );
    let times: Vec<Option<f64>> = front.iter().chain(&column).map(|c| c.t).collect();
    let tables = TablesWindow::of(&times, &rec.counters_at);
    let warnings = trust_warnings(
        params,
        &rec.counters,
        tables,
        max_density_ratio,
        max_mean_density_dev,
        rec.min_dt,
    );
    let notes: Vec<String> = fallback_note(&rec.counters, tables).into_iter().collect();
    let status = match error {
        None => "completed",
        Some(FluidError::Interrupted { .. }) => "interrupted",
        Some(_) => "failed",
    };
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
            diagnostics: rec.diagnostics,
        },
        front,
        column,
        column_near: crossings(false, &near_series),
        column_wall: crossings(false, &wall_series),
        density_noise,
        wall_layer: vec![],
        mass_drift: (rec.mass - rec.mass0) / rec.mass0,
        max_density_ratio,
        max_density_t,
        max_mach,
        max_mach_t,
        solver: params.mls.solver.name().into(),
        mls_fallbacks: rec.counters.mls_fallbacks,
        sph_fallbacks: rec.counters.sph_fallbacks,
        neighbor_builds: rec.counters.neighbor_builds,
        predictor_builds: rec.counters.predictor_builds,
        evaluations: rec.counters.evaluations,
        min_dt: rec.min_dt,
        max_mean_density_dev,
        status: status.into(),
        error: error.map(|e| e.to_string()),
        trusted: error.is_none() && warnings.is_empty(),
        warnings,
        notes,
        cpu_steal: rec.cpu_steal,
        interleaved: rec.interleaved,
        run_id: String::new(),
        commit: String::new(),
        params: params.clone(),
    }
}

/// Writes `summary.json` into `dir`.
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<(), FluidError> {
    let json = serde_json::to_string_pretty(summary).expect("summary serialises");
    let p = dir.join("summary.json");
    write_atomic(&p, json.as_bytes()).map_err(|e| FluidError::from(IoFailure::new(&p, e)))
}

/// Writes `summary.json`, `series.csv` and `tables.md` into `dir`.
pub fn write_outputs(dir: &Path, summary: &Summary, series: &[Sample]) -> Result<(), FluidError> {
    write_summary(dir, summary)?;
    let mut csv = String::from(
        "t,step,dt,front_z,column_h,kinetic_energy,max_density_ratio,column_near,column_wall,density_noise,mean_density_dev\n",
    );
    for s in series {
        let _ = writeln!(
            csv,
            "{:.6},{},{:.6e},{:.6},{:.6},{:.6e},{:.6},{:.6},{:.6},{:.6e},{:.6e}",
            s.t,
            s.step,
            s.dt,
            s.front,
            s.column,
            s.kinetic_energy,
            s.max_density_ratio,
            s.column_near,
            s.column_wall,
            s.density_noise,
            s.mean_density_dev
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
