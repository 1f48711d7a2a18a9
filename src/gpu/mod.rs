//! The dam break on the GPU: wgpu compute shaders (WGSL, f32) for the whole time step.
//!
//! Every step runs on the device, many steps per submission; the host reads back only every
//! `K` steps (for diagnostics, snapshots and timings):
//!
//! 1. **Neighbour search by cell sort** ([`shaders`]: `cells_count`, `cells_scan`,
//!    `cells_scatter`): the cell of each fluid particle and its rank in the cell (atomic
//!    counts), a multi-level exclusive scan of the counts (cell starts), a scatter of the
//!    particles (with pressure and sound speed) into cell order, and a sort of each cell's slice
//!    by particle id, so that every run sums the pairs in the same order (deterministic). Cells are at least `2h` wide, so
//!    the pair loops visit the 3 × 3 cells around a particle.
//! 2. **Walls**: mirror ghosts are not stored: a particle within `2h` of a wall also visits the
//!    cells around its own mirror image and takes the particles found there as ghosts (mirrored
//!    position, `−v` or the free-slip velocity, same mass, density and pressure) — the same
//!    pairs as `fluid::walls` (a ghost of `j` is within `2h` of `i` exactly when `j` is within
//!    `2h` of the mirror image of `i`), without a ghost buffer. Lennard-Jones as `fluid::walls`.
//! 3. **Forces** (`forces`): `sph`, `mls-corr` and `mls` as `fluid::schemes`, order-2 MLS with
//!    LDLᵀ and the Jacobi pseudo-inverse in the shader (`mls`), `ε` a uniform; the CFL maxima by
//!    workgroup reduction and `atomicMax` on the f32 bits.
//! 4. **Integration** (`integrate`): the CFL step computed on the device, predictor, second
//!    evaluation, corrector and the blow-up checks, a compensated f32 clock.
//!
//! - [`device`]: adapter and device (functions take `&Device, &Queue` through [`GpuContext`]),
//!   the adapter report of `dam_break --gpu-info` ([`device::AdapterReport`], software or not),
//!   the no-adapter error, the `MLSPH_REQUIRE_GPU` rule of the tests;
//! - [`layout`]: `#[repr(C)]` host mirrors of the WGSL structs;
//! - [`shared`]: the numbers host and shaders share (flag slots, error codes, the uniform's
//!   method, solver and diffusion codes, `SIGMA2`, `MORRIS_EPS`), written once in Rust;
//! - [`shaders`]: the WGSL sources and their composition, behind a header generated from
//!   [`shared`] (and the workgroup size);
//! - [`uniform`]: the run's constants [`SimParams`](layout::SimParams) ([`sim_params`](sim::sim_params));
//! - [`buffers`]: the buffers the pipelines share, the copy back to the host;
//! - [`pipelines`]: one module per pipeline family (`cells`, `forces`, `integrate`, `probe`),
//!   each owning its bind-group layout, pipelines and named bindings;
//! - `flags` (private): the `flags` buffer read back (counters, the recorded error as a
//!   [`FluidError`](crate::fluid::FluidError));
//! - [`sim`]: [`GpuSimulation`], the orchestration: batches of steps, readback, timestamps;
//! - [`dam_break`]: the `--gpu` driver (same outputs as the CPU one) and the timing figure.

pub mod buffers;
pub mod dam_break;
pub mod device;
mod flags;
pub mod layout;
pub mod pipelines;
pub mod shaders;
pub mod shared;
pub mod sim;
pub mod uniform;

pub use device::{GpuContext, GpuError};
pub use sim::{GpuSimulation, GpuTimings};
