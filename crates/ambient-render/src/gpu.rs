//! A headless wgpu device (no window), as the tests, screenshots and the LUT check use it.

/// Why no device could be had.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No adapter: no Vulkan driver (install Mesa's lavapipe: `apt-get install mesa-vulkan-drivers`).
    #[error(
        "no GPU adapter found ({0}); for software Vulkan install Mesa's lavapipe (`apt-get install mesa-vulkan-drivers`)"
    )]
    NoAdapter(wgpu::RequestAdapterError),
    /// The adapter refused to open a device.
    #[error("the GPU adapter '{adapter}' could not open a device: {source}")]
    Device {
        /// The adapter's name.
        adapter: String,
        /// What went wrong.
        source: wgpu::RequestDeviceError,
    },
}

/// Instance, adapter, device and queue.
pub struct GpuContext {
    /// The wgpu instance.
    pub instance: wgpu::Instance,
    /// The chosen adapter.
    pub adapter: wgpu::Adapter,
    /// The device.
    pub device: wgpu::Device,
    /// Its queue.
    pub queue: wgpu::Queue,
}

impl GpuContext {
    /// Open a headless device on the default adapter (the backends and power preference follow
    /// `WGPU_BACKEND` / `WGPU_POWER_PREF`). Logs the adapter.
    pub fn headless() -> Result<Self, GpuError> {
        Self::with_instance(Self::instance(), None)
    }

    /// A wgpu instance with the backends from `WGPU_BACKEND` (on Vulkan the display handle is unused).
    pub fn instance() -> wgpu::Instance {
        wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env())
    }

    /// Opens a device on `instance` able to present to `surface` (when given).
    pub fn with_instance(instance: wgpu::Instance, surface: Option<&wgpu::Surface<'_>>) -> Result<Self, GpuError> {
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::from_env().unwrap_or_default(),
            force_fallback_adapter: false,
            compatible_surface: surface,
            ..Default::default()
        }))
        .map_err(GpuError::NoAdapter)?;
        let info = adapter.get_info();
        log::info!("GPU adapter: {} ({:?}, driver {} {})", info.name, info.backend, info.driver, info.driver_info);
        let (device, queue) = pollster::block_on(
            // Blending into the linear (Rgba32Float) target, for alpha-blended materials, where the
            // adapter can.
            adapter.request_device(&wgpu::DeviceDescriptor {
                label: Some("ambient"),
                required_features: adapter.features() & wgpu::Features::FLOAT32_BLENDABLE,
                ..Default::default()
            }),
        )
        .map_err(|source| GpuError::Device { adapter: info.name.clone(), source })?;
        Ok(Self { instance, adapter, device, queue })
    }

    /// The adapter's name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)").
    pub fn adapter_name(&self) -> String {
        self.adapter.get_info().name
    }
}
