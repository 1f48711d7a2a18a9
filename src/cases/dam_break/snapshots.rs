//! The dam break's pictures: density snapshots on a fixed scale shared by all methods, the
//! departure from the hydrostatic density, and VTU frames of the state.

use crate::Real;
use crate::fluid::eos::Tait;
use crate::fluid::params::Params;
use crate::fluid::state::State;
use crate::io::png::{FieldPlot, diverging, field_png, viridis};
use crate::io::vtk::{Frame, write_vtu};
use std::io;
use std::path::{Path, PathBuf};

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
pub fn hydrostatic_deviation<T: Real, const D: usize>(state: &State<T, D>, p: &Params) -> Vec<f64> {
    let w = 2.0 * p.numerics.h;
    let nx = (p.case.box_width / w).ceil().max(1.0) as usize;
    let strip = |x: f64| ((x / w).floor().max(0.0) as usize).min(nx - 1);
    let mut eta = vec![f64::NEG_INFINITY; nx];
    for x in &state.pos {
        let k = strip(x[0].f64());
        eta[k] = eta[k].max(x[1].f64() + 0.5 * p.numerics.dp);
    }
    let tait = Tait {
        rho0: p.physics.rho0,
        c0: p.sound_speed(),
        gamma: p.physics.gamma,
    };
    state
        .pos
        .iter()
        .zip(&state.rho)
        .map(|(x, r)| {
            let depth = (eta[strip(x[0].f64())] - x[1].f64()).max(0.0);
            r.f64() - tait.density(p.physics.rho0 * p.physics.gravity * depth)
        })
        .collect()
}

/// Writes `density_t{ts}.png` and `density_dev_t{ts}.png` of `state` into `dir`; on failure
/// returns the path and the error.
pub fn write_snapshots<T: Real, const D: usize>(
    dir: &Path,
    ts: f64,
    state: &State<T, D>,
    params: &Params,
    title: &str,
) -> Result<(), (PathBuf, String)> {
    let path = dir.join(format!("density_t{ts:.2}.png"));
    snapshot_png(&path, state, params, title).map_err(|e| (path.clone(), e))?;
    let path = dir.join(format!("density_dev_t{ts:.2}.png"));
    let dev = hydrostatic_deviation(state, params);
    let title = format!("{title}, ρ − ρ_H");
    let plot = FieldPlot {
        title: &title,
        values: &dev,
        scale: (-DEVIATION_SCALE, DEVIATION_SCALE),
        label: "ρ − ρ_H (kg/m³)",
        map: diverging,
        extent: (params.case.box_width, params.case.box_height),
        dp: params.numerics.dp,
    };
    field_png(&path, &state.pos, &plot).map_err(|e| (path.clone(), e))
}

/// Draws the particles of `state` coloured by density on the fixed scale, with the box outline,
/// a colour bar and `title`, as a PNG at `path`.
pub fn snapshot_png<T: Real, const D: usize>(
    path: &Path,
    state: &State<T, D>,
    p: &Params,
    title: &str,
) -> Result<(), String> {
    let rho: Vec<f64> = state.rho.iter().map(|r| r.f64()).collect();
    let plot = FieldPlot {
        title,
        values: &rho,
        scale: DENSITY_SCALE,
        label: "ρ (kg/m³)",
        map: viridis,
        extent: (p.case.box_width, p.case.box_height),
        dp: p.numerics.dp,
    };
    field_png(path, &state.pos, &plot)
}

/// Writes one VTU frame of `s` (positions, velocity, density, pressure from `tait`, id).
pub fn write_vtu_state<T: Real, const D: usize>(
    path: &Path,
    s: &State<T, D>,
    tait: &Tait<T>,
) -> io::Result<()> {
    let pressure: Vec<T> = s.rho.iter().map(|&r| tait.pressure(r)).collect();
    write_vtu(
        path,
        &Frame {
            pos: &s.pos,
            vel: &s.vel,
            rho: &s.rho,
            pressure: &pressure,
            id: &s.id,
        },
    )
}
