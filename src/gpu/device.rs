//! Adapter and device selection.

use std::sync::Arc;

/// Why the GPU path could not start or continue.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GpuError {
    /// No adapter at all (no GPU driver, no software Vulkan).
    #[error(
        "no GPU adapter was found: install a Vulkan driver (on Debian/Ubuntu, `apt-get install \
         mesa-vulkan-drivers libvulkan1` gives a software device) or run without --gpu"
    )]
    NoAdapter,
    /// The adapter refused the device we need.
    #[error("the GPU adapter '{adapter}' refused a device: {message}")]
    Device {
        /// Adapter name.
        adapter: String,
        /// wgpu's message.
        message: String,
    },
    /// A problem of the run's size on this adapter.
    #[error("{0}")]
    Limits(String),
    /// The run itself failed (a blow-up, a singular MLS matrix, a bad parameter).
    #[error(transparent)]
    Fluid(#[from] crate::fluid::FluidError),
    /// Mapping a buffer or waiting for the device failed.
    #[error("the GPU failed while reading back results: {0}")]
    Readback(String),
}

/// A device and its queue, with what the simulation needs to know about the adapter.
#[derive(Clone, Debug)]
pub struct GpuContext {
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
    /// The adapter's name (`summary.json`'s `adapter`).
    pub adapter_name: String,
    /// The adapter's type (discrete, integrated, CPU, ...).
    pub device_type: wgpu::DeviceType,
    /// Whether timestamp queries are enabled on `device`.
    pub timestamps: bool,
}

impl GpuContext {
    /// Requests the best adapter (high performance) and a device with timestamp queries when
    /// the adapter offers them.
    pub fn new() -> Result<Self, GpuError> {
        pollster::block_on(Self::new_async())
    }

    async fn new_async() -> Result<Self, GpuError> {
        let adapter = request_adapter().await?;
        let info = adapter.get_info();
        let timestamps = adapter.features().contains(wgpu::Features::TIMESTAMP_QUERY);
        let features = if timestamps {
            wgpu::Features::TIMESTAMP_QUERY
        } else {
            wgpu::Features::empty()
        };
        let al = adapter.limits();
        let limits = wgpu::Limits {
            max_storage_buffer_binding_size: al.max_storage_buffer_binding_size,
            max_buffer_size: al.max_buffer_size,
            max_storage_buffers_per_shader_stage: al.max_storage_buffers_per_shader_stage.min(16),
            max_compute_workgroups_per_dimension: al.max_compute_workgroups_per_dimension,
            ..wgpu::Limits::default()
        };
        let (device, queue) = adapter
            .request_device(&wgpu::DeviceDescriptor {
                label: Some("mlsph"),
                required_features: features,
                required_limits: limits,
                experimental_features: wgpu::ExperimentalFeatures::disabled(),
                memory_hints: wgpu::MemoryHints::Performance,
                trace: wgpu::Trace::Off,
            })
            .await
            .map_err(|e| GpuError::Device {
                adapter: info.name.clone(),
                message: e.to_string(),
            })?;
        let ctx = GpuContext {
            device,
            queue,
            adapter_name: info.name.clone(),
            device_type: info.device_type,
            timestamps,
        };
        ctx.device.on_uncaptured_error(Arc::new(|e: wgpu::Error| {
            panic!("wgpu error: {e}");
        }));
        Ok(ctx)
    }
}

/// The adapter wgpu picks for `--gpu` (high performance, no fallback adapter).
async fn request_adapter() -> Result<wgpu::Adapter, GpuError> {
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
    instance
        .request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            force_fallback_adapter: false,
            compatible_surface: None,
            apply_limit_buckets: false,
        })
        .await
        .map_err(|_| GpuError::NoAdapter)
}

/// A software rasteriser (Mesa's llvmpipe/lavapipe, SwiftShader, or any adapter of type `Cpu`):
/// it runs the shaders, but its timings are not a GPU's.
pub fn is_software(name: &str, device_type: wgpu::DeviceType) -> bool {
    let n = name.to_lowercase();
    device_type == wgpu::DeviceType::Cpu
        || ["llvmpipe", "lavapipe", "swiftshader"]
            .iter()
            .any(|k| n.contains(k))
}

/// The adapter `--gpu` would use, as `dam_break --gpu-info` prints it.
#[derive(Clone, Debug)]
pub struct AdapterReport {
    /// Name, backend, device type, driver.
    pub info: wgpu::AdapterInfo,
    /// Everything the adapter offers (the device asks only for `TIMESTAMP_QUERY`).
    pub features: wgpu::Features,
    /// The adapter's limits.
    pub limits: wgpu::Limits,
}

impl AdapterReport {
    /// Asks wgpu for the adapter (no device is created).
    pub fn probe() -> Result<Self, GpuError> {
        let adapter = pollster::block_on(request_adapter())?;
        Ok(AdapterReport {
            info: adapter.get_info(),
            features: adapter.features(),
            limits: adapter.limits(),
        })
    }

    /// See [`is_software`].
    pub fn is_software(&self) -> bool {
        is_software(&self.info.name, self.info.device_type)
    }

    /// `key: value` lines (stable keys, for scripts): `adapter`, `backend`, `device_type`,
    /// `vendor`, `device`, `driver`, `driver_info`, `shader_f64`, `timestamp_query`,
    /// `max_storage_buffer_binding_size`, `max_buffer_size`, `software` (`yes`/`no`).
    pub fn to_text(&self) -> String {
        let yes = |b: bool| if b { "yes" } else { "no" };
        let i = &self.info;
        format!(
            "adapter: {}\nbackend: {:?}\ndevice_type: {:?}\nvendor: {:#x}\ndevice: {:#x}\ndriver: {}\n\
             driver_info: {}\nshader_f64: {}\ntimestamp_query: {}\n\
             max_storage_buffer_binding_size: {}\nmax_buffer_size: {}\nsoftware: {}\n",
            i.name,
            i.backend,
            i.device_type,
            i.vendor,
            i.device,
            i.driver,
            i.driver_info,
            yes(self.features.contains(wgpu::Features::SHADER_F64)),
            yes(self.features.contains(wgpu::Features::TIMESTAMP_QUERY)),
            self.limits.max_storage_buffer_binding_size,
            self.limits.max_buffer_size,
            yes(self.is_software()),
        )
    }
}

/// The name of the variable that turns skipped GPU tests into failures (set in CI).
pub const REQUIRE_GPU_VAR: &str = "MLSPH_REQUIRE_GPU";

/// For tests: a context, or `None` with a printed reason when there is no adapter, unless
/// `MLSPH_REQUIRE_GPU` is set to a non-empty value other than `0` (then it panics).
pub fn test_context() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(c) => Some(c),
        Err(e) => {
            let required = std::env::var(REQUIRE_GPU_VAR)
                .map(|v| !v.is_empty() && v != "0")
                .unwrap_or(false);
            if required {
                panic!("{REQUIRE_GPU_VAR} is set but the GPU is unavailable: {e}");
            }
            eprintln!("skipping GPU test: {e} (set {REQUIRE_GPU_VAR}=1 to make this a failure)");
            None
        }
    }
}
