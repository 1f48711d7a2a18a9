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
//! claim that MLS needs far fewer neighbours than SPH), and the stencil cost of each solver.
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
//! The code is split by job:
//!
//! | module | what it does |
//! |---|---|
//! | `axes` | [`Operator`], [`Region`], [`Precision`]: the axes of the tables |
//! | `config` | [`Config`], its sweeps ([`EpsSweep`], [`SupportSweep`]) and [`UserCloud`] |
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
mod rows;
mod spectra;
mod study;
mod summary;
mod sweeps;
mod tables;

pub use axes::{Operator, Precision, Region};
pub use config::{Config, EpsSweep, SupportSweep, UserCloud, quadratic_len};
pub use fits::{fit_rate, fit_rates};
pub use output::{Written, write_outputs};
pub use poisson::{POISSON_HEADER, PoissonRow, PoissonStudy, poisson_rates};
pub use rows::{
    EPS_HEADER, ERRORS_HEADER, EpsRow, ErrorRow, RATES_HEADER, RateRow, SUPPORT_HEADER, Study,
    SupportRow,
};
pub use spectra::SpectrumRow;
pub use study::run;
pub use summary::summary_markdown;
pub use tables::{EpsWindow, eps_windows, rate_table};

use level::Level;
