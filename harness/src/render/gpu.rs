//! Finding a GPU (or Mesa's software rasterisers) without a window or a display server.

use serde::Serialize;

#[derive(Debug, Clone, thiserror::Error)]
pub enum RenderError {
    #[error(
        "no graphics adapter found for backends {backends}. Headless rendering needs a GPU driver or \
         Mesa's software rasterisers: `apt-get install -y mesa-vulkan-drivers` (Vulkan lavapipe) or \
         `apt-get install -y libegl1 libgl1-mesa-dri` (GL llvmpipe), then try WGPU_BACKEND=vulkan or \
         WGPU_BACKEND=gl ({detail})"
    )]
    NoAdapter { backends: String, detail: String },
    #[error("the graphics device could not be opened on {adapter}: {detail}")]
    Device { adapter: String, detail: String },
    #[error("rendering failed: {0}")]
    Gpu(String),
    #[error("{0}")]
    Input(String),
}

/// What `harness doctor` reports about the adapter in use.
#[derive(Debug, Clone, Serialize)]
pub struct AdapterReport {
    pub name: String,
    pub backend: String,
    pub device_type: String,
    pub driver: String,
    pub driver_info: String,
}

pub struct Gpu {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub adapter: AdapterReport,
}

/// Which backends to try: `WGPU_BACKEND` (e.g. `vulkan`, `gl`) when set, else `requested`, else all.
pub fn backends(requested: Option<wgpu::Backends>) -> wgpu::Backends {
    wgpu::Backends::from_env()
        .or(requested)
        .unwrap_or(wgpu::Backends::all())
}

/// Opens a device. With `WGPU_BACKEND` (or `requested`) set, the best adapter of those backends;
/// otherwise the best of all: a discrete GPU, then an integrated one, then a virtual one, then
/// software, where GL llvmpipe goes before Vulkan lavapipe (about 1.7x faster measured at 128x128).
pub fn open(requested: Option<wgpu::Backends>) -> Result<Gpu, RenderError> {
    let backends = backends(requested);
    let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    descriptor.backends = backends;
    let instance = wgpu::Instance::new(descriptor);
    let adapters = pollster::block_on(instance.enumerate_adapters(backends));
    let rank = |a: &wgpu::Adapter| {
        let info = a.get_info();
        let kind = match info.device_type {
            wgpu::DeviceType::DiscreteGpu => 0,
            wgpu::DeviceType::IntegratedGpu => 1,
            wgpu::DeviceType::VirtualGpu => 2,
            wgpu::DeviceType::Cpu => 3,
            wgpu::DeviceType::Other => 4,
        };
        let backend = match (info.device_type, info.backend) {
            (wgpu::DeviceType::Cpu, wgpu::Backend::Gl) => 0,
            (wgpu::DeviceType::Cpu, _) => 1,
            (_, wgpu::Backend::Gl) => 1,
            _ => 0,
        };
        (kind, backend)
    };
    let adapter = adapters
        .into_iter()
        .min_by_key(rank)
        .ok_or_else(|| RenderError::NoAdapter {
            backends: format!("{backends:?}"),
            detail: "no adapter enumerated".to_string(),
        })?;
    let info = adapter.get_info();
    let report = AdapterReport {
        name: info.name.clone(),
        backend: format!("{:?}", info.backend),
        device_type: format!("{:?}", info.device_type),
        driver: info.driver.clone(),
        driver_info: info.driver_info.clone(),
    };
    let descriptor = wgpu::DeviceDescriptor {
        label: Some("harness renderer"),
        required_features: wgpu::Features::empty(),
        required_limits: wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits()),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::MemoryUsage,
        trace: wgpu::Trace::Off,
    };
    let (device, queue) = pollster::block_on(adapter.request_device(&descriptor)).map_err(|e| {
        RenderError::Device {
            adapter: format!("{} ({:?})", info.name, info.backend),
            detail: e.to_string(),
        }
    })?;
    Ok(Gpu {
        device,
        queue,
        adapter: report,
    })
}

/// Whether Mesa's CPU features are capped (`GALLIUM_OVERRIDE_CPU_CAPS` at SSE4.1 or below, or
/// `GALLIUM_NOSSE`), which makes llvmpipe's and lavapipe's images independent of the CPU model.
pub fn mesa_code_is_portable() -> bool {
    let capped = std::env::var("GALLIUM_OVERRIDE_CPU_CAPS").is_ok_and(|caps| {
        ["nosse", "sse", "sse2", "sse3", "ssse3", "sse4.1"].contains(&caps.as_str())
    });
    // Mesa's debug_get_bool_option: these spellings are false, anything else set is true.
    let no_sse = std::env::var("GALLIUM_NOSSE").is_ok_and(|v| {
        !matches!(
            v.as_str(),
            "" | "0" | "n" | "no" | "f" | "F" | "false" | "FALSE"
        )
    });
    capped || no_sse
}
