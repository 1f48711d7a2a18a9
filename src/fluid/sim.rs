//! The time loop: ghosts, neighbour list, two force evaluations and the predictor/corrector.
//!
//! **Integrator** (the paper's explicit predictor/corrector, Section 4):
//! from `X^n, V^n, ρ^n` compute `F^n` and `Δt*`; predict `X̃ = X^n + Δt* V^n`,
//! `Ṽ = V^n + Δt* F^n`, `ρ̃ = ρ^n + Δt* Dρ^n`; evaluate `F̃` and `Δt**`; take
//! `Δt = min(Δt*, Δt**)`, `F^{n+1} = (F^n + F̃)/2`, `V^{n+1} = V^n + Δt F^{n+1}`,
//! `X^{n+1} = X^n + Δt (V^n + V^{n+1})/2`, `ρ^{n+1} = ρ^n + Δt (Dρ^n + Dρ̃)/2`.
//!
//! **Time step** (CFL, `k = cfl`): `Δt = k min(√(h/f_M), h/(c_max + max|μ_ij|))`, and
//! `Δt ≤ 0.125 h²/ν_max`; the last step is shortened to land on `t_end`.
//!
//! **Neighbour list** (a Verlet list): built over fluid and ghosts with radius `2h (1 + skin)`,
//! and kept over steps, predictor and corrector alike, while no particle has moved more than
//! `skin · h` since the build; the ghosts are re-placed from the current state at every
//! evaluation. Particles are re-sorted by cell for memory locality at the first rebuild after
//! `sort_every` steps.
//!
//! **The skin** (`skin`, default 0.2) trades builds against longer rows: every evaluation
//! filters the list's `(1 + skin)²` times more entries down to those within `2h`. Measured on
//! the paper's case with `examples/skin_sweep` (one simulation per skin from the same state,
//! steps interleaved, 300–400 each, 2 threads on a shared 2-core AMD EPYC, December 2026),
//! ms per solver step:
//!
//! | method, t | skin 0.1 | 0.15 | 0.2 | 0.3 | 0.4 |
//! |---|---|---|---|---|---|
//! | `sph`, 0.065 s | 10.19 | 10.93 | 10.89 | 12.04 | 12.87 |
//! | `sph`, 0.56 s | 11.79 | 11.54 | 11.63 | 12.31 | 13.02 |
//! | `sph`, 0.97 s | 7.79 | 7.28 | 7.40 | 7.43 | 7.99 |
//! | `mls`, 0.56 s | — | 11.72 | 11.70 | 11.76 | 11.79 |
//! | `mls`, 0.95 s | — | 10.40 | 10.30 | 10.23 | 10.35 |
//!
//! From 0.15 to 0.3 the cost is flat within the machine's noise (±2 %) for both: a larger
//! skin saves build time (SPH at 0.97 s: 0.18 builds per step at 0.2, 0.085 at 0.4, about
//! 3.4 ms per build on that loaded machine) and spends it again filtering the longer rows
//! (43 entries per particle at 0.2, 58 at 0.4). So the default stays at 0.2. (The machine was
//! loaded: an SPH step took 7–12 ms there, against 4.7 ms in a quiet whole run.)

use super::LIGHT_LOOP_MIN;
use super::boundary::Ghost;
use super::forces::{Derivs, ForceError, ForceParams, Model, Particles, evaluate};
use super::params::{Params, box_size};
use super::schemes::scheme_of;
use super::state::State;
use super::walls::{BoxWalls, LennardJones, MirrorBox};
use crate::Real;
use crate::mls::{Dim, MlsDim};
use crate::neighbors::{
    CellGrid, ListBuffers, NeighborError, NeighborList, cell_list_unsorted_into,
};
use rayon::prelude::*;
use std::time::Instant;

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum FluidError {
    /// A value out of range in the configuration.
    #[error(transparent)]
    Config(#[from] super::params::ConfigError),
    /// The simulation blew up.
    #[error("the simulation blew up at step {step}, t = {time:.5} s: particle {particle} {cause}")]
    BlowUp {
        /// Step number (the step that failed).
        step: usize,
        /// Simulated time at the start of that step (s).
        time: f64,
        /// Original id of the offending particle.
        particle: u32,
        /// What happened to it.
        cause: String,
    },
    /// A force evaluation failed (a singular MLS matrix with LDLᵀ).
    #[error("step {step}, t = {time:.5} s: {source}")]
    Force {
        /// Step number.
        step: usize,
        /// Simulated time (s).
        time: f64,
        /// The failure.
        source: ForceError,
    },
    /// An output file could not be written (not a configuration error: exit code 1).
    #[error(transparent)]
    Io(#[from] super::error::IoFailure),
    /// The backend itself failed (a lost device, a failed read-back); what was computed up to
    /// then is kept.
    #[error("step {step}, t = {time:.5} s: the backend failed: {message}")]
    Backend {
        /// Step number.
        step: usize,
        /// Simulated time (s).
        time: f64,
        /// The backend's error.
        message: String,
    },
    /// The neighbour search failed (non-finite positions).
    #[error("step {step}, t = {time:.5} s: neighbour search failed: {source}")]
    Neighbors {
        /// Step number.
        step: usize,
        /// Simulated time (s).
        time: f64,
        /// The failure.
        source: NeighborError,
    },
    /// The time step is so small that reaching `t_end` would take more than
    /// [`MAX_STEPS`] steps (checked after the first step, and
    /// again whenever the run reaches that many steps).
    #[error(
        "the time step is {dt:e} s at step {step} (t = {time:.5} s): reaching t_end = {t_end} s \
         would take {needed:.2e} steps, more than the limit of {max:.0e}; a force dominates the \
         time-step condition: check sound_speed, lj_r0, lj_strength, h and dp"
    )]
    StepTooSmall {
        /// The step (s).
        dt: f64,
        /// Step number.
        step: usize,
        /// Simulated time (s).
        time: f64,
        /// The end time (s).
        t_end: f64,
        /// Steps the run would need in all.
        needed: f64,
        /// The limit ([`MAX_STEPS`]).
        max: f64,
    },
    /// The run was asked to stop (SIGINT, SIGTERM, SIGHUP, or [`crate::io::interrupt::request`]);
    /// its outputs up to then are written with `status: "interrupted"`.
    #[error("interrupted at step {step}, t = {time:.5} s")]
    Interrupted {
        /// Steps taken.
        step: usize,
        /// Simulated time (s).
        time: f64,
    },
}

/// The most steps a run may take (a time step that would need more fails with
/// [`FluidError::StepTooSmall`]): 10⁸ steps of the paper's 12 800 particles are about a week
/// of CPU time.
pub const MAX_STEPS: f64 = 1e8;

/// Wall-clock time spent per phase (s), the paper's Figure 4 split.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timings {
    /// Ghosts, sorting and the neighbour list: the builds, and at each step the start-of-step
    /// particles (the state copied in with its pressures, sound speeds and volumes, in one
    /// pass with the skin test that decides on a build) and both sets of ghost images.
    pub neighbors: f64,
    /// Force evaluations (two per step).
    pub forces: f64,
    /// Predictor, corrector and checks. The predictor's pass also derives the half-step
    /// particles' pressures, sound speeds and volumes and measures their displacement for the
    /// skin test (until December 2026 both were counted in `neighbors`).
    pub integrate: f64,
}

impl<T: Real, const D: usize> Model<T, D>
where
    Dim<D>: MlsDim<D>,
{
    /// The model `params` names: the scheme of `method` with the MLS solver of `[mls]`, and the
    /// mirror box with Lennard-Jones walls ([`MirrorBox`]) when `walls` is on, no further body
    /// forces.
    pub fn from_params(params: &Params) -> Self {
        let fp = ForceParams::<T>::from_params(params);
        let boundary = params.boundary.walls.then(|| {
            let walls = BoxWalls::new(box_size::<D>(params).map(T::c));
            Box::new(MirrorBox {
                walls,
                slip: params.boundary.wall_slip,
                lj: LennardJones {
                    walls,
                    strength: fp.lj_strength,
                    r0: fp.lj_r0,
                },
            }) as Box<dyn super::boundary::Boundary<T, D>>
        });
        Model {
            scheme: scheme_of::<T, D>(params.numerics.method, params.mls.solver),
            boundary,
            body: vec![],
        }
    }
}

/// A running simulation in `D` dimensions (2 by default): the state, the [`Model`] (scheme,
/// boundary, body forces) and the time loop.
pub struct Simulation<T: Real, const D: usize = 2> {
    /// The parameters it was built from.
    pub params: Params,
    /// The run constants in the working precision.
    pub fp: ForceParams<T>,
    /// The scheme, boundary and body forces.
    pub model: Model<T, D>,
    /// The fluid particles.
    pub state: State<T, D>,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step: usize,
    /// The last step's Δt (s).
    pub last_dt: f64,
    /// Cumulative timings.
    pub timings: Timings,
    /// The current neighbour list (over fluid followed by ghosts).
    pub nl: NeighborList,
    /// Fluid + ghosts at the start of the last step.
    pub parts: Particles<T, D>,
    /// MLS fallbacks to the pseudo-inverse, summed over all evaluations.
    pub fallbacks: usize,
    /// Particle evaluations that used plain SPH for too few MLS neighbours, summed.
    pub sph_fallbacks: usize,
    /// Particle evaluations of the forces, summed (two evaluations of every fluid particle per
    /// step).
    pub evaluations: usize,
    ghosts: Vec<Ghost<D>>,
    x_build: Vec<[T; D]>,
    /// The list builds' buffers, kept with `nl` from one build to the next.
    list_bufs: ListBuffers,
    stale: bool,
    last_sort: Option<usize>,
    /// Neighbour-list builds so far (at the start of a step).
    pub builds: usize,
    /// Builds for the predictor's positions so far (see [`Counters::predictor_builds`]).
    ///
    /// [`Counters::predictor_builds`]: crate::fluid::backend::Counters::predictor_builds
    pub predictor_builds: usize,
    d1: Derivs<T, D>,
    d2: Derivs<T, D>,
    /// The predictor's particles: the fluid at the half step (written there by the
    /// predictor), then its ghosts.
    tmp: Particles<T, D>,
}

impl<T: Real, const D: usize> Simulation<T, D>
where
    Dim<D>: MlsDim<D>,
{
    /// A simulation of the given initial state with the model `params` names
    /// ([`Model::from_params`]; validates the parameters).
    pub fn new(params: Params, state: State<T, D>) -> Result<Self, FluidError> {
        let model = Model::from_params(&params);
        Self::with_model(params, state, model)
    }

    /// A simulation of the given initial state with any model: a scheme, a boundary and body
    /// forces of the caller's (validates the parameters, which still give the run constants,
    /// the time step and the neighbour list).
    pub fn with_model(
        params: Params,
        state: State<T, D>,
        model: Model<T, D>,
    ) -> Result<Self, FluidError> {
        params.validate()?;
        let fp = ForceParams::<T>::from_params(&params);
        Ok(Simulation {
            params,
            fp,
            model,
            state,
            time: 0.0,
            step: 0,
            last_dt: 0.0,
            timings: Timings::default(),
            nl: NeighborList::default(),
            parts: Particles::default(),
            fallbacks: 0,
            sph_fallbacks: 0,
            evaluations: 0,
            ghosts: vec![],
            x_build: vec![],
            list_bufs: ListBuffers::default(),
            stale: true,
            last_sort: None,
            builds: 0,
            predictor_builds: 0,
            d1: Derivs::default(),
            d2: Derivs::default(),
            tmp: Particles::default(),
        })
    }

    fn search_radius(&self) -> T {
        T::c(2.0 * self.params.numerics.h * (1.0 + self.params.numerics.skin))
    }

    /// Fills `out` with the fluid particles of `s` followed by the ghosts of `ghosts`.
    fn assemble(
        fp: &ForceParams<T>,
        model: &Model<T, D>,
        s: &State<T, D>,
        ghosts: &[Ghost<D>],
        out: &mut Particles<T, D>,
    ) {
        Self::load_fluid(fp, s, None, out);
        Self::add_images(model, ghosts, out);
    }

    /// Makes the fluid particles of `s`, with their derived quantities, the particles of
    /// `out` (nothing after: ghosts to follow), in one pass; with `ahead = Some((x_build, τ))`
    /// it returns, from the same pass, the largest squared distance of `x + τ v` from
    /// `x_build` (see [`refresh`](Self::refresh)), else zero.
    fn load_fluid(
        fp: &ForceParams<T>,
        s: &State<T, D>,
        ahead: Option<(&[[T; D]], T)>,
        out: &mut Particles<T, D>,
    ) -> T {
        out.fill_fluid(s.len(), &fp.tait, |k0, c| {
            let at = k0..k0 + c.pos.len();
            c.pos.copy_from_slice(&s.pos[at.clone()]);
            c.vel.copy_from_slice(&s.vel[at.clone()]);
            c.rho.copy_from_slice(&s.rho[at.clone()]);
            c.mass.copy_from_slice(&s.mass[at.clone()]);
            match ahead {
                None => T::zero(),
                Some((xb, tau)) => super::max_in(at, |k| {
                    let (x, v) = (&s.pos[k], &s.vel[k]);
                    dist2(&crate::real::arr(|a| x[a] + tau * v[a]), &xb[k])
                }),
            }
        })
    }

    /// Appends the ghosts of `ghosts` to `out`, whose fluid particles, derived quantities
    /// included, are in place (and nothing after them): each with the state of its source.
    fn add_images(model: &Model<T, D>, ghosts: &[Ghost<D>], out: &mut Particles<T, D>) {
        if let Some(b) = &model.boundary {
            out.push_images(ghosts, b.as_ref());
        }
    }

    /// True when a squared displacement `d2` is beyond the skin, `skin · h` (compared in f64).
    fn beyond(&self, d2: T) -> bool {
        let allowed = self.params.numerics.skin * self.params.numerics.h;
        d2.f64() > allowed * allowed
    }

    fn dt_of(&self, d: &Derivs<T, D>) -> f64 {
        let h = self.params.numerics.h;
        let fm = d.max_acc.f64();
        let a = if fm > 0.0 {
            (h / fm).sqrt()
        } else {
            f64::INFINITY
        };
        let b = h / (d.max_sound.f64() + d.max_mu.f64());
        let nu = d.max_nu.f64();
        let c = if nu > 0.0 {
            0.125 * h * h / nu
        } else {
            f64::INFINITY
        };
        (self.params.numerics.cfl * a.min(b)).min(c)
    }

    /// Builds ghosts and the neighbour list for the current state (sorting first when due).
    pub fn prepare(&mut self) -> Result<(), FluidError> {
        let t0 = Instant::now();
        let (step, time) = (self.step, self.time);
        let nerr = |source| FluidError::Neighbors { step, time, source };
        let every = self.params.numerics.sort_every;
        if every > 0 && self.last_sort.is_none_or(|s| self.step >= s + every) {
            let grid =
                CellGrid::new(&self.state.pos, T::c(2.0 * self.params.numerics.h)).map_err(nerr)?;
            self.state.permute(&grid.order);
            self.last_sort = Some(self.step);
        }
        if let Some(b) = &self.model.boundary {
            b.ghosts(&self.state.pos, self.search_radius(), &mut self.ghosts);
        } else {
            self.ghosts.clear();
        }
        Self::assemble(
            &self.fp,
            &self.model,
            &self.state,
            &self.ghosts,
            &mut self.parts,
        );
        let r = self.search_radius();
        cell_list_unsorted_into(&self.parts.pos, r, &mut self.list_bufs, &mut self.nl)
            .map_err(nerr)?;
        self.x_build.clone_from(&self.state.pos);
        self.stale = false;
        self.builds += 1;
        self.timings.neighbors += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// Keeps the neighbour list while no particle has moved more than `skin · h` since it was
    /// built (then every pair closer than `2h` is still in the list of radius `2h(1 + skin)`);
    /// otherwise rebuilds it. The ghosts are re-placed from the current state either way.
    ///
    /// The test looks one predictor step ahead: it rebuilds when `x + τ v`, with `τ` 1.25 times
    /// the last step, would be beyond the skin. Without that, nearly every build came from the
    /// predictor's positions crossing the skin inside the step, and the next step built again
    /// from the corrected positions (two builds per crossing; 195 of 196 at the paper's
    /// resolution to t = 0.3 s). The predictor's own check stays, for a step that grew more.
    fn refresh(&mut self) -> Result<(), FluidError> {
        let t0 = Instant::now();
        if self.stale || self.x_build.len() != self.state.len() {
            self.timings.neighbors += t0.elapsed().as_secs_f64();
            return self.prepare();
        }
        // The particles from the state, and the test, in one pass (a rebuild redoes the
        // particles, after a sort, for one step in ten or so).
        let tau = T::c(1.25 * self.last_dt);
        let ahead = Some((&self.x_build[..], tau));
        let d2 = Self::load_fluid(&self.fp, &self.state, ahead, &mut self.parts);
        if self.beyond(d2) {
            self.timings.neighbors += t0.elapsed().as_secs_f64();
            return self.prepare();
        }
        Self::add_images(&self.model, &self.ghosts, &mut self.parts);
        self.timings.neighbors += t0.elapsed().as_secs_f64();
        Ok(())
    }

    /// The time derivatives at the current state (for tests and diagnostics); call
    /// [`prepare`](Self::prepare) first.
    pub fn derivatives(&self) -> Result<Derivs<T, D>, ForceError> {
        let mut d = Derivs::default();
        evaluate(&self.fp, &self.model, &self.parts, &self.nl, &mut d)?;
        Ok(d)
    }

    /// Advances one step; returns Δt.
    ///
    /// The step runs on a thread of rayon's pool ([`on_pool`]): its parallel loops then cost
    /// a fork on the worker's own queue, not a hand-over from the calling thread each.
    pub fn step(&mut self) -> Result<f64, FluidError> {
        on_pool(|| self.step_on_pool())
    }

    fn step_on_pool(&mut self) -> Result<f64, FluidError> {
        let (step, time) = (self.step, self.time);
        self.refresh()?;
        let ids = &self.state.id;
        let ferr = |source: ForceError| {
            let source = match source {
                ForceError::Singular {
                    particle,
                    x,
                    y,
                    neighbors,
                    source,
                } => ForceError::Singular {
                    particle: ids[particle] as usize,
                    x,
                    y,
                    neighbors,
                    source,
                },
            };
            FluidError::Force { step, time, source }
        };

        let t0 = Instant::now();
        evaluate(&self.fp, &self.model, &self.parts, &self.nl, &mut self.d1).map_err(ferr)?;
        self.timings.forces += t0.elapsed().as_secs_f64();

        let t1 = Instant::now();
        let remaining = self.params.case.t_end - self.time;
        let mut dt1 = self.dt_of(&self.d1);
        if remaining > 0.0 {
            dt1 = dt1.min(remaining);
        }
        let dt1t = T::c(dt1);
        let s = &self.state;
        let n = s.len();
        // The predictor writes the fluid's half-step state straight into the predictor's
        // particles (no copy), derives their pressures etc. and measures their displacement
        // since the list build, chunk by chunk in one pass.
        let (d1, xb) = (&self.d1, &self.x_build[..]);
        let moved = self.tmp.fill_fluid(n, &self.fp.tait, |k0, c| {
            let at = k0..k0 + c.pos.len();
            let src = s.pos[at.clone()].iter().zip(&s.vel[at.clone()]);
            let src = src.zip(&s.rho[at.clone()]);
            let der = d1.acc[at.clone()].iter().zip(&d1.drho[at.clone()]);
            let dst = c.pos.iter_mut().zip(c.vel.iter_mut()).zip(c.rho.iter_mut());
            for ((((xp, vp), rp), ((x, v), r)), (a, dr)) in dst.zip(src).zip(der) {
                *xp = crate::real::arr(|k| x[k] + dt1t * v[k]);
                *vp = crate::real::arr(|k| v[k] + dt1t * a[k]);
                *rp = *r + dt1t * *dr;
            }
            c.mass.copy_from_slice(&s.mass[at.clone()]);
            let xp = &*c.pos;
            super::max_in(0..xp.len(), |k| dist2(&xp[k], &xb[k0 + k]))
        });
        self.timings.integrate += t1.elapsed().as_secs_f64();

        let t2 = Instant::now();
        Self::add_images(&self.model, &self.ghosts, &mut self.tmp);
        if self.beyond(moved) {
            // The predictor moved a particle beyond the skin: the list no longer covers 2h.
            self.stale = true;
            self.predictor_builds += 1;
            let nerr = |source| FluidError::Neighbors { step, time, source };
            let r = self.search_radius();
            cell_list_unsorted_into(&self.tmp.pos, r, &mut self.list_bufs, &mut self.nl)
                .map_err(nerr)?;
        }
        self.timings.neighbors += t2.elapsed().as_secs_f64();

        let t3 = Instant::now();
        evaluate(&self.fp, &self.model, &self.tmp, &self.nl, &mut self.d2).map_err(ferr)?;
        self.timings.forces += t3.elapsed().as_secs_f64();

        let t4 = Instant::now();
        let mut dt = dt1.min(self.dt_of(&self.d2));
        if remaining > 0.0 {
            dt = dt.min(remaining);
        }
        let dtt = T::c(dt);
        let half = T::c(0.5);
        let s = &mut self.state;
        let (d1, d2) = (&self.d1, &self.d2);
        s.pos
            .par_iter_mut()
            .zip(s.vel.par_iter_mut())
            .zip(s.rho.par_iter_mut())
            .zip(d1.acc.par_iter().zip(&d2.acc))
            .zip(d1.drho.par_iter().zip(&d2.drho))
            .with_min_len(LIGHT_LOOP_MIN)
            .for_each(|((((x, v), r), (a1, a2)), (dr1, dr2))| {
                let v0 = *v;
                let v1: [T; D] = crate::real::arr(|k| v0[k] + dtt * half * (a1[k] + a2[k]));
                for k in 0..D {
                    x[k] += dtt * half * (v0[k] + v1[k]);
                }
                *v = v1;
                *r += dtt * half * (*dr1 + *dr2);
            });
        self.fallbacks += self.d1.fallbacks + self.d2.fallbacks;
        self.sph_fallbacks += self.d1.sph_fallbacks + self.d2.sph_fallbacks;
        self.evaluations += 2 * s.len();
        self.check(step, time, dt)?;
        self.time += dt;
        self.step += 1;
        self.last_dt = dt;
        self.timings.integrate += t4.elapsed().as_secs_f64();
        Ok(dt)
    }

    /// Stops the run on a non-finite value, a particle outside the box or a collapsed Δt.
    fn check(&self, step: usize, time: f64, dt: f64) -> Result<(), FluidError> {
        let s = &self.state;
        let blow = |k: usize, cause: String| FluidError::BlowUp {
            step,
            time,
            particle: s.id[k],
            cause,
        };
        if !(dt.is_finite() && dt > 1e-12) {
            let k = (0..s.len())
                .max_by(|&a, &b| {
                    let norm = |v: &[T; D]| v.iter().fold(0.0f64, |s, c| s.hypot(c.f64()));
                    let (na, nb) = (norm(&self.d1.acc[a]), norm(&self.d1.acc[b]));
                    na.partial_cmp(&nb).unwrap_or(std::cmp::Ordering::Equal)
                })
                .unwrap_or(0);
            return Err(blow(
                k,
                format!("has the largest acceleration and the time step collapsed to {dt:e} s"),
            ));
        }
        // The first offender (lowest index): the chunks in parallel, each tested whole without
        // branches (one dynamic call of the boundary per chunk), then the first bad chunk
        // particle by particle; then what is wrong with it.
        let sound = |k: usize| {
            let (x, v, r) = (&s.pos[k], &s.vel[k], s.rho[k]);
            x.iter().all(|c| c.is_finite())
                && v.iter().all(|c| c.is_finite())
                && r.is_finite()
                && r > T::zero()
                && self.model.boundary.as_ref().is_none_or(|b| b.contains(x))
        };
        let chunk_sound = |c: usize| {
            let at = c * CHECK_CHUNK..((c + 1) * CHECK_CHUNK).min(s.len());
            let finite = s.pos[at.clone()]
                .iter()
                .zip(&s.vel[at.clone()])
                .zip(&s.rho[at.clone()])
                .fold(true, |ok, ((x, v), &r)| {
                    let mut good = r.is_finite() & (r > T::zero());
                    for k in 0..D {
                        good &= x[k].is_finite() & v[k].is_finite();
                    }
                    ok & good
                });
            finite
                && self
                    .model
                    .boundary
                    .as_ref()
                    .is_none_or(|b| b.first_outside(&s.pos[at]).is_none())
        };
        let Some(c) = (0..s.len().div_ceil(CHECK_CHUNK))
            .into_par_iter()
            .with_min_len(LIGHT_LOOP_MIN / CHECK_CHUNK)
            .position_first(|c| !chunk_sound(c))
        else {
            return Ok(());
        };
        let chunk = c * CHECK_CHUNK..((c + 1) * CHECK_CHUNK).min(s.len());
        let k = chunk
            .clone()
            .find(|&k| !sound(k))
            .expect("the chunk holds an unsound particle");
        let (x, v, r) = (s.pos[k], s.vel[k], s.rho[k]);
        if !x.iter().all(|c| c.is_finite()) {
            return Err(blow(
                k,
                format!("has a non-finite position {:?}", x.map(|c| c.f64())),
            ));
        }
        if !v.iter().all(|c| c.is_finite()) {
            return Err(blow(
                k,
                format!("has a non-finite velocity {:?}", v.map(|c| c.f64())),
            ));
        }
        if !(r.is_finite() && r > T::zero()) {
            return Err(blow(
                k,
                format!("has density {} (not finite and positive)", r.f64()),
            ));
        }
        if let Some(b) = &self.model.boundary {
            if !b.contains(&x) {
                let at: Vec<String> = x.iter().map(|c| format!("{:.4}", c.f64())).collect();
                return Err(blow(
                    k,
                    format!("left the {} at ({}) m", b.name(), at.join(", ")),
                ));
            }
        }
        Ok(())
    }
}

/// Particles per chunk of the state's check after each step.
const CHECK_CHUNK: usize = 2048;

/// Runs `f` on a thread of rayon's global pool and returns its result (directly when called
/// from one).
///
/// A parallel loop started from a thread outside the pool hands its work to the pool and
/// sleeps until it is done: two thread wake-ups per loop. A loop over 12 800 `f64` of a few ns
/// each took 18–20 µs on average from the main thread of a 2-core machine, against 2.2–2.6 µs
/// from a worker (one thread alone: 2 µs). A step runs a dozen or more parallel loops; run on
/// the pool, it pays the hand-over once. The work and its results are the same.
pub fn on_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    rayon::scope(|_| f())
}

/// `|a − b|²` (the skin test's measure).
#[inline(always)]
fn dist2<T: Real, const D: usize>(a: &[T; D], b: &[T; D]) -> T {
    let e = super::forces::diff(a, b);
    super::forces::dot(&e, &e)
}
