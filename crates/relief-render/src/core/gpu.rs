//! The device: instance, adapter, device and queue, the features relief asks for and the
//! limits it reads. Every other part borrows a [`GpuContext`]; it must never know what is drawn.

use crate::RenderError;

/// The wgpu objects every other part of the renderer borrows.
pub struct GpuContext {
    /// The instance the adapter came from; a window surface must be made from the same one.
    pub instance: wgpu::Instance,
    /// The adapter in use (lavapipe, llvmpipe or a real GPU).
    pub adapter: wgpu::Adapter,
    /// The logical device.
    pub device: wgpu::Device,
    /// The queue work is submitted on.
    pub queue: wgpu::Queue,
    /// Whether GPU pass timings can be measured on this device.
    pub timestamps: bool,
}

impl GpuContext {
    /// Opens a device with no surface, for headless rendering and tests.
    ///
    /// `WGPU_BACKEND` (`vulkan`, `gl`, …) chooses the backend; by default every native backend is
    /// tried, so llvmpipe's GL is used when it is the only adapter.
    pub fn headless() -> Result<Self, RenderError> {
        let instance = Self::new_instance();
        Self::with_instance(instance, None)
    }

    /// Opens a device with no surface on one of `backends` only, e.g. to compare backends.
    pub fn headless_on(backends: wgpu::Backends) -> Result<Self, RenderError> {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        descriptor.backends = backends;
        Self::with_instance(wgpu::Instance::new(descriptor), None)
    }

    /// Creates the instance with the backends `WGPU_BACKEND` asks for.
    pub fn new_instance() -> wgpu::Instance {
        let mut descriptor = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
        descriptor.backends =
            wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY | wgpu::Backends::GL);
        wgpu::Instance::new(descriptor)
    }

    /// Opens a device on `instance` that can present to `surface`, if one is given.
    pub fn with_instance(
        instance: wgpu::Instance,
        surface: Option<&wgpu::Surface<'_>>,
    ) -> Result<Self, RenderError> {
        let adapter =
            pollster::block_on(
                instance.request_adapter(&wgpu::RequestAdapterOptions {
                    power_preference: wgpu::PowerPreference::from_env()
                        .unwrap_or(wgpu::PowerPreference::HighPerformance),
                    force_fallback_adapter: false,
                    compatible_surface: surface,
                    ..Default::default()
                }),
            )
            .map_err(|error| RenderError::NoAdapter(error.to_string()))?;
        // PRIMITIVE_INDEX where the adapter has it, for the compute path's visibility buffer
        // (`crate::core::formats::Attributes::Visibility`); without it that path keeps the G-buffer.
        // TIMESTAMP_QUERY_INSIDE_ENCODERS times the compute path's copy, which runs outside any
        // pass.
        let wanted = wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS
            | wgpu::Features::PRIMITIVE_INDEX
            // The compute path stores a BGRA frame's lit colour in its own format and copies it.
            | wgpu::Features::BGRA8UNORM_STORAGE;
        let features = adapter.features() & wanted;
        // Up to 8 storage buffers a stage where the adapter has them (WebGPU's default; the
        // downlevel minimum is 4): the visibility buffer's compute pass binds
        // `crate::names::VISIBILITY_STORAGE_BUFFERS`, and keeps the G-buffer where it cannot.
        let limits = wgpu::Limits {
            max_storage_buffers_per_shader_stage: adapter
                .limits()
                .max_storage_buffers_per_shader_stage
                .clamp(4, 8),
            ..wgpu::Limits::downlevel_defaults().using_resolution(adapter.limits())
        };
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("relief device"),
            required_features: features,
            required_limits: limits,
            ..Default::default()
        }))
        .map_err(|error| RenderError::NoDevice(error.to_string()))?;
        let info = adapter.get_info();
        log::info!(
            "adapter: {} ({:?}, {:?})",
            info.name,
            info.backend,
            info.device_type
        );
        Ok(Self {
            instance,
            adapter,
            device,
            queue,
            timestamps: features.contains(wgpu::Features::TIMESTAMP_QUERY),
        })
    }

    /// A one-line description of the adapter, for reports.
    pub fn adapter_description(&self) -> String {
        let info = self.adapter.get_info();
        format!(
            "{} ({:?}, driver {} {})",
            info.name, info.backend, info.driver, info.driver_info
        )
    }

    /// Waits until the GPU has finished everything submitted so far (benchmarks call it outside
    /// the timed part of a frame, so the queue does not grow without bound).
    pub fn wait_idle(&self) -> Result<(), RenderError> {
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map(|_| ())
            .map_err(|error| RenderError::Readback(error.to_string()))
    }
}
