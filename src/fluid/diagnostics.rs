//! Measured quantities of the dam break (Martin & Moyce 1952).
//!
//! - **Main body**: particles are linked when closer than `1.5 Δp`; the main body is the largest
//!   connected cluster. Droplets and sprays that separated from it by more than `1.5 Δp` do not
//!   count for the front or the column.
//! - **Surge front** `Z`: the largest `x` of the main body plus `Δp/2` (a particle stands for a
//!   cell of width `Δp`, so `Z = a` at `t = 0`).
//! - **Column height** `H` (Table 2), a free-surface gauge on a vertical line `x = x_g`: the
//!   fluid's kernel-weighted volume fraction
//!
//!   `s(y) = Σ_j V_j W(|(x_g, y) − x_j|, h)`, `V_j = m_j/ρ_j`,
//!
//!   over the fluid particles only (no ghosts) is evaluated upwards from `y = 0` in steps of
//!   `Δp/4`; the surface is the first height where `s` falls below `1/2` after having been at
//!   or above it, interpolated linearly between the two steps. `s = 1` inside the fluid and
//!   `≈ 1/2` on a flat free surface (half the kernel's support is filled), so the gauge reads
//!   the surface, not the highest particle, and a sheet or drop above a gap does not count.
//!   - `column` places the line at `x_g = 0.2 a` from the left wall (the placement of
//!     DualSPHysics's validation of this case): outside the numerical boundary layer that the
//!     no-slip wall and the artificial viscosity grow, `δ ≈ √(ν_art t)` with
//!     `ν_art ≈ α c h/8`, about 0.12 m at `t = 0.5 s` at the paper's resolution;
//!   - `column_near`: the same gauge at `x_g = 2h`, inside that layer;
//!   - `column_wall`: the raw measure of earlier versions, the largest `y` of the main body
//!     among the particles within `Δp` of the left wall, plus `Δp/2`. It reads the film that
//!     clings to the wall (the paper's "small peak adherent to the left boundary").
//!
//!   A film one particle thick standing on the gauge line has `s ≈ 0.47` at the line and does
//!   not count; one two particles thick has `s ≈ 0.78` there and does (it is fluid over most of
//!   the kernel's support; tests/fluid.rs).
//! - **Density noise**: the RMS over the main body of `(ρ_i − ρ̄_i)/ρ_0`, with `ρ̄_i` the
//!   Shepard-smoothed density `Σ_j m_j W_ij / Σ_j V_j W_ij` over the fluid neighbours within
//!   `2h` (`i` included). It vanishes for a density field that is linear over a kernel support
//!   (a hydrostatic column, to `O(h²)`), and measures the particle-to-particle noise the paper's
//!   Figures 1–3 show.
//! - **Wall layer**: the profile `v_y(x)` next to the left wall, the mean vertical velocity of
//!   the main body's particles in strips of width `Δp` from the wall out to `0.3 a`, over the
//!   middle of the column (`0.3 H < y < 0.7 H`, `H` the gauge's height). The wall holds the fluid
//!   back (no-slip ghosts and viscosity); its thickness is where `|v_y|` first reaches 90 % of
//!   its value at the gauge line `0.2 a` ([`layer_thickness`]).
//! - Non-dimensional times: `T = t √(2g/a)` for the front, `T = t √(g/a)` for the column.

use super::forces::FluidKernel;
use super::params::Params;
use super::state::State;
use crate::Real;
use crate::kernel::Kernel;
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
    /// RMS of `(ρ_i − ρ̄_i)/ρ_0` over the main body.
    pub density_noise: f64,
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

/// The threshold of the free-surface gauge: half the kernel's support filled.
pub const GAUGE_THRESHOLD: f64 = 0.5;

/// Where the column gauge stands, as a fraction of the column width `a` from the left wall.
pub const GAUGE_X_OVER_A: f64 = 0.2;

/// The free-surface gauge on the vertical line `x = x_g` (see the module docs): the height (m)
/// where `s(y) = Σ_j V_j W(|(x_g, y) − x_j|, h)` first falls below [`GAUGE_THRESHOLD`] after
/// having been at or above it, scanning upwards from `y = 0` in steps of `Δp/4`; 0 when `s`
/// never reaches the threshold (no fluid on the line).
pub fn surface_gauge<T: Real>(state: &State<T>, x_g: f64, h: f64, dp: f64) -> f64 {
    let r = FluidKernel::radius(h);
    // The particles within the support of the line, binned by height (bins of one support).
    let mut y_top = 0.0f64;
    let mut band: Vec<(f64, f64, f64)> = vec![];
    for k in 0..state.len() {
        let (x, y) = (state.pos[k][0].f64(), state.pos[k][1].f64());
        let dx = x - x_g;
        if dx.abs() < r && y.is_finite() {
            band.push((dx * dx, y, (state.mass[k] / state.rho[k]).f64()));
            y_top = y_top.max(y);
        }
    }
    if band.is_empty() {
        return 0.0;
    }
    let nbins = (y_top / r).floor().max(0.0) as usize + 2;
    let mut bins: Vec<Vec<(f64, f64, f64)>> = vec![vec![]; nbins];
    for &(dx2, y, v) in &band {
        let b = ((y.max(0.0) / r).floor() as usize).min(nbins - 1);
        bins[b].push((dx2, y, v));
    }
    let s_at = |y: f64| -> f64 {
        let b = (y / r).floor() as isize;
        let mut s = 0.0;
        for bb in (b - 1).max(0)..=(b + 1).min(nbins as isize - 1) {
            for &(dx2, yj, v) in &bins[bb as usize] {
                let d = (dx2 + (y - yj) * (y - yj)).sqrt();
                if d < r {
                    s += v * FluidKernel::value::<f64, 2>(d, h);
                }
            }
        }
        s
    };
    let step = 0.25 * dp;
    let steps = ((y_top + r) / step).ceil() as usize + 1;
    let mut armed = false;
    let (mut y0, mut s0) = (0.0, s_at(0.0));
    armed |= s0 >= GAUGE_THRESHOLD;
    for k in 1..=steps {
        let y1 = k as f64 * step;
        let s1 = s_at(y1);
        if armed && s1 < GAUGE_THRESHOLD {
            let f = (s0 - GAUGE_THRESHOLD) / (s0 - s1);
            return y0 + f.clamp(0.0, 1.0) * step;
        }
        armed |= s1 >= GAUGE_THRESHOLD;
        (y0, s0) = (y1, s1);
    }
    0.0
}

/// RMS over the particles of `mask` of `(ρ_i − ρ̄_i)/ρ_0`, `ρ̄_i` the Shepard-smoothed density
/// over the fluid neighbours within `2h` (rows of `nl` beyond `state.len()`, and neighbours
/// `j ≥ state.len()`, i.e. ghosts, are ignored; the list must reach `2h`).
pub fn density_noise<T: Real>(
    state: &State<T>,
    nl: &NeighborList,
    mask: &[bool],
    h: f64,
    rho0: f64,
) -> f64 {
    use rayon::prelude::*;
    let n = state.len();
    let r2 = FluidKernel::radius(h).powi(2);
    // Per particle in parallel, summed serially in index order: the same bits for any thread
    // count.
    let devs: Vec<Option<f64>> = (0..n.min(nl.len()))
        .into_par_iter()
        .map(|i| {
            if !mask[i] {
                return None;
            }
            let xi = state.pos[i];
            let (mut num, mut den) = (0.0f64, 0.0f64);
            let mut self_seen = false;
            for &j in nl.neighbors(i) {
                let j = j as usize;
                if j >= n {
                    continue;
                }
                self_seen |= j == i;
                let xj = state.pos[j];
                let d2 = (xi[0] - xj[0]).f64().powi(2) + (xi[1] - xj[1]).f64().powi(2);
                if d2 < r2 {
                    let w = FluidKernel::value::<f64, 2>(d2.sqrt(), h);
                    num += state.mass[j].f64() * w;
                    den += (state.mass[j] / state.rho[j]).f64() * w;
                }
            }
            if !self_seen {
                let w = FluidKernel::value::<f64, 2>(0.0, h);
                num += state.mass[i].f64() * w;
                den += (state.mass[i] / state.rho[i]).f64() * w;
            }
            (den > 0.0).then(|| (state.rho[i].f64() - num / den) / rho0)
        })
        .collect();
    let (mut sum, mut count) = (0.0f64, 0usize);
    for d in devs.into_iter().flatten() {
        sum += d * d;
        count += 1;
    }
    if count == 0 {
        0.0
    } else {
        (sum / count as f64).sqrt()
    }
}

/// Everything of a [`Sample`] at one instant but its time stamp (zero; see [`Sample::at`]):
/// front, the three column measures, energy, largest density and density noise. `nl` lists, for the fluid particles (its first `state.len()`
/// rows), every fluid neighbour within `2h` at least; ghosts after the fluid are ignored.
pub fn measure<T: Real>(state: &State<T>, nl: &NeighborList, p: &Params) -> Sample {
    let dp = p.dp;
    let body = main_body(state, nl, 1.5 * dp);
    let mut front = 0.0f64;
    let mut wall = 0.0f64;
    for (k, x) in state.pos.iter().enumerate() {
        if !body[k] {
            continue;
        }
        let (px, py) = (x[0].f64(), x[1].f64());
        front = front.max(px + 0.5 * dp);
        if px < dp {
            wall = wall.max(py + 0.5 * dp);
        }
    }
    let (a, h0) = (p.column_width, p.column_height);
    let max_rho = state.rho.iter().fold(0.0f64, |m, r| m.max(r.f64()));
    Sample {
        front: front / a,
        column: surface_gauge(state, GAUGE_X_OVER_A * a, p.h, dp) / h0,
        column_near: surface_gauge(state, 2.0 * p.h, p.h, dp) / h0,
        column_wall: wall / h0,
        kinetic_energy: state.kinetic_energy(),
        max_density_ratio: max_rho / p.rho0,
        density_noise: density_noise(state, nl, &body, p.h, p.rho0),
        ..Sample::default()
    }
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[i as usize];
        parent[i as usize] = parent[p as usize];
        i = p;
    }
    i
}

/// Labels of the largest connected cluster (links shorter than `link`), using the pairs of a
/// neighbour list whose first `state.len()` rows are the fluid particles (ghosts, if any, are
/// ignored). Returns a mask.
pub fn main_body<T: Real>(state: &State<T>, nl: &NeighborList, link: f64) -> Vec<bool> {
    let n = state.len();
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let l2 = link * link;
    for i in 0..n.min(nl.len()) {
        for &j in nl.neighbors(i) {
            let j = j as usize;
            if j <= i || j >= n {
                continue;
            }
            let (a, b) = (state.pos[i], state.pos[j]);
            let d2 = (a[0] - b[0]).f64().powi(2) + (a[1] - b[1]).f64().powi(2);
            if d2 < l2 {
                let (ri, rj) = (find(&mut parent, i as u32), find(&mut parent, j as u32));
                if ri != rj {
                    // Union by smaller root index: deterministic.
                    let (lo, hi) = if ri < rj { (ri, rj) } else { (rj, ri) };
                    parent[hi as usize] = lo;
                }
            }
        }
    }
    let mut size = vec![0u32; n];
    let roots: Vec<u32> = (0..n as u32).map(|i| find(&mut parent, i)).collect();
    for &r in &roots {
        size[r as usize] += 1;
    }
    let best = (0..n)
        .max_by_key(|&r| (size[r], std::cmp::Reverse(r)))
        .unwrap_or(0) as u32;
    roots.iter().map(|&r| r == best).collect()
}

/// Front, wall column (`column_wall` of [`measure`]), kinetic energy and largest density ratio
/// (`a` = column width, `h0` = column height, `dp` = spacing): the measures that need no `h`.
pub fn sample<T: Real>(
    state: &State<T>,
    nl: &NeighborList,
    dp: f64,
    a: f64,
    h0: f64,
    rho0: f64,
) -> (f64, f64, f64, f64) {
    let body = main_body(state, nl, 1.5 * dp);
    let mut front = 0.0f64;
    let mut column = 0.0f64;
    for (k, x) in state.pos.iter().enumerate() {
        if !body[k] {
            continue;
        }
        let (px, py) = (x[0].f64(), x[1].f64());
        front = front.max(px + 0.5 * dp);
        if px < dp {
            column = column.max(py + 0.5 * dp);
        }
    }
    let max_rho = state.rho.iter().fold(0.0f64, |m, r| m.max(r.f64()));
    (
        front / a,
        column / h0,
        state.kinetic_energy(),
        max_rho / rho0,
    )
}

/// The first time a series crosses `value` (upwards when `rising`), linearly interpolated
/// between samples; `None` if it never does.
pub fn crossing_time(series: &[(f64, f64)], value: f64, rising: bool) -> Option<f64> {
    let hit = |v: f64| if rising { v >= value } else { v <= value };
    for w in series.windows(2) {
        let ((t0, v0), (t1, v1)) = (w[0], w[1]);
        if !hit(v0) && hit(v1) {
            let s = if v1 != v0 {
                (value - v0) / (v1 - v0)
            } else {
                1.0
            };
            return Some(t0 + s.clamp(0.0, 1.0) * (t1 - t0));
        }
    }
    match series.first() {
        Some(&(t, v)) if hit(v) => Some(t),
        _ => None,
    }
}

/// The profile `v_y(x)` next to the left wall (see the module docs): `(x, mean v_y, count)` for
/// strips of width `Δp` from `x = 0` to `0.3 a`, over `0.3 H < y < 0.7 H` with `H` the column
/// height (m) the gauge reads; strips without particles are left out.
pub fn wall_profile<T: Real>(state: &State<T>, p: &Params, height: f64) -> Vec<(f64, f64, usize)> {
    let nl = crate::neighbors::cell_list(&state.pos, T::c(1.5 * p.dp)).unwrap_or_default();
    let body = main_body(state, &nl, 1.5 * p.dp);
    let nb = ((0.3 * p.column_width) / p.dp).ceil().max(1.0) as usize;
    let mut sum = vec![(0.0f64, 0usize); nb];
    for k in 0..state.len() {
        let (x, y) = (state.pos[k][0].f64(), state.pos[k][1].f64());
        let inside = body[k] && 0.3 * height < y && y < 0.7 * height && x >= 0.0;
        if !inside {
            continue;
        }
        let b = (x / p.dp).floor() as usize;
        if b < nb {
            sum[b].0 += state.vel[k][1].f64();
            sum[b].1 += 1;
        }
    }
    sum.iter()
        .enumerate()
        .filter(|(_, s)| s.1 > 0)
        .map(|(b, s)| ((b as f64 + 0.5) * p.dp, s.0 / s.1 as f64, s.1))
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
