//! Particle state and initial conditions.

use super::eos::Tait;
use super::params::Params;
use crate::Real;

/// The fluid particles (structure of arrays). Particles may be re-sorted for memory locality;
/// `id` keeps each particle's original index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State<T> {
    /// Positions (m).
    pub pos: Vec<[T; 2]>,
    /// Velocities (m/s).
    pub vel: Vec<[T; 2]>,
    /// Densities (kg/m³).
    pub rho: Vec<T>,
    /// Masses (kg).
    pub mass: Vec<T>,
    /// Original index of each particle.
    pub id: Vec<u32>,
}

impl<T: Real> State<T> {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    /// Total mass, summed in the order of the original ids (so re-sorting the particles does
    /// not change the rounding).
    pub fn total_mass(&self) -> f64 {
        let mut by_id = vec![0.0f64; self.len()];
        for (m, &i) in self.mass.iter().zip(&self.id) {
            by_id[i as usize] = m.f64();
        }
        by_id.iter().sum()
    }
    /// Total kinetic energy `Σ m |v|² / 2` (J per metre of depth).
    pub fn kinetic_energy(&self) -> f64 {
        self.mass
            .iter()
            .zip(&self.vel)
            .map(|(m, v)| 0.5 * m.f64() * (v[0].f64().powi(2) + v[1].f64().powi(2)))
            .sum()
    }
    /// Reorders all arrays: element `k` becomes the old element `order[k]`.
    pub fn permute(&mut self, order: &[u32]) {
        fn p<X: Copy>(v: &[X], order: &[u32]) -> Vec<X> {
            order.iter().map(|&i| v[i as usize]).collect()
        }
        self.pos = p(&self.pos, order);
        self.vel = p(&self.vel, order);
        self.rho = p(&self.rho, order);
        self.mass = p(&self.mass, order);
        self.id = p(&self.id, order);
    }
    /// The state in another precision.
    pub fn cast<U: Real>(&self) -> State<U> {
        State {
            pos: self.pos.iter().map(|x| x.map(|c| U::c(c.f64()))).collect(),
            vel: self.vel.iter().map(|x| x.map(|c| U::c(c.f64()))).collect(),
            rho: self.rho.iter().map(|c| U::c(c.f64())).collect(),
            mass: self.mass.iter().map(|c| U::c(c.f64())).collect(),
            id: self.id.clone(),
        }
    }
}

/// A water column of `column_width × column_height` at the left of the box, on a square lattice
/// of spacing `Δp` with the first row and column at `Δp/2` from the walls (so that mirror ghosts
/// continue the lattice). Densities are hydrostatic through the Tait law, `P = ρ_0 g (H_0 − y)`,
/// and each particle's mass is `ρ_i Δp²`, so the initial SPH density is consistent with its
/// volume `Δp²`.
pub fn water_column<T: Real>(p: &Params) -> State<T> {
    let nx = (p.case.column_width / p.numerics.dp).round() as usize;
    let ny = (p.case.column_height / p.numerics.dp).round() as usize;
    let tait = Tait {
        rho0: p.physics.rho0,
        c0: p.sound_speed(),
        gamma: p.physics.gamma,
    };
    let mut s = State::default();
    for j in 0..ny {
        for i in 0..nx {
            let x = (i as f64 + 0.5) * p.numerics.dp;
            let y = (j as f64 + 0.5) * p.numerics.dp;
            let rho = tait.density(p.physics.rho0 * p.physics.gravity * (p.case.column_height - y));
            s.pos.push([T::c(x), T::c(y)]);
            s.vel.push([T::zero(); 2]);
            s.rho.push(T::c(rho));
            s.mass.push(T::c(rho * p.numerics.dp * p.numerics.dp));
            s.id.push(s.id.len() as u32);
        }
    }
    s
}
