//! The device buffers of a run that the pipelines share, the particles to and from the device
//! layout, and the copy back to the host.

use super::device::{GpuContext, GpuError};
use super::layout::{Control, GpuParticle, GpuSorted, SimParams};
use super::shared::{flag, red};
use crate::fluid::state::State;
use wgpu::util::DeviceExt;

/// Most steps in one submission (12 timestamps per step in one query set of ≤ 4096).
pub const MAX_BATCH: u32 = 256;

/// Bytes of the `flags` buffer.
pub const FLAG_BYTES: u64 = flag::SLOTS as u64 * 4;
/// Bytes of the `red` buffer.
pub const RED_BYTES: u64 = red::SLOTS as u64 * 4;
/// Bytes of the `control` buffer.
pub const CONTROL_BYTES: u64 = std::mem::size_of::<Control>() as u64;
/// Bytes of one particle in the state buffers.
pub const PARTICLE_BYTES: u64 = std::mem::size_of::<GpuParticle>() as u64;
/// Bytes of one particle's rates `(dv/dt, dρ/dt, 0)` in `d1`, `d2`.
pub const DERIV_BYTES: u64 = 16;

/// Storage buffers: read and written by the shaders, copied to and from.
pub(crate) const STORAGE: wgpu::BufferUsages = wgpu::BufferUsages::STORAGE
    .union(wgpu::BufferUsages::COPY_SRC)
    .union(wgpu::BufferUsages::COPY_DST);

/// A zeroed storage buffer of at least `size` bytes (16 at least).
pub(crate) fn zeroed(device: &wgpu::Device, label: &str, size: u64) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size.max(16),
        usage: STORAGE,
        mapped_at_creation: false,
    })
}

/// A buffer with initial contents.
pub(crate) fn init(
    device: &wgpu::Device,
    label: &str,
    bytes: &[u8],
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents: bytes,
        usage,
    })
}

/// The buffers of a run, named as the WGSL bindings that see them.
pub(crate) struct Buffers {
    /// The run's constants (uniform).
    pub params: wgpu::Buffer,
    /// The device clock and run state.
    pub control: wgpu::Buffer,
    /// The particles, in id order.
    pub state: wgpu::Buffer,
    /// The predictor's particles.
    pub pred: wgpu::Buffer,
    /// Rates of the first evaluation (at the state).
    pub d1: wgpu::Buffer,
    /// Rates of the second evaluation (at the prediction).
    pub d2: wgpu::Buffer,
    /// The CFL maxima ([`red`]).
    pub red: wgpu::Buffer,
    /// The recorded error and the counters ([`flag`]).
    pub flags: wgpu::Buffer,
    /// The Δt of each step of a batch.
    pub dt_log: wgpu::Buffer,
    /// Counts, then starts, of the cells (`n_cells + 1`).
    pub cells: wgpu::Buffer,
    /// The cell of each particle.
    pub pcell: wgpu::Buffer,
    /// The rank of each particle in its cell.
    pub prank: wgpu::Buffer,
    /// The particles in cell order, with pressure and sound speed.
    pub sorted: wgpu::Buffer,
    /// The id of each particle in cell order.
    pub sorted_id: wgpu::Buffer,
}

impl Buffers {
    /// Uploads the constants and the particles (in id order); everything else starts zeroed.
    pub fn new(device: &wgpu::Device, sp: &SimParams, parts: &[GpuParticle]) -> Self {
        let n = parts.len() as u64;
        let zeroed = |label: &str, size: u64| zeroed(device, label, size);
        Buffers {
            params: init(
                device,
                "params",
                bytemuck::bytes_of(sp),
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            control: init(
                device,
                "control",
                bytemuck::bytes_of(&Control::default()),
                STORAGE,
            ),
            state: init(device, "state", bytemuck::cast_slice(parts), STORAGE),
            pred: init(device, "pred", bytemuck::cast_slice(parts), STORAGE),
            d1: zeroed("d1", n * DERIV_BYTES),
            d2: zeroed("d2", n * DERIV_BYTES),
            red: zeroed("red", RED_BYTES),
            flags: zeroed("flags", FLAG_BYTES),
            dt_log: zeroed("dt_log", MAX_BATCH as u64 * 4),
            cells: zeroed("cells", (sp.n_cells as u64 + 1) * 4),
            pcell: zeroed("pcell", n * 4),
            prank: zeroed("prank", n * 4),
            sorted: zeroed("sorted", n * std::mem::size_of::<GpuSorted>() as u64),
            sorted_id: zeroed("sorted_id", n * 4),
        }
    }
}

/// The particles of `state` in id order (slot k holds particle id k; the ids must be a
/// permutation of `0..n`).
pub(crate) fn particles_of(state: &State<f32>) -> Result<Vec<GpuParticle>, GpuError> {
    let n = state.len();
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
    Ok(parts)
}

/// The state of particles read back in id order (`id[k] = k`).
pub(crate) fn state_of(parts: &[GpuParticle]) -> State<f32> {
    State {
        pos: parts.iter().map(|p| p.pos).collect(),
        vel: parts.iter().map(|p| p.vel).collect(),
        rho: parts.iter().map(|p| p.rho).collect(),
        mass: parts.iter().map(|p| p.mass).collect(),
        id: (0..parts.len() as u32).collect(),
    }
}

/// Copies `bufs` (with their byte sizes) to the host after the work already encoded in `enc`,
/// submits, and waits.
pub(crate) fn submit_and_read(
    ctx: &GpuContext,
    mut enc: wgpu::CommandEncoder,
    bufs: &[(&wgpu::Buffer, u64)],
) -> Result<Vec<Vec<u8>>, GpuError> {
    let d = &ctx.device;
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
    ctx.queue.submit([enc.finish()]);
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
