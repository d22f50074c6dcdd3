//! Offscreen targets for headless rendering and probes, and reading their pixels back.

use crate::RenderError;
use crate::core::gpu::GpuContext;
use crate::names::OFFSCREEN_FORMAT;

/// Pixels read back from the GPU: tightly packed RGBA8 rows, top row first.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Pixels {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// `width * height * 4` bytes.
    pub rgba: Vec<u8>,
}

/// A colour texture to render into without a window, and read back.
pub struct OffscreenTarget {
    texture: wgpu::Texture,
    /// The view to pass as a [`crate::FrameTarget`].
    pub view: wgpu::TextureView,
    /// Size in pixels.
    pub size: (u32, u32),
}

impl OffscreenTarget {
    /// Creates a `width × height` target in [`OFFSCREEN_FORMAT`]; zero is taken as one, and a
    /// size beyond what the device can hold is an error rather than a device fault.
    pub fn new(gpu: &GpuContext, width: u32, height: u32) -> Result<Self, RenderError> {
        Self::with_format(gpu, width, height, OFFSCREEN_FORMAT)
    }

    /// Creates a target in `format` (e.g. [`crate::PROBE_FORMAT`] for probes).
    pub fn with_format(
        gpu: &GpuContext,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
    ) -> Result<Self, RenderError> {
        // COPY_DST: the compute path copies its result into a target of its own format. Where
        // the format without its sRGB suffix takes storage writes (floats, 8-bit RGBA), the
        // texture is made in that format and viewed in `format` for rendering, so the compute
        // path's shading pass writes it itself (the shader sRGB-encodes what it stores) and
        // nothing is copied.
        let storage = format.remove_srgb_suffix();
        // Viewing a texture in another format (its sRGB twin) is a downlevel feature: GL lacks it.
        let views_other_formats = storage == format
            || gpu
                .adapter
                .get_downlevel_capabilities()
                .flags
                .contains(wgpu::DownlevelFlags::VIEW_FORMATS);
        let storable = views_other_formats
            && storage
                .guaranteed_format_features(gpu.device.features())
                .allowed_usages
                .contains(wgpu::TextureUsages::STORAGE_BINDING);
        if !storable {
            return Self::with_usage(gpu, width, height, format, wgpu::TextureUsages::COPY_DST);
        }
        Self::create(
            gpu,
            (width, height),
            (storage, format),
            wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::STORAGE_BINDING,
        )
    }

    /// Creates a target in `format` that is a render attachment, can be read back, and has
    /// `usage` besides: without `COPY_DST` it stands for a swapchain that takes no copies.
    pub fn with_usage(
        gpu: &GpuContext,
        width: u32,
        height: u32,
        format: wgpu::TextureFormat,
        usage: wgpu::TextureUsages,
    ) -> Result<Self, RenderError> {
        Self::create(gpu, (width, height), (format, format), usage)
    }

    /// A texture of `formats.0` viewed in `formats.1` (the same format up to sRGB-ness).
    fn create(
        gpu: &GpuContext,
        (width, height): (u32, u32),
        (texture_format, view_format): (wgpu::TextureFormat, wgpu::TextureFormat),
        usage: wgpu::TextureUsages,
    ) -> Result<Self, RenderError> {
        let max = gpu.device.limits().max_texture_dimension_2d;
        if width > max || height > max {
            return Err(RenderError::TooLarge { width, height, max });
        }
        let texture = gpu.device.create_texture(&wgpu::TextureDescriptor {
            label: Some("offscreen frame"),
            size: wgpu::Extent3d {
                width: width.max(1),
                height: height.max(1),
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: texture_format,
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC | usage,
            view_formats: if view_format == texture_format {
                &[]
            } else {
                std::slice::from_ref(&view_format)
            },
        });
        // An sRGB view of a storage texture is for rendering only (sRGB takes no storage writes).
        let view = texture.create_view(&wgpu::TextureViewDescriptor {
            format: Some(view_format),
            usage: (view_format != texture_format)
                .then_some(wgpu::TextureUsages::RENDER_ATTACHMENT),
            ..Default::default()
        });
        Ok(Self {
            texture,
            view,
            size: (width.max(1), height.max(1)),
        })
    }

    /// Copies an 8-bit RGBA target back to the CPU, waiting for the GPU.
    pub fn read(&self, gpu: &GpuContext) -> Result<Pixels, RenderError> {
        let (width, height) = self.size;
        let rgba = self.read_bytes(gpu, 4)?;
        Ok(Pixels {
            width,
            height,
            rgba,
        })
    }

    /// Copies an `Rgba32Float` target back to the CPU: `width × height` texels, top row first.
    pub fn read_rgba32f(&self, gpu: &GpuContext) -> Result<Vec<[f32; 4]>, RenderError> {
        let bytes = self.read_bytes(gpu, 16)?;
        Ok(bytes
            .chunks_exact(16)
            .map(|texel| {
                let mut out = [0.0f32; 4];
                for (value, chunk) in out.iter_mut().zip(texel.chunks_exact(4)) {
                    *value = f32::from_le_bytes([chunk[0], chunk[1], chunk[2], chunk[3]]);
                }
                out
            })
            .collect())
    }

    fn read_bytes(&self, gpu: &GpuContext, bytes_per_texel: u32) -> Result<Vec<u8>, RenderError> {
        crate::core::readback::read_texture_level(
            &gpu.device,
            &gpu.queue,
            &self.texture,
            (0, bytes_per_texel),
        )
    }
}
