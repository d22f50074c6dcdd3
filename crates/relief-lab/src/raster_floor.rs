//! The raster floor: what a render pass over the whole frame costs on this adapter when its
//! shaders do nothing, for each kind of output the renderer's raster passes write.
//!
//! The compute path's first pass is a raster pass (the visibility buffer's 8-byte ids or the
//! G-buffer); the forward path's is the whole method in a fragment shader. On GPUs whose pixel
//! shaders run on a few SMs (`docs/gpu-timings.md`) that pass, not the compute shading, can
//! bound the compute path, which beats the forward march by a wide margin only where that pass
//! is small beside it. The floor says how small it can be: one triangle covering the frame,
//! drawn
//!
//! - depth-only (no fragment stage: what a depth pre-pass costs),
//! - writing a 4-byte id (`R32Uint`: a visibility buffer packing draw and triangle in 32 bits),
//! - writing 8-byte ids (`Rg32Uint`: the visibility buffer as the renderer writes it),
//! - writing 8-bit colour (`Rgba8Unorm`: a forward pass with a free shader),
//!
//! each with a `Depth32Float` depth test and write, timed by timestamp queries, several times,
//! the median kept. A raster pass far above its floor spends its time in its vertex or fragment
//! work; one near it can only shrink by writing less or not rasterising at all.

use relief_render::{GpuContext, PassTimer, RenderError, TimingReadback};

/// The blit's frame-covering triangle (`vs_blit`), then the floor's fragment entries.
const SHADER: [&str; 2] = [
    include_str!("../../../shaders/blit.wgsl"),
    include_str!("../../../shaders/raster_floor.wgsl"),
];

/// One kind of raster pass the floor times.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FloorPass {
    /// Depth test and write, no fragment stage.
    DepthOnly,
    /// A fragment stage storing one `u32`.
    Id32,
    /// A fragment stage storing two `u32`s (the visibility buffer's format).
    Id64,
    /// A fragment stage storing 8-bit RGBA.
    Color8,
}

impl FloorPass {
    /// Every kind, cheapest output first.
    pub const ALL: [FloorPass; 4] = [Self::DepthOnly, Self::Id32, Self::Id64, Self::Color8];

    /// Stable id for reports and the pass's timestamp label.
    pub fn id(self) -> &'static str {
        match self {
            Self::DepthOnly => "depth_only",
            Self::Id32 => "id32",
            Self::Id64 => "id64",
            Self::Color8 => "color8",
        }
    }

    /// Its fragment entry and colour target (`None`: depth-only).
    fn output(self) -> Option<(&'static str, wgpu::TextureFormat)> {
        match self {
            Self::DepthOnly => None,
            Self::Id32 => Some(("fs_id32", wgpu::TextureFormat::R32Uint)),
            Self::Id64 => Some(("fs_id64", wgpu::TextureFormat::Rg32Uint)),
            Self::Color8 => Some(("fs_color8", wgpu::TextureFormat::Rgba8Unorm)),
        }
    }
}

/// What [`raster_floor`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct RasterFloor {
    /// The frame's size in pixels.
    pub size: (u32, u32),
    /// Timed runs per kind.
    pub runs: u32,
    /// Each kind's median milliseconds, in [`FloorPass::ALL`]'s order.
    pub median_ms: Vec<(String, f64)>,
}

impl RasterFloor {
    /// The median of `pass`, when measured.
    pub fn ms(&self, pass: FloorPass) -> Option<f64> {
        self.median_ms
            .iter()
            .find(|(id, _)| id == pass.id())
            .map(|(_, ms)| *ms)
    }

    /// A raster pass of `pass_ms` writing what `pass` writes over `coverage` (0–1) of the frame,
    /// against the floor over those pixels: the whole frame's floor times the coverage. `None`
    /// where `pass` was not measured or nothing is covered.
    pub fn ratio(&self, pass: FloorPass, pass_ms: f64, coverage: f64) -> Option<RasterRatio> {
        let floor_ms = self.ms(pass)? * coverage;
        (floor_ms > 0.0 && pass_ms.is_finite()).then(|| RasterRatio {
            pass_ms,
            coverage,
            floor_ms,
            ratio: pass_ms / floor_ms,
        })
    }
}

/// A raster pass against its floor over the pixels it covers ([`RasterFloor::ratio`]).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct RasterRatio {
    /// The pass's GPU milliseconds.
    pub pass_ms: f64,
    /// The share of the frame's pixels it covers.
    pub coverage: f64,
    /// The floor's milliseconds over those pixels.
    pub floor_ms: f64,
    /// `pass_ms / floor_ms`: 1 is the floor, below 1 a pass that beats the hardware pass's floor
    /// (the compute raster does not rasterise through the fragment stage at all).
    pub ratio: f64,
}

/// The pipeline of `pass`: the frame-covering triangle with a depth test and write, and the
/// pass's fragment entry and colour target where it has one.
fn pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    pass: FloorPass,
) -> wgpu::RenderPipeline {
    let output = pass.output();
    let targets = output.map(|(_, format)| {
        [Some(wgpu::ColorTargetState {
            format,
            blend: None,
            write_mask: wgpu::ColorWrites::ALL,
        })]
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(pass.id()),
        layout: None,
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_blit"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[],
        },
        primitive: wgpu::PrimitiveState::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: relief_render::DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: output
            .zip(targets.as_ref())
            .map(|((entry, _), targets)| wgpu::FragmentState {
                module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                targets,
            }),
        multiview_mask: None,
        cache: None,
    })
}

/// Times each [`FloorPass`] over a `size` frame `runs` times (after one untimed frame that pays
/// for compilation and first touches). `None` where the adapter has no timestamp queries: a
/// render pass this short cannot be told from submission overhead by the wall clock.
pub fn raster_floor(
    gpu: &GpuContext,
    size: (u32, u32),
    runs: u32,
) -> Result<Option<RasterFloor>, RenderError> {
    if !gpu.timestamps {
        return Ok(None);
    }
    let device = &gpu.device;
    let extent = wgpu::Extent3d {
        width: size.0.max(1),
        height: size.1.max(1),
        depth_or_array_layers: 1,
    };
    let target = |format, label| {
        device
            .create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: extent,
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
                view_formats: &[],
            })
            .create_view(&wgpu::TextureViewDescriptor::default())
    };
    let depth = target(relief_render::DEPTH_FORMAT, "raster floor depth");
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("raster floor"),
        source: wgpu::ShaderSource::Wgsl(SHADER.concat().into()),
    });
    let passes: Vec<_> = FloorPass::ALL
        .iter()
        .map(|&pass| {
            let output = pass.output();
            let pipeline = pipeline(device, &module, pass);
            let view = output.map(|(_, format)| target(format, pass.id()));
            (pass, pipeline, view)
        })
        .collect();
    let mut timer = PassTimer::new(device, &gpu.queue, true, FloorPass::ALL.len() as u32);
    let mut times: Vec<Vec<f64>> = vec![Vec::new(); passes.len()];
    for run in 0..=runs.max(1) {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("raster floor"),
        });
        timer.begin_frame();
        for (pass, pipeline, view) in &passes {
            let color = view.as_ref().map(|view| wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            });
            // A depth-only pipeline has no colour target, so its pass lists no attachment.
            let colors: Vec<_> = color.into_iter().map(Some).collect();
            let mut render = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some(pass.id()),
                color_attachments: &colors,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &depth,
                    // Cleared each pass, so every pass writes every pixel's depth.
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(1.0),
                        store: wgpu::StoreOp::Store,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: timer.render_pass_writes(pass.id()),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            render.set_pipeline(pipeline);
            render.draw(0..3, 0..1);
        }
        timer.resolve(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        let timings = timer.finish_frame(device, TimingReadback::Blocking);
        if run == 0 {
            continue;
        }
        for (slot, (pass, _, _)) in passes.iter().enumerate() {
            let timing = timings
                .iter()
                .find(|t| t.pass == pass.id())
                .ok_or_else(|| {
                    RenderError::Readback(format!(
                        "the raster floor's {} pass timestamps did not come back",
                        pass.id()
                    ))
                })?;
            times[slot].push(timing.milliseconds);
        }
    }
    let median_ms = passes
        .iter()
        .zip(times)
        .map(|((pass, _, _), mut ms)| {
            ms.sort_by(f64::total_cmp);
            (pass.id().to_owned(), ms[ms.len() / 2])
        })
        .collect();
    Ok(Some(RasterFloor {
        size: (extent.width, extent.height),
        runs: runs.max(1),
        median_ms,
    }))
}
