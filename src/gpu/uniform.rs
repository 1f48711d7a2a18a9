//! The run's uniform: [`SimParams`] from the fluid's run constants
//! ([`ForceParams::from_params`], the same function the CPU uses), the initial state (the cell
//! grid) and the codes of [`shared`].

use super::device::GpuError;
use super::layout::SimParams;
use super::shared;
use crate::fluid::forces::ForceParams;
use crate::fluid::params::{Params, WallSlip};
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
    let fp = ForceParams::<f32>::from_params(p);
    let h = fp.h;
    let mut cs = 2.0 * h;
    let (origin, extent) = if p.boundary.walls {
        if p.case.box_width <= 4.0 * p.numerics.h || p.case.box_height <= 4.0 * p.numerics.h {
            return Err(GpuError::Limits(format!(
                "the GPU walls need a box wider and taller than 4h = {} m",
                4.0 * p.numerics.h
            )));
        }
        (
            [0.0f32, 0.0],
            [p.case.box_width as f32, p.case.box_height as f32],
        )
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
    let (c0, rho0, gamma) = (fp.tait.c0, fp.tait.rho0, fp.tait.gamma);
    Ok(SimParams {
        n_fluid: state.len() as u32,
        n_cells: nx * ny,
        grid_nx: nx,
        grid_ny: ny,
        origin,
        cell_size: cs,
        inv_cell: 1.0 / cs,
        h,
        h_mls: fp.h_mls,
        box_w: p.case.box_width as f32,
        box_h: p.case.box_height as f32,
        walls: p.boundary.walls as u32,
        no_slip: (p.boundary.wall_slip == WallSlip::NoSlip) as u32,
        alpha: fp.alpha,
        nu: fp.nu,
        gravity: fp.gravity,
        rho0,
        c0,
        gamma,
        gamma_int: small_int(p.physics.gamma),
        sound_exp_int: small_int((p.physics.gamma - 1.0) * 0.5),
        stiffness: c0 * c0 * rho0 / gamma,
        lj_strength: fp.lj_strength,
        lj_r0: fp.lj_r0,
        eps: fp.eps,
        solver: shared::solver_code(p.mls.solver),
        cfl: p.numerics.cfl as f32,
        t_end: p.case.t_end as f32,
        t_stop: p.case.t_end as f32,
        method: shared::method_code(p.numerics.method),
        // The difference form everywhere: an indicator threshold no particle reaches.
        surface_lo: fp.surface.map_or(1e30, |s| s.0),
        surface_hi: fp.surface.map_or(2e30, |s| s.1),
        mls_visc: fp.mls_visc_factor,
        min_mls: fp.min_mls_neighbors.min(u32::MAX as usize) as u32,
        diffusion: shared::diffusion_code(p),
        delta: fp.diffusion_delta,
        min_offset2: (p.mls.min_mls_offset * p.mls.min_mls_offset) as f32,
        pad2: 0,
        pad3: 0,
    })
}
