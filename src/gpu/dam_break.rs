//! The `--gpu` dam break: [`GpuBackend`] puts [`GpuSimulation`] behind the fluid's
//! [`Backend`] trait, so the one driver of `crate::cases::dam_break` runs it and writes the
//! same outputs as on the CPU (`summary.json` with `backend: "gpu"` and the adapter's name,
//! `series.csv`, snapshots, `tables.md`, VTU frames); [`run`] adds `timings.csv` and the paper's
//! Figure 4 (`timings.png`, drawn by `crate::report::timing`), and `gpu.json` (adapter, compute
//! time without the host's diagnostics, per-batch timings).
//!
//! The device takes batches of up to `batch` steps per submission and the state is read back
//! after each, so diagnostics are sampled once per batch (`series.csv` has a row every `batch`
//! steps, not `diag_every`); a batch stops at each snapshot time (and, with VTK on, at each
//! frame time), so the snapshot shows the state just past it, as on the CPU.

use super::device::{GpuContext, GpuError};
use super::sim::{GpuSimulation, GpuTimings};
use crate::cases::dam_break::geometry::water_column;
use crate::cases::dam_break::{RunOptions, RunResult, drive_with};
use crate::fluid::backend::{Backend, Counters};
use crate::fluid::params::Params;
use crate::fluid::sim::FluidError;
use crate::fluid::state::State;
use crate::io::{IoFailure, write_file};
use crate::neighbors::NeighborList;
use crate::report::timing::write_timings;
use std::path::Path;

/// Default steps per submission (and per diagnostic sample).
pub const DEFAULT_BATCH: u32 = 50;

/// A GPU run: the driver's result and the per-batch timings.
#[derive(Debug)]
pub struct GpuRun {
    /// Summary, series, final state and error, as on the CPU.
    pub result: RunResult,
    /// Timings of every batch (Figure 4).
    pub batches: Vec<GpuTimings>,
}

/// The GPU simulation as a [`Backend`]: batches of steps, the state read back after each.
pub struct GpuBackend {
    /// The device simulation.
    pub gpu: GpuSimulation,
    /// The state last read back.
    pub state: State<f32>,
    /// Steps per submission.
    pub batch: u32,
}

impl GpuBackend {
    /// A backend for `params` on the device of `ctx`, at the initial water column.
    pub fn new(ctx: &GpuContext, params: &Params, batch: u32) -> Result<Self, GpuError> {
        let state = water_column::<f32, 2>(params);
        let gpu = GpuSimulation::new(ctx, params, &state)?;
        Ok(GpuBackend {
            gpu,
            state,
            batch: batch.max(1),
        })
    }

    fn backend_error(&self, e: GpuError) -> FluidError {
        match e {
            GpuError::Fluid(e) => e,
            e => FluidError::Backend {
                step: self.gpu.step,
                time: self.gpu.time,
                message: e.to_string(),
            },
        }
    }
}

impl Backend for GpuBackend {
    type Scalar = f32;
    fn name(&self) -> &'static str {
        "gpu"
    }
    fn adapter(&self) -> Option<String> {
        Some(self.gpu.adapter_name().to_string())
    }
    fn batch(&self) -> usize {
        self.batch as usize
    }
    /// The device's clock is f32 (compensated): a relative tolerance.
    fn tolerance(&self, target: f64) -> f64 {
        1e-6 * target.max(1.0)
    }
    fn start(&mut self) -> Result<(), FluidError> {
        Ok(())
    }
    fn advance(&mut self, t_stop: f64, max_steps: usize) -> Result<usize, FluidError> {
        let k = self
            .gpu
            .steps_to(t_stop, max_steps.min(u32::MAX as usize) as u32);
        let r = self.gpu.run_batch_with_state(k, t_stop);
        // Read the state back whatever happened: a failed batch keeps what it computed.
        match self.gpu.last_state.take() {
            Some(s) => self.state = s,
            None => match self.gpu.read_state() {
                Ok(s) => self.state = s,
                Err(e) if r.is_ok() => return Err(self.backend_error(e)),
                Err(_) => {}
            },
        }
        r.map_err(|e| self.backend_error(e))
    }
    fn time(&self) -> f64 {
        self.gpu.time
    }
    fn steps(&self) -> usize {
        self.gpu.step
    }
    fn last_dt(&self) -> f64 {
        self.gpu.last_dt
    }
    fn state(&self) -> &State<f32> {
        &self.state
    }
    fn neighbor_list(&self) -> Option<&NeighborList> {
        None
    }
    fn counters(&self) -> Counters {
        Counters {
            timings: self.gpu.timings,
            mls_fallbacks: self.gpu.fallbacks,
            sph_fallbacks: self.gpu.sph_fallbacks,
            neighbor_builds: self.gpu.builds,
            predictor_builds: 0,
            // Two force evaluations of every particle per step, as on the CPU.
            evaluations: 2 * self.gpu.step * self.gpu.len(),
        }
    }
}

/// Runs the dam break of `params` on the device of `ctx` through the cases' driver and writes
/// its outputs under `opts.out_dir/<method>/`, with `timings.csv`, `timings.png` and
/// `gpu.json`. A run that fails on the way (blow-up, singular matrix, a device error) writes its
/// outputs and returns them with the error, as on the CPU.
pub fn run(
    ctx: &GpuContext,
    params: &Params,
    opts: &RunOptions,
    batch: u32,
) -> Result<GpuRun, GpuError> {
    params
        .validate()
        .and_then(|()| crate::cases::dam_break::resources::check_memory(params))
        .map_err(|e| GpuError::Fluid(FluidError::Config(e)))?;
    let mut b = GpuBackend::new(ctx, params, batch)?;
    let method = params.numerics.method.name();
    // Figure 4 and gpu.json go into the run's folder before it is published.
    let extra = |b: &GpuBackend, dir: &Path, result: &RunResult| -> Result<(), IoFailure> {
        let gpu = &b.gpu;
        let device = format!("{} (GPU, f32)", gpu.adapter_name());
        write_timings(dir, &[(method, &gpu.batches)], &device)?;
        let compute: f64 = gpu.batches.iter().map(|b| b.wall).sum();
        let info = serde_json::json!({
            "adapter": gpu.adapter_name(),
            "device_type": format!("{:?}", ctx.device_type),
            "timestamps": ctx.timestamps,
            "n_fluid": gpu.len(),
            "steps": gpu.step,
            "batch": batch,
            "wall_s": result.summary.wall_s,
            "compute_s": compute,
            "particle_steps_per_s_compute": if compute > 0.0 { gpu.len() as f64 * gpu.step as f64 / compute } else { 0.0 },
            "timings_s": gpu.timings,
            "batches": gpu.batches,
        });
        let p = dir.join("gpu.json");
        write_file(&p, serde_json::to_string_pretty(&info).unwrap().as_bytes())
    };
    let result = drive_with(&mut b, params, opts, extra).map_err(GpuError::Fluid)?;
    let gpu = &b.gpu;
    Ok(GpuRun {
        result: RunResult {
            timing_samples: vec![],
            ..result
        },
        batches: gpu.batches.clone(),
    })
}
