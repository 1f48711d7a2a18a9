//! The convergence study: measured orders of accuracy of the SPH and MLS operators against
//! theory (`cargo run --release --bin convergence`).
//!
//! For each cloud kind (jittered lattice, uniform random) and each resolution (`n` points per
//! side, the spacing halving from level to level, `h = h/Δp · Δp` with `h/Δp` fixed), the study
//! evaluates six operators on analytic fields with exact derivatives ([`Field`](crate::cloud::Field)):
//!
//! | operator | formula | order | expected rate with `h/Δp` fixed |
//! |---|---|---|---|
//! | `sph_grad` | Eq. 4, minus form, `Σ_j V_j (u_j − u_i) ∇_i W_ij` | 0 | none (≈ 0) on disordered points; 0 at the edge |
//! | `mls1_grad` | order-1 MLS (Eqs. 9–10) | 1 | 1 |
//! | `mls2_grad` | order-2 MLS (Eq. 16) | 2 | 2 |
//! | `sph_lap` | Morris (Eq. 14) | 0 | none: the error grows like `1/h` (rate −1) |
//! | `mls1_lap` | Morris with the order-1 corrected kernel gradients (Eq. 15) | 1 | none: likewise |
//! | `mls2_lap` | order-2 MLS (Eq. 17) | 2 | 1 (in `f32` down to the round-off floor `ε_M |u|/h²`) |
//!
//! each MLS operator with both solvers (LDLᵀ, Jacobi pseudo-inverse) and in `f64` and `f32`
//! (positions, volumes and values converted to `f32`, errors computed in `f64`). Every point is
//! labelled [`Region::Interior`] (farther than the SPH support radius, `2h` for the default
//! kernel, from the edge of the domain) or [`Region::Boundary`]. Errors are the RMS and the maximum over a region of
//! `|∇u_h − ∇u|` (Euclidean norm) or `|∇²u_h − ∇²u|`; rates are the least-squares slopes of
//! `log error` against `log h`.
//!
//! Three further studies: an `ε` sweep (order 2, both solvers, `f32` and `f64`, one
//! mid-resolution cloud, two MLS supports), a sweep of the MLS support `h_mls/h` (the paper's
//! claim that MLS needs far fewer neighbours than SPH; on a finer cloud of each kind, each
//! stencil timed: accuracy against cost, see [below](#the-mls-support-of-stencils-on-clouds)),
//! and the stencil cost of each solver. Every MLS stencil is built on the neighbour list of its
//! own support `2 h_mls` (the level's list, cut with
//! [`NeighborList::within`](crate::neighbors::NeighborList::within) where `h_mls < h`), so that
//! its cost is that of its own neighbours.
//! With [`Config::poisson`] (`--poisson`), a fourth: the implicit solve of `−∇²u = f` with the
//! order-2 MLS Laplacian ([`poisson`](crate::poisson)), its error and rate against `h`.
//!
//! The study runs from a [`Config`] ([`Config::standard`], [`Config::quick`], or a smaller one in
//! tests) with [`run`]; [`write_outputs`] writes the CSV files, plots and `summary.md`. The
//! kernel of SPH and of the MLS weights is [`Config::kernel`] (the paper's Wendland C2 unless
//! changed; `--kernel` on the command line); [`run`] turns it into a type parameter once, with
//! [`KernelKind::dispatch`](crate::kernel::KernelKind::dispatch), and the MLS solver of each
//! stencil build with [`SolverKind::dispatch`](crate::solve::SolverKind::dispatch).
//!
//! Stencils are built row by row with [`stencil_row`](crate::mls::stencil_row) (the building block of
//! [`MlsStencil::build`](crate::mls::MlsStencil::build)), so that a row whose matrix LDLᵀ finds
//! singular is counted as a failure and left out of the errors instead of failing the level.
//!
//! # User clouds
//!
//! A user cloud ([`Config::user_cloud`], `--points FILE.csv`) is one level. The analytic fields
//! are defined on the unit box, so the study first moves and scales it there with one factor,
//! keeping its aspect ratio: `x' = (x − lo) · s`, `lo` the lower corner of its bounding box,
//! `s = 1/L`, `L` the box's longest side ([`UnitBoxMap`]; `summary.md` gives `s` and `lo`).
//! A cloud scaled by `1e-12` or `1e12` thus gives the errors of the unscaled one. Its spacing is
//!
//! `Δp = median_i min_{j ≠ i} |x'_i − x'_j|`, and `h = h/Δp · Δp`,
//!
//! the median nearest-neighbour distance (the median, so that a few isolated points do not
//! inflate it); for a lattice it is the lattice step, for the jittered lattices of the study
//! about 0.8 of it, for a uniform random cloud about half of `(V/n)^{1/D}`. Volumes are equal,
//! the mapped bounding box's volume over `n`. [`UserCloud::geometry`] rejects two points closer
//! than [`DUPLICATE_FRACTION`] `· Δp` and a flat cloud (RMS spread across its thinnest principal
//! direction below [`FLAT_FRACTION`] `· Δp`: points on a line in 2D, on a plane in 3D), naming
//! the points ([`CloudProblem`]).
//!
//! # The MLS support of stencils on clouds
//!
//! The study keeps `h_mls = h` (`--h-mls-over-h 1`), the paper's choice, in every dimension:
//! its rates do not depend on it. The support sweep shows what another support trades: on the
//! 2D clouds of 160 per side, `h_mls/h` = 0.8 has about 20 neighbours instead of 31; on the
//! jittered cloud its order-2 gradient's RMS error is a third smaller, but its order-2
//! Laplacian's largest error (at the cloud's edge) 1.8 times larger; on the random cloud 3
//! LDLᵀ rows fail and the Laplacian's RMS error over the others grows 140-fold (`summary.md`,
//! "MLS support sweep"). The default support of [`build_stencil`](crate::operators::build_stencil)
//! (and of the Python module) was chosen from the same trade-off, measured through the user's
//! path: see the [`operators`](crate::operators#how-the-default-support-was-chosen-accuracy-cost-and-robustness)
//! docs (1.6 Δp in 1D and 2D, 1.44 Δp in 3D).
//!
//! # Memory
//!
//! [`estimate_memory`] adds up, before anything is allocated, the largest phase of the study:
//! for the error table the clouds of every level (they are built up front) and the largest
//! level's neighbour list with the stencil rows aligned with it ([`bytes_per_pair`]: 4 bytes of
//! index and `d_M` scalars of order-2 rows, twice while a build is timed more than once), for
//! the sweeps their cloud, for the Poisson sub-study its stencil, matrices and sparse LU
//! ([`LU_FILL`]). Pairs are `n^D · min(n^D, ν)` for a generated level, `ν` from
//! [`expected_neighbors`] (`1 + 1.25 ω_D (R/Δp)^D`, at least a lattice's count), and counted with a
//! kd-tree for a user cloud. The sum is raised by [`MARGIN`] and [`BASE_BYTES`] added;
//! [`check_memory`] refuses a study whose estimate exceeds the available memory
//! ([`available_memory_bytes`](crate::resources::available_memory_bytes)).
//!
//! The code is split by job:
//!
//! | module | what it does |
//! |---|---|
//! | `axes` | [`Operator`], [`Region`], [`Precision`]: the axes of the tables |
//! | `config` | [`Config`], its sweeps ([`EpsSweep`], [`SupportSweep`]) and [`UserCloud`] |
//! | `user` | a user cloud's map into the unit box, its spacing `Δp` and checks ([`UserCloud::geometry`]) |
//! | `resources` | the study's memory, estimated before it runs ([`estimate_memory`], [`check_memory`]) |
//! | `rows` | the CSV headers, one row type per table, [`Study`] |
//! | `study` | [`run`]: kernel and dimension dispatch, the error table |
//! | `level` | the clouds and a level (neighbour list, regions, exact fields) |
//! | `evaluation` | the operators at one level: stencils built, timed, applied, compared |
//! | `fits` | error statistics over a region, the rows of `errors.csv`, the rates |
//! | `spectra` | eigenvalues of the order-2 matrices ([`SpectrumRow`]) |
//! | `sweeps` | the `ε` sweep and the support sweep |
//! | `poisson` | the Poisson sub-study: [`PoissonStudy`], [`PoissonRow`], its plot and section |
//! | `output` | [`write_outputs`] and the choices the tables share |
//! | `tables` | [`rate_table`], [`eps_windows`] |
//! | `summary` | [`summary_markdown`], one function per section |
//! | `plots` | the plots |

mod axes;
mod config;
mod evaluation;
mod fits;
mod level;
mod output;
mod plots;
mod poisson;
mod resources;
mod rows;
mod spectra;
mod study;
mod summary;
mod sweeps;
mod tables;
mod user;

pub use axes::{Operator, Precision, Region};
pub use config::{Config, EpsSweep, SupportSweep, UserCloud, quadratic_len};
pub use fits::{fit_rate, fit_rates};
pub use output::{Written, write_outputs};
pub use poisson::{POISSON_HEADER, PoissonRow, PoissonStudy, poisson_rates};
pub use resources::{
    BASE_BYTES, LU_FILL, MARGIN, MemoryEstimate, NEIGHBOR_SLACK, bytes_per_pair, check_memory,
    check_memory_here, estimate_memory, expected_neighbors,
};
pub use rows::{
    EPS_HEADER, ERRORS_HEADER, EpsRow, ErrorRow, RATES_HEADER, RateRow, SUPPORT_HEADER, Study,
    SupportRow,
};
pub use spectra::SpectrumRow;
pub use study::run;
pub use summary::summary_markdown;
pub use tables::{EpsWindow, eps_windows, rate_table};
pub use user::{CloudGeometry, CloudProblem, DUPLICATE_FRACTION, FLAT_FRACTION, UnitBoxMap};

use level::Level;
