//! The force evaluation: one call runs the [`Scheme`]'s pair interactions, then the body forces
//! once per particle (gravity, and the boundary's, e.g. Lennard-Jones walls), then the density
//! diffusion term of the continuity equation; rayon-parallel over the fluid particles.
//!
//! The schemes' formulas are in [`crate::fluid::schemes`]. With `x_ij = x_i − x_j`,
//! `∇_i W_ij = x_ij F_ij` and `V_j = m_j/ρ_j`:
//!
//! # Density diffusion (δ-SPH)
//!
//! With `density_diffusion` on, the continuity equation of every scheme gains
//!
//! `D_i = δ h c₀ Σ_j ψ_ij (x_ji · ∇_i W_ij)/r_ij² V_j = δ h c₀ Σ_j ψ_ij (−F_ij) V_j`,
//!
//! summed over the *fluid* neighbours within `2h` (the ghosts take no part, so no diffusive
//! flux crosses a wall), with the plain kernel gradient of `h` for all schemes.
//! `δ = diffusion_delta = 0.1`.
//!
//! - `molteni` (Molteni & Colagrossi 2009): `ψ_ij = 2 (ρ_j − ρ_i)`. Under gravity the density
//!   of a fluid at rest is not uniform, and this term diffuses it: the hydrostatic profile drifts.
//! - `fourtakas` (the default for `mls`): `ψ_ij = 2 (ρ_j − ρ_i − Δρ^H_ij)`, the hydrostatic part
//!   of the difference subtracted, after Fourtakas et al. (2019). We take
//!   `Δρ^H_ij = ρ̄_ij g (y_i − y_j)/c̄_ij²` (`ρ̄`, `c̄` the pair means, `y` the vertical axis, axis
//!   1): from `dP = −ρ g dy` and `dP = c² dρ`, so the term vanishes for a fluid at rest to second
//!   order in `y_ij`, whatever the depth, needs no free-surface height, and stays antisymmetric
//!   (`Σ_i V_i D_i = 0`). Fourtakas et al. write `Δρ^H` with the Tait law from the depth
//!   difference alone, which is the same to first order. We chose this over Antuono et al.
//!   (2010)'s renormalised density gradient because it needs no second pass over the particles
//!   (one loop, here and on the GPU).

use super::boundary::{Boundary, Ghost};
use super::eos::{Tait, TaitEval};
use super::params::{DensityDiffusion, MlsPressure, Params};
use super::schemes::Scheme;
use crate::Real;
use crate::kernel::{Kernel, WendlandC2};
use crate::neighbors::NeighborList;
use crate::solve::{Epsilon, SolveError, SolverKind};
use crate::sph::MORRIS_EPS;
use rayon::prelude::*;

/// The kernel of the fluid model (the paper's).
pub type FluidKernel = WendlandC2;

/// The run constants of the force evaluation, in the working precision: every number the
/// schemes, the body forces and the GPU's uniform block take from [`Params`], derived in one
/// place ([`ForceParams::from_params`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ForceParams<T> {
    /// Smoothing length.
    pub h: T,
    /// MLS support length.
    pub h_mls: T,
    /// Artificial viscosity coefficient.
    pub alpha: T,
    /// Kinematic viscosity.
    pub nu: T,
    /// Gravity (m/s², along −y, axis 1).
    pub gravity: T,
    /// Equation of state.
    pub tait: Tait<T>,
    /// Lennard-Jones strength `D_LJ = lj_strength · g H_0`.
    pub lj_strength: T,
    /// Lennard-Jones cut-off `r_0 = lj_r0 · Δp`.
    pub lj_r0: T,
    /// MLS solver.
    pub solver: SolverKind,
    /// MLS zero threshold (given, or the paper's `d_M ε_M` with the order-2 basis's `d_M`: 5 in
    /// 2D, 9 in 3D).
    pub eps: T,
    /// Fewer MLS neighbours than this: plain SPH for that particle.
    pub min_mls_neighbors: usize,
    /// `(min_mls_offset · h_mls)²`: neighbours closer than this do not count towards
    /// `min_mls_neighbors`.
    pub min_mls_offset2: T,
    /// Direct MLS: the free-surface ramp `(lo, hi)` of the indicator `h |Σ_j α_ij|`; `None`:
    /// the difference form everywhere.
    pub surface: Option<(T, T)>,
    /// Direct MLS: the factor on `α c_s h` in `ν_i`.
    pub mls_visc_factor: T,
    /// Density diffusion (resolved: never `Auto`; `None` also when `δ = 0`).
    pub diffusion: DensityDiffusion,
    /// Its coefficient `δ`.
    pub diffusion_delta: T,
}

impl<T: Real> ForceParams<T> {
    /// The run constants of `p` (validated or not) in precision `T`.
    pub fn from_params(p: &Params) -> Self {
        let eps = p
            .mls
            .epsilon
            .map(Epsilon::Value)
            .unwrap_or(Epsilon::Paper)
            // `d_M` of the order-2 basis: 5 in 2D, 9 in 3D.
            .value::<T>(crate::convergence::quadratic_len(p.case.dim));
        let diffusion = if p.numerics.diffusion_delta > 0.0 {
            p.diffusion()
        } else {
            DensityDiffusion::None
        };
        ForceParams {
            h: T::c(p.numerics.h),
            h_mls: T::c(p.h_mls()),
            alpha: T::c(p.numerics.alpha),
            nu: T::c(p.physics.nu),
            gravity: T::c(p.physics.gravity),
            tait: Tait {
                rho0: T::c(p.physics.rho0),
                c0: T::c(p.sound_speed()),
                gamma: T::c(p.physics.gamma),
            },
            lj_strength: T::c(p.boundary.lj_strength * p.physics.gravity * p.case.column_height),
            lj_r0: T::c(p.boundary.lj_r0 * p.numerics.dp),
            solver: p.mls.solver,
            eps,
            min_mls_neighbors: p.mls.min_mls_neighbors,
            min_mls_offset2: T::c((p.mls.min_mls_offset * p.h_mls()).powi(2)),
            surface: match p.mls.mls_pressure {
                MlsPressure::SurfaceSwitch => {
                    Some((T::c(p.mls.surface_lo), T::c(p.mls.surface_hi)))
                }
                MlsPressure::Difference => None,
            },
            mls_visc_factor: T::c(p.mls.mls_visc_factor),
            diffusion,
            diffusion_delta: T::c(p.numerics.diffusion_delta),
        }
    }
}

/// Fluid particles followed by ghosts, with the per-particle quantities the pair loop reads.
#[derive(Clone, Debug, Default)]
pub struct Particles<T, const D: usize = 2> {
    /// Number of fluid particles (the first ones).
    pub n_fluid: usize,
    /// Positions.
    pub pos: Vec<[T; D]>,
    /// Velocities.
    pub vel: Vec<[T; D]>,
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

impl<T: Real, const D: usize> Particles<T, D> {
    /// Clears and reserves room for `n` particles.
    pub fn clear(&mut self, n_fluid: usize) {
        self.n_fluid = n_fluid;
        self.pos.clear();
        self.vel.clear();
        self.rho.clear();
        self.mass.clear();
    }
    /// Appends an image of particle `k` (a ghost) at `x` with velocity `v`: its density, mass
    /// and derived quantities are `k`'s (call after [`derive`](Self::derive)).
    #[inline]
    pub fn push_image(&mut self, k: usize, x: [T; D], v: [T; D]) {
        self.pos.push(x);
        self.vel.push(v);
        self.rho.push(self.rho[k]);
        self.mass.push(self.mass[k]);
        self.press.push(self.press[k]);
        self.p_rho2.push(self.p_rho2[k]);
        self.sound.push(self.sound[k]);
        self.vol.push(self.vol[k]);
    }
    /// The six per-particle scalars, in the order of the fields: density, mass, pressure,
    /// `P/ρ²`, sound speed, volume.
    fn scalars_mut(&mut self) -> [&mut Vec<T>; 6] {
        [
            &mut self.rho,
            &mut self.mass,
            &mut self.press,
            &mut self.p_rho2,
            &mut self.sound,
            &mut self.vol,
        ]
    }
    /// Appends the images of `ghosts` (each ghost's state from `boundary`'s
    /// [`ghost_state`](Boundary::ghost_state) of its source, and its source's density, mass and
    /// derived quantities) after the [`n_fluid`](Self::n_fluid) fluid particles, dropping
    /// whatever followed them: [`push_image`](Self::push_image) for a whole ghost set, with
    /// one dynamic call of the boundary and each array written in one pass.
    ///
    /// For the paper's case after 1 000 steps (988 ghosts) it took 8.6–9.2 µs, against
    /// 22.8–23.2 µs for `push_image` ghost by ghost (the same values; best of 200, five
    /// alternated runs, one thread; December 2026). The step calls it twice.
    pub fn push_images(&mut self, ghosts: &[Ghost<D>], boundary: &dyn Boundary<T, D>) {
        let (n, m) = (self.n_fluid, self.n_fluid + ghosts.len());
        for a in [&mut self.pos, &mut self.vel] {
            a.truncate(n);
            a.resize(m, [T::zero(); D]);
        }
        let (fx, gx) = self.pos.split_at_mut(n);
        let (fv, gv) = self.vel.split_at_mut(n);
        boundary.ghost_states(ghosts, fx, fv, gx, gv);
        // The six scalars in one pass over the ghosts (one source index, six loads from it).
        let mut scalars = self.scalars_mut().map(|a| {
            a.truncate(n);
            a.resize(m, T::zero());
            a.split_at_mut(n)
        });
        let [(f0, g0), (f1, g1), (f2, g2), (f3, g3), (f4, g4), (f5, g5)] = &mut scalars;
        let (f0, f1, f2, f3, f4, f5) = (&f0[..n], &f1[..n], &f2[..n], &f3[..n], &f4[..n], &f5[..n]);
        let (g0, g1, g2, g3, g4, g5) = (
            &mut g0[..ghosts.len()],
            &mut g1[..ghosts.len()],
            &mut g2[..ghosts.len()],
            &mut g3[..ghosts.len()],
            &mut g4[..ghosts.len()],
            &mut g5[..ghosts.len()],
        );
        for (j, g) in ghosts.iter().enumerate() {
            let k = g.source as usize;
            g0[j] = f0[k];
            g1[j] = f1[k];
            g2[j] = f2[k];
            g3[j] = f3[k];
            g4[j] = f4[k];
            g5[j] = f5[k];
        }
    }
    /// Makes these the `n` fluid particles `fill` writes, with their derived quantities, and
    /// nothing after (the last ghosts dropped): one pass over chunks of particles, each written
    /// by `fill` (its first index and its positions, velocities, densities and masses, to be
    /// overwritten whole), then derived as by [`derive`](Self::derive), while in cache.
    /// Returns the largest of the values `fill` returns (zero when `n = 0`; NaN ignored, as by
    /// `max`): a check over the same particles, done in the same pass.
    ///
    /// In parallel, from twice [`LIGHT_LOOP_MIN`](super::LIGHT_LOOP_MIN) particles.
    pub(crate) fn fill_fluid<F>(&mut self, n: usize, tait: &Tait<T>, fill: F) -> T
    where
        F: Fn(usize, FluidChunk<'_, T, D>) -> T + Sync,
    {
        self.n_fluid = n;
        for a in [&mut self.pos, &mut self.vel] {
            a.truncate(n);
            a.resize(n, [T::zero(); D]);
        }
        for a in self.scalars_mut() {
            a.truncate(n);
            a.resize(n, T::zero());
        }
        let tait = tait.eval();
        let fluid = self
            .pos
            .par_chunks_mut(DERIVE_CHUNK)
            .zip(self.vel.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.rho.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.mass.par_chunks_mut(DERIVE_CHUNK));
        let derived = self
            .press
            .par_chunks_mut(DERIVE_CHUNK)
            .zip(self.p_rho2.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.sound.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.vol.par_chunks_mut(DERIVE_CHUNK));
        fluid
            .zip(derived)
            .enumerate()
            .with_min_len(super::LIGHT_LOOP_MIN / DERIVE_CHUNK)
            .map(
                |(c, ((((pos, vel), rho), mass), (((press, p_rho2), sound), vol)))| {
                    let m = fill(
                        c * DERIVE_CHUNK,
                        FluidChunk {
                            pos,
                            vel,
                            rho: &mut *rho,
                            mass: &mut *mass,
                        },
                    );
                    // Compiled for AVX2 where the CPU has it (`crate::wide`: the same bits).
                    crate::wide::run(DeriveChunk {
                        tait: &tait,
                        rho,
                        mass,
                        press,
                        p_rho2,
                        sound,
                        vol,
                    });
                    m
                },
            )
            .reduce(T::zero, |a, b| a.max(b))
    }

    /// Fills the derived arrays (pressure, `P/ρ²`, sound speed, volume) from `rho` and `mass`.
    pub fn derive(&mut self, tait: &Tait<T>) {
        let n = self.pos.len();
        // `resize` also truncates what ghosts appended last time.
        for a in [
            &mut self.press,
            &mut self.p_rho2,
            &mut self.sound,
            &mut self.vol,
        ] {
            a.resize(n, T::zero());
        }
        let (rho, mass) = (&self.rho, &self.mass);
        let tait = tait.eval();
        self.press
            .par_chunks_mut(DERIVE_CHUNK)
            .zip(self.p_rho2.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.sound.par_chunks_mut(DERIVE_CHUNK))
            .zip(self.vol.par_chunks_mut(DERIVE_CHUNK))
            .zip(
                rho.par_chunks(DERIVE_CHUNK)
                    .zip(mass.par_chunks(DERIVE_CHUNK)),
            )
            .with_min_len(super::LIGHT_LOOP_MIN / DERIVE_CHUNK)
            .for_each(|((((p, pr2), c), v), (r, m))| {
                // Compiled for AVX2 where the CPU has it (`crate::wide`: the same bits).
                crate::wide::run(DeriveChunk {
                    tait: &tait,
                    rho: r,
                    mass: m,
                    press: p,
                    p_rho2: pr2,
                    sound: c,
                    vol: v,
                })
            });
    }
}

/// A chunk of the fluid particles for [`Particles::fill_fluid`] to write.
pub(crate) struct FluidChunk<'a, T, const D: usize> {
    /// Positions.
    pub pos: &'a mut [[T; D]],
    /// Velocities.
    pub vel: &'a mut [[T; D]],
    /// Densities.
    pub rho: &'a mut [T],
    /// Masses.
    pub mass: &'a mut [T],
}

/// Particles per task of [`Particles::derive`].
const DERIVE_CHUNK: usize = 1024;

/// A chunk of [`Particles::derive`], as a [`crate::wide::Task`].
struct DeriveChunk<'a, T> {
    tait: &'a TaitEval<T>,
    rho: &'a [T],
    mass: &'a [T],
    press: &'a mut [T],
    p_rho2: &'a mut [T],
    sound: &'a mut [T],
    vol: &'a mut [T],
}

impl<T: Real> crate::wide::Task for DeriveChunk<'_, T> {
    type Output = ();
    #[inline(always)]
    fn call(self) {
        let DeriveChunk {
            tait,
            rho,
            mass,
            press,
            p_rho2,
            sound,
            vol,
        } = self;
        let tait = *tait;
        for ((((p, pr2), c), v), (&r, &m)) in press
            .iter_mut()
            .zip(p_rho2.iter_mut())
            .zip(sound.iter_mut())
            .zip(vol.iter_mut())
            .zip(rho.iter().zip(mass))
        {
            *p = tait.pressure(r);
            *pr2 = *p / (r * r);
            *c = tait.sound_speed(r);
            *v = m / r;
        }
    }
}

/// Time derivatives of the fluid particles and what the time step needs.
#[derive(Clone, Debug, Default)]
pub struct Derivs<T, const D: usize = 2> {
    /// Accelerations `dv/dt`.
    pub acc: Vec<[T; D]>,
    /// `dρ/dt`.
    pub drho: Vec<T>,
    /// Largest `|dv/dt|` (the CFL's `f_M`).
    pub max_acc: T,
    /// Largest `|μ_ij|` over approaching pairs.
    pub max_mu: T,
    /// Largest kinematic viscosity used (`ν`, or `ν + k α c_s h` in MLS).
    pub max_nu: T,
    /// Largest local sound speed.
    pub max_sound: T,
    /// Rows solved by the pseudo-inverse after an LDLᵀ failure (`auto` solver).
    pub fallbacks: usize,
    /// Particles that had too few MLS neighbours and used the plain SPH formulas.
    pub sph_fallbacks: usize,
    /// The scheme's interactions already added the run's density diffusion to `drho` (the
    /// per-particle MLS schemes do, inside their particle loop); [`evaluate`] then does not
    /// add it again.
    pub diffusion_added: bool,
}

/// A force evaluation that could not be completed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ForceError {
    /// The MLS matrix of a fluid particle with at least `min_mls_neighbors` neighbours in its
    /// support is singular for LDLᵀ (a sparser particle takes plain SPH instead).
    #[error(
        "the MLS matrix of particle {particle} at ({x:.4}, {y:.4}) m is singular ({source}); it \
         has {neighbors} neighbours within the MLS support 2 h_mls: use --solver auto or \
         jacobi, or a larger h"
    )]
    Singular {
        /// Index of the particle (in the current order; the simulation maps it to the id).
        particle: usize,
        /// Its x position (m).
        x: f64,
        /// Its y position (m).
        y: f64,
        /// Its neighbours within the MLS support `2 h_mls` (centre excluded).
        neighbors: usize,
        /// The solver's error.
        source: SolveError,
    },
}

/// An acceleration field acting on each fluid particle on its own (no pairs), applied once per
/// evaluation after the scheme's interactions: the Lennard-Jones walls, or any force a user
/// adds. Gravity is the model's own ([`ForceParams::gravity`]).
pub trait BodyForce<T: Real, const D: usize>: Send + Sync {
    /// The acceleration at `x`.
    fn accel(&self, x: &[T; D]) -> [T; D];
    /// Adds [`accel`](Self::accel) at `pos[i]` to `acc[i]` for every fluid particle, in
    /// parallel (one dynamic call per evaluation).
    fn add_to(&self, pos: &[[T; D]], acc: &mut [[T; D]]) {
        add_field(pos, acc, |x| self.accel(x));
    }
}

/// Adds `field(pos[i])` to `acc[i]` for every particle: the loop of [`BodyForce::add_to`] and
/// [`Boundary::add_body_forces`], on one thread below 2 × [`super::LIGHT_LOOP_MIN`]
/// particles.
#[inline]
pub(crate) fn add_field<T: Real, const D: usize>(
    pos: &[[T; D]],
    acc: &mut [[T; D]],
    field: impl Fn(&[T; D]) -> [T; D] + Sync,
) {
    acc.par_iter_mut()
        .zip(pos.par_iter())
        .with_min_len(super::LIGHT_LOOP_MIN)
        .for_each(|(a, x)| {
            let f = field(x);
            for k in 0..D {
                a[k] += f[k];
            }
        });
}

/// What an evaluation runs: the scheme, the boundary (ghosts, containment and its body force)
/// and any further body forces.
pub struct Model<T: Real, const D: usize> {
    /// The pair interactions.
    pub scheme: Box<dyn Scheme<T, D>>,
    /// The walls (`None`: free space).
    pub boundary: Option<Box<dyn Boundary<T, D>>>,
    /// Body forces besides gravity and the boundary's.
    pub body: Vec<Box<dyn BodyForce<T, D>>>,
}

/// `a · b`, summed from the first component (so that `D = 2` rounds as `a₀b₀ + a₁b₁`).
#[inline(always)]
pub fn dot<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let mut s = a[0] * b[0];
    for k in 1..D {
        s += a[k] * b[k];
    }
    s
}

/// `a − b`.
#[inline(always)]
pub fn diff<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> [T; D] {
    let mut o = [T::zero(); D];
    for k in 0..D {
        o[k] = a[k] - b[k];
    }
    o
}

/// Evaluates the time derivatives of the fluid particles of `parts` (neighbour list over all
/// of `parts`, centre included, radius ≥ 2h): the scheme's interactions, then gravity, the
/// boundary's body force and the model's other body forces, then the density diffusion.
pub fn evaluate<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    model: &Model<T, D>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    out: &mut Derivs<T, D>,
) -> Result<(), ForceError> {
    let n = parts.n_fluid;
    out.acc.resize(n, [T::zero(); D]);
    out.drho.resize(n, T::zero());
    out.max_mu = T::zero();
    out.max_nu = fp.nu;
    out.fallbacks = 0;
    out.sph_fallbacks = 0;
    out.diffusion_added = false;
    model.scheme.interactions(fp, parts, nl, out)?;
    // Gravity, then the boundary's body force, then the others: each applied once.
    for a in &mut out.acc {
        a[1] -= fp.gravity;
    }
    if let Some(b) = &model.boundary {
        b.add_body_forces(&parts.pos[..n], &mut out.acc);
    }
    for bf in &model.body {
        bf.add_to(&parts.pos[..n], &mut out.acc);
    }
    // √ of the largest |a|², which is the largest √|a|² (√ is monotonic and correctly
    // rounded): one square root instead of one per particle.
    let acc = &out.acc;
    out.max_acc = super::max_over(n, |k| dot(&acc[k], &acc[k])).sqrt();
    let sound = &parts.sound[..n];
    out.max_sound = super::max_over(n, |k| sound[k]);
    if let Some(dd) = Diffusion::of::<D>(fp)
        && !out.diffusion_added
    {
        add_density_diffusion(&dd, parts, nl, &mut out.drho);
    }
    Ok(())
}

/// The density-diffusion term of a run (formula in the module docs): its constants, and one
/// particle's sum over a list of neighbours. The per-particle MLS schemes add it inside their
/// own particle loop, over the neighbours within `2h` they have already selected (and set
/// [`Derivs::diffusion_added`]); the others get the separate pass of [`evaluate`]. Both give
/// the same bits.
#[derive(Clone, Copy, Debug)]
pub struct Diffusion<T> {
    c: SphConsts<T>,
    /// `2 δ h c₀`.
    coef: T,
    /// With the hydrostatic part of `ψ` (Fourtakas).
    hydro: bool,
    g: T,
}

impl<T: Real> Diffusion<T> {
    /// The term of `fp` in `D` dimensions, `None` when the run has none (`δ = 0` or `none`).
    pub fn of<const D: usize>(fp: &ForceParams<T>) -> Option<Self> {
        (fp.diffusion != DensityDiffusion::None && fp.diffusion_delta > T::zero()).then(|| {
            Diffusion {
                c: SphConsts::new::<D>(fp),
                coef: fp.diffusion_delta * fp.h * fp.tait.c0 * T::c(2.0),
                hydro: fp.diffusion == DensityDiffusion::Fourtakas,
                g: fp.gravity,
            }
        })
    }

    /// `D_i`, to be added to `dρ_i/dt`, from the neighbours `row` of fluid particle `i` (any
    /// superset of its fluid neighbours within `2h`, in the list's order: the others, the
    /// centre and ghosts contribute nothing); `terms` is scratch. Inline, so that it is
    /// compiled into the caller's [`crate::wide`] copy.
    #[inline(always)]
    pub fn of_particle<const D: usize>(
        &self,
        parts: &Particles<T, D>,
        i: usize,
        row: &[u32],
        terms: &mut Vec<T>,
    ) -> T {
        // The terms without branches (the list reaches beyond 2h, about a third of its
        // entries, so a test there is one the CPU cannot predict), into a buffer, so that this
        // loop is vector code; then their sum in row order. A skipped neighbour (a ghost, the
        // centre, beyond the support) subtracts +0, which leaves any sum as it is: the same bits
        // as skipping it. `q < SUPPORT` is the kernel's own test, under which `f_inside = f`.
        terms.resize(row.len(), T::zero());
        // One loop per setting, so that neither tests `hydro`.
        if self.hydro {
            diffusion_terms::<T, D, true>(parts, &self.c, i, self.g, row, terms);
        } else {
            diffusion_terms::<T, D, false>(parts, &self.c, i, self.g, row, terms);
        }
        let mut sum = T::zero();
        for &t in terms.iter() {
            sum -= t;
        }
        self.coef * sum
    }
}

/// Adds the density-diffusion term to `dρ_i/dt` of every fluid particle (see the module docs):
/// `D_i = δ h c₀ Σ_j ψ_ij (−F_ij) V_j` over the fluid neighbours within `2h` (ghosts take no
/// part: no diffusive flux through a wall), with `ψ_ij = 2 (ρ_j − ρ_i)` (Molteni) or
/// `ψ_ij = 2 (ρ_j − ρ_i − ρ̄_ij g (y_i − y_j)/c̄_ij²)` (hydrostatic part subtracted). `ψ` is
/// antisymmetric in the pair, so `Σ_i V_i D_i = 0`. Each particle sums its own neighbours
/// serially: the result does not depend on the thread count.
fn add_density_diffusion<T: Real, const D: usize>(
    dd: &Diffusion<T>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    drho: &mut [T],
) {
    let n = parts.n_fluid;
    drho[..n]
        .par_iter_mut()
        .enumerate()
        .for_each_init(Vec::new, |terms, (i, d)| {
            // Compiled for AVX2 where the CPU has it (`crate::wide`: the same bits either way).
            *d += crate::wide::run(DiffusionRow {
                dd,
                parts,
                nl,
                i,
                terms,
            });
        });
}

/// One particle's sum of [`add_density_diffusion`], as a [`crate::wide::Task`].
struct DiffusionRow<'a, T: Real, const D: usize> {
    dd: &'a Diffusion<T>,
    parts: &'a Particles<T, D>,
    nl: &'a NeighborList,
    i: usize,
    /// Scratch: the row's terms.
    terms: &'a mut Vec<T>,
}

impl<T: Real, const D: usize> crate::wide::Task for DiffusionRow<'_, T, D> {
    type Output = T;
    #[inline(always)]
    fn call(self) -> T {
        let DiffusionRow {
            dd,
            parts,
            nl,
            i,
            terms,
        } = self;
        dd.of_particle(parts, i, nl.neighbors(i), terms)
    }
}

/// The terms `ψ_ij F_ij V_j` of [`Diffusion::of_particle`] (0 for a skipped neighbour), `HYDRO` with the
/// hydrostatic part of `ψ`: in blocks of 4 neighbours with the lanes innermost (straight-line
/// code the compiler turns into vector code; a plain loop over the row is not, for its bounds
/// checks), the last block padded with the centre, which is skipped.
#[inline(always)]
fn diffusion_terms<T: Real, const D: usize, const HYDRO: bool>(
    parts: &Particles<T, D>,
    c: &SphConsts<T>,
    i: usize,
    g: T,
    row: &[u32],
    terms: &mut [T],
) {
    const L: usize = 4;
    let full = row.len() - row.len() % L;
    for (js, t) in row[..full]
        .chunks_exact(L)
        .zip(terms[..full].chunks_exact_mut(L))
    {
        let js: &[u32; L] = js.try_into().expect("a whole block");
        let t: &mut [T; L] = t.try_into().expect("a whole block");
        *t = diffusion_block::<T, D, HYDRO>(parts, c, i, g, js);
    }
    if full < row.len() {
        let mut js = [i as u32; L];
        js[..row.len() - full].copy_from_slice(&row[full..]);
        let t = diffusion_block::<T, D, HYDRO>(parts, c, i, g, &js);
        terms[full..].copy_from_slice(&t[..row.len() - full]);
    }
}

/// One block of [`diffusion_terms`].
#[inline(always)]
fn diffusion_block<T: Real, const D: usize, const HYDRO: bool>(
    parts: &Particles<T, D>,
    c: &SphConsts<T>,
    i: usize,
    g: T,
    js: &[u32; 4],
) -> [T; 4] {
    let n = parts.n_fluid;
    let half = T::c(0.5);
    let support = T::c(FluidKernel::SUPPORT);
    let (xi, ri, ci) = (parts.pos[i], parts.rho[i], parts.sound[i]);
    // The gathers, then lane by lane the operations of the scalar form.
    let pj: [[T; D]; 4] = crate::real::arr(|l| parts.pos[js[l] as usize]);
    let rj: [T; 4] = crate::real::arr(|l| parts.rho[js[l] as usize]);
    let cj: [T; 4] = crate::real::arr(|l| parts.sound[js[l] as usize]);
    let vj: [T; 4] = crate::real::arr(|l| parts.vol[js[l] as usize]);
    let mut t = [T::zero(); 4];
    for l in 0..4 {
        let j = js[l] as usize;
        let x = diff(&xi, &pj[l]);
        let r2 = dot(&x, &x);
        let q = r2.sqrt() * c.inv_h;
        let f = c.fnorm * FluidKernel::f_inside(q);
        let mut psi = rj[l] - ri;
        if HYDRO {
            let cm = half * (ci + cj[l]);
            psi -= half * (ri + rj[l]) * g * x[1] / (cm * cm);
        }
        let term = psi * f * vj[l];
        let keep = (j < n) & (j != i) & (r2 < c.r2max) & (q < support);
        t[l] = if keep { term } else { T::zero() };
    }
    t
}

/// The per-run constants of the SPH pair terms.
#[derive(Clone, Copy, Debug)]
pub struct SphConsts<T> {
    /// `η² = 0.01 h²`.
    pub eta2: T,
    /// `(2h)²`.
    pub r2max: T,
    /// `σ_D / h^(D+2)`: `F_ij = fnorm · f(r/h)`.
    pub fnorm: T,
    /// `1/h`.
    pub inv_h: T,
    /// `4ν`.
    pub four_nu: T,
}

impl<T: Real> SphConsts<T> {
    /// The constants of `fp` in `D` dimensions.
    pub fn new<const D: usize>(fp: &ForceParams<T>) -> Self {
        let h = fp.h;
        let mut hp = h;
        for _ in 1..D + 2 {
            hp *= h;
        }
        SphConsts {
            eta2: T::c(MORRIS_EPS) * h * h,
            r2max: FluidKernel::radius(h) * FluidKernel::radius(h),
            fnorm: T::c(FluidKernel::sigma(D)) / hp,
            inv_h: T::one() / h,
            four_nu: T::c(4.0) * fp.nu,
        }
    }
}

/// The artificial viscosity `Π_ij = −α c̄ μ_ij / ρ̄` and `|μ_ij|` of a pair, branch-free:
/// `μ_ij = h min(v_ij·x_ij, 0)/(r² + η²)` vanishes for receding pairs. `inv_e = 1/(r² + η²)`,
/// `inv_rs = 1/(ρ_i + ρ_j)` (so `c̄/ρ̄ = (c_i + c_j) inv_rs`).
#[inline(always)]
pub fn artificial<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    i: usize,
    j: usize,
    vdx: T,
    inv_e: T,
    inv_rs: T,
) -> (T, T) {
    artificial_of(fp, parts.sound[i] + parts.sound[j], vdx, inv_e, inv_rs)
}

/// [`artificial`] from the pair's sum of sound speeds `c_i + c_j`.
#[inline(always)]
pub fn artificial_of<T: Real>(
    fp: &ForceParams<T>,
    sound_sum: T,
    vdx: T,
    inv_e: T,
    inv_rs: T,
) -> (T, T) {
    let mu = fp.h * vdx.min(T::zero()) * inv_e;
    (-fp.alpha * sound_sum * inv_rs * mu, -mu)
}

/// The SPH terms of one pair, per unit mass of the other particle: `dv_i/dt` gains
/// `m_j (k v − g x)` and `dρ_i/dt` gains `m_j fd`, with `x = x_ij`, `v = v_ij`,
/// `g = F_ij (P_i/ρ_i² + P_j/ρ_j² + Π_ij)`, `k = F_ij 4ν/(ρ_i + ρ_j) r²/(r² + η²)`,
/// `fd = F_ij v_ij·x_ij`; `mu = |μ_ij|`.
#[derive(Clone, Copy, Debug)]
pub struct PairTerms<T, const D: usize> {
    /// `x_ij`.
    pub x: [T; D],
    /// `v_ij`.
    pub v: [T; D],
    /// Pressure and artificial-viscosity factor.
    pub g: T,
    /// Morris viscosity factor.
    pub k: T,
    /// Continuity factor.
    pub fd: T,
    /// `|μ_ij|`.
    pub mu: T,
}

/// The SPH pair terms of `(i, j)` ([`PairTerms`]); `None` outside the support.
#[inline(always)]
pub fn sph_pair<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    c: &SphConsts<T>,
    parts: &Particles<T, D>,
    i: usize,
    j: usize,
) -> Option<PairTerms<T, D>> {
    let x = diff(&parts.pos[i], &parts.pos[j]);
    let r2 = dot(&x, &x);
    if !(r2 < c.r2max) {
        return None;
    }
    Some(pair_terms(fp, c, parts, i, j, x, r2))
}

/// The SPH pair terms of `(i, j)` ([`PairTerms`]) from `x = x_ij` and `r2 = |x_ij|²`, for a pair
/// inside the support (`r2 < (2h)²`; [`sph_pair`] tests it).
#[inline(always)]
pub fn pair_terms<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    c: &SphConsts<T>,
    parts: &Particles<T, D>,
    i: usize,
    j: usize,
    x: [T; D],
    r2: T,
) -> PairTerms<T, D> {
    let v = diff(&parts.vel[i], &parts.vel[j]);
    let (g, k, fd, mu) = pair_factors(
        fp,
        c,
        r2,
        dot(&v, &x),
        [parts.rho[i], parts.rho[j]],
        [parts.p_rho2[i], parts.p_rho2[j]],
        [parts.sound[i], parts.sound[j]],
    );
    PairTerms { x, v, g, k, fd, mu }
}

/// The scalar factors `(g, k, fd, |μ_ij|)` of an SPH pair ([`PairTerms`]) inside the support
/// (`r2 = |x_ij|² < (2h)²`), from `vdx = v_ij·x_ij` and the two particles' densities, `P/ρ²`
/// and sound speeds (`[i, j]` each): the one formula of [`pair_terms`] and of the SPH scheme's
/// blocks of pairs.
#[inline(always)]
pub fn pair_factors<T: Real>(
    fp: &ForceParams<T>,
    c: &SphConsts<T>,
    r2: T,
    vdx: T,
    rho: [T; 2],
    p_rho2: [T; 2],
    sound: [T; 2],
) -> (T, T, T, T) {
    let f = c.fnorm * FluidKernel::f_inside(r2.sqrt() * c.inv_h);
    let inv_e = T::one() / (r2 + c.eta2);
    let inv_rs = T::one() / (rho[0] + rho[1]);
    let (pi_ij, mu) = artificial_of(fp, sound[0] + sound[1], vdx, inv_e, inv_rs);
    (
        f * (p_rho2[0] + p_rho2[1] + pi_ij),
        f * c.four_nu * inv_rs * r2 * inv_e,
        f * vdx,
        mu,
    )
}

/// What one fluid particle's interactions give (per-particle schemes).
#[derive(Clone, Copy, Debug)]
pub struct One<T, const D: usize> {
    /// `dv_i/dt` from the interactions.
    pub acc: [T; D],
    /// `dρ_i/dt`.
    pub drho: T,
    /// Largest `|μ_ij|`.
    pub mu: T,
    /// The kinematic viscosity used.
    pub nu: T,
    /// The MLS solve fell back to the pseudo-inverse.
    pub fallback: bool,
    /// Too few MLS neighbours: plain SPH was used.
    pub sph_fallback: bool,
}

impl<T: Real, const D: usize> Default for One<T, D> {
    fn default() -> Self {
        One {
            acc: [T::zero(); D],
            drho: T::zero(),
            mu: T::zero(),
            nu: T::zero(),
            fallback: false,
            sph_fallback: false,
        }
    }
}

/// Plain SPH for particle `i` over all its neighbours (each pair from `i`'s side).
#[inline]
pub fn sph_particle<T: Real, const D: usize>(
    fp: &ForceParams<T>,
    parts: &Particles<T, D>,
    nl: &NeighborList,
    i: usize,
) -> One<T, D> {
    let c = SphConsts::new::<D>(fp);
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
        for k in 0..D {
            one.acc[k] += mj * (t.k * t.v[k] - t.g * t.x[k]);
        }
        one.drho += mj * t.fd;
    }
    one
}

/// Runs `f` for every fluid particle in parallel (with per-thread scratch from `init`) and
/// writes the results into `out` (`acc`, `drho`, the maxima of `μ` and `ν`, the fallback
/// counts), in particle order: the building block of per-particle schemes. The particles run
/// in chunks, each writing its own part of `out` directly; the maxima and counts are combined
/// chunk by chunk (the same values for any thread count). The first failure in particle order
/// is returned.
pub fn per_particle<T, const D: usize, S, I, F>(
    n: usize,
    out: &mut Derivs<T, D>,
    init: I,
    f: F,
) -> Result<(), ForceError>
where
    T: Real,
    I: Fn() -> S + Sync + Send,
    F: Fn(&mut S, usize) -> Result<One<T, D>, ForceError> + Sync + Send,
{
    /// Particles per chunk: enough to amortise the task, small enough to balance two to a
    /// few dozen threads.
    const CHUNK: usize = 256;
    struct Tally<T> {
        mu: T,
        nu: T,
        fallbacks: usize,
        sph_fallbacks: usize,
    }
    let tallies: Vec<Result<Tally<T>, ForceError>> = out.acc[..n]
        .par_chunks_mut(CHUNK)
        .zip(out.drho[..n].par_chunks_mut(CHUNK))
        .enumerate()
        .map_init(init, |sc, (c, (acc, drho))| {
            let mut t = Tally {
                mu: T::zero(),
                nu: T::zero(),
                fallbacks: 0,
                sph_fallbacks: 0,
            };
            for (o, (a, d)) in acc.iter_mut().zip(drho.iter_mut()).enumerate() {
                let one = f(sc, c * CHUNK + o)?;
                *a = one.acc;
                *d = one.drho;
                t.mu = t.mu.max(one.mu);
                t.nu = t.nu.max(one.nu);
                t.fallbacks += one.fallback as usize;
                t.sph_fallbacks += one.sph_fallback as usize;
            }
            Ok(t)
        })
        .collect();
    for t in tallies {
        let t = t?;
        out.max_mu = out.max_mu.max(t.mu);
        out.max_nu = out.max_nu.max(t.nu);
        out.fallbacks += t.fallbacks;
        out.sph_fallbacks += t.sph_fallbacks;
    }
    Ok(())
}
