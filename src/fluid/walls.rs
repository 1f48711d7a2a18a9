//! Walls of the box: mirror ghosts (Liu et al. 2002) and run-time Lennard-Jones particles.
//!
//! The box is `[0, W] × [0, H]`. Every fluid particle within `reach` (= `2h` plus the neighbour
//! skin) of a wall gets a mirror image across it, with the same mass, density and pressure; near
//! a corner (within reach of two walls) one more image is mirrored through both walls. No-slip
//! ghosts carry `−v`; free-slip ghosts reverse only the normal component(s).
//!
//! Ghosts do not prevent penetration by themselves, so a repulsive Lennard-Jones force acts from
//! a virtual particle at the particle's projection on each wall (the midpoint of the particle
//! and its ghost): `f = D_LJ [(r_0/d)^12 − (r_0/d)^6] x/d²` for `d < r_0`, with `x` from the
//! wall point to the particle and `d = |x|`. With ghosts the rest distance of the first layer
//! from a wall is `Δp/2`, so **(choice)** `r_0 = Δp/2` by default (GPUSPH's `r_0 = Δp` belongs to
//! wall particles placed `Δp` from the fluid): the force vanishes at rest and repels only
//! particles that come closer than the initial layer. `D_LJ = 5 g H_0` as in GPUSPH.

use super::params::WallSlip;
use crate::Real;

/// A ghost: which fluid particle it mirrors and across which walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Ghost {
    /// The fluid particle it mirrors.
    pub source: u32,
    /// Mirrored across `x = 0` (−1), `x = W` (+1) or neither (0).
    pub mx: i8,
    /// Mirrored across `y = 0` (−1), `y = H` (+1) or neither (0).
    pub my: i8,
}

/// The box `[0, width] × [0, height]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoxWalls<T> {
    /// Width `W`.
    pub width: T,
    /// Height `H`.
    pub height: T,
}

impl<T: Real> BoxWalls<T> {
    /// True when `x` is inside the closed box.
    #[inline]
    pub fn contains(&self, x: &[T; 2]) -> bool {
        x[0] >= T::zero() && x[0] <= self.width && x[1] >= T::zero() && x[1] <= self.height
    }

    /// Appends the ghosts of the particles at `pos` (within `reach` of a wall) to `out`.
    pub fn ghosts(&self, pos: &[[T; 2]], reach: T, out: &mut Vec<Ghost>) {
        out.clear();
        for (i, x) in pos.iter().enumerate() {
            let mx: i8 = if x[0] < reach {
                -1
            } else if x[0] > self.width - reach {
                1
            } else {
                0
            };
            let my: i8 = if x[1] < reach {
                -1
            } else if x[1] > self.height - reach {
                1
            } else {
                0
            };
            let s = i as u32;
            if mx != 0 {
                out.push(Ghost {
                    source: s,
                    mx,
                    my: 0,
                });
            }
            if my != 0 {
                out.push(Ghost {
                    source: s,
                    mx: 0,
                    my,
                });
            }
            if mx != 0 && my != 0 {
                out.push(Ghost { source: s, mx, my });
            }
        }
    }

    /// The ghost's position.
    #[inline]
    pub fn ghost_position(&self, g: &Ghost, x: &[T; 2]) -> [T; 2] {
        let two = T::c(2.0);
        let gx = match g.mx {
            -1 => -x[0],
            1 => two * self.width - x[0],
            _ => x[0],
        };
        let gy = match g.my {
            -1 => -x[1],
            1 => two * self.height - x[1],
            _ => x[1],
        };
        [gx, gy]
    }

    /// The ghost's velocity.
    #[inline]
    pub fn ghost_velocity(g: &Ghost, v: &[T; 2], slip: WallSlip) -> [T; 2] {
        match slip {
            WallSlip::NoSlip => [-v[0], -v[1]],
            WallSlip::FreeSlip => [
                if g.mx != 0 { -v[0] } else { v[0] },
                if g.my != 0 { -v[1] } else { v[1] },
            ],
        }
    }

    /// The Lennard-Jones acceleration on a particle at `x` from the four walls.
    #[inline]
    pub fn lennard_jones(&self, x: &[T; 2], strength: T, r0: T) -> [T; 2] {
        let mut f = [T::zero(); 2];
        if r0 <= T::zero() {
            return f;
        }
        // Signed distances along the inward normals: left, right, bottom, top.
        let walls = [
            (0, x[0], T::one()),
            (0, self.width - x[0], -T::one()),
            (1, x[1], T::one()),
            (1, self.height - x[1], -T::one()),
        ];
        for (axis, d, n) in walls {
            if d < r0 {
                // Clamp d away from 0 so a particle exactly on the wall gets a large finite push.
                let d = d.max(r0 * T::c(0.05));
                let q = r0 / d;
                let q6 = q * q * q * q * q * q;
                f[axis] += strength * (q6 * q6 - q6) / d * n;
            }
        }
        f
    }
}
