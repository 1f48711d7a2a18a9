//! The run's uniform: [`SimParams`] from the fluid [`Params`] and the initial state (the cell
//! grid, the equation of state, the codes of [`shared`]).

use super::device::GpuError;
use super::layout::SimParams;
use super::shared;
use crate::fluid::params::{MlsPressure, Params, WallSlip};
use crate::fluid::state::State;

/// `x` as an integer when it is one in `0..=64` (then the shaders take powers by products), else −1.
fn small_int(x: f64) -> i32 {
    if (0.0..=64.0).contains(&x) && x.fract() == 0.0 {
        x as i32
    } else {
        -1
    }
}

/// The device constants of a run (grid from the box, or from the particles without walls).
pub fn sim_params(p: &Params, state: &State<f32>) -> Result<SimParams, GpuError> {
    let h = p.h as f32;
    let mut cs = 2.0 * h;
    let (origin, extent) = if p.walls {
        if p.box_width <= 4.0 * p.h || p.box_height <= 4.0 * p.h {
            return Err(GpuError::Limits(format!(
                "the GPU walls need a box wider and taller than 4h = {} m",
                4.0 * p.h
            )));
        }
        ([0.0f32, 0.0], [p.box_width as f32, p.box_height as f32])
    } else {
        let mut lo = [f32::INFINITY; 2];
        let mut hi = [f32::NEG_INFINITY; 2];
        for x in &state.pos {
            for a in 0..2 {
                lo[a] = lo[a].min(x[a]);
                hi[a] = hi[a].max(x[a]);
            }
        }
        if state.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let m = 4.0 * cs;
        (
            [lo[0] - m, lo[1] - m],
            [hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m],
        )
    };
    // Keep the grid under 2^26 cells.
    while ((extent[0] / cs).ceil() as f64) * ((extent[1] / cs).ceil() as f64) > 6.7e7 {
        cs *= 1.5;
    }
    let nx = ((extent[0] / cs).ceil() as u32).max(1);
    let ny = ((extent[1] / cs).ceil() as u32).max(1);
    let c0 = p.sound_speed() as f32;
    let rho0 = p.rho0 as f32;
    let gamma = p.gamma as f32;
    Ok(SimParams {
        n_fluid: state.len() as u32,
        n_cells: nx * ny,
        grid_nx: nx,
        grid_ny: ny,
        origin,
        cell_size: cs,
        inv_cell: 1.0 / cs,
        h,
        h_mls: p.h_mls() as f32,
        box_w: p.box_width as f32,
        box_h: p.box_height as f32,
        walls: p.walls as u32,
        no_slip: (p.wall_slip == WallSlip::NoSlip) as u32,
        alpha: p.alpha as f32,
        nu: p.nu as f32,
        gravity: p.gravity as f32,
        rho0,
        c0,
        gamma,
        gamma_int: small_int(p.gamma),
        sound_exp_int: small_int((p.gamma - 1.0) * 0.5),
        stiffness: c0 * c0 * rho0 / gamma,
        lj_strength: (p.lj_strength * p.gravity * p.column_height) as f32,
        lj_r0: (p.lj_r0 * p.dp) as f32,
        eps: p.epsilon.map(|e| e as f32).unwrap_or(5.0 * f32::EPSILON),
        solver: shared::solver_code(p.solver),
        cfl: p.cfl as f32,
        t_end: p.t_end as f32,
        t_stop: p.t_end as f32,
        method: shared::method_code(p.method),
        // The difference form everywhere: an indicator threshold no particle reaches.
        surface_lo: match p.mls_pressure {
            MlsPressure::SurfaceSwitch => p.surface_lo as f32,
            MlsPressure::Difference => 1e30,
        },
        surface_hi: match p.mls_pressure {
            MlsPressure::SurfaceSwitch => p.surface_hi as f32,
            MlsPressure::Difference => 2e30,
        },
        mls_visc: p.mls_visc_factor as f32,
        min_mls: p.min_mls_neighbors.min(u32::MAX as usize) as u32,
        diffusion: shared::diffusion_code(p),
        delta: p.diffusion_delta as f32,
        pad1: 0,
        pad2: 0,
        pad3: 0,
    })
}
