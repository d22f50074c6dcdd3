//! The exact tracer's height pyramid, built on the GPU from the uploaded height map
//! (`shaders/pyramid.wgsl`, one dispatch per level) whenever a material's heights are uploaded
//! for a method that samples [`TextureSlot::Pyramid`](relief_material::TextureSlot): at load and
//! after every height-map change (a reloaded material is a new upload). The layout is
//! `relief_material::pyramid`'s, whose CPU build is what tests compare this one with.

use relief_material::pyramid::padded_size;
use relief_material::texture::mip_count;

const SHADER: &str = include_str!("../../../../shaders/pyramid.wgsl");
/// The pyramid's format: largest and smallest height in red and green (read with `textureLoad`;
/// f16 like the heights, so exact).
pub const PYRAMID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const WORKGROUP: u32 = 8;

/// The two kernels (level 0 from the heights, level k from level k − 1), compiled once per
/// device.
#[derive(Debug)]
pub struct PyramidBuilder {
    base: wgpu::ComputePipeline,
    level: wgpu::ComputePipeline,
}

impl PyramidBuilder {
    /// Compiles the kernels.
    pub fn new(device: &wgpu::Device) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("height pyramid"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let pipeline = |entry: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: None,
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                cache: None,
            })
        };
        Self {
            base: pipeline("cs_pyramid_base"),
            level: pipeline("cs_pyramid_level"),
        }
    }

    /// The pyramid of `heights` (a single-channel float texture; level 0 is read), recorded and
    /// submitted on `queue`.
    pub fn build(
        &self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        heights: &wgpu::Texture,
        label: &str,
    ) -> wgpu::Texture {
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(label) });
        let pyramid = self.record(device, &mut encoder, heights, (label, None));
        queue.submit([encoder.finish()]);
        pyramid
    }

    /// Records the build of `heights`' pyramid into `encoder` as one compute pass (with
    /// `timestamps` when timed), returning the texture it fills.
    pub fn record(
        &self,
        device: &wgpu::Device,
        encoder: &mut wgpu::CommandEncoder,
        heights: &wgpu::Texture,
        (label, timestamps): (&str, Option<wgpu::ComputePassTimestampWrites<'_>>),
    ) -> wgpu::Texture {
        let (width, height) = padded_size(heights.width(), heights.height());
        let levels = mip_count(width, height);
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some(label),
            size: wgpu::Extent3d {
                width,
                height,
                depth_or_array_layers: 1,
            },
            mip_level_count: levels,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: PYRAMID_FORMAT,
            usage: wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        let level_view = |level: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some(label),
                base_mip_level: level,
                mip_level_count: Some(1),
                ..Default::default()
            })
        };
        // Levels 0 to `level − 1`, of which the kernel reads the last.
        let lower_levels = |level: u32| {
            texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some(label),
                base_mip_level: 0,
                mip_level_count: Some(level),
                ..Default::default()
            })
        };
        let height_view = heights.create_view(&wgpu::TextureViewDescriptor {
            base_mip_level: 0,
            mip_level_count: Some(1),
            ..Default::default()
        });
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(label),
            timestamp_writes: timestamps,
        });
        for level in 0..levels {
            let (pipeline, source) = if level == 0 {
                (&self.base, height_view.clone())
            } else {
                (&self.level, lower_levels(level))
            };
            let bind = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some(label),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(&source),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(&level_view(level)),
                    },
                ],
            });
            let (w, h) = ((width >> level).max(1), (height >> level).max(1));
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, &bind, &[]);
            pass.dispatch_workgroups(w.div_ceil(WORKGROUP), h.div_ceil(WORKGROUP), 1);
        }
        drop(pass);
        texture
    }
}

/// Level `level` of a pyramid texture read back as `[largest, smallest]` per cell, row-major
/// (tests and tools: it waits for the GPU).
pub fn read_level(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    pyramid: &wgpu::Texture,
    level: u32,
) -> Result<Vec<[f32; 2]>, crate::RenderError> {
    let bytes = crate::core::readback::read_texture_level(device, queue, pyramid, (level, 8))?;
    let value = |texel: &[u8], at: usize| half::f16::from_le_bytes([texel[at], texel[at + 1]]);
    Ok(bytes
        .chunks_exact(8)
        .map(|texel| [value(texel, 0).to_f32(), value(texel, 2).to_f32()])
        .collect())
}
