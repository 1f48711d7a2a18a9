//! Measured quantities of the dam break (Martin & Moyce 1952).
//!
//! - **Main body**: particles are linked when closer than `1.5 Δp`; the main body is the largest
//!   connected cluster. Droplets and sprays that separated from it by more than `1.5 Δp` do not
//!   count for the front or the column.
//! - **Surge front** `Z`: the largest `x` of the main body plus `Δp/2` (a particle stands for a
//!   cell of width `Δp`, so `Z = a` at `t = 0`).
//! - **Column height** `H`: the largest `y` of the main body among the particles within `Δp` of
//!   the left wall, plus `Δp/2` (so `H = H_0` at `t = 0`).
//! - Non-dimensional times: `T = t √(2g/a)` for the front, `T = t √(g/a)` for the column.

use super::state::State;
use crate::Real;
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
    /// `H/H_0`.
    pub column: f64,
    /// Kinetic energy (J/m).
    pub kinetic_energy: f64,
    /// `max ρ / ρ_0`.
    pub max_density_ratio: f64,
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

/// Measures a sample (`a` = column width, `h0` = column height, `dp` = spacing).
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
