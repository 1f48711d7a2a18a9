//! [`GpuSimulation`]: one run on the device — the pipelines of [`pipelines`](super::pipelines)
//! over the buffers of [`buffers`](super::buffers), batches of steps, readback, timestamps.

use super::buffers::{
    Buffers, CONTROL_BYTES, DERIV_BYTES, FLAG_BYTES, PARTICLE_BYTES, RED_BYTES, particles_of,
    state_of, submit_and_read,
};
use super::device::{GpuContext, GpuError};
use super::flags::Flags;
use super::layout::{Control, GpuParticle, SimParams};
use super::pipelines::Eval;
use super::pipelines::cells::Cells;
use super::pipelines::forces::Forces;
use super::pipelines::integrate::Integrate;
use super::pipelines::probe::{Probe, neighbor_tags};
use super::shared::{flag, red};
use crate::fluid::params::Params;
use crate::fluid::sim::{FluidError, Timings};
use crate::fluid::state::State;
use std::time::Instant;

pub use super::buffers::MAX_BATCH;
pub use super::pipelines::probe::{GhostTag, PROBE_MAX_NB};
pub use super::uniform::sim_params;

/// The passes of a step, each with two timestamps (begin, end).
const PASSES: [&str; 6] = [
    "neighbours 1",
    "forces 1",
    "predictor",
    "neighbours 2",
    "forces 2",
    "corrector",
];
/// Timestamp queries per step.
const QUERIES_PER_STEP: u32 = 2 * PASSES.len() as u32;

/// Timings of one batch of steps, from timestamp queries (s).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct GpuTimings {
    /// Simulated time at the end of the batch (s).
    pub t: f64,
    /// Steps in the batch.
    pub steps: usize,
    /// Cell sort (two per step).
    pub neighbors: f64,
    /// Force evaluations (two per step).
    pub forces: f64,
    /// Time step, predictor and corrector.
    pub integrate: f64,
    /// Wall-clock time of the batch on the host, readback included.
    pub wall: f64,
}

/// The device side of a run: buffers, pipelines and the host's view of the clock.
pub struct GpuSimulation {
    ctx: GpuContext,
    /// The run's parameters.
    pub params: Params,
    /// The constants uploaded to the device.
    pub sp: SimParams,
    n: u32,
    buffers: Buffers,
    cells: Cells,
    forces: Forces,
    integrate: Integrate,
    probe: Probe,
    queries: Option<(wgpu::QuerySet, wgpu::Buffer)>,
    /// Simulated time (s), the sum of the device's Δt in f64.
    pub time: f64,
    /// Steps taken.
    pub step: usize,
    /// The last step's Δt (s).
    pub last_dt: f64,
    /// Cumulative timings per phase (s), from timestamps (zero without them).
    pub timings: Timings,
    /// Per-batch timings.
    pub batches: Vec<GpuTimings>,
    /// MLS rows solved by the pseudo-inverse after an LDLᵀ failure.
    pub fallbacks: usize,
    /// Particle evaluations that used plain SPH (fewer than `min_mls_neighbors` neighbours at
    /// `min_mls_offset · h_mls` or more).
    pub sph_fallbacks: usize,
    /// Cell sorts so far (two per step).
    pub builds: usize,
    /// The state read back with the last batch of [`run_batch_with_state`](Self::run_batch_with_state).
    pub last_state: Option<State<f32>>,
}

impl GpuSimulation {
    /// Uploads `state` (any order; particle `id` k goes to slot k) and builds the pipelines.
    pub fn new(ctx: &GpuContext, params: &Params, state: &State<f32>) -> Result<Self, GpuError> {
        params
            .validate()
            .map_err(|e| GpuError::Fluid(FluidError::Config(e)))?;
        let n = state.len();
        if n == 0 {
            return Err(GpuError::Limits("no fluid particles".into()));
        }
        let parts = particles_of(state)?;
        let sp = sim_params(params, state)?;
        let d = &ctx.device;
        let max_bytes = d.limits().max_storage_buffer_binding_size;
        if (n as u64) * PARTICLE_BYTES > max_bytes {
            return Err(GpuError::Limits(format!(
                "{n} particles need {} bytes per buffer, over this adapter's storage binding limit of {max_bytes}",
                n as u64 * PARTICLE_BYTES
            )));
        }
        let buffers = Buffers::new(d, &sp, &parts);
        let n = n as u32;
        let method = params.numerics.method;
        let cells = Cells::new(d, method, &buffers, sp.n_cells, n);
        let forces = Forces::new(d, method, &buffers, n);
        let integrate = Integrate::new(d, method, &buffers, n);
        let probe = Probe::new(d, method, n);
        let queries = ctx.timestamps.then(|| {
            let count = QUERIES_PER_STEP * MAX_BATCH;
            (
                d.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count,
                }),
                d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamps"),
                    size: count as u64 * 8,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
            )
        });
        Ok(GpuSimulation {
            ctx: ctx.clone(),
            params: params.clone(),
            sp,
            n,
            buffers,
            cells,
            forces,
            integrate,
            probe,
            queries,
            time: 0.0,
            step: 0,
            last_dt: 0.0,
            timings: Timings::default(),
            batches: vec![],
            fallbacks: 0,
            sph_fallbacks: 0,
            builds: 0,
            last_state: None,
        })
    }

    /// The adapter's name.
    pub fn adapter_name(&self) -> &str {
        &self.ctx.adapter_name
    }

    /// Number of fluid particles.
    pub fn len(&self) -> usize {
        self.n as usize
    }

    /// True when there are no particles (never: [`GpuSimulation::new`] refuses that).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    fn timestamp_writes(&self, q: Option<u32>) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        match (&self.queries, q) {
            (Some((qs, _)), Some(q)) => Some(wgpu::ComputePassTimestampWrites {
                query_set: qs,
                beginning_of_pass_write_index: Some(q),
                end_of_pass_write_index: Some(q + 1),
            }),
            _ => None,
        }
    }

    /// The six passes of a step (timestamps from query `q` on, two per pass, when given).
    fn encode_step(&self, enc: &mut wgpu::CommandEncoder, q: Option<u32>) {
        {
            let mut p = self.pass(enc, q, 0);
            self.integrate.encode_begin(&mut p);
            self.cells.encode(&mut p, Eval::State);
        }
        self.forces.encode(&mut self.pass(enc, q, 1), Eval::State);
        self.integrate.encode_predictor(&mut self.pass(enc, q, 2));
        self.cells
            .encode(&mut self.pass(enc, q, 3), Eval::Predicted);
        self.forces
            .encode(&mut self.pass(enc, q, 4), Eval::Predicted);
        self.integrate.encode_corrector(&mut self.pass(enc, q, 5));
    }

    /// Pass `k` of a step ([`PASSES`]), with its timestamps when the step's first query `q` is
    /// given.
    fn pass<'e>(
        &'e self,
        enc: &'e mut wgpu::CommandEncoder,
        q: Option<u32>,
        k: usize,
    ) -> wgpu::ComputePass<'e> {
        enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(PASSES[k]),
            timestamp_writes: self.timestamp_writes(q.map(|q| q + 2 * k as u32)),
        })
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
    }

    fn read(
        &self,
        enc: wgpu::CommandEncoder,
        bufs: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>, GpuError> {
        submit_and_read(&self.ctx, enc, bufs)
    }

    fn set_stop(&mut self, t_stop: f64) {
        self.sp.t_stop = t_stop as f32;
        self.ctx
            .queue
            .write_buffer(&self.buffers.params, 0, bytemuck::bytes_of(&self.sp));
    }

    /// About how many steps reach `t` from the current time (at least 1, at most `max`): from
    /// the last Δt, or before the first step from the acoustic bound `Δt ≤ k h / c_s`, so that a
    /// batch that stops at `t` is not padded with many idle steps.
    pub fn steps_to(&self, t: f64, max: u32) -> u32 {
        let left = t.min(self.params.case.t_end) - self.time;
        let dt = if self.last_dt > 0.0 {
            self.last_dt
        } else {
            self.params.numerics.cfl * self.params.numerics.h / self.params.sound_speed()
        };
        if !(left > 0.0 && dt > 0.0) {
            return 1;
        }
        ((left / dt * 1.02).ceil() + 1.0).clamp(1.0, max.max(1) as f64) as u32
    }

    /// Takes up to `max_steps` steps (≤ [`MAX_BATCH`]) in one submission, stopping early once
    /// the clock reaches `t_stop` or `t_end`, then reads back the clock, the errors and the
    /// timestamps. Returns the steps taken; an error of the run (blow-up, singular MLS matrix)
    /// comes back as [`GpuError::Fluid`], with the state left at the failing step.
    pub fn run_batch(&mut self, max_steps: u32, t_stop: f64) -> Result<usize, GpuError> {
        self.batch(max_steps, t_stop, false)
    }

    /// [`run_batch`](Self::run_batch), and the state at the end of the batch copied back in the
    /// same submission, into [`last_state`](Self::last_state) (also when the batch fails).
    pub fn run_batch_with_state(&mut self, max_steps: u32, t_stop: f64) -> Result<usize, GpuError> {
        self.batch(max_steps, t_stop, true)
    }

    fn batch(&mut self, max_steps: u32, t_stop: f64, with_state: bool) -> Result<usize, GpuError> {
        let t0 = Instant::now();
        let k = max_steps.clamp(1, MAX_BATCH);
        self.set_stop(t_stop.min(self.params.case.t_end));
        // Reset the batch's step counter.
        self.ctx.queue.write_buffer(
            &self.buffers.control,
            std::mem::offset_of!(Control, batch_step) as u64,
            bytemuck::bytes_of(&0u32),
        );
        let mut enc = self.encoder();
        for s in 0..k {
            self.encode_step(
                &mut enc,
                self.queries.as_ref().map(|_| QUERIES_PER_STEP * s),
            );
        }
        let b = &self.buffers;
        let mut bufs: Vec<(&wgpu::Buffer, u64)> = vec![
            (&b.control, CONTROL_BYTES),
            (&b.flags, FLAG_BYTES),
            (&b.dt_log, k as u64 * 4),
        ];
        if with_state {
            bufs.push((&b.state, self.n as u64 * PARTICLE_BYTES));
        }
        if let Some((qs, resolve)) = &self.queries {
            enc.resolve_query_set(qs, 0..QUERIES_PER_STEP * k, resolve, 0);
            bufs.push((resolve, (QUERIES_PER_STEP * k) as u64 * 8));
        }
        let mut out = self.read(enc, &bufs)?;
        if with_state {
            let parts: Vec<GpuParticle> = bytemuck::pod_collect_to_vec(&out.remove(3));
            self.last_state = Some(state_of(&parts));
        }
        let control: Control = bytemuck::pod_read_unaligned(&out[0][..CONTROL_BYTES as usize]);
        let flags = Flags(bytemuck::pod_collect_to_vec(&out[1]));
        let dts: Vec<f32> = bytemuck::pod_collect_to_vec(&out[2]);
        let taken = control.batch_step as usize;
        for &dt in &dts[..taken.min(dts.len())] {
            self.time += dt as f64;
            self.last_dt = dt as f64;
        }
        self.step = control.step as usize;
        self.builds += 2 * taken;
        self.fallbacks = flags.get(flag::FALLBACKS) as usize;
        self.sph_fallbacks = flags.get(flag::SPH) as usize;
        let mut bt = GpuTimings {
            t: self.time,
            steps: taken,
            ..Default::default()
        };
        if out.len() > 3 {
            let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(&out[3]);
            let period = self.ctx.queue.get_timestamp_period() as f64 * 1e-9;
            // Steps after the last one taken were idle: count the taken ones (and the failing
            // one, if any).
            let counted = (taken + flags.failed() as usize).min(k as usize);
            let per_step = QUERIES_PER_STEP as usize;
            for s in 0..counted {
                // The duration of pass p of step s (PASSES).
                let span = |p: usize| {
                    let a = ticks[per_step * s + 2 * p];
                    let b = ticks[per_step * s + 2 * p + 1];
                    b.saturating_sub(a) as f64 * period
                };
                bt.neighbors += span(0) + span(3);
                bt.forces += span(1) + span(4);
                bt.integrate += span(2) + span(5);
            }
        }
        bt.wall = t0.elapsed().as_secs_f64();
        self.timings.neighbors += bt.neighbors;
        self.timings.forces += bt.forces;
        self.timings.integrate += bt.integrate;
        self.batches.push(bt);
        if flags.failed() {
            return Err(GpuError::Fluid(self.error_of(&flags)?));
        }
        Ok(taken)
    }

    fn error_of(&self, flags: &Flags) -> Result<FluidError, GpuError> {
        flags.error(self.time, self.sp.eps, || self.read_derivs())
    }

    /// The fluid particles, in id order (`id[k] = k`).
    pub fn read_state(&self) -> Result<State<f32>, GpuError> {
        let out = self.read(
            self.encoder(),
            &[(&self.buffers.state, self.n as u64 * PARTICLE_BYTES)],
        )?;
        let parts: Vec<GpuParticle> = bytemuck::pod_collect_to_vec(&out[0]);
        Ok(state_of(&parts))
    }

    fn read_derivs(&self) -> Result<Vec<[f32; 4]>, GpuError> {
        let out = self.read(
            self.encoder(),
            &[(&self.buffers.d1, self.n as u64 * DERIV_BYTES)],
        )?;
        Ok(bytemuck::pod_collect_to_vec(&out[0]))
    }

    /// One force evaluation at the current state (cell sort and forces only, nothing advances):
    /// `(dv/dt, dρ/dt)` per particle in id order, and the maxima `[|a|, |μ|, ν, c]`.
    pub fn derivatives(&mut self) -> Result<(Vec<[f32; 3]>, [f32; 4]), GpuError> {
        self.set_stop(1e30);
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("derivatives"),
                timestamp_writes: None,
            });
            self.integrate.encode_begin(&mut pass);
            self.cells.encode(&mut pass, Eval::State);
            self.forces.encode(&mut pass, Eval::State);
        }
        let b = &self.buffers;
        let out = self.read(
            enc,
            &[
                (&b.d1, self.n as u64 * DERIV_BYTES),
                (&b.red, RED_BYTES),
                (&b.flags, FLAG_BYTES),
            ],
        )?;
        self.ctx
            .queue
            .write_buffer(&b.red, 0, &[0u8; RED_BYTES as usize]);
        let d: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&out[0]);
        let maxima: Vec<u32> = bytemuck::pod_collect_to_vec(&out[1]);
        let flags = Flags(bytemuck::pod_collect_to_vec(&out[2]));
        if flags.failed() {
            return Err(GpuError::Fluid(self.error_of(&flags)?));
        }
        Ok((
            d.iter().map(|v| [v[0], v[1], v[2]]).collect(),
            [red::ACC, red::MU, red::NU, red::SOUND].map(|k| f32::from_bits(maxima[k as usize])),
        ))
    }

    /// A probe after the cell sort of the current state: its outputs, read back.
    fn run_probe(&mut self, stencils: bool) -> Result<Vec<Vec<u8>>, GpuError> {
        self.set_stop(1e30);
        self.probe.bind(&self.ctx.device, &self.buffers);
        let p = self.probe.bound();
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("probe"),
                timestamp_writes: None,
            });
            self.integrate.encode_begin(&mut pass);
            self.cells.encode(&mut pass, Eval::State);
            p.encode(&mut pass, stencils);
        }
        self.read(enc, &p.outputs(stencils))
    }

    /// The neighbours (within `2h`, self included) of every fluid particle as the pair loops
    /// visit them: `(id, mx, my)` with the mirror walls of a ghost (0, 0 for a fluid particle),
    /// in id order, unsorted. Rows longer than [`PROBE_MAX_NB`] are truncated.
    pub fn probe_neighbors(&mut self) -> Result<Vec<Vec<GhostTag>>, GpuError> {
        let out = self.run_probe(false)?;
        let count: Vec<u32> = bytemuck::pod_collect_to_vec(&out[0]);
        let list: Vec<u32> = bytemuck::pod_collect_to_vec(&out[1]);
        let state = self.read_state()?;
        Ok(neighbor_tags(&count, &list, &state.pos, &self.sp))
    }

    /// The MLS stencil of every particle applied to the velocity components `u`, `v`:
    /// `[∂x u, ∂y u, ∇²u, status, ∂x v, ∂y v, ∇²v, in_support]` in id order (status as
    /// [`shared::mls_status`](super::shared::mls_status): 0 LDLᵀ, 1 fallback, 2 Jacobi,
    /// 3 singular, 4 non-finite).
    pub fn probe_stencils(&mut self) -> Result<Vec<[f32; 8]>, GpuError> {
        let out = self.run_probe(true)?;
        Ok(bytemuck::pod_collect_to_vec(&out[0]))
    }
}
