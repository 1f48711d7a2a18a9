//! A weakly compressible SPH model of a 2D fluid in a closed box, with the paper's three force
//! evaluations (`sph`, `mls-corr`, `mls`), and its dam break (Section 4).
//!
//! - [`params`]: run parameters and their validation (`experiments/dam_break.toml`);
//! - [`eos`]: the Tait equation of state (Eq. 20);
//! - [`state`]: particles and the initial water column (hydrostatic densities);
//! - [`walls`]: mirror ghosts (no-slip or free-slip, corner ghosts) and Lennard-Jones wall
//!   particles at the particle's projection on the wall;
//! - [`forces`]: the three force evaluations, artificial and Morris viscosity;
//! - [`sim`]: the CFL time step and the predictor/corrector, rayon-parallel;
//! - [`diagnostics`]: measures any case can use (main body, free-surface gauge, density noise);
//! - [`backend`]: the [`Backend`] trait a case's driver runs a simulation through (the CPU
//!   [`Simulation`] here, the GPU's in `crate::gpu`).
//!
//! Cases (geometry, validation data, outputs) are in `crate::cases`; file output in `crate::io`.
//!
//! The model is two-dimensional (the paper's case); the MLS operators it uses are generic.

pub mod backend;
pub mod diagnostics;
pub mod eos;
pub mod forces;
pub mod params;
pub mod sim;
pub mod state;
pub mod walls;

pub use backend::Backend;
pub use params::{DensityDiffusion, Method, MlsPressure, Params, WallSlip};
pub use sim::{FluidError, Simulation};
pub use state::State;
