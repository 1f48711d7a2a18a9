//! The interface a case's driver runs a simulation through, whatever computes it: the CPU
//! [`Simulation`] here, the GPU's `GpuSimulation` (in `crate::gpu`).
//!
//! A driver calls [`Backend::start`] once, then [`Backend::advance`] until the end time, and
//! between calls reads the state ([`Backend::state`]) for its diagnostics, snapshots and
//! frames. A backend that takes one step per call (`batch() == 1`, the CPU) is sampled every
//! `diag_every` steps; one that takes batches (the GPU, which reads its state back once per
//! batch) is sampled after every batch.

use super::sim::{FluidError, Simulation, Timings};
use super::state::State;
use crate::Real;
use crate::mls::{Dim, MlsDim};
use crate::neighbors::NeighborList;

/// Counters of a run, for its summary.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Counters {
    /// Cumulative phase timings (s).
    pub timings: Timings,
    /// MLS rows solved by the pseudo-inverse after an LDLᵀ failure.
    pub mls_fallbacks: usize,
    /// Particle evaluations that used plain SPH (too few MLS neighbours).
    pub sph_fallbacks: usize,
    /// Neighbour-list builds at the start of a step.
    pub neighbor_builds: usize,
    /// Extra builds inside a step, for the predictor's positions (a particle moved beyond the
    /// skin within the step; the next step then builds again).
    pub predictor_builds: usize,
    /// Particle evaluations of the forces (fluid particles × force evaluations): the
    /// denominator of the fallback fractions.
    pub evaluations: usize,
}

/// A simulation in `D` dimensions a driver can advance and observe.
pub trait Backend<const D: usize = 2> {
    /// The scalar of its state (`f64` or `f32`).
    type Scalar: Real;
    /// `cpu` or `gpu` (in `summary.json`).
    fn name(&self) -> &'static str;
    /// `f64` or `f32`.
    fn precision(&self) -> &'static str {
        Self::Scalar::NAME
    }
    /// The device's name, where there is one.
    fn adapter(&self) -> Option<String> {
        None
    }
    /// Steps per [`advance`](Self::advance) call at most (1: one step at a time).
    fn batch(&self) -> usize;
    /// How close to a target time the clock counts as having reached it (s).
    fn tolerance(&self, target: f64) -> f64;
    /// Prepares the first step (neighbour list, ghosts).
    fn start(&mut self) -> Result<(), FluidError>;
    /// Takes up to `max_steps` steps, stopping once the clock reaches `t_stop`; returns the
    /// steps taken. After an error the state is the last one the backend could read.
    fn advance(&mut self, t_stop: f64, max_steps: usize) -> Result<usize, FluidError>;
    /// Simulated time (s).
    fn time(&self) -> f64;
    /// Steps taken.
    fn steps(&self) -> usize;
    /// The last step's Δt (s).
    fn last_dt(&self) -> f64;
    /// The current state of the fluid particles.
    fn state(&self) -> &State<Self::Scalar, D>;
    /// A neighbour list over the state's particles (ghosts after them, if any) reaching at least
    /// `2h`, when the backend has one at hand.
    fn neighbor_list(&self) -> Option<&NeighborList>;
    /// Counters for the summary.
    fn counters(&self) -> Counters;
}

impl<T: Real, const D: usize> Backend<D> for Simulation<T, D>
where
    Dim<D>: MlsDim<D>,
{
    type Scalar = T;
    fn name(&self) -> &'static str {
        "cpu"
    }
    fn batch(&self) -> usize {
        1
    }
    fn tolerance(&self, _target: f64) -> f64 {
        1e-12
    }
    fn start(&mut self) -> Result<(), FluidError> {
        self.prepare()
    }
    fn advance(&mut self, t_stop: f64, max_steps: usize) -> Result<usize, FluidError> {
        let mut taken = 0;
        while taken < max_steps && self.time < t_stop - 1e-12 {
            Simulation::step(self)?;
            taken += 1;
        }
        Ok(taken)
    }
    fn time(&self) -> f64 {
        self.time
    }
    fn steps(&self) -> usize {
        self.step
    }
    fn last_dt(&self) -> f64 {
        self.last_dt
    }
    fn state(&self) -> &State<T, D> {
        &self.state
    }
    fn neighbor_list(&self) -> Option<&NeighborList> {
        Some(&self.nl)
    }
    fn counters(&self) -> Counters {
        Counters {
            timings: self.timings,
            mls_fallbacks: self.fallbacks,
            sph_fallbacks: self.sph_fallbacks,
            neighbor_builds: self.builds,
            predictor_builds: self.predictor_builds,
            evaluations: self.evaluations,
        }
    }
}
