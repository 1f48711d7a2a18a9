//! Walls of the box: mirror ghosts (Liu et al. 2002) and run-time Lennard-Jones particles, in
//! `D` dimensions.
//!
//! The box is `[0, L_0] × … × [0, L_{D−1}]`. Every fluid particle within `reach` (= `2h` plus the
//! neighbour skin) of a wall gets a mirror image across it, with the same mass, density and
//! pressure; near an edge or a corner (within reach of two or three walls) it also gets the
//! images mirrored through each combination of those walls (3 in a 2D corner, 7 in a 3D corner).
//! No-slip ghosts carry `−v`; free-slip ghosts reverse only the mirrored component(s).
//!
//! Ghosts do not prevent penetration by themselves, so a repulsive Lennard-Jones force acts from
//! a virtual particle at the particle's projection on each wall (the midpoint of the particle
//! and its ghost): `f = D_LJ [(r_0/d)^12 − (r_0/d)^6] x/d²` for `d < r_0`, with `x` from the
//! wall point to the particle and `d = |x|`. With ghosts the rest distance of the first layer
//! from a wall is `Δp/2`, so **(choice)** `r_0 = Δp/2` by default (GPUSPH's `r_0 = Δp` belongs to
//! wall particles placed `Δp` from the fluid): the force vanishes at rest and repels only
//! particles that come closer than the initial layer. `D_LJ = 5 g H_0` as in GPUSPH.
//! [`LennardJones`] is that force as a [`BodyForce`]; [`MirrorBox`] is the [`Boundary`] of both.

use super::boundary::{Boundary, Ghost};
use super::forces::BodyForce;
use super::params::WallSlip;
use crate::Real;

/// The box `[0, size_0] × … × [0, size_{D−1}]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxWalls<T, const D: usize = 2> {
    /// The box's extent along each axis.
    pub size: [T; D],
}

impl<T: Real, const D: usize> BoxWalls<T, D> {
    /// The box of extent `size`.
    pub fn new(size: [T; D]) -> Self {
        BoxWalls { size }
    }

    /// True when `x` is inside the closed box.
    #[inline]
    pub fn contains(&self, x: &[T; D]) -> bool {
        (0..D).all(|a| x[a] >= T::zero() && x[a] <= self.size[a])
    }

    /// Appends the ghosts of the particles at `pos` (within `reach` of a wall) to `out` (after
    /// clearing it): for each particle, one image per non-empty set of the walls it is near, in
    /// the order of the set's bit mask (in 2D: across x, across y, across both).
    pub fn ghosts(&self, pos: &[[T; D]], reach: T, out: &mut Vec<Ghost<D>>) {
        out.clear();
        for (i, x) in pos.iter().enumerate() {
            let near: [i8; D] = std::array::from_fn(|a| {
                if x[a] < reach {
                    -1
                } else if x[a] > self.size[a] - reach {
                    1
                } else {
                    0
                }
            });
            if near.iter().all(|&m| m == 0) {
                continue;
            }
            for mask in 1u32..(1 << D) {
                if (0..D).any(|a| mask & (1 << a) != 0 && near[a] == 0) {
                    continue;
                }
                out.push(Ghost {
                    source: i as u32,
                    mirror: std::array::from_fn(|a| if mask & (1 << a) != 0 { near[a] } else { 0 }),
                });
            }
        }
    }

    /// The ghost's position.
    #[inline]
    pub fn ghost_position(&self, g: &Ghost<D>, x: &[T; D]) -> [T; D] {
        let two = T::c(2.0);
        std::array::from_fn(|a| match g.mirror[a] {
            -1 => -x[a],
            1 => two * self.size[a] - x[a],
            _ => x[a],
        })
    }

    /// The ghost's velocity.
    #[inline]
    pub fn ghost_velocity(g: &Ghost<D>, v: &[T; D], slip: WallSlip) -> [T; D] {
        match slip {
            WallSlip::NoSlip => std::array::from_fn(|a| -v[a]),
            WallSlip::FreeSlip => {
                std::array::from_fn(|a| if g.mirror[a] != 0 { -v[a] } else { v[a] })
            }
        }
    }

    /// The Lennard-Jones acceleration on a particle at `x` from the `2D` walls.
    #[inline]
    pub fn lennard_jones(&self, x: &[T; D], strength: T, r0: T) -> [T; D] {
        let mut f = [T::zero(); D];
        if r0 <= T::zero() {
            return f;
        }
        // Signed distances along the inward normals: low then high wall of each axis.
        for axis in 0..D {
            for (d, n) in [(x[axis], T::one()), (self.size[axis] - x[axis], -T::one())] {
                if d < r0 {
                    // Clamp d away from 0 so a particle exactly on the wall gets a large finite
                    // push.
                    let d = d.max(r0 * T::c(0.05));
                    let q = r0 / d;
                    let q6 = q * q * q * q * q * q;
                    f[axis] += strength * (q6 * q6 - q6) / d * n;
                }
            }
        }
        f
    }
}

/// The Lennard-Jones wall force of a box (see the module docs) as a body force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LennardJones<T, const D: usize = 2> {
    /// The walls.
    pub walls: BoxWalls<T, D>,
    /// `D_LJ` (m/s² scale).
    pub strength: T,
    /// The cut-off `r_0` (m).
    pub r0: T,
}

impl<T: Real, const D: usize> BodyForce<T, D> for LennardJones<T, D> {
    fn accel(&self, x: &[T; D]) -> [T; D] {
        self.walls.lennard_jones(x, self.strength, self.r0)
    }
}

/// The closed box with mirror ghosts and Lennard-Jones walls: the paper's boundary.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MirrorBox<T, const D: usize = 2> {
    /// The walls.
    pub walls: BoxWalls<T, D>,
    /// The ghosts' velocity rule.
    pub slip: WallSlip,
    /// The repulsive wall force.
    pub lj: LennardJones<T, D>,
}

impl<T: Real, const D: usize> Boundary<T, D> for MirrorBox<T, D> {
    fn name(&self) -> &'static str {
        "box"
    }
    fn ghosts(&self, pos: &[[T; D]], reach: T, out: &mut Vec<Ghost<D>>) {
        self.walls.ghosts(pos, reach, out);
    }
    fn ghost_state(&self, g: &Ghost<D>, x: &[T; D], v: &[T; D]) -> ([T; D], [T; D]) {
        (
            self.walls.ghost_position(g, x),
            BoxWalls::ghost_velocity(g, v, self.slip),
        )
    }
    fn contains(&self, x: &[T; D]) -> bool {
        self.walls.contains(x)
    }
    fn body_force(&self, x: &[T; D]) -> [T; D] {
        self.lj.accel(x)
    }
}
