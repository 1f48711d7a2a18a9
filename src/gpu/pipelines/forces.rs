//! The force evaluation (`forces.wgsl`, with `mls.wgsl`): density and momentum rates of every
//! particle, and the CFL maxima.

use super::{Eval, Module, dispatch};
use crate::fluid::params::Method;
use crate::gpu::buffers::Buffers;
use crate::gpu::shaders::Shader;

bindings! {
    /// The buffers of `forces.wgsl`, in binding order.
    pub struct ForcesBuffers {
        /// The run's constants.
        params: Uniform,
        /// The run state (`idle`, `step`).
        control: Read,
        /// The cell starts.
        cell_start: Read,
        /// The particles in cell order.
        sorted: Read,
        /// Their ids.
        sorted_id: Read,
        /// The rates `(dv/dt, dρ/dt, 0)` per particle id (`d1` or `d2`).
        derivs: Write,
        /// The CFL maxima (`RED_*` slots).
        red: Write,
        /// The recorded error and the counters (`FLAG_*` slots).
        flags: Write,
    }
}

/// The force pipeline and its bind groups.
pub(crate) struct Forces {
    forces: wgpu::ComputePipeline,
    /// Per [`Eval`]: into `d1` or `d2`.
    groups: [wgpu::BindGroup; 2],
    n: u32,
}

impl Forces {
    /// Compiles the shader for `method` and binds it to `b` (`n` particles).
    pub fn new(device: &wgpu::Device, method: Method, b: &Buffers, n: u32) -> Self {
        let m = Module::new(device, Shader::Forces, method);
        let groups = [&b.d1, &b.d2].map(|derivs| {
            m.bind(
                device,
                ForcesBuffers {
                    params: &b.params,
                    control: &b.control,
                    cell_start: &b.cells,
                    sorted: &b.sorted,
                    sorted_id: &b.sorted_id,
                    derivs,
                    red: &b.red,
                    flags: &b.flags,
                }
                .buffers(),
            )
        });
        Forces {
            forces: m.pipeline(device, "forces"),
            groups,
            n,
        }
    }

    /// One force evaluation (after the cell sort of the same [`Eval`]).
    pub fn encode(&self, pass: &mut wgpu::ComputePass, eval: Eval) {
        dispatch(pass, &self.forces, &self.groups[eval as usize], self.n);
    }
}
