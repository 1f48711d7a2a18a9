//! The state of the fluid particles, in `D` dimensions (2 by default).

use crate::Real;

/// The fluid particles (structure of arrays). Particles may be re-sorted for memory locality;
/// `id` keeps each particle's original index.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct State<T, const D: usize = 2> {
    /// Positions (m).
    pub pos: Vec<[T; D]>,
    /// Velocities (m/s).
    pub vel: Vec<[T; D]>,
    /// Densities (kg/m³).
    pub rho: Vec<T>,
    /// Masses (kg).
    pub mass: Vec<T>,
    /// Original index of each particle.
    pub id: Vec<u32>,
}

impl<T: Real, const D: usize> State<T, D> {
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
    /// Total kinetic energy `Σ m |v|² / 2` (J, or J per metre of depth in 2D).
    pub fn kinetic_energy(&self) -> f64 {
        self.mass
            .iter()
            .zip(&self.vel)
            .map(|(m, v)| {
                let mut v2 = v[0].f64().powi(2);
                for c in &v[1..] {
                    v2 += c.f64().powi(2);
                }
                0.5 * m.f64() * v2
            })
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
    pub fn cast<U: Real>(&self) -> State<U, D> {
        State {
            pos: self.pos.iter().map(|x| x.map(|c| U::c(c.f64()))).collect(),
            vel: self.vel.iter().map(|x| x.map(|c| U::c(c.f64()))).collect(),
            rho: self.rho.iter().map(|c| U::c(c.f64())).collect(),
            mass: self.mass.iter().map(|c| U::c(c.f64())).collect(),
            id: self.id.clone(),
        }
    }
}
