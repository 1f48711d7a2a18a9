//! The time step (`integrate.wgsl`): `begin` (is there a step to take?), the CFL step `dt1`,
//! `predict`, `dt2`, `correct` with the blow-up checks, and `finish` (the compensated clock).

use super::{Module, dispatch, dispatch_one};
use crate::fluid::params::Method;
use crate::gpu::buffers::Buffers;
use crate::gpu::shaders::Shader;

bindings! {
    /// The buffers of `integrate.wgsl`, in binding order.
    pub struct IntegrateBuffers {
        /// The run's constants.
        params: Uniform,
        /// The device clock and run state.
        control: Write,
        /// The particles.
        state: Write,
        /// The predictor's particles.
        pred: Write,
        /// Rates at the state.
        d1: Read,
        /// Rates at the prediction.
        d2: Read,
        /// The CFL maxima (read, then reset).
        red: Write,
        /// The recorded error and the counters.
        flags: Write,
        /// The Δt of each step of the batch.
        dt_log: Write,
    }
}

/// The integration pipelines and their bind group.
pub(crate) struct Integrate {
    begin: wgpu::ComputePipeline,
    dt1: wgpu::ComputePipeline,
    predict: wgpu::ComputePipeline,
    dt2: wgpu::ComputePipeline,
    correct: wgpu::ComputePipeline,
    finish: wgpu::ComputePipeline,
    group: wgpu::BindGroup,
    n: u32,
}

impl Integrate {
    /// Compiles the shader and binds it to `b` (`n` particles).
    pub fn new(device: &wgpu::Device, method: Method, b: &Buffers, n: u32) -> Self {
        let m = Module::new(device, Shader::Integrate, method);
        let group = m.bind(
            device,
            IntegrateBuffers {
                params: &b.params,
                control: &b.control,
                state: &b.state,
                pred: &b.pred,
                d1: &b.d1,
                d2: &b.d2,
                red: &b.red,
                flags: &b.flags,
                dt_log: &b.dt_log,
            }
            .buffers(),
        );
        Integrate {
            begin: m.pipeline(device, "begin"),
            dt1: m.pipeline(device, "dt1"),
            predict: m.pipeline(device, "predict"),
            dt2: m.pipeline(device, "dt2"),
            correct: m.pipeline(device, "correct"),
            finish: m.pipeline(device, "finish"),
            group,
            n,
        }
    }

    /// `begin`: the device decides whether a step is to be taken (`control.idle`).
    pub fn encode_begin(&self, pass: &mut wgpu::ComputePass) {
        dispatch_one(pass, &self.begin, &self.group);
    }

    /// `dt1` and `predict` (after the first force evaluation).
    pub fn encode_predictor(&self, pass: &mut wgpu::ComputePass) {
        dispatch_one(pass, &self.dt1, &self.group);
        dispatch(pass, &self.predict, &self.group, self.n);
    }

    /// `dt2`, `correct` and `finish` (after the second force evaluation).
    pub fn encode_corrector(&self, pass: &mut wgpu::ComputePass) {
        dispatch_one(pass, &self.dt2, &self.group);
        dispatch(pass, &self.correct, &self.group, self.n);
        dispatch_one(pass, &self.finish, &self.group);
    }
}
