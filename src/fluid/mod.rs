//! A weakly compressible SPH model of a fluid in 2D or 3D, built from composable parts: a
//! [`schemes::Scheme`] (the paper's three force evaluations `sph`, `mls-corr`, `mls`), a
//! [`boundary::Boundary`] (the mirror box with Lennard-Jones walls) and body forces.
//!
//! - [`params`]: run parameters and their validation (`experiments/dam_break.toml`);
//! - [`eos`]: the Tait equation of state (Eq. 20);
//! - [`state`]: the particles;
//! - [`walls`]: the mirror box (mirror ghosts, no-slip or free-slip, edge and corner ghosts) and
//!   Lennard-Jones wall particles at the particle's projection on the wall;
//! - [`schemes`]: the [`schemes::Scheme`] trait and the paper's three (`sph`, `mls-corr`,
//!   `mls`), one file each, with their formulas;
//! - [`boundary`]: the [`boundary::Boundary`] trait (ghosts, containment, body force);
//! - [`forces`]: one evaluation — scheme, body forces, density diffusion — and the run
//!   constants ([`forces::ForceParams::from_params`]);
//! - [`error`]: the output-failure type `FluidError::Io` holds;
//! - [`sim`]: the CFL time step and the predictor/corrector, rayon-parallel;
//! - [`diagnostics`]: measures any case can use (main body, free-surface gauge, density noise);
//! - [`backend`]: the [`Backend`] trait a case's driver runs a simulation through (the CPU
//!   [`Simulation`] here, the GPU's in `crate::gpu`).
//!
//! Cases (geometry, validation data, outputs) are in `crate::cases`; file output in `crate::io`.
//!
//! Everything is generic over the dimension `D` (2 by default; 3 for the extruded dam break)
//! through [`crate::mls::Dim`], which also carries the MLS basis sizes.

pub mod backend;
pub mod boundary;
pub mod diagnostics;
pub mod eos;
pub mod error;
pub mod forces;
pub mod params;
pub mod schemes;
pub mod sim;
pub mod state;
pub mod walls;

pub use backend::Backend;
pub use params::{DensityDiffusion, Method, MlsPressure, Params, WallSlip};
pub use sim::{FluidError, Simulation};
pub use state::State;

/// The fewest particles per task of the step's light loops (a few ns per particle: the time
/// integration, the derived quantities, the state's check): below twice that they run on one
/// thread, since waking a second worker for them costs more than it saves (paper case, 12 800
/// particles, 2 threads: the predictor took 88 µs in parallel against 66 µs on one thread).
pub(crate) const LIGHT_LOOP_MIN: usize = 1 << 14;

/// The largest of `f(k)` over `k` in `0..n`, and `T::zero()` (every use takes magnitudes, so
/// zero is the least possible value); NaN values are ignored, as by `max`.
///
/// Four running maxima (element `k` into maximum `k mod 4`), combined at the end: `max` is
/// exact, associative and commutative, so this is the value of a serial fold from zero, without
/// its chain of one `max` latency per element (a serial fold over the paper case's 12 800
/// particles took ≈ 28 µs, and the step had six of them). In parallel chunks of
/// [`LIGHT_LOOP_MIN`] from twice that many elements.
pub(crate) fn max_over<T: crate::Real>(n: usize, f: impl Fn(usize) -> T + Sync) -> T {
    use rayon::prelude::*;
    if n < 2 * LIGHT_LOOP_MIN {
        return max_in(0..n, &f);
    }
    (0..n.div_ceil(LIGHT_LOOP_MIN))
        .into_par_iter()
        .map(|c| max_in(c * LIGHT_LOOP_MIN..((c + 1) * LIGHT_LOOP_MIN).min(n), &f))
        .reduce(T::zero, |a, b| a.max(b))
}

/// The largest of `f(k)` over `k` in `range`, and `T::zero()`, on this thread: four running
/// maxima, as in [`max_over`].
#[inline(always)]
pub(crate) fn max_in<T: crate::Real>(range: std::ops::Range<usize>, f: impl Fn(usize) -> T) -> T {
    let (lo, hi) = (range.start, range.end);
    let mut m = [T::zero(); 4];
    let mut k = lo;
    while k + 4 <= hi {
        for (l, ml) in m.iter_mut().enumerate() {
            *ml = ml.max(f(k + l));
        }
        k += 4;
    }
    for (l, kk) in (k..hi).enumerate() {
        m[l] = m[l].max(f(kk));
    }
    m[0].max(m[1]).max(m[2].max(m[3]))
}
