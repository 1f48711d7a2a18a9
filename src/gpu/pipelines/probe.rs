//! The test probes (`probe.wgsl`, with `mls.wgsl`; not used by the time loop): the neighbour
//! list of every particle as the pair loops see it, and the MLS stencil applied to the
//! velocity components. The shader is compiled with the run; its buffers and pipelines are made
//! on first use.

use super::{Module, dispatch};
use crate::fluid::params::Method;
use crate::gpu::buffers::{Buffers, STORAGE};
use crate::gpu::layout::SimParams;
use crate::gpu::shaders::Shader;
use crate::gpu::shared::probe;

/// Neighbours kept per particle by the neighbour-list probe.
pub const PROBE_MAX_NB: usize = probe::MAX_NB as usize;

/// A neighbour as `(id, mx, my)`: the particle and the walls its ghost is mirrored through
/// (`0, 0` for the particle itself), as `fluid::walls::Ghost`.
pub type GhostTag = (u32, i8, i8);

bindings! {
    /// The buffers of `probe.wgsl`, in binding order.
    pub struct ProbeBuffers {
        /// The run's constants.
        params: Uniform,
        /// The run state.
        control: Read,
        /// The cell starts.
        cell_start: Read,
        /// The particles in cell order.
        sorted: Read,
        /// Their ids.
        sorted_id: Read,
        /// Neighbours found per particle id.
        out_count: Write,
        /// [`PROBE_MAX_NB`] entries per particle id: `id | image << PROBE_IMAGE_SHIFT`.
        out_list: Write,
        /// Two `vec4` per particle id: the stencil applied to `u` and to `v`.
        out_mls: Write,
    }
}

/// The probe shader, and its pipelines and buffers once used.
pub(crate) struct Probe {
    module: Module,
    bound: Option<Bound>,
    n: u32,
}

/// The probe's pipelines, output buffers and bind group.
pub(crate) struct Bound {
    neighbors: wgpu::ComputePipeline,
    stencils: wgpu::ComputePipeline,
    count: wgpu::Buffer,
    list: wgpu::Buffer,
    mls: wgpu::Buffer,
    group: wgpu::BindGroup,
    n: u32,
}

impl Probe {
    /// Compiles the shader (`n` particles).
    pub fn new(device: &wgpu::Device, method: Method, n: u32) -> Self {
        Probe {
            module: Module::new(device, Shader::Probe, method),
            bound: None,
            n,
        }
    }

    /// Makes the pipelines and output buffers, bound to `b`, unless done already.
    pub fn bind(&mut self, device: &wgpu::Device, b: &Buffers) {
        if self.bound.is_some() {
            return;
        }
        let n = self.n as u64;
        let mk = |size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("probe"),
                size,
                usage: STORAGE,
                mapped_at_creation: false,
            })
        };
        let count = mk(n * 4);
        let list = mk(n * PROBE_MAX_NB as u64 * 4);
        let mls = mk(n * 32);
        let group = self.module.bind(
            device,
            ProbeBuffers {
                params: &b.params,
                control: &b.control,
                cell_start: &b.cells,
                sorted: &b.sorted,
                sorted_id: &b.sorted_id,
                out_count: &count,
                out_list: &list,
                out_mls: &mls,
            }
            .buffers(),
        );
        self.bound = Some(Bound {
            neighbors: self.module.pipeline(device, "neighbors"),
            stencils: self.module.pipeline(device, "stencils"),
            count,
            list,
            mls,
            group,
            n: self.n,
        });
    }

    /// The pipelines and buffers made by [`bind`](Self::bind).
    pub fn bound(&self) -> &Bound {
        self.bound.as_ref().expect("Probe::bind first")
    }
}

impl Bound {
    /// The stencil probe or the neighbour-list probe (after the cell sort of the state).
    pub fn encode(&self, pass: &mut wgpu::ComputePass, stencils: bool) {
        let p = if stencils {
            &self.stencils
        } else {
            &self.neighbors
        };
        dispatch(pass, p, &self.group, self.n);
    }

    /// The buffers to read back, with their sizes: `out_mls`, or `out_count` and `out_list`.
    pub fn outputs(&self, stencils: bool) -> Vec<(&wgpu::Buffer, u64)> {
        let n = self.n as u64;
        if stencils {
            vec![(&self.mls, n * 32)]
        } else {
            vec![
                (&self.count, n * 4),
                (&self.list, n * PROBE_MAX_NB as u64 * 4),
            ]
        }
    }
}

/// The neighbour lists of the probe's output: per particle id the entries of `list` (at most
/// [`PROBE_MAX_NB`]), the image decoded into the mirror walls of the particle at `pos`.
pub(crate) fn neighbor_tags(
    count: &[u32],
    list: &[u32],
    pos: &[[f32; 2]],
    sp: &SimParams,
) -> Vec<Vec<GhostTag>> {
    let reach = 2.0 * sp.h;
    let side = |v: f32, top: f32| -> i8 {
        if sp.walls == 0 {
            0
        } else if v < reach {
            -1
        } else if v > top - reach {
            1
        } else {
            0
        }
    };
    (0..pos.len())
        .map(|i| {
            let x = pos[i];
            let (sx, sy) = (side(x[0], sp.box_w), side(x[1], sp.box_h));
            let c = (count[i] as usize).min(PROBE_MAX_NB);
            list[i * PROBE_MAX_NB..i * PROBE_MAX_NB + c]
                .iter()
                .map(|&e| {
                    let (mx, my) = match e >> probe::IMAGE_SHIFT {
                        0 => (0, 0),
                        1 => (sx, 0),
                        2 => (0, sy),
                        _ => (sx, sy),
                    };
                    (e & ((1 << probe::IMAGE_SHIFT) - 1), mx, my)
                })
                .collect()
        })
        .collect()
}
