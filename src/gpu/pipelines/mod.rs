//! The compute pipelines, one module per shader family, each owning its bind-group layout, its
//! pipelines and its bind groups:
//!
//! - [`cells`]: `cells_count.wgsl`, `cells_scan.wgsl`, `cells_scatter.wgsl` (the cell sort);
//! - [`forces`]: `forces.wgsl` (with `mls.wgsl`);
//! - [`integrate`]: `integrate.wgsl` (time step, predictor, corrector, clock);
//! - [`probe`]: `probe.wgsl` (test probes: neighbour lists, MLS stencils).
//!
//! A pipeline's buffers are a struct with one field per binding, named as the WGSL variable and
//! declared in binding order with the access the shader has (`Uniform`, `Read`, `Write`): the
//! struct gives the bind group, its `LAYOUT` table the bind-group layout (and `tests/gpu.rs`
//! compares the table with the WGSL declarations, through [`bindings`]).

use super::shaders::{Shader, WORKGROUP_SIZE, source};
use crate::fluid::params::Method;
use std::borrow::Cow;

/// A struct of `&wgpu::Buffer`, one per binding of group 0 in binding order, named as the WGSL
/// variables, with `LAYOUT` (name and access of each binding) and `buffers()` (in order).
macro_rules! bindings {
    (
        $(#[$meta:meta])*
        pub struct $name:ident {
            $( $(#[$fdoc:meta])* $field:ident: $access:ident, )*
        }
    ) => {
        $(#[$meta])*
        pub struct $name<'a> {
            $( $(#[$fdoc])* pub $field: &'a wgpu::Buffer, )*
        }

        impl $name<'_> {
            /// The bindings in order (binding `k` is entry `k`), named as in the WGSL.
            pub const LAYOUT: &'static [$crate::gpu::pipelines::Binding] = &[
                $( $crate::gpu::pipelines::Binding {
                    name: stringify!($field),
                    access: $crate::gpu::pipelines::Access::$access,
                }, )*
            ];

            /// The buffers in binding order.
            pub fn buffers(&self) -> Vec<&wgpu::Buffer> {
                vec![$(self.$field),*]
            }
        }
    };
}

pub mod cells;
pub mod forces;
pub mod integrate;
pub mod probe;

/// How a shader sees a buffer.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Access {
    /// `var<uniform>`.
    Uniform,
    /// `var<storage, read>`.
    Read,
    /// `var<storage, read_write>`.
    Write,
}

/// One binding of a pipeline's group 0 (its index is its place in the table).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Binding {
    /// The WGSL variable.
    pub name: &'static str,
    /// How the shader sees it.
    pub access: Access,
}

/// The binding table of a shader module.
pub fn bindings(shader: Shader) -> &'static [Binding] {
    match shader {
        Shader::CellsCount => cells::CountBuffers::LAYOUT,
        Shader::CellsScan => cells::ScanBuffers::LAYOUT,
        Shader::CellsScatter => cells::ScatterBuffers::LAYOUT,
        Shader::Forces => forces::ForcesBuffers::LAYOUT,
        Shader::Integrate => integrate::IntegrateBuffers::LAYOUT,
        Shader::Probe => probe::ProbeBuffers::LAYOUT,
    }
}

/// The two force evaluations of a step: at the state (into `d1`) and at the prediction (into
/// `d2`). Indexes the bind groups that differ between them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Eval {
    /// At the state.
    State = 0,
    /// At the prediction.
    Predicted = 1,
}

/// A compiled shader module with its bind-group and pipeline layouts.
pub(crate) struct Module {
    pub layout: wgpu::BindGroupLayout,
    pipeline_layout: wgpu::PipelineLayout,
    module: wgpu::ShaderModule,
}

impl Module {
    /// Compiles `shader` for `method`, with the bind-group layout of its binding table.
    pub fn new(device: &wgpu::Device, shader: Shader, method: Method) -> Self {
        let label = format!("{shader:?}");
        let entries: Vec<wgpu::BindGroupLayoutEntry> = bindings(shader)
            .iter()
            .enumerate()
            .map(|(k, b)| wgpu::BindGroupLayoutEntry {
                binding: k as u32,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::Buffer {
                    ty: match b.access {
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
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(&label),
            entries: &entries,
        });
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

    /// The pipeline of the entry point `entry`.
    pub fn pipeline(&self, device: &wgpu::Device, entry: &str) -> wgpu::ComputePipeline {
        device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(entry),
            layout: Some(&self.pipeline_layout),
            module: &self.module,
            entry_point: Some(entry),
            compilation_options: Default::default(),
            cache: None,
        })
    }

    /// A bind group of `buffers`, in binding order (from a bindings struct's `buffers()`).
    pub fn bind(&self, device: &wgpu::Device, buffers: Vec<&wgpu::Buffer>) -> wgpu::BindGroup {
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
            layout: &self.layout,
            entries: &entries,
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

/// Dispatches `p` over `n` threads.
pub(crate) fn dispatch(
    pass: &mut wgpu::ComputePass,
    p: &wgpu::ComputePipeline,
    bg: &wgpu::BindGroup,
    n: u32,
) {
    let (x, y) = groups(n);
    pass.set_pipeline(p);
    pass.set_bind_group(0, bg, &[]);
    pass.dispatch_workgroups(x, y, 1);
}

/// Dispatches one workgroup of `p` (the single-thread entry points).
pub(crate) fn dispatch_one(
    pass: &mut wgpu::ComputePass,
    p: &wgpu::ComputePipeline,
    bg: &wgpu::BindGroup,
) {
    pass.set_pipeline(p);
    pass.set_bind_group(0, bg, &[]);
    pass.dispatch_workgroups(1, 1, 1);
}
