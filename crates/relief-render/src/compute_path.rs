//! The compute shading path: a thin raster pass writes a G-buffer (`shaders/visibility.wgsl`,
//! `gbuffer.wgsl`) and depth, a compute pass runs every draw's method per pixel
//! (`compute.wgsl`: the same method, effect and lighting functions as the fragment stage) over
//! the 8×8 tiles the draw covers (`crate::compute_tiles`), and a blit brings the result into the
//! frame's own format.
//!
//! Why: on the data-centre GPUs relief is measured on, fragment work runs on a few of the chip's
//! SMs while compute runs on all of them; the marching methods are loops of dependent fetches,
//! which is exactly the work to move. Why a G-buffer and not a visibility buffer (triangle and
//! instance ids, attributes re-interpolated in compute): it needs no vertex data in storage
//! buffers and no re-interpolation code beside the vertex stage's own, at 32 bytes a pixel; the
//! visibility buffer's smaller raster output is left for a later measurement.
//!
//! What this path does differently (and reports): a pixel keeps one surface, so a silhouette's
//! hole shows the background instead of the surface behind; the pixel depth offset is not
//! written (the depth test ran in the raster pass); draws whose method has no compute entry in
//! its row (the reference, whose work is geometry) are drawn by the forward pass on top, against
//! the G-buffer's depth.

use std::collections::HashMap;

use bytemuck::{Pod, Zeroable};
use relief_graph::{GraphError, PassNode, Resources};
use relief_material::{Effects, ShadingMethod};

use crate::frame::{FRAME, FrameContext, PreparedDraw};
use crate::pipeline::BindLayouts;
use crate::shader::ShaderLibrary;
use crate::variant::{DrawPart, VariantKey, VertexLayout, vertex_buffer_layout, vertex_entry};

/// The G-buffer's first target (UV and its derivatives).
pub const GBUFFER_A: &str = "gbuffer a";
/// The G-buffer's second target (normal, tangent, flags, draw index).
pub const GBUFFER_B: &str = "gbuffer b";
/// What the compute pass stores per pixel before the blit.
pub const SHADED: &str = "shaded";
/// The thin raster pass.
pub const GBUFFER_PASS: &str = "gbuffer";
/// The compute shading pass.
pub const SHADE_PASS: &str = "shade";
/// The copy into the frame's format.
pub const BLIT_PASS: &str = "blit";

/// The G-buffer targets' format: 4 × 32-bit words each.
pub const GBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// The compute pass's output: storable everywhere, exact for probe records.
pub const SHADED_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// The compute pass's parameters (`ComputeShade` in `shaders/compute.wgsl`).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(crate) struct ComputeShadeUniform {
    pub(crate) inverse_view_proj: [[f32; 4]; 4],
    pub(crate) background: [f32; 4],
    pub(crate) control: [u32; 4],
}

impl ComputeShadeUniform {
    /// The parameters of a frame of `scene` at `aspect` writing `output` (the lit colour, probe
    /// records or step records; the background is "not covered" for records).
    pub(crate) fn new(
        scene: &crate::scene::FrameScene,
        aspect: f32,
        output: crate::variant::FragmentOutput,
    ) -> Self {
        use crate::variant::FragmentOutput;
        let background = match output {
            FragmentOutput::Shaded => {
                let [r, g, b] = scene.clear_color.map(|c| c as f32);
                [r, g, b, 1.0]
            }
            FragmentOutput::Probe | FragmentOutput::Steps => [0.0; 4],
        };
        let mode = match output {
            FragmentOutput::Shaded => 0,
            FragmentOutput::Probe => 1,
            FragmentOutput::Steps => 2,
        };
        Self {
            inverse_view_proj: scene
                .camera
                .view_projection(aspect)
                .inverse()
                .to_cols_array_2d(),
            background,
            control: [0, 0, mode, 0],
        }
    }
}

/// The WGSL mirror of [`ComputeShadeUniform`], checked by a test against `compute.wgsl`.
pub const COMPUTE_SHADE_FIELDS: [(&str, usize); 3] = [
    (
        "inverse_view_proj",
        std::mem::offset_of!(ComputeShadeUniform, inverse_view_proj),
    ),
    (
        "background",
        std::mem::offset_of!(ComputeShadeUniform, background),
    ),
    (
        "control",
        std::mem::offset_of!(ComputeShadeUniform, control),
    ),
];

fn compute_entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

/// Group 3 of `cs_shade`.
pub(crate) fn compute_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let uint = wgpu::BindingType::Texture {
        sample_type: wgpu::TextureSampleType::Uint,
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("compute shading layout"),
        entries: &[
            compute_entry(3, uint),
            compute_entry(4, uint),
            compute_entry(
                5,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            ),
            compute_entry(
                6,
                wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: SHADED_FORMAT,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
            ),
            compute_entry(
                9,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
            ),
            compute_entry(10, storage(true)),
            compute_entry(11, storage(false)),
            compute_entry(12, storage(false)),
        ],
    })
}

fn storage(read_only: bool) -> wgpu::BindingType {
    wgpu::BindingType::Buffer {
        ty: wgpu::BufferBindingType::Storage { read_only },
        has_dynamic_offset: false,
        min_binding_size: None,
    }
}

/// Group 3 of `cs_tiles` and `cs_tile_args` (the only groups they use): the G-buffer's draw
/// field and depth, the output (for the background), the parameters, the draws' entries and the
/// tile lists (with their flags), counts and dispatch sizes (`compute.wgsl`).
pub(crate) fn tiles_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("compute tiles layout"),
        entries: &[
            compute_entry(
                4,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Uint,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            ),
            compute_entry(
                5,
                wgpu::BindingType::Texture {
                    sample_type: wgpu::TextureSampleType::Depth,
                    view_dimension: wgpu::TextureViewDimension::D2,
                    multisampled: false,
                },
            ),
            compute_entry(
                6,
                wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: SHADED_FORMAT,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
            ),
            compute_entry(
                9,
                wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: false,
                    min_binding_size: None,
                },
            ),
            compute_entry(10, storage(true)),
            compute_entry(11, storage(false)),
            compute_entry(12, storage(false)),
            compute_entry(13, storage(false)),
        ],
    })
}

const BLIT_SHADER: &str = include_str!("../../../shaders/blit.wgsl");

/// The compute path's pipelines, compiled on first use.
#[derive(Default)]
pub(crate) struct ComputePipelines {
    gbuffer: HashMap<VertexLayout, wgpu::RenderPipeline>,
    shade: HashMap<(ShadingMethod, Effects), wgpu::ComputePipeline>,
    /// `cs_tiles` and `cs_tile_args` (from the flat method's composition: they use no method).
    tiles: Option<(wgpu::ComputePipeline, wgpu::ComputePipeline)>,
    blit: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    blit_layout: Option<wgpu::BindGroupLayout>,
}

/// The effects the compute path runs for `key` (the depth offset is a raster-stage effect).
pub(crate) fn compute_effects(key: VariantKey) -> Effects {
    Effects {
        depth_offset: false,
        ..key.effects
    }
}

impl ComputePipelines {
    pub(crate) fn prepare(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        library: &ShaderLibrary,
        (gbuffer_module, depth, early_exit): (&wgpu::ShaderModule, wgpu::TextureFormat, bool),
        key: VariantKey,
    ) {
        self.gbuffer.entry(key.layout).or_insert_with(|| {
            gbuffer_pipeline(device, layouts, gbuffer_module, depth, key.layout)
        });
        let constants = [("early_exit", if early_exit { 1.0 } else { 0.0 })];
        if self.tiles.is_none() {
            let composed = library.compose_compute(ShadingMethod::Flat, Effects::NONE);
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("compute tiles"),
                source: wgpu::ShaderSource::Wgsl(composed.text.into()),
            });
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("compute tiles"),
                bind_group_layouts: &[None, None, None, Some(&layouts.tiles)],
                immediate_size: 0,
            });
            let pipeline = |entry: &str| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(&layout),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: wgpu::PipelineCompilationOptions {
                        constants: &constants,
                        ..Default::default()
                    },
                    cache: None,
                })
            };
            self.tiles = Some((pipeline("cs_tiles"), pipeline("cs_tile_args")));
        }
        let effects = compute_effects(key);
        self.shade.entry((key.method, effects)).or_insert_with(|| {
            let composed = library.compose_compute(key.method, effects);
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some(&format!("compute shading ({})", key.method.id())),
                source: wgpu::ShaderSource::Wgsl(composed.text.into()),
            });
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("compute shading"),
                bind_group_layouts: &[
                    Some(&layouts.frame),
                    Some(&layouts.object),
                    Some(layouts.material(key.method)),
                    Some(&layouts.compute),
                ],
                immediate_size: 0,
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("compute shading ({})", key.method.id())),
                layout: Some(&layout),
                module: &module,
                entry_point: Some("cs_shade"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            })
        });
    }

    /// Pipelines created so far (G-buffer rasters, shading dispatches, the tile pair, blits).
    pub(crate) fn count(&self) -> usize {
        self.gbuffer.len()
            + self.shade.len()
            + self.blit.len()
            + 2 * usize::from(self.tiles.is_some())
    }

    pub(crate) fn gbuffer(&self, layout: VertexLayout) -> Option<&wgpu::RenderPipeline> {
        self.gbuffer.get(&layout)
    }

    pub(crate) fn shade(&self, key: VariantKey) -> Option<&wgpu::ComputePipeline> {
        self.shade.get(&(key.method, compute_effects(key)))
    }

    /// The blit into `format` targets and its layout, compiled on first use.
    pub(crate) fn prepare_blit(&mut self, device: &wgpu::Device, format: wgpu::TextureFormat) {
        let layout = self
            .blit_layout
            .get_or_insert_with(|| {
                device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some("blit layout"),
                    entries: &[wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    }],
                })
            })
            .clone();
        self.blit.entry(format).or_insert_with(|| {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("blit"),
                source: wgpu::ShaderSource::Wgsl(BLIT_SHADER.into()),
            });
            let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("blit"),
                bind_group_layouts: &[Some(&layout)],
                immediate_size: 0,
            });
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some("blit"),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &module,
                    entry_point: Some("vs_blit"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    buffers: &[],
                },
                primitive: wgpu::PrimitiveState::default(),
                depth_stencil: None,
                multisample: wgpu::MultisampleState::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &module,
                    entry_point: Some("fs_blit"),
                    compilation_options: wgpu::PipelineCompilationOptions::default(),
                    targets: &[Some(wgpu::ColorTargetState {
                        format,
                        blend: None,
                        write_mask: wgpu::ColorWrites::ALL,
                    })],
                }),
                multiview_mask: None,
                cache: None,
            })
        });
    }

    pub(crate) fn blit(
        &self,
        format: wgpu::TextureFormat,
    ) -> Option<(&wgpu::RenderPipeline, &wgpu::BindGroupLayout)> {
        Some((self.blit.get(&format)?, self.blit_layout.as_ref()?))
    }
}

fn gbuffer_pipeline(
    device: &wgpu::Device,
    layouts: &BindLayouts,
    module: &wgpu::ShaderModule,
    depth: wgpu::TextureFormat,
    layout: VertexLayout,
) -> wgpu::RenderPipeline {
    let key = VariantKey::new(
        ShadingMethod::Flat,
        layout == VertexLayout::PositionNormalUvTangent,
    );
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some("gbuffer"),
        bind_group_layouts: &[Some(&layouts.frame), Some(&layouts.object)],
        immediate_size: 0,
    });
    let target = Some(wgpu::ColorTargetState {
        format: GBUFFER_FORMAT,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&format!("gbuffer / {layout:?}")),
        layout: Some(&pipeline_layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(vertex_entry(key, DrawPart::Surface)),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(vertex_buffer_layout(key, DrawPart::Surface))],
        },
        primitive: wgpu::PrimitiveState {
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: depth,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_gbuffer"),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[target.clone(), target],
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Whether `draw` is shaded by the compute pass (its row lists the compute path).
pub(crate) fn computed(draw: &PreparedDraw) -> bool {
    crate::method::spec(draw.key.method)
        .paths
        .contains(&crate::method::ShadingPath::Compute)
}

/// The compute path's bind groups for one frame's transients.
pub(crate) struct ComputeBindGroups {
    /// Group 3 of `cs_shade`.
    pub(crate) shade: wgpu::BindGroup,
    /// Group 3 of `cs_tiles` and `cs_tile_args`.
    pub(crate) tiles: wgpu::BindGroup,
    /// The blit's source binding.
    pub(crate) blit: wgpu::BindGroup,
}

/// What the compute path's passes share, beside the frame context.
pub(crate) struct ComputeFrame<'a> {
    pub(crate) groups: &'a ComputeBindGroups,
    /// Per draw (by its index in the frame) its bounds and tile segment (`compute_draws` in
    /// `compute.wgsl`; [`crate::compute_tiles::plan`]).
    pub(crate) draws: &'a [crate::compute_tiles::ComputeDraw],
    /// The tile lists' buffers (their counts are cleared and their dispatch sizes read here).
    pub(crate) tiles: &'a crate::compute_tiles::TileBuffers,
    /// The frame's size in pixels.
    pub(crate) size: (u32, u32),
}

/// Declares the compute path's G-buffer raster pass (creating both G-buffer targets and the
/// depth buffer, which the compute pass reads) and its shading pass (creating [`SHADED`]) in a
/// `size` frame's graph. The caller adds what reads [`SHADED`]: the frame's blit, or a compare
/// view's pass.
pub(crate) fn declare_passes(graph: &mut relief_graph::RenderGraph, size: (u32, u32)) {
    use relief_graph::{PassKind, TextureInfo};
    let sampled = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let gbuffer = |label: &str| TextureInfo::new(size, GBUFFER_FORMAT, sampled).with_label(label);
    graph
        .add_pass(GBUFFER_PASS, PassKind::Render)
        .creates(GBUFFER_A, gbuffer("gbuffer a"))
        .creates(GBUFFER_B, gbuffer("gbuffer b"))
        .creates(
            crate::frame::DEPTH,
            TextureInfo::new(size, crate::renderer::DEPTH_FORMAT, sampled).with_label("depth"),
        );
    graph
        .add_pass(SHADE_PASS, PassKind::Compute)
        .reads(GBUFFER_A)
        .reads(GBUFFER_B)
        .reads(crate::frame::DEPTH)
        .creates(
            SHADED,
            TextureInfo::new(
                size,
                SHADED_FORMAT,
                wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
            )
            .with_label("shaded"),
        );
}

/// The pixels `corners` (object-space points) cover under `clip_from_object` in a `size` frame,
/// `[x0, y0, x1, y1)`, one pixel wider each way for rasterisation's edges; the whole frame when a
/// corner is at or behind the eye (its projection is unbounded).
pub(crate) fn pixel_rect(
    clip_from_object: glam::Mat4,
    corners: impl IntoIterator<Item = glam::Vec3>,
    size: (u32, u32),
) -> [u32; 4] {
    let full = [0, 0, size.0, size.1];
    let (mut lo, mut hi) = (
        glam::Vec2::splat(f32::INFINITY),
        glam::Vec2::splat(f32::NEG_INFINITY),
    );
    for corner in corners {
        let clip = clip_from_object * corner.extend(1.0);
        // NaN fails `is_finite`, so the comparison below sees numbers only.
        if !clip.is_finite() || clip.w <= 1e-6 {
            return full;
        }
        let ndc = glam::Vec2::new(clip.x, clip.y) / clip.w;
        // NDC y is up; pixel rows run down.
        let pixel = glam::Vec2::new(
            (ndc.x * 0.5 + 0.5) * size.0 as f32,
            (0.5 - ndc.y * 0.5) * size.1 as f32,
        );
        lo = lo.min(pixel);
        hi = hi.max(pixel);
    }
    if lo.x > hi.x || lo.y > hi.y {
        return [0, 0, 0, 0];
    }
    let clamp = |v: f32, max: u32| v.clamp(0.0, max as f32) as u32;
    [
        clamp(lo.x.floor() - 1.0, size.0),
        clamp(lo.y.floor() - 1.0, size.1),
        clamp(hi.x.ceil() + 1.0, size.0),
        clamp(hi.y.ceil() + 1.0, size.1),
    ]
}

pub(crate) struct GBufferPass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for GBufferPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let attachment = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    // Zero: draw index 0, no geometry.
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(GBUFFER_PASS),
            color_attachments: &[
                attachment(resources.view(GBUFFER_A)?),
                attachment(resources.view(GBUFFER_B)?),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: resources.view(crate::frame::DEPTH)?,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(GBUFFER_PASS),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        for draw in context.draws.iter().filter(|draw| computed(draw)) {
            let Some(pipeline) = context.pipelines.compute.gbuffer(draw.key.layout) else {
                continue;
            };
            let mesh = &context.meshes[draw.mesh];
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            // The vertex stage reads the draw's transform at its instance index (its slot).
            for range in mesh.index_ranges(draw.submesh) {
                pass.draw_indexed(range, 0, draw.slot()..draw.slot() + 1);
            }
        }
        Ok(())
    }
}

pub(crate) struct ShadePass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ShadePass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let Some(frame) = &context.compute else {
            return Ok(());
        };
        encoder.clear_buffer(&frame.tiles.counts, 0, None);
        encoder.clear_buffer(&frame.tiles.list, 0, None);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(SHADE_PASS),
            timestamp_writes: context.timer.compute_pass_writes(SHADE_PASS),
        });
        // The background and each draw's tile list, then each list's dispatch size.
        if let Some((tiles, args)) = &context.pipelines.compute.tiles {
            pass.set_bind_group(3, &frame.groups.tiles, &[]);
            pass.set_pipeline(tiles);
            let tile = crate::compute_tiles::TILE;
            // An invocation per tile row: 8 tile columns × 8 rows a workgroup.
            let columns = frame.size.0.div_ceil(tile);
            pass.dispatch_workgroups(columns.div_ceil(8), frame.size.1.div_ceil(8), 1);
            pass.set_pipeline(args);
            pass.dispatch_workgroups((frame.draws.len() as u32).div_ceil(64).max(1), 1, 1);
        }
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        pass.set_bind_group(3, &frame.groups.shade, &[]);
        for (index, draw) in context.draws.iter().enumerate() {
            let Some(entry) = frame.draws.get(index) else {
                continue;
            };
            if !computed(draw) || entry.is_empty() {
                continue;
            }
            let (Some(pipeline), Some(material)) = (
                context.pipelines.compute.shade(draw.key),
                context.materials[draw.material].bind_group(draw.key.method),
            ) else {
                continue;
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_bind_group(2, material, &[]);
            if entry.listed() {
                pass.dispatch_workgroups_indirect(&frame.tiles.args, index as u64 * 12);
            } else {
                let [x0, y0, x1, y1] = entry.rect;
                pass.dispatch_workgroups((x1 - x0).div_ceil(8), (y1 - y0).div_ceil(8), 1);
            }
        }
        Ok(())
    }
}

/// A full-frame copy into the frame's format: of the compute path's result (`source: None`, its
/// blit binding from the frame's [`ComputeFrame`]) or of a compare view's image.
pub(crate) struct BlitPass<'b> {
    pub(crate) name: &'static str,
    pub(crate) source: Option<&'b wgpu::BindGroup>,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for BlitPass<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let format = context.pipelines.formats().color;
        let source = match (self.source, &context.compute) {
            (Some(source), _) => source,
            (None, Some(frame)) => &frame.groups.blit,
            (None, None) => return Ok(()),
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(self.name),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: resources.view(FRAME)?,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(context.clear_color),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: context.timer.render_pass_writes(self.name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some((pipeline, _)) = context.pipelines.compute.blit(format) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, source, &[]);
            pass.draw(0..3, 0..1);
        }
        Ok(())
    }
}
