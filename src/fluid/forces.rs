//! The three force evaluations of the paper's Section 4, rayon-parallel over fluid particles.
//!
//! With `x_ij = x_i − x_j`, `v_ij = v_i − v_j`, `∇_i W_ij = x_ij F_ij` and `η² = 0.01 h²`:
//!
//! - **`sph`**: `dρ_i/dt = Σ_j m_j v_ij · ∇_i W_ij`;
//!   `dv_i/dt = −Σ_j m_j (P_i/ρ_i² + P_j/ρ_j² + Π_ij) ∇_i W_ij +
//!   Σ_j m_j 4ν/(ρ_i + ρ_j) F_ij r_ij²/(r_ij² + η²) v_ij + g + f_LJ` (Eq. 14 viscosity), with the
//!   artificial viscosity `Π_ij = −α c̄_ij μ_ij / ρ̄_ij`, `μ_ij = h v_ij·x_ij/(r_ij² + η²)` for
//!   approaching pairs (`v_ij·x_ij < 0`), else 0; `c̄`, `ρ̄` pair means of the local sound speed
//!   and density.
//! - **`mls-corr`**: the same with `∇_i W_ij` replaced by the order-2 corrected kernel gradient
//!   `∇̃_i W_ij` (Eq. 18), and the viscous term by `ν (∇²v)_i` from the order-2 MLS Laplacian
//!   (Eq. 17).
//! - **`mls`**: `dρ_i/dt = −ρ_i (∇·v)_i`, `dv_i/dt = −(∇P)_i/ρ_i + ν_i (∇²v)_i + g + f_LJ`, all
//!   derivatives from order-2 MLS, with `ν_i = ν + k_ν α c_s h` where `(∇·v)_i < 0`, else `ν`
//!   (`k_ν = mls_visc_factor`: 1 is the literal reading of the paper, whose `ν + α c_s h` is eight
//!   times the effective viscosity `α c_s h/(2(d + 2))` of the artificial term in 2D; the default
//!   1/8 is that effective viscosity). The pressure gradient, see below.
//!
//! # The free surface in direct MLS
//!
//! The MLS gradient is the difference form `(∇u)_i = Σ_j α_ij (u_j − u_i)` (Eq. 16), i.e.
//! `Σ_j α_ij u_j − u_i A_i` with the *anchor vector* `A_i = Σ_j α_ij`. `A_i = 0` for a
//! neighbourhood symmetric about `i` (the interior, and near walls, whose mirror ghosts complete
//! the neighbourhood); at a free surface, where the neighbours lie on one side, `A_i` points into
//! the fluid with `h |A_i| ≈ 0.86` for the top row of a lattice at `h = 1.6 Δp`, ≈ 0.19 for the
//! second row, below 10⁻³ deeper (measured). Linearising the surface particle's own density and
//! velocity, `dδρ/dt = −ρ (∂(∇·v)/∂v_i) δv = ρ A_i·δv` and
//! `dδv/dt = −(c²/ρ) (∂(∇P)/∂P_i) δρ = (c²/ρ) A_i δρ`, so `d²δρ/dt² = c² |A_i|² δρ`: the
//! difference form makes a free-surface particle a saddle that grows like `exp(c |A_i| t)`
//! (`c |A_i|` ≈ 2 700 s⁻¹ on the top row at the paper's resolution, c_s = 62.6 m/s, h = 0.02 m;
//! the coupling to the neighbours slows it, but not by much: the paper's formula as written blows the dam break up
//! at t ≈ 0.012 s, and a tank at rest at t ≈ 0.06 s, measured). Damping (density diffusion,
//! viscosity) cannot remove a saddle; the sign of the self-coupling must change. SPH's symmetric
//! form `Σ_j m_j (P_i/ρ_i² + P_j/ρ_j²) ∇_i W_ij` has the opposite sign there, which is why SPH
//! and `mls-corr` are stable.
//!
//! `mls_pressure = "surface-switch"` (the default) therefore uses
//!
//! `(∇P)_i = Σ_j α_ij P_j − (1 − 2θ_i) P_i A_i`,
//! `θ_i = clamp((h |A_i| − s_lo)/(s_hi − s_lo), 0, 1)`,
//!
//! with `s_lo = surface_lo = 0.05`, `s_hi = surface_hi = 0.2`: the difference form (exact for
//! constant and linear fields) where `θ = 0`, i.e. everywhere but the outer two rows; the
//! sum form `Σ_j α_ij (P_j + P_i)` where `θ = 1`, which flips the self-coupling to a stable
//! oscillation and is consistent where `P_i = 0`, the free-surface condition (surface particles
//! settle at `P_i ≈ −ρ g Δp/2` instead of `+ρ g Δp/2`, a density change of 10⁻⁴ ρ₀). The same
//! switch is used for SPH by Sun et al. (2017, δ⁺-SPH, "tensile instability control"); here the
//! indicator is the MLS anchor itself, so no separate surface detection is needed. Measured on
//! the tank at rest (1 m × 0.5 m, Δp = 0.025): largest speed after 0.5 s 5·10⁻⁴ m/s (0.02 % of
//! √(gH)), bottom pressure +0.05 %. `mls_pressure = "difference"` keeps the paper's formula.
//!
//! # Density diffusion (δ-SPH)
//!
//! With `density_diffusion` on, the continuity equation of every method gains
//!
//! `D_i = δ h c₀ Σ_j ψ_ij (x_ji · ∇_i W_ij)/r_ij² V_j = δ h c₀ Σ_j ψ_ij (−F_ij) V_j`,
//!
//! summed over the *fluid* neighbours within `2h` (the mirror ghosts take no part, so no
//! diffusive flux crosses a wall), with the plain kernel gradient of `h` for all three methods.
//! `δ = diffusion_delta = 0.1`.
//!
//! - `molteni` (Molteni & Colagrossi 2009): `ψ_ij = 2 (ρ_j − ρ_i)`. Under gravity the density
//!   of a fluid at rest is not uniform, and this term diffuses it: the hydrostatic profile drifts.
//! - `fourtakas` (the default for `mls`): `ψ_ij = 2 (ρ_j − ρ_i − Δρ^H_ij)`, the hydrostatic part
//!   of the difference subtracted, after Fourtakas et al. (2019). We take
//!   `Δρ^H_ij = ρ̄_ij g (y_i − y_j)/c̄_ij²` (`ρ̄`, `c̄` the pair means): from `dP = −ρ g dy` and
//!   `dP = c² dρ`, so the term vanishes for a fluid at rest to second order in `y_ij`, whatever
//!   the depth, needs no free-surface height, and stays antisymmetric (`Σ_i V_i D_i = 0`).
//!   Fourtakas et al. write `Δρ^H` with the Tait law from the depth difference alone, which is
//!   the same to first order. We chose this over Antuono et al. (2010)'s renormalised density
//!   gradient because it needs no second pass over the particles (one loop, here and on the GPU).
//!
//! `sph` evaluates each fluid pair once and applies it to both particles (deterministically,
//! whatever the thread count); the MLS methods loop per particle.
//!
//! The MLS stencils use weights `V_j W(r_ij, h_mls)` with `V_j = m_j/ρ_j` and the Wendland C2
//! kernel; ghosts take part as neighbours. Only the gradient and Laplacian rows are formed
//! ([`stencil_row_projected`]), inside the particle loop, so nothing per pair is stored.

use super::eos::Tait;
use super::params::{DensityDiffusion, Method};
use super::walls::BoxWalls;
use crate::Real;
use crate::basis::Quadratic;
use crate::kernel::{Kernel, WendlandC2};
use crate::mls::{grad_lap_projection, stencil_row_projected};
use crate::neighbors::NeighborList;
use crate::solve::{Auto, Jacobi, Ldlt, SolveError, SolverKind, SymSolver};
use crate::sph::MORRIS_EPS;
use rayon::prelude::*;

/// The kernel of the fluid model (the paper's).
pub type FluidKernel = WendlandC2;

/// Everything the force evaluation needs besides the particles.
#[derive(Clone, Copy, Debug)]
pub struct ForceParams<T> {
    /// Force evaluation.
    pub method: Method,
    /// Smoothing length.
    pub h: T,
    /// MLS support length.
    pub h_mls: T,
    /// Artificial viscosity coefficient.
    pub alpha: T,
    /// Kinematic viscosity.
    pub nu: T,
    /// Gravity (m/s², pointing down).
    pub gravity: T,
    /// Equation of state.
    pub tait: Tait<T>,
    /// Walls (None: free space).
    pub walls: Option<BoxWalls<T>>,
    /// Lennard-Jones strength `D_LJ`.
    pub lj_strength: T,
    /// Lennard-Jones cut-off `r_0`.
    pub lj_r0: T,
    /// MLS solver.
    pub solver: SolverKind,
    /// MLS zero threshold.
    pub eps: T,
    /// Fewer MLS neighbours than this: plain SPH for that particle.
    pub min_mls_neighbors: usize,
    /// Direct MLS: the free-surface ramp `(lo, hi)` of the indicator `h |Σ_j α_ij|`; `None`:
    /// the difference form everywhere.
    pub surface: Option<(T, T)>,
    /// Direct MLS: the factor on `α c_s h` in `ν_i`.
    pub mls_visc_factor: T,
    /// Density diffusion (resolved: never `Auto`).
    pub diffusion: DensityDiffusion,
    /// Its coefficient `δ`.
    pub diffusion_delta: T,
}

/// Fluid particles followed by ghosts, with the per-particle quantities the pair loop reads.
#[derive(Clone, Debug, Default)]
pub struct Particles<T> {
    /// Number of fluid particles (the first ones).
    pub n_fluid: usize,
    /// Positions.
    pub pos: Vec<[T; 2]>,
    /// Velocities.
    pub vel: Vec<[T; 2]>,
    /// Densities.
    pub rho: Vec<T>,
    /// Masses.
    pub mass: Vec<T>,
    /// Pressures.
    pub press: Vec<T>,
    /// `P/ρ²`.
    pub p_rho2: Vec<T>,
    /// Local sound speeds.
    pub sound: Vec<T>,
    /// Volumes `m/ρ`.
    pub vol: Vec<T>,
}

impl<T: Real> Particles<T> {
    /// Clears and reserves room for `n` particles.
    pub fn clear(&mut self, n_fluid: usize) {
        self.n_fluid = n_fluid;
        self.pos.clear();
        self.vel.clear();
        self.rho.clear();
        self.mass.clear();
    }
    /// Fills the derived arrays (pressure, `P/ρ²`, sound speed, volume) from `rho` and `mass`.
    pub fn derive(&mut self, tait: &Tait<T>) {
        let n = self.pos.len();
        self.press.resize(n, T::zero());
        self.p_rho2.resize(n, T::zero());
        self.sound.resize(n, T::zero());
        self.vol.resize(n, T::zero());
        let (rho, mass) = (&self.rho, &self.mass);
        self.press
            .par_iter_mut()
            .zip(self.p_rho2.par_iter_mut())
            .zip(self.sound.par_iter_mut())
            .zip(self.vol.par_iter_mut())
            .enumerate()
            .for_each(|(i, (((p, pr2), c), v))| {
                let r = rho[i];
                *p = tait.pressure(r);
                *pr2 = *p / (r * r);
                *c = tait.sound_speed(r);
                *v = mass[i] / r;
            });
    }
}

/// Time derivatives of the fluid particles and what the time step needs.
#[derive(Clone, Debug, Default)]
pub struct Derivs<T> {
    /// Accelerations `dv/dt`.
    pub acc: Vec<[T; 2]>,
    /// `dρ/dt`.
    pub drho: Vec<T>,
    /// Largest `|dv/dt|` (the CFL's `f_M`).
    pub max_acc: T,
    /// Largest `|μ_ij|` over approaching pairs.
    pub max_mu: T,
    /// Largest kinematic viscosity used (`ν`, or `ν + α c_s h` in MLS).
    pub max_nu: T,
    /// Largest local sound speed.
    pub max_sound: T,
    /// Rows solved by the pseudo-inverse after an LDLᵀ failure (`auto` solver).
    pub fallbacks: usize,
    /// Particles that had too few MLS neighbours and used the plain SPH formulas.
    pub sph_fallbacks: usize,
}

/// A force evaluation that could not be completed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ForceError {
    /// The MLS matrix of a fluid particle is singular for LDLᵀ.
    #[error(
        "the MLS matrix of particle {particle} at ({x:.4}, {y:.4}) m is singular ({source}); it \
         has {neighbors} neighbours within 2h: use --solver auto or jacobi, or a \
         larger h"
    )]
    Singular {
        /// Index of the particle (in the current order; the simulation maps it to the id).
        particle: usize,
        /// Its x position (m).
        x: f64,
        /// Its y position (m).
        y: f64,
        /// Its neighbours (centre excluded).
        neighbors: usize,
        /// The solver's error.
        source: SolveError,
    },
}

#[derive(Clone, Copy, Default)]
struct One<T> {
    acc: [T; 2],
    drho: T,
    mu: T,
    nu: T,
    fallback: bool,
    sph_fallback: bool,
}

/// Evaluates the time derivatives of the fluid particles of `parts` (neighbour list over all
/// of `parts`, centre included, radius ≥ 2h).
pub fn evaluate<T: Real>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    out: &mut Derivs<T>,
) -> Result<(), ForceError> {
    if fp.method == Method::Sph {
        sph_pairs(fp, parts, nl, out);
    } else {
        match fp.solver {
            SolverKind::Ldlt => evaluate_with::<T, Ldlt>(fp, parts, nl, out)?,
            SolverKind::Jacobi => evaluate_with::<T, Jacobi>(fp, parts, nl, out)?,
            SolverKind::Auto => evaluate_with::<T, Auto>(fp, parts, nl, out)?,
        }
    }
    if fp.diffusion != DensityDiffusion::None && fp.diffusion_delta > T::zero() {
        add_density_diffusion(fp, parts, nl, &mut out.drho);
    }
    Ok(())
}

/// Adds the density-diffusion term to `dρ_i/dt` of every fluid particle (see the module docs):
/// `D_i = δ h c₀ Σ_j ψ_ij (−F_ij) V_j` over the fluid neighbours within `2h` (ghosts take no
/// part: no diffusive flux through a wall), with `ψ_ij = 2 (ρ_j − ρ_i)` (Molteni) or
/// `ψ_ij = 2 (ρ_j − ρ_i − ρ̄_ij g (y_i − y_j)/c̄_ij²)` (hydrostatic part subtracted). `ψ` is
/// antisymmetric in the pair, so `Σ_i V_i D_i = 0`. Each particle sums its own neighbours
/// serially: the result does not depend on the thread count.
fn add_density_diffusion<T: Real>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    drho: &mut [T],
) {
    let n = parts.n_fluid;
    let c = SphConsts::new(fp);
    let coef = fp.diffusion_delta * fp.h * fp.tait.c0 * T::c(2.0);
    let hydro = fp.diffusion == DensityDiffusion::Fourtakas;
    let (g, half) = (fp.gravity, T::c(0.5));
    drho[..n].par_iter_mut().enumerate().for_each(|(i, d)| {
        let (xi, ri, ci) = (parts.pos[i], parts.rho[i], parts.sound[i]);
        let mut sum = T::zero();
        for &j in nl.neighbors(i) {
            let j = j as usize;
            if j >= n || j == i {
                continue;
            }
            let xj = parts.pos[j];
            let x = [xi[0] - xj[0], xi[1] - xj[1]];
            let r2 = x[0] * x[0] + x[1] * x[1];
            if !(r2 < c.r2max) {
                continue;
            }
            let f = c.fnorm * FluidKernel::f(r2.sqrt() * c.inv_h);
            let rj = parts.rho[j];
            let mut psi = rj - ri;
            if hydro {
                let cm = half * (ci + parts.sound[j]);
                psi -= half * (ri + rj) * g * x[1] / (cm * cm);
            }
            sum -= psi * f * parts.vol[j];
        }
        *d += coef * sum;
    });
}

fn evaluate_with<T: Real, S: SymSolver>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    out: &mut Derivs<T>,
) -> Result<(), ForceError> {
    let n = parts.n_fluid;
    let results: Vec<Result<One<T>, ForceError>> = (0..n)
        .into_par_iter()
        .map_init(
            || {
                (
                    vec![[T::zero(); 5]; 128],
                    vec![[T::zero(); 3]; 128],
                    Vec::<u32>::with_capacity(128),
                )
            },
            |(scratch, rows, close), i| {
                let mut one = match fp.method {
                    Method::Sph => sph_particle(fp, parts, nl, i),
                    Method::MlsCorr | Method::Mls => {
                        mls_particle::<T, S>(fp, parts, nl, i, scratch, rows, close)?
                    }
                };
                one.acc[1] -= fp.gravity;
                if let Some(w) = &fp.walls {
                    let f = w.lennard_jones(&parts.pos[i], fp.lj_strength, fp.lj_r0);
                    one.acc[0] += f[0];
                    one.acc[1] += f[1];
                }
                Ok(one)
            },
        )
        .collect();
    out.acc.resize(n, [T::zero(); 2]);
    out.drho.resize(n, T::zero());
    out.max_acc = T::zero();
    out.max_mu = T::zero();
    out.max_nu = fp.nu;
    out.fallbacks = 0;
    out.sph_fallbacks = 0;
    for (i, r) in results.into_iter().enumerate() {
        let one = r?;
        out.acc[i] = one.acc;
        out.drho[i] = one.drho;
        let a = (one.acc[0] * one.acc[0] + one.acc[1] * one.acc[1]).sqrt();
        out.max_acc = out.max_acc.max(a);
        out.max_mu = out.max_mu.max(one.mu);
        out.max_nu = out.max_nu.max(one.nu);
        out.fallbacks += one.fallback as usize;
        out.sph_fallbacks += one.sph_fallback as usize;
    }
    out.max_sound = parts.sound[..n].iter().fold(T::zero(), |a, &b| a.max(b));
    Ok(())
}

/// Fixed chunks of the pair-once SPH evaluation (independent of the thread count, so that the
/// sums, and the runs, are reproducible).
const SPH_CHUNKS: usize = 8;

/// Plain SPH with each fluid–fluid pair evaluated once and applied to both particles (the pair
/// terms are antisymmetric in `x_ij`, `v_ij`; `dρ` is symmetric), fluid–ghost pairs from the
/// fluid side. The fluid particles are cut into [`SPH_CHUNKS`] fixed ranges, each accumulating
/// into its own buffer in a fixed order, and the buffers are summed in chunk order: the result
/// does not depend on the scheduling. Equal to [`sph_particle`] for every particle up to
/// rounding (tests/fluid.rs).
fn sph_pairs<T: Real>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    out: &mut Derivs<T>,
) {
    let n = parts.n_fluid;
    let c = SphConsts::new(fp);
    let chunk = n.div_ceil(SPH_CHUNKS).max(1);
    // Per chunk: [a_x, a_y, dρ] for every fluid particle, and the largest |μ|.
    let bufs: Vec<(Vec<[T; 3]>, T)> = (0..n.div_ceil(chunk))
        .into_par_iter()
        .map(|ck| {
            let mut b = vec![[T::zero(); 3]; n];
            let mut mu_max = T::zero();
            for i in ck * chunk..((ck + 1) * chunk).min(n) {
                let mi = parts.mass[i];
                let mut ai = [T::zero(); 3];
                for &j in nl.neighbors(i) {
                    let j = j as usize;
                    // Each fluid pair once (j > i); ghosts (j ≥ n) only act on i.
                    if j <= i {
                        continue;
                    }
                    let Some(t) = sph_pair(fp, &c, parts, i, j) else {
                        continue;
                    };
                    mu_max = mu_max.max(t.mu);
                    let mj = parts.mass[j];
                    ai[0] += mj * (t.k * t.v[0] - t.g * t.x[0]);
                    ai[1] += mj * (t.k * t.v[1] - t.g * t.x[1]);
                    ai[2] += mj * t.fd;
                    if j < n {
                        let bj = &mut b[j];
                        bj[0] += mi * (t.g * t.x[0] - t.k * t.v[0]);
                        bj[1] += mi * (t.g * t.x[1] - t.k * t.v[1]);
                        bj[2] += mi * t.fd;
                    }
                }
                let bi = &mut b[i];
                bi[0] += ai[0];
                bi[1] += ai[1];
                bi[2] += ai[2];
            }
            (b, mu_max)
        })
        .collect();
    out.acc.resize(n, [T::zero(); 2]);
    out.drho.resize(n, T::zero());
    let walls = fp.walls;
    out.acc
        .par_iter_mut()
        .zip(out.drho.par_iter_mut())
        .enumerate()
        .for_each(|(i, (a, d))| {
            let mut s = [T::zero(); 3];
            for (b, _) in &bufs {
                s[0] += b[i][0];
                s[1] += b[i][1];
                s[2] += b[i][2];
            }
            s[1] -= fp.gravity;
            if let Some(w) = &walls {
                let f = w.lennard_jones(&parts.pos[i], fp.lj_strength, fp.lj_r0);
                s[0] += f[0];
                s[1] += f[1];
            }
            *a = [s[0], s[1]];
            *d = s[2];
        });
    out.max_acc = out
        .acc
        .iter()
        .fold(T::zero(), |m, a| m.max((a[0] * a[0] + a[1] * a[1]).sqrt()));
    out.max_mu = bufs.iter().fold(T::zero(), |m, b| m.max(b.1));
    out.max_nu = fp.nu;
    out.fallbacks = 0;
    out.sph_fallbacks = 0;
    out.max_sound = parts.sound[..n].iter().fold(T::zero(), |a, &b| a.max(b));
}

/// The artificial viscosity `Π_ij = −α c̄ μ_ij / ρ̄` and `|μ_ij|` of a pair, branch-free:
/// `μ_ij = h min(v_ij·x_ij, 0)/(r² + η²)` vanishes for receding pairs. `inv_e = 1/(r² + η²)`,
/// `inv_rs = 1/(ρ_i + ρ_j)` (so `c̄/ρ̄ = (c_i + c_j) inv_rs`).
#[inline(always)]
fn artificial<T: Real>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    i: usize,
    j: usize,
    vdx: T,
    inv_e: T,
    inv_rs: T,
) -> (T, T) {
    let mu = fp.h * vdx.min(T::zero()) * inv_e;
    (
        -fp.alpha * (parts.sound[i] + parts.sound[j]) * inv_rs * mu,
        -mu,
    )
}

/// The per-run constants of the SPH pair terms.
struct SphConsts<T> {
    eta2: T,
    r2max: T,
    fnorm: T,
    inv_h: T,
    four_nu: T,
}

impl<T: Real> SphConsts<T> {
    fn new(fp: &ForceParams<T>) -> Self {
        let h = fp.h;
        SphConsts {
            eta2: T::c(MORRIS_EPS) * h * h,
            r2max: FluidKernel::radius(h) * FluidKernel::radius(h),
            fnorm: T::c(FluidKernel::sigma(2)) / (h * h * h * h),
            inv_h: T::one() / h,
            four_nu: T::c(4.0) * fp.nu,
        }
    }
}

/// The SPH terms of one pair, per unit mass of the other particle: `dv_i/dt` gains
/// `m_j (k v − g x)` and `dρ_i/dt` gains `m_j fd`, with `x = x_ij`, `v = v_ij`,
/// `g = F_ij (P_i/ρ_i² + P_j/ρ_j² + Π_ij)`, `k = F_ij 4ν/(ρ_i + ρ_j) r²/(r² + η²)`,
/// `fd = F_ij v_ij·x_ij`; `mu = |μ_ij|`. `None` outside the support.
struct PairTerms<T> {
    x: [T; 2],
    v: [T; 2],
    g: T,
    k: T,
    fd: T,
    mu: T,
}

#[inline(always)]
fn sph_pair<T: Real>(
    fp: &ForceParams<T>,
    c: &SphConsts<T>,
    parts: &Particles<T>,
    i: usize,
    j: usize,
) -> Option<PairTerms<T>> {
    let (xi, xj) = (parts.pos[i], parts.pos[j]);
    let x = [xi[0] - xj[0], xi[1] - xj[1]];
    let r2 = x[0] * x[0] + x[1] * x[1];
    if !(r2 < c.r2max) {
        return None;
    }
    let f = c.fnorm * FluidKernel::f(r2.sqrt() * c.inv_h);
    let (vi, vj) = (parts.vel[i], parts.vel[j]);
    let v = [vi[0] - vj[0], vi[1] - vj[1]];
    let vdx = v[0] * x[0] + v[1] * x[1];
    let inv_e = T::one() / (r2 + c.eta2);
    let inv_rs = T::one() / (parts.rho[i] + parts.rho[j]);
    let (pi_ij, mu) = artificial(fp, parts, i, j, vdx, inv_e, inv_rs);
    Some(PairTerms {
        x,
        v,
        g: f * (parts.p_rho2[i] + parts.p_rho2[j] + pi_ij),
        k: f * c.four_nu * inv_rs * r2 * inv_e,
        fd: f * vdx,
        mu,
    })
}

#[inline]
fn sph_particle<T: Real>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    i: usize,
) -> One<T> {
    let c = SphConsts::new(fp);
    let mut one = One {
        nu: fp.nu,
        ..Default::default()
    };
    for &j in nl.neighbors(i) {
        // The centre itself has r2 = 0 and x = 0: it contributes nothing, no test needed.
        let Some(t) = sph_pair(fp, &c, parts, i, j as usize) else {
            continue;
        };
        one.mu = one.mu.max(t.mu);
        let mj = parts.mass[j as usize];
        one.acc[0] += mj * (t.k * t.v[0] - t.g * t.x[0]);
        one.acc[1] += mj * (t.k * t.v[1] - t.g * t.x[1]);
        one.drho += mj * t.fd;
    }
    one
}

#[inline]
fn mls_particle<T: Real, S: SymSolver>(
    fp: &ForceParams<T>,
    parts: &Particles<T>,
    nl: &NeighborList,
    i: usize,
    scratch: &mut Vec<[T; 5]>,
    rows: &mut Vec<[T; 3]>,
    close: &mut Vec<u32>,
) -> Result<One<T>, ForceError> {
    // The Verlet list reaches 2h (1 + skin): keep the neighbours within 2h (≥ the MLS support
    // 2 h_mls), which is all the stencil and the pair terms use.
    let r2max = FluidKernel::radius(fp.h) * FluidKernel::radius(fp.h);
    let xi = parts.pos[i];
    close.clear();
    close.extend(nl.neighbors(i).iter().copied().filter(|&j| {
        let xj = parts.pos[j as usize];
        let d = [xj[0] - xi[0], xj[1] - xi[1]];
        d[0] * d[0] + d[1] * d[1] < r2max
    }));
    let nb = &close[..];
    if scratch.len() < nb.len() {
        scratch.resize(nb.len(), [T::zero(); 5]);
        rows.resize(nb.len(), [T::zero(); 3]);
    }
    let proj = grad_lap_projection::<T, 2, 5, 3, Quadratic>();
    let info = stencil_row_projected::<T, 2, 5, 3, Quadratic, FluidKernel, S>(
        i,
        nb,
        &parts.pos,
        &parts.vol,
        fp.h_mls,
        fp.eps,
        &proj,
        scratch,
        &mut rows[..nb.len()],
    )
    .map_err(|source| ForceError::Singular {
        particle: i,
        x: parts.pos[i][0].f64(),
        y: parts.pos[i][1].f64(),
        neighbors: nb.len() - 1,
        source,
    })?;
    if info.in_support < fp.min_mls_neighbors {
        // A splash or a thin sheet: too few neighbours for a trustworthy quadratic fit.
        let mut one = sph_particle(fp, parts, nl, i);
        one.sph_fallback = true;
        return Ok(one);
    }
    let h = fp.h;
    let eta2 = T::c(MORRIS_EPS) * h * h;
    let r2max = FluidKernel::radius(h) * FluidKernel::radius(h);
    let (xi, vi, pi, pri, rhoi) = (
        parts.pos[i],
        parts.vel[i],
        parts.press[i],
        parts.p_rho2[i],
        parts.rho[i],
    );
    let mut one: One<T> = One {
        fallback: info.fell_back,
        ..Default::default()
    };
    let mut lap = [T::zero(); 2];
    let mut grad_p = [T::zero(); 2];
    let mut div = T::zero();
    // Σ_j α_ij, the anchor vector of the difference form.
    let mut anchor = [T::zero(); 2];
    for (&j, a) in nb.iter().zip(rows.iter()) {
        let j = j as usize;
        if j == i {
            continue;
        }
        let xj = parts.pos[j];
        let x = [xi[0] - xj[0], xi[1] - xj[1]];
        let r2 = x[0] * x[0] + x[1] * x[1];
        let vj = parts.vel[j];
        let v = [vi[0] - vj[0], vi[1] - vj[1]];
        let (pi_ij, mu) = if r2 < r2max {
            let inv_rs = T::one() / (rhoi + parts.rho[j]);
            artificial(
                fp,
                parts,
                i,
                j,
                v[0] * x[0] + v[1] * x[1],
                T::one() / (r2 + eta2),
                inv_rs,
            )
        } else {
            (T::zero(), T::zero())
        };
        one.mu = one.mu.max(mu);
        // u_ji = u_j − u_i = −v_ij.
        lap[0] -= a[2] * v[0];
        lap[1] -= a[2] * v[1];
        match fp.method {
            Method::MlsCorr => {
                // m_j ∇̃_i W_ij = m_j α_ij / V_j = ρ_j α_ij.
                let rj = parts.rho[j];
                let pc = -rj * (pri + parts.p_rho2[j] + pi_ij);
                one.acc[0] += pc * a[0];
                one.acc[1] += pc * a[1];
                one.drho += rj * (v[0] * a[0] + v[1] * a[1]);
            }
            _ => {
                let pj = parts.press[j];
                grad_p[0] += a[0] * pj;
                grad_p[1] += a[1] * pj;
                anchor[0] += a[0];
                anchor[1] += a[1];
                div -= a[0] * v[0] + a[1] * v[1];
            }
        }
    }
    match fp.method {
        Method::MlsCorr => {
            one.nu = fp.nu;
            one.acc[0] += fp.nu * lap[0];
            one.acc[1] += fp.nu * lap[1];
        }
        _ => {
            // (∇P)_i = Σ_j α_ij P_j − (1 − 2θ_i) P_i Σ_j α_ij: the difference form at θ = 0,
            // the sum form at θ = 1.
            let theta = match fp.surface {
                Some((lo, hi)) => {
                    let s = h * (anchor[0] * anchor[0] + anchor[1] * anchor[1]).sqrt();
                    ((s - lo) / (hi - lo)).max(T::zero()).min(T::one())
                }
                None => T::zero(),
            };
            let self_p = pi * (T::one() - T::c(2.0) * theta);
            grad_p[0] -= self_p * anchor[0];
            grad_p[1] -= self_p * anchor[1];
            let nu = if div < T::zero() {
                fp.nu + fp.mls_visc_factor * fp.alpha * fp.tait.c0 * h
            } else {
                fp.nu
            };
            one.nu = nu;
            one.acc[0] += -grad_p[0] / rhoi + nu * lap[0];
            one.acc[1] += -grad_p[1] / rhoi + nu * lap[1];
            one.drho = -rhoi * div;
        }
    }
    Ok(one)
}
