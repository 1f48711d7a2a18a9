//! The dam break's geometry and initial state.
//!
//! In 2D the box is `W × H` (`box_width × box_height`) with the column `a × H_0` at its left.
//! In 3D (`--dim 3`) the paper's column is extruded across a channel of width `a`
//! (`column_width`): the box is `W × H × a`, walled on all six sides (mirror ghosts and
//! Lennard-Jones walls, like the 2D box), so the flow is the 2D one plus whatever the side walls
//! do to it. `y` is vertical in both.

use crate::Real;
use crate::fluid::eos::Tait;
use crate::fluid::params::Params;
use crate::fluid::state::State;

pub use crate::fluid::params::box_size;

/// A water column of `column_width × column_height` (× `column_width` across the channel in 3D)
/// at the left of the box, on a square lattice of spacing `Δp` with the first row and column at
/// `Δp/2` from the walls (so that mirror ghosts continue the lattice). Densities are
/// hydrostatic through the Tait law, `P = ρ_0 g (H_0 − y)`, and each particle's mass is
/// `ρ_i Δp^D`, so the initial SPH density is consistent with its volume `Δp^D`. Particles are
/// numbered with `x` fastest, then `y`, then `z`.
pub fn water_column<T: Real, const D: usize>(p: &Params) -> State<T, D> {
    let dp = p.numerics.dp;
    let counts: [usize; D] = std::array::from_fn(|a| {
        let len = if a == 1 {
            p.case.column_height
        } else {
            p.case.column_width
        };
        (len / dp).round() as usize
    });
    let tait = Tait {
        rho0: p.physics.rho0,
        c0: p.sound_speed(),
        gamma: p.physics.gamma,
    };
    let total: usize = counts.iter().product();
    let mut s = State::default();
    for k in 0..total {
        let mut rest = k;
        let idx: [usize; D] = std::array::from_fn(|a| {
            let i = rest % counts[a];
            rest /= counts[a];
            i
        });
        let x: [f64; D] = std::array::from_fn(|a| (idx[a] as f64 + 0.5) * dp);
        let rho = tait.density(p.physics.rho0 * p.physics.gravity * (p.case.column_height - x[1]));
        s.pos.push(x.map(T::c));
        s.vel.push([T::zero(); D]);
        s.rho.push(T::c(rho));
        let mut mass = rho;
        for _ in 0..D {
            mass *= dp;
        }
        s.mass.push(T::c(mass));
        s.id.push(s.id.len() as u32);
    }
    s
}
