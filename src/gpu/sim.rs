//! [`GpuSimulation`]: the device buffers and pipelines of one run, batches of steps, readback.

use super::device::{GpuContext, GpuError};
use super::layout::{Control, GpuParticle, GpuSorted, ScanLevel, SimParams};
use super::shaders::{Shader, WORKGROUP_SIZE, source};
use super::shared::{self, error, flag, probe, red};
use crate::fluid::forces::ForceError;
use crate::fluid::params::{Method, MlsPressure, Params, WallSlip};
use crate::fluid::sim::{FluidError, Timings};
use crate::fluid::state::State;
use crate::solve::SolveError;
use std::borrow::Cow;
use std::time::Instant;
use wgpu::util::DeviceExt;

/// Most steps in one submission (12 timestamps per step in one query set of ≤ 4096).
pub const MAX_BATCH: u32 = 256;
/// Neighbours kept per particle by the neighbour-list probe.
pub const PROBE_MAX_NB: usize = probe::MAX_NB as usize;

/// A neighbour as `(id, mx, my)`: the particle and the walls its ghost is mirrored through
/// (`0, 0` for the particle itself), as `fluid::walls::Ghost`.
pub type GhostTag = (u32, i8, i8);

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

#[derive(Clone, Copy)]
enum Access {
    Uniform,
    Read,
    Write,
}

fn bind_layout(device: &wgpu::Device, label: &str, access: &[Access]) -> wgpu::BindGroupLayout {
    let entries: Vec<wgpu::BindGroupLayoutEntry> = access
        .iter()
        .enumerate()
        .map(|(k, a)| wgpu::BindGroupLayoutEntry {
            binding: k as u32,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: match a {
                    Access::Uniform => wgpu::BufferBindingType::Uniform,
                    Access::Read => wgpu::BufferBindingType::Storage { read_only: true },
                    Access::Write => wgpu::BufferBindingType::Storage { read_only: false },
                },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        })
        .collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

fn bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    buffers: &[&wgpu::Buffer],
) -> wgpu::BindGroup {
    let entries: Vec<wgpu::BindGroupEntry> = buffers
        .iter()
        .enumerate()
        .map(|(k, b)| wgpu::BindGroupEntry {
            binding: k as u32,
            resource: b.as_entire_binding(),
        })
        .collect();
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: None,
        layout,
        entries: &entries,
    })
}

struct Module {
    layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
}

impl Module {
    fn new(device: &wgpu::Device, shader: Shader, method: Method, access: &[Access]) -> Self {
        let label = format!("{shader:?}");
        let layout = bind_layout(device, &label, access);
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(&label),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&label),
            source: wgpu::ShaderSource::Wgsl(Cow::Owned(source(shader, method))),
        });
        Module {
            layout,
            pipeline_layout,
            module,
        }
    }
    fn pipeline(&self, device: &wgpu::Device, entry: &str) -> wgpu::ComputePipeline {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&self.pipeline_layout),
            module: &self.module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
    }
}

/// Workgroups for `n` threads, spread over y beyond the per-dimension limit.
fn groups(n: u32) -> (u32, u32) {
    let g = n.div_ceil(WORKGROUP_SIZE).max(1);
    if g <= 65535 {
        (g, 1)
    } else {
        (65535, g.div_ceil(65535))
    }
}

fn dispatch(pass: &mut wgpu::ComputePass, p: &wgpu::ComputePipeline, bg: &wgpu::BindGroup, n: u32) {
    let (x, y) = groups(n);
    pass.set_pipeline(p);
    pass.set_bind_group(0, bg, &[]);
    pass.dispatch_workgroups(x, y, 1);
}

fn dispatch_one(pass: &mut wgpu::ComputePass, p: &wgpu::ComputePipeline, bg: &wgpu::BindGroup) {
    pass.set_pipeline(p);
    pass.set_bind_group(0, bg, &[]);
    pass.dispatch_workgroups(1, 1, 1);
}

struct Probe {
    pl_neighbors: wgpu::ComputePipeline,
    pl_stencils: wgpu::ComputePipeline,
    count: wgpu::Buffer,
    list: wgpu::Buffer,
    mls: wgpu::Buffer,
    bg: wgpu::BindGroup,
}

/// The device side of a run: buffers, pipelines and the host's view of the clock.
pub struct GpuSimulation {
    ctx: GpuContext,
    /// The run's parameters.
    pub params: Params,
    /// The constants uploaded to the device.
    pub sp: SimParams,
    n: u32,
    b_params: wgpu::Buffer,
    b_control: wgpu::Buffer,
    b_state: wgpu::Buffer,
    b_d1: wgpu::Buffer,
    b_red: wgpu::Buffer,
    b_flags: wgpu::Buffer,
    b_dt_log: wgpu::Buffer,
    b_cells: wgpu::Buffer,
    b_sorted: wgpu::Buffer,
    b_sorted_id: wgpu::Buffer,
    scan_bgs: Vec<(wgpu::BindGroup, u32)>,
    pl_clear: wgpu::ComputePipeline,
    pl_count: wgpu::ComputePipeline,
    pl_scan_block: wgpu::ComputePipeline,
    pl_scan_add: wgpu::ComputePipeline,
    pl_scatter: wgpu::ComputePipeline,
    pl_sort_cells: wgpu::ComputePipeline,
    pl_forces: wgpu::ComputePipeline,
    pl_begin: wgpu::ComputePipeline,
    pl_dt1: wgpu::ComputePipeline,
    pl_predict: wgpu::ComputePipeline,
    pl_dt2: wgpu::ComputePipeline,
    pl_correct: wgpu::ComputePipeline,
    pl_finish: wgpu::ComputePipeline,
    bg_count: [wgpu::BindGroup; 2],
    bg_scatter: [wgpu::BindGroup; 2],
    bg_forces: [wgpu::BindGroup; 2],
    bg_integrate: wgpu::BindGroup,
    probe_module: Module,
    probe: Option<Probe>,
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
    /// Particle evaluations that used plain SPH (fewer than `min_mls_neighbors` neighbours).
    pub sph_fallbacks: usize,
    /// Cell sorts so far (two per step).
    pub builds: usize,
    /// The state read back with the last batch of [`run_batch_with_state`](Self::run_batch_with_state).
    pub last_state: Option<State<f32>>,
}

fn state_of(parts: &[GpuParticle]) -> State<f32> {
    State {
        pos: parts.iter().map(|p| p.pos).collect(),
        vel: parts.iter().map(|p| p.vel).collect(),
        rho: parts.iter().map(|p| p.rho).collect(),
        mass: parts.iter().map(|p| p.mass).collect(),
        id: (0..parts.len() as u32).collect(),
    }
}

fn small_int(x: f64) -> i32 {
    if (0.0..=64.0).contains(&x) && x.fract() == 0.0 {
        x as i32
    } else {
        -1
    }
}

/// The device constants of a run (grid from the box, or from the particles without walls).
pub fn sim_params(p: &Params, state: &State<f32>) -> Result<SimParams, GpuError> {
    let h = p.h as f32;
    let mut cs = 2.0 * h;
    let (origin, extent) = if p.walls {
        if p.box_width <= 4.0 * p.h || p.box_height <= 4.0 * p.h {
            return Err(GpuError::Limits(format!(
                "the GPU walls need a box wider and taller than 4h = {} m",
                4.0 * p.h
            )));
        }
        ([0.0f32, 0.0], [p.box_width as f32, p.box_height as f32])
    } else {
        let mut lo = [f32::INFINITY; 2];
        let mut hi = [f32::NEG_INFINITY; 2];
        for x in &state.pos {
            for a in 0..2 {
                lo[a] = lo[a].min(x[a]);
                hi[a] = hi[a].max(x[a]);
            }
        }
        if state.is_empty() {
            lo = [0.0; 2];
            hi = [0.0; 2];
        }
        let m = 4.0 * cs;
        (
            [lo[0] - m, lo[1] - m],
            [hi[0] - lo[0] + 2.0 * m, hi[1] - lo[1] + 2.0 * m],
        )
    };
    // Keep the grid under 2^26 cells.
    while ((extent[0] / cs).ceil() as f64) * ((extent[1] / cs).ceil() as f64) > 6.7e7 {
        cs *= 1.5;
    }
    let nx = ((extent[0] / cs).ceil() as u32).max(1);
    let ny = ((extent[1] / cs).ceil() as u32).max(1);
    let c0 = p.sound_speed() as f32;
    let rho0 = p.rho0 as f32;
    let gamma = p.gamma as f32;
    Ok(SimParams {
        n_fluid: state.len() as u32,
        n_cells: nx * ny,
        grid_nx: nx,
        grid_ny: ny,
        origin,
        cell_size: cs,
        inv_cell: 1.0 / cs,
        h,
        h_mls: p.h_mls() as f32,
        box_w: p.box_width as f32,
        box_h: p.box_height as f32,
        walls: p.walls as u32,
        no_slip: (p.wall_slip == WallSlip::NoSlip) as u32,
        alpha: p.alpha as f32,
        nu: p.nu as f32,
        gravity: p.gravity as f32,
        rho0,
        c0,
        gamma,
        gamma_int: small_int(p.gamma),
        sound_exp_int: small_int((p.gamma - 1.0) * 0.5),
        stiffness: c0 * c0 * rho0 / gamma,
        lj_strength: (p.lj_strength * p.gravity * p.column_height) as f32,
        lj_r0: (p.lj_r0 * p.dp) as f32,
        eps: p.epsilon.map(|e| e as f32).unwrap_or(5.0 * f32::EPSILON),
        solver: shared::solver_code(p.solver),
        cfl: p.cfl as f32,
        t_end: p.t_end as f32,
        t_stop: p.t_end as f32,
        method: shared::method_code(p.method),
        // The difference form everywhere: an indicator threshold no particle reaches.
        surface_lo: match p.mls_pressure {
            MlsPressure::SurfaceSwitch => p.surface_lo as f32,
            MlsPressure::Difference => 1e30,
        },
        surface_hi: match p.mls_pressure {
            MlsPressure::SurfaceSwitch => p.surface_hi as f32,
            MlsPressure::Difference => 2e30,
        },
        mls_visc: p.mls_visc_factor as f32,
        min_mls: p.min_mls_neighbors.min(u32::MAX as usize) as u32,
        diffusion: shared::diffusion_code(p),
        delta: p.diffusion_delta as f32,
        pad1: 0,
        pad2: 0,
        pad3: 0,
    })
}

/// Bytes of the `flags` buffer.
const FLAG_BYTES: u64 = flag::SLOTS as u64 * 4;
/// Bytes of the `red` buffer.
const RED_BYTES: u64 = red::SLOTS as u64 * 4;
/// Bytes of the `control` buffer.
const CONTROL_BYTES: u64 = std::mem::size_of::<Control>() as u64;

/// The recorded error and the counters of the `flags` buffer, by slot ([`flag`]).
struct Flags(Vec<u32>);

impl Flags {
    fn get(&self, slot: u32) -> u32 {
        self.0[slot as usize]
    }
    /// A slot holding `f32` bits.
    fn float(&self, slot: u32) -> f64 {
        f32::from_bits(self.get(slot)) as f64
    }
    fn failed(&self) -> bool {
        self.get(flag::ERRORS) != 0
    }
}

const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::COPY_SRC)
    .union(wgpu::BufferUsages::COPY_DST);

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
        let mut parts = vec![GpuParticle::default(); n];
        let mut seen = vec![false; n];
        for k in 0..n {
            let id = state.id[k] as usize;
            if id >= n || seen[id] {
                return Err(GpuError::Limits(
                    "particle ids must be a permutation of 0..n".into(),
                ));
            }
            seen[id] = true;
            parts[id] = GpuParticle {
                pos: state.pos[k],
                vel: state.vel[k],
                rho: state.rho[k],
                mass: state.mass[k],
                pad: [0.0; 2],
            };
        }
        let sp = sim_params(params, state)?;
        let d = &ctx.device;
        let max_bytes = d.limits().max_storage_buffer_binding_size;
        if (n as u64) * 32 > max_bytes {
            return Err(GpuError::Limits(format!(
                "{n} particles need {} bytes per buffer, over this adapter's storage binding limit of {max_bytes}",
                n * 32
            )));
        }
        let init = |label: &str, bytes: &[u8], usage| {
            d.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents: bytes,
                usage,
            })
        };
        let zeroed = |label: &str, size: u64| {
            d.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: size.max(16),
                usage: STORAGE,
                mapped_at_creation: false,
            })
        };
        let b_params = init(
            "params",
            bytemuck::bytes_of(&sp),
            wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        );
        let b_control = init("control", bytemuck::bytes_of(&Control::default()), STORAGE);
        let b_state = init("state", bytemuck::cast_slice(&parts), STORAGE);
        let b_pred = init("pred", bytemuck::cast_slice(&parts), STORAGE);
        let nb = n as u64;
        let b_d1 = zeroed("d1", nb * 16);
        let b_d2 = zeroed("d2", nb * 16);
        let b_red = zeroed("red", RED_BYTES);
        let b_flags = zeroed("flags", FLAG_BYTES);
        let b_dt_log = zeroed("dt_log", MAX_BATCH as u64 * 4);
        let n_cells = sp.n_cells as u64;
        let b_cells = zeroed("cells", (n_cells + 1) * 4);
        let b_pcell = zeroed("pcell", nb * 4);
        let b_prank = zeroed("prank", nb * 4);
        let b_sorted = zeroed("sorted", nb * std::mem::size_of::<GpuSorted>() as u64);
        let b_sorted_id = zeroed("sorted_id", nb * 4);

        use Access::*;
        let m_count = Module::new(
            d,
            Shader::CellsCount,
            params.method,
            &[Uniform, Read, Read, Write, Write, Write],
        );
        let m_scan = Module::new(
            d,
            Shader::CellsScan,
            params.method,
            &[Uniform, Write, Write],
        );
        let m_scatter = Module::new(
            d,
            Shader::CellsScatter,
            params.method,
            &[Uniform, Read, Read, Read, Read, Read, Write, Write],
        );
        let m_forces = Module::new(
            d,
            Shader::Forces,
            params.method,
            &[Uniform, Read, Read, Read, Read, Write, Write, Write],
        );
        let m_integrate = Module::new(
            d,
            Shader::Integrate,
            params.method,
            &[
                Uniform, Write, Write, Write, Read, Read, Write, Write, Write,
            ],
        );
        let probe_module = Module::new(
            d,
            Shader::Probe,
            params.method,
            &[Uniform, Read, Read, Read, Read, Write, Write, Write],
        );

        // Scan levels: level 0 scans the cell counts, level l + 1 the block sums of level l.
        let mut scan_bgs = vec![];
        let mut data = b_cells.clone();
        let mut len = (n_cells + 1) as u32;
        loop {
            let blocks = len.div_ceil(WORKGROUP_SIZE);
            let sums = zeroed("scan sums", blocks as u64 * 4);
            let u = init(
                "scan level",
                bytemuck::bytes_of(&ScanLevel { len, pad: [0; 3] }),
                wgpu::BufferUsages::UNIFORM,
            );
            scan_bgs.push((bind_group(d, &m_scan.layout, &[&u, &data, &sums]), len));
            if blocks <= 1 {
                break;
            }
            data = sums;
            len = blocks;
        }

        let bg_count = [&b_state, &b_pred].map(|src| {
            bind_group(
                d,
                &m_count.layout,
                &[&b_params, &b_control, src, &b_cells, &b_pcell, &b_prank],
            )
        });
        let bg_scatter = [&b_state, &b_pred].map(|src| {
            bind_group(
                d,
                &m_scatter.layout,
                &[
                    &b_params,
                    &b_control,
                    src,
                    &b_cells,
                    &b_pcell,
                    &b_prank,
                    &b_sorted,
                    &b_sorted_id,
                ],
            )
        });
        let bg_forces = [&b_d1, &b_d2].map(|out| {
            bind_group(
                d,
                &m_forces.layout,
                &[
                    &b_params,
                    &b_control,
                    &b_cells,
                    &b_sorted,
                    &b_sorted_id,
                    out,
                    &b_red,
                    &b_flags,
                ],
            )
        });
        let bg_integrate = bind_group(
            d,
            &m_integrate.layout,
            &[
                &b_params, &b_control, &b_state, &b_pred, &b_d1, &b_d2, &b_red, &b_flags, &b_dt_log,
            ],
        );
        let queries = ctx.timestamps.then(|| {
            let count = 12 * MAX_BATCH;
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
            pl_clear: m_count.pipeline(d, "clear"),
            pl_count: m_count.pipeline(d, "count"),
            pl_scan_block: m_scan.pipeline(d, "scan_block"),
            pl_scan_add: m_scan.pipeline(d, "scan_add"),
            pl_scatter: m_scatter.pipeline(d, "scatter"),
            pl_sort_cells: m_scatter.pipeline(d, "sort_cells"),
            pl_forces: m_forces.pipeline(d, "forces"),
            pl_begin: m_integrate.pipeline(d, "begin"),
            pl_dt1: m_integrate.pipeline(d, "dt1"),
            pl_predict: m_integrate.pipeline(d, "predict"),
            pl_dt2: m_integrate.pipeline(d, "dt2"),
            pl_correct: m_integrate.pipeline(d, "correct"),
            pl_finish: m_integrate.pipeline(d, "finish"),
            ctx: ctx.clone(),
            params: params.clone(),
            sp,
            n: n as u32,
            b_params,
            b_control,
            b_state,
            b_d1,
            b_red,
            b_flags,
            b_dt_log,
            b_cells,
            b_sorted,
            b_sorted_id,
            scan_bgs,
            bg_count,
            bg_scatter,
            bg_forces,
            bg_integrate,
            probe_module,
            probe: None,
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

    /// Cell sort of the state (`which` = 0) or the prediction (1), with `begin` first if asked.
    fn encode_cells(&self, pass: &mut wgpu::ComputePass, which: usize) {
        dispatch(
            pass,
            &self.pl_clear,
            &self.bg_count[which],
            self.sp.n_cells + 1,
        );
        dispatch(pass, &self.pl_count, &self.bg_count[which], self.n);
        for (bg, len) in &self.scan_bgs {
            dispatch(pass, &self.pl_scan_block, bg, *len);
        }
        for (bg, len) in self.scan_bgs.iter().rev().skip(1) {
            dispatch(pass, &self.pl_scan_add, bg, *len);
        }
        dispatch(pass, &self.pl_scatter, &self.bg_scatter[which], self.n);
        dispatch(
            pass,
            &self.pl_sort_cells,
            &self.bg_scatter[which],
            self.sp.n_cells,
        );
    }

    fn encode_step(&self, enc: &mut wgpu::CommandEncoder, q: Option<u32>) {
        let ts = |k: u32| q.map(|q| q + 2 * k);
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("neighbours 1"),
                timestamp_writes: self.timestamp_writes(ts(0)),
            });
            dispatch_one(&mut pass, &self.pl_begin, &self.bg_integrate);
            self.encode_cells(&mut pass, 0);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("forces 1"),
                timestamp_writes: self.timestamp_writes(ts(1)),
            });
            dispatch(&mut pass, &self.pl_forces, &self.bg_forces[0], self.n);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("predictor"),
                timestamp_writes: self.timestamp_writes(ts(2)),
            });
            dispatch_one(&mut pass, &self.pl_dt1, &self.bg_integrate);
            dispatch(&mut pass, &self.pl_predict, &self.bg_integrate, self.n);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("neighbours 2"),
                timestamp_writes: self.timestamp_writes(ts(3)),
            });
            self.encode_cells(&mut pass, 1);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("forces 2"),
                timestamp_writes: self.timestamp_writes(ts(4)),
            });
            dispatch(&mut pass, &self.pl_forces, &self.bg_forces[1], self.n);
        }
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("corrector"),
                timestamp_writes: self.timestamp_writes(ts(5)),
            });
            dispatch_one(&mut pass, &self.pl_dt2, &self.bg_integrate);
            dispatch(&mut pass, &self.pl_correct, &self.bg_integrate, self.n);
            dispatch_one(&mut pass, &self.pl_finish, &self.bg_integrate);
        }
    }

    /// Copies `bufs` (with their byte sizes) to the host after the work already encoded in
    /// `enc`, submits, and waits.
    fn submit_and_read(
        &self,
        mut enc: wgpu::CommandEncoder,
        bufs: &[(&wgpu::Buffer, u64)],
    ) -> Result<Vec<Vec<u8>>, GpuError> {
        let d = &self.ctx.device;
        let staging: Vec<wgpu::Buffer> = bufs
            .iter()
            .map(|(b, size)| {
                let s = d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("staging"),
                    size: (*size).max(4),
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                enc.copy_buffer_to_buffer(b, 0, &s, 0, *size);
                s
            })
            .collect();
        self.ctx.queue.submit([enc.finish()]);
        for s in &staging {
            s.map_async(wgpu::MapMode::Read, .., |r| {
                if let Err(e) = r {
                    eprintln!("map failed: {e}");
                }
            });
        }
        d.poll(wgpu::PollType::wait_indefinitely())
            .map_err(|e| GpuError::Readback(e.to_string()))?;
        let mut out = vec![];
        for s in &staging {
            let v = s
                .get_mapped_range(..)
                .map_err(|e| GpuError::Readback(e.to_string()))?
                .to_vec();
            s.unmap();
            out.push(v);
        }
        Ok(out)
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: None })
    }

    fn set_stop(&mut self, t_stop: f64) {
        self.sp.t_stop = t_stop as f32;
        self.ctx
            .queue
            .write_buffer(&self.b_params, 0, bytemuck::bytes_of(&self.sp));
    }

    /// About how many steps reach `t` from the current time (at least 1, at most `max`): from
    /// the last Δt, or before the first step from the acoustic bound `Δt ≤ k h / c_s`, so that a
    /// batch that stops at `t` is not padded with many idle steps.
    pub fn steps_to(&self, t: f64, max: u32) -> u32 {
        let left = t.min(self.params.t_end) - self.time;
        let dt = if self.last_dt > 0.0 {
            self.last_dt
        } else {
            self.params.cfl * self.params.h / self.params.sound_speed()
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
        self.set_stop(t_stop.min(self.params.t_end));
        // Reset the batch's step counter.
        self.ctx.queue.write_buffer(
            &self.b_control,
            std::mem::offset_of!(Control, batch_step) as u64,
            bytemuck::bytes_of(&0u32),
        );
        let mut enc = self.encoder();
        for s in 0..k {
            self.encode_step(&mut enc, self.queries.as_ref().map(|_| 12 * s));
        }
        let mut bufs: Vec<(&wgpu::Buffer, u64)> = vec![
            (&self.b_control, CONTROL_BYTES),
            (&self.b_flags, FLAG_BYTES),
            (&self.b_dt_log, k as u64 * 4),
        ];
        if with_state {
            bufs.push((&self.b_state, self.n as u64 * 32));
        }
        if let Some((qs, resolve)) = &self.queries {
            enc.resolve_query_set(qs, 0..12 * k, resolve, 0);
            bufs.push((resolve, 12 * k as u64 * 8));
        }
        let mut out = self.submit_and_read(enc, &bufs)?;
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
            for s in 0..counted {
                let span = |p: usize| {
                    let a = ticks[12 * s + 2 * p];
                    let b = ticks[12 * s + 2 * p + 1];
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
        let f = |slot: u32| flags.float(slot);
        let (x, y) = (f(flag::X), f(flag::Y));
        let (step, time, particle) = (
            flags.get(flag::STEP) as usize,
            self.time,
            flags.get(flag::PARTICLE),
        );
        let blow = |cause: String| FluidError::BlowUp {
            step,
            time,
            particle,
            cause,
        };
        let code = flags.get(flag::CODE);
        Ok(match code {
            error::SINGULAR | error::NONFINITE_MATRIX => {
                let pivot = flags.get(flag::PIVOT);
                FluidError::Force {
                    step,
                    time,
                    source: ForceError::Singular {
                        particle: particle as usize,
                        x,
                        y,
                        neighbors: flags.get(flag::NEIGHBORS) as usize,
                        source: if code == error::SINGULAR {
                            SolveError::ZeroPivot {
                                index: pivot as usize,
                                value: f(flag::PIVOT_VALUE),
                                epsilon: self.sp.eps as f64,
                            }
                        } else {
                            SolveError::NonFinite {
                                row: (pivot / 8) as usize,
                                col: (pivot % 8) as usize,
                            }
                        },
                    },
                }
            }
            error::POSITION => blow(format!("has a non-finite position {:?}", [x, y])),
            error::VELOCITY => blow(format!("has a non-finite velocity {:?}", [x, y])),
            error::DENSITY => blow(format!("has density {x} (not finite and positive)")),
            error::LEFT_BOX => blow(format!("left the box at ({x:.4}, {y:.4}) m")),
            _ => {
                let acc = self.read_derivs()?;
                let k = (0..acc.len())
                    .max_by(|&a, &b| {
                        let na = acc[a][0].hypot(acc[a][1]);
                        let nb = acc[b][0].hypot(acc[b][1]);
                        na.partial_cmp(&nb).unwrap_or(std::cmp::Ordering::Equal)
                    })
                    .unwrap_or(0);
                FluidError::BlowUp {
                    step,
                    time,
                    particle: k as u32,
                    cause: format!(
                        "has the largest acceleration and the time step collapsed to {x:e} s"
                    ),
                }
            }
        })
    }

    /// The fluid particles, in id order (`id[k] = k`).
    pub fn read_state(&self) -> Result<State<f32>, GpuError> {
        let out = self.submit_and_read(self.encoder(), &[(&self.b_state, self.n as u64 * 32)])?;
        let parts: Vec<GpuParticle> = bytemuck::pod_collect_to_vec(&out[0]);
        Ok(state_of(&parts))
    }

    fn read_derivs(&self) -> Result<Vec<[f32; 4]>, GpuError> {
        let out = self.submit_and_read(self.encoder(), &[(&self.b_d1, self.n as u64 * 16)])?;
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
            dispatch_one(&mut pass, &self.pl_begin, &self.bg_integrate);
            self.encode_cells(&mut pass, 0);
            dispatch(&mut pass, &self.pl_forces, &self.bg_forces[0], self.n);
        }
        let out = self.submit_and_read(
            enc,
            &[
                (&self.b_d1, self.n as u64 * 16),
                (&self.b_red, RED_BYTES),
                (&self.b_flags, FLAG_BYTES),
            ],
        )?;
        self.ctx
            .queue
            .write_buffer(&self.b_red, 0, &[0u8; RED_BYTES as usize]);
        let d: Vec<[f32; 4]> = bytemuck::pod_collect_to_vec(&out[0]);
        let red: Vec<u32> = bytemuck::pod_collect_to_vec(&out[1]);
        let flags = Flags(bytemuck::pod_collect_to_vec(&out[2]));
        if flags.failed() {
            return Err(GpuError::Fluid(self.error_of(&flags)?));
        }
        Ok((
            d.iter().map(|v| [v[0], v[1], v[2]]).collect(),
            [red::ACC, red::MU, red::NU, red::SOUND].map(|k| f32::from_bits(red[k as usize])),
        ))
    }

    fn probe(&mut self) -> &Probe {
        if self.probe.is_none() {
            let d = &self.ctx.device;
            let n = self.n as u64;
            let mk = |size: u64| {
                d.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("probe"),
                    size,
                    usage: STORAGE,
                    mapped_at_creation: false,
                })
            };
            let count = mk(n * 4);
            let list = mk(n * PROBE_MAX_NB as u64 * 4);
            let mls = mk(n * 32);
            let bg = bind_group(
                d,
                &self.probe_module.layout,
                &[
                    &self.b_params,
                    &self.b_control,
                    &self.b_cells,
                    &self.b_sorted,
                    &self.b_sorted_id,
                    &count,
                    &list,
                    &mls,
                ],
            );
            self.probe = Some(Probe {
                pl_neighbors: self.probe_module.pipeline(d, "neighbors"),
                pl_stencils: self.probe_module.pipeline(d, "stencils"),
                count,
                list,
                mls,
                bg,
            });
        }
        self.probe.as_ref().unwrap()
    }

    fn run_probe(&mut self, stencils: bool) -> Result<Vec<Vec<u8>>, GpuError> {
        self.set_stop(1e30);
        self.probe();
        let p = self.probe.as_ref().unwrap();
        let mut enc = self.encoder();
        {
            let mut pass = enc.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("probe"),
                timestamp_writes: None,
            });
            dispatch_one(&mut pass, &self.pl_begin, &self.bg_integrate);
            self.encode_cells(&mut pass, 0);
            let pl = if stencils {
                &p.pl_stencils
            } else {
                &p.pl_neighbors
            };
            dispatch(&mut pass, pl, &p.bg, self.n);
        }
        let n = self.n as u64;
        if stencils {
            self.submit_and_read(enc, &[(&p.mls, n * 32)])
        } else {
            self.submit_and_read(
                enc,
                &[(&p.count, n * 4), (&p.list, n * PROBE_MAX_NB as u64 * 4)],
            )
        }
    }

    /// The neighbours (within `2h`, self included) of every fluid particle as the pair loops
    /// visit them: `(id, mx, my)` with the mirror walls of a ghost (0, 0 for a fluid particle),
    /// in id order, unsorted. Rows longer than [`PROBE_MAX_NB`] are truncated.
    pub fn probe_neighbors(&mut self) -> Result<Vec<Vec<GhostTag>>, GpuError> {
        let out = self.run_probe(false)?;
        let count: Vec<u32> = bytemuck::pod_collect_to_vec(&out[0]);
        let list: Vec<u32> = bytemuck::pod_collect_to_vec(&out[1]);
        let state = self.read_state()?;
        let reach = 2.0 * self.sp.h;
        Ok((0..self.n as usize)
            .map(|i| {
                let x = state.pos[i];
                let side = |v: f32, top: f32| -> i8 {
                    if !self.params.walls {
                        0
                    } else if v < reach {
                        -1
                    } else if v > top - reach {
                        1
                    } else {
                        0
                    }
                };
                let (sx, sy) = (side(x[0], self.sp.box_w), side(x[1], self.sp.box_h));
                let c = (count[i] as usize).min(PROBE_MAX_NB);
                list[i * PROBE_MAX_NB..i * PROBE_MAX_NB + c]
                    .iter()
                    .map(|&e| {
                        let img = e >> probe::IMAGE_SHIFT;
                        let (mx, my) = match img {
                            0 => (0, 0),
                            1 => (sx, 0),
                            2 => (0, sy),
                            _ => (sx, sy),
                        };
                        (e & ((1 << probe::IMAGE_SHIFT) - 1), mx, my)
                    })
                    .collect()
            })
            .collect())
    }

    /// The MLS stencil of every particle applied to the velocity components `u`, `v`:
    /// `[∂x u, ∂y u, ∇²u, status, ∂x v, ∂y v, ∇²v, in_support]` in id order (status as
    /// [`shared::mls_status`]: 0 LDLᵀ, 1 fallback, 2 Jacobi, 3 singular, 4 non-finite).
    pub fn probe_stencils(&mut self) -> Result<Vec<[f32; 8]>, GpuError> {
        let out = self.run_probe(true)?;
        Ok(bytemuck::pod_collect_to_vec(&out[0]))
    }
}
