//! # mlsph — higher-order moving least-squares operators for SPH
//!
//! This crate implements G. Bilotta, G. Russo, A. Hérault, C. Del Negro, *Moving least-squares
//! corrections for smoothed particle hydrodynamics*, Annals of Geophysics 54(5), 2011:
//!
//! - [`kernel`]: smoothing kernels (Wendland C2 — the paper's ψ₃,₁ —, cubic B-spline,
//!   Wendland C4, quintic spline), normalised in 1–3D with analytic gradient factors;
//! - [`basis`]: the order-1 and order-2 "extended vectors" `p(x)` and the affine basis of Eq. 7;
//! - [`solve`]: LDLᵀ (non-radical Cholesky) and the Jacobi-rotation pseudo-inverse with the
//!   paper's `ε` rule, and an `Auto` fallback;
//! - [`mls`]: MLS stencils (gradient, Hessian, Laplacian, divergence), the corrected kernel
//!   gradients of Eqs. 11 and 18, the first-order kernel correction and density filter (Eq. 7);
//! - [`sph`]: the classic SPH operators they replace (Eqs. 3–6, 13–15);
//! - [`neighbors`]: CSR neighbour lists from a cell grid or a kd-tree;
//! - [`operators`]: the operators as a library: a stencil from bare points
//!   ([`operators::build_stencil`]), whole-field evaluation, one derivative as a CSR matrix;
//!   `sparse` (feature `sparse`): the MLS and SPH operators as faer sparse matrices
//!   (`MlsStencil::to_sparse`); `poisson` (feature `sparse`): an implicit solve of `−∇²u = f`
//!   with the order-2 MLS Laplacian and faer's sparse LU; `interop` (feature `nalgebra`):
//!   nalgebra points in, `SVector` gradients and `SMatrix` Hessians out;
//! - [`cloud`]: seeded scattered clouds and analytic fields with exact derivatives;
//! - [`fluid`]: a weakly compressible SPH model with the three force evaluations (`sph`,
//!   `mls-corr`, `mls`) and the [`fluid::Backend`] trait drivers run it through;
//! - [`cases`]: the paper's dam break (geometry, Martin & Moyce's data, gauges, outputs, the
//!   driver); [`io`]: atomic writes, VTU/PVD, PNG snapshots; [`report`]: tables, plots, the
//!   reproduction report; [`gpu`]: the whole time step in wgpu compute shaders;
//!   [`resources`]: the machine's available memory, for guards that refuse a run too large
//!   for it.
//!
//! Layers, each importing only from those before it: numerics core (`kernel`, `basis`,
//! `solve`, `mls`, `sph`, `neighbors`, `cloud`) → `fluid` → `io`, `cases`, `gpu`, `report`,
//! `convergence` → the binaries.
//!
//! All numerics are generic over the dimension `D ∈ {1, 2, 3}` and the scalar (`f32`, `f64`).
//!
//! # Use it from your code
//!
//! Examples (`cargo run --release --example NAME`): `examples/gradient_on_my_cloud.rs` (a CSV
//! cloud in, its order-2 gradient out), `examples/laplacian_3d.rs` (the Laplacian of
//! nalgebra points in the unit cube and its rate), `examples/poisson.rs` (the implicit Poisson
//! solve, its error and rate). The Python module (`pip install ./python`, `import mlsph`)
//! wraps [`operators::build_stencil`]; see the README.
//!
//! ```
//! use mlsph::{basis::Quadratic, mls::MlsStencil};
//! use mlsph::operators::{Component, StencilOptions, build_stencil};
//! let pts: Vec<[f64; 2]> = (0..900).map(|k| [(k % 30) as f64 / 29.0, (k / 30) as f64 / 29.0]).collect();
//! let st: MlsStencil<f64, 2, 5, Quadratic> = build_stencil(&pts, &StencilOptions::default()).unwrap();
//! let u: Vec<f64> = pts.iter().map(|p| p[0] * p[0] - p[1]).collect();
//! let lap = st.laplacian_field(&u).unwrap();
//! assert!(lap.iter().all(|l| (l - 2.0).abs() < 1e-8));
//! let a = st.csr(Component::Laplacian).unwrap(); // row = target, column = source
//! assert_eq!(a.mul_vec(&u).len(), pts.len());
//! ```
//!
//! ```
//! use mlsph::{basis::Quadratic, kernel::WendlandC2, mls::MlsStencil, solve::{Epsilon, Ldlt}};
//! use mlsph::neighbors::NeighborList;
//! // A 9 × 9 lattice with spacing 0.1 and the field u = x² + 3xy.
//! let pts: Vec<[f64; 2]> = (0..81).map(|k| [(k % 9) as f64 * 0.1, (k / 9) as f64 * 0.1]).collect();
//! let u: Vec<f64> = pts.iter().map(|p| p[0] * p[0] + 3.0 * p[0] * p[1]).collect();
//! let h = 0.16;
//! let nl = NeighborList::brute_force(&pts, 2.0 * h);
//! let vol = vec![0.01; pts.len()];
//! let st = MlsStencil::<f64, 2, _, Quadratic>::build::<WendlandC2, Ldlt>(&pts, &vol, &nl, h, Epsilon::Paper).unwrap();
//! let i = 0; // a corner point: a one-sided neighbourhood, still exact
//! let g = st.gradient(i, &u);
//! assert!((g[0] - 0.0).abs() < 1e-10 && (g[1] - 0.0).abs() < 1e-10);
//! assert!((st.laplacian(i, &u).unwrap() - 2.0).abs() < 1e-9);
//! ```
#![warn(missing_docs)]

pub mod basis;
pub mod cases;
pub mod cloud;
pub mod convergence;
pub mod fluid;
pub mod gpu;
#[cfg(feature = "nalgebra")]
pub mod interop;
pub mod io;
pub mod kernel;
pub mod mls;
pub mod neighbors;
pub mod operators;
#[cfg(feature = "sparse")]
pub mod poisson;
pub mod real;
pub mod report;
pub mod resources;
pub mod solve;
#[cfg(feature = "sparse")]
pub mod sparse;
pub mod sph;
pub mod wide;

pub use real::Real;
