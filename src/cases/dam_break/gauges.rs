//! The dam break's measures (Martin & Moyce 1952), built on [`crate::fluid::diagnostics`].
//!
//! - **Surge front** `Z`: the largest `x` of the main body plus `Δp/2` (a particle stands for a
//!   cell of width `Δp`, so `Z = a` at `t = 0`).
//! - **Column height** `H` (Table 2) from the free-surface gauge
//!   ([`surface_gauge_at`]; in 3D on the channel's centre line `z = a/2`, [`gauge_line`]):
//!   - `column` places the line at `x_g = 0.2 a` from the left wall (the placement of
//!     DualSPHysics's validation of this case): outside the numerical boundary layer that the
//!     no-slip wall and the artificial viscosity grow, `δ ≈ √(ν_art t)` with
//!     `ν_art ≈ α c h/8`, about 0.12 m at `t = 0.5 s` at the paper's resolution;
//!   - `column_near`: the same gauge at `x_g = 2h`, inside that layer;
//!   - `column_wall`: the raw measure of earlier versions, the largest `y` of the main body
//!     among the particles within `Δp` of the left wall, plus `Δp/2`. It reads the film that
//!     clings to the wall (the paper's "small peak adherent to the left boundary").
//! - **Density noise** ([`density_noise`](crate::fluid::diagnostics::density_noise)) over the
//!   main body, computed with it in one pass over the list ([`main_body_and_noise`]).
//! - **Wall layer**: the profile `v_y(x)` next to the left wall, the mean vertical velocity of
//!   the main body's particles in strips of width `Δp` from the wall out to `0.3 a`, over the
//!   middle of the column (`0.3 H < y < 0.7 H`, across the whole channel in 3D, `H` the gauge's height). The wall holds the fluid
//!   back (no-slip ghosts and viscosity); its thickness is where `|v_y|` first reaches 90 % of
//!   its value at the gauge line `0.2 a` ([`layer_thickness`]).
//! - Non-dimensional times: `T = t √(2g/a)` for the front, `T = t √(g/a)` for the column.

use crate::Real;
use crate::fluid::diagnostics::{front_and_wall, main_body, main_body_and_noise, surface_gauge_at};
use crate::fluid::params::Params;
use crate::fluid::state::State;
use crate::neighbors::NeighborList;

/// Front, column and global quantities at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t: f64,
    /// Step.
    pub step: usize,
    /// Last Δt (s).
    pub dt: f64,
    /// `Z/a`.
    pub front: f64,
    /// `H/H_0` from the free-surface gauge at `0.2 a`.
    pub column: f64,
    /// `H/H_0` from the free-surface gauge at `2h`.
    pub column_near: f64,
    /// `H/H_0` from the highest main-body particle within `Δp` of the wall.
    pub column_wall: f64,
    /// Kinetic energy (J/m).
    pub kinetic_energy: f64,
    /// `max ρ / ρ_0`.
    pub max_density_ratio: f64,
    /// The largest speed `|v|` of a fluid particle (m/s).
    pub max_speed: f64,
    /// RMS of `(ρ_i − ρ̄_i)/ρ_0` over the main body.
    pub density_noise: f64,
    /// Mean of `|ρ_i/ρ_0 − 1|` over every fluid particle (the compressibility the run allows;
    /// weak compressibility assumes about 1 %).
    pub mean_density_dev: f64,
}

impl Sample {
    /// The same measures stamped with time `t`, step `step` and last step `dt`.
    pub fn at(self, t: f64, step: usize, dt: f64) -> Sample {
        Sample {
            t,
            step,
            dt,
            ..self
        }
    }
}

/// Where the column gauge stands, as a fraction of the column width `a` from the left wall.
pub const GAUGE_X_OVER_A: f64 = 0.2;

/// Everything of a [`Sample`] at one instant but its time stamp (zero; see [`Sample::at`]):
/// front, the three column measures, energy, largest density and speed, density noise. `nl` lists, for the fluid particles (its first `state.len()`
/// rows), every fluid neighbour within `2h` at least; ghosts after the fluid are ignored.
pub fn measure<T: Real, const D: usize>(
    state: &State<T, D>,
    nl: &NeighborList,
    p: &Params,
) -> Sample {
    let dp = p.numerics.dp;
    let (a, h0) = (p.case.column_width, p.case.column_height);
    // The two serial gauges beside the main body and its density noise (one parallel pass
    // over the list).
    let gauge = |x: f64| surface_gauge_at(state, &gauge_line(x, a), p.numerics.h, dp) / h0;
    let ((column, column_near), (body, noise)) = rayon::join(
        || rayon::join(|| gauge(GAUGE_X_OVER_A * a), || gauge(2.0 * p.numerics.h)),
        || main_body_and_noise(state, nl, 1.5 * dp, p.numerics.h, p.physics.rho0),
    );
    let (front, wall) = front_and_wall(state, &body, dp);
    let max_rho = state.rho.iter().fold(0.0f64, |m, r| m.max(r.f64()));
    let max_v2 = state.vel.iter().fold(0.0f64, |m, v| {
        m.max(v.iter().map(|c| c.f64() * c.f64()).sum::<f64>())
    });
    let rho0 = p.physics.rho0;
    let mean_dev = state
        .rho
        .iter()
        .map(|r| (r.f64() / rho0 - 1.0).abs())
        .sum::<f64>()
        / state.len().max(1) as f64;
    Sample {
        front: front / a,
        column,
        column_near,
        column_wall: wall / h0,
        kinetic_energy: state.kinetic_energy(),
        max_density_ratio: max_rho / p.physics.rho0,
        max_speed: max_v2.sqrt(),
        density_noise: noise,
        mean_density_dev: mean_dev,
        ..Sample::default()
    }
}

/// The vertical gauge line at `x` (in 3D at the channel's centre line, `z = a/2`).
pub fn gauge_line<const D: usize>(x: f64, a: f64) -> [f64; D] {
    std::array::from_fn(|k| match k {
        0 => x,
        1 => 0.0,
        _ => 0.5 * a,
    })
}

/// The profile `v_y(x)` next to the left wall (see the module docs): `(x, mean v_y, count)` for
/// strips of width `Δp` from `x = 0` to `0.3 a`, over `0.3 H < y < 0.7 H` with `H` the column
/// height (m) the gauge reads; strips without particles are left out.
pub fn wall_profile<T: Real, const D: usize>(
    state: &State<T, D>,
    p: &Params,
    height: f64,
) -> Vec<(f64, f64, usize)> {
    let nl = crate::neighbors::cell_list(&state.pos, T::c(1.5 * p.numerics.dp)).unwrap_or_default();
    let body = main_body(state, &nl, 1.5 * p.numerics.dp);
    let nb = ((0.3 * p.case.column_width) / p.numerics.dp)
        .ceil()
        .max(1.0) as usize;
    let mut sum = vec![(0.0f64, 0usize); nb];
    for k in 0..state.len() {
        let (x, y) = (state.pos[k][0].f64(), state.pos[k][1].f64());
        let inside = body[k] && 0.3 * height < y && y < 0.7 * height && x >= 0.0;
        if !inside {
            continue;
        }
        let b = (x / p.numerics.dp).floor() as usize;
        if b < nb {
            sum[b].0 += state.vel[k][1].f64();
            sum[b].1 += 1;
        }
    }
    sum.iter()
        .enumerate()
        .filter(|(_, s)| s.1 > 0)
        .map(|(b, s)| ((b as f64 + 0.5) * p.numerics.dp, s.0 / s.1 as f64, s.1))
        .collect()
}

/// `|v_y|` of the strip of `profile` (from [`wall_profile`]) nearest `x_ref`; `None` for an
/// empty profile.
pub fn reference_speed(profile: &[(f64, f64, usize)], x_ref: f64) -> Option<f64> {
    profile
        .iter()
        .min_by(|a, b| (a.0 - x_ref).abs().total_cmp(&(b.0 - x_ref).abs()))
        .map(|q| q.1.abs())
}

/// The thickness (m) of the layer the wall holds back: the first strip centre of `profile`
/// (from [`wall_profile`]) where `|v_y|` reaches 90 % of [`reference_speed`] at `x_ref`;
/// `None` when the profile is empty or the reference speed is zero.
pub fn layer_thickness(profile: &[(f64, f64, usize)], x_ref: f64) -> Option<f64> {
    let v_ref = reference_speed(profile, x_ref)?;
    if !(v_ref > 0.0) {
        return None;
    }
    profile
        .iter()
        .find(|q| q.1.abs() >= 0.9 * v_ref)
        .map(|q| q.0)
}
