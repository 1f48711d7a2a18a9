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
//! - [`diagnostics`]: surge front, column height, energies;
//! - [`dam_break`]: the driver that runs a case and writes its outputs.
//!
//! The model is two-dimensional (the paper's case); the MLS operators it uses are generic.

pub mod dam_break;
pub mod diagnostics;
pub mod eos;
pub mod forces;
pub mod params;
pub mod sim;
pub mod state;
pub mod walls;

pub use params::{DensityDiffusion, Method, MlsPressure, Params, WallSlip};
pub use sim::{FluidError, Simulation};
pub use state::State;
