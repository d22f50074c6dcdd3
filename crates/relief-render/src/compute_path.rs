//! The compute shading path: a thin raster pass writes a G-buffer (`shaders/visibility.wgsl`,
//! `gbuffer.wgsl`) and depth, a compute pass runs every draw's method per pixel
//! (`compute.wgsl`: the same method, effect and lighting functions as the fragment stage), one
//! dispatch per batch of instanced draws over the 8×8 tiles they cover (`crate::compute_tiles`),
//! and a blit brings the result into the frame's own format.
//!
//! Why: on the data-centre GPUs relief is measured on, fragment work runs on a few of the chip's
//! SMs while compute runs on all of them; the marching methods are loops of dependent fetches,
//! which is exactly the work to move.
//!
//! What the raster pass keeps is [`Attributes`]: the G-buffer (the default: 32 bytes a pixel, the
//! interpolated attributes themselves) or a visibility buffer (`shaders/visibility_raster.wgsl`:
//! 8 bytes a pixel, the draw and triangle; `cs_shade_visibility` fetches the triangle from the
//! mesh's buffers bound as storage, transforms its vertices with the vertex stage's own function,
//! intersects the pixel's ray for barycentrics and their screen derivatives, and interpolates).
//! `docs/gpu-timings.md` ("G-buffer or visibility buffer") has the measurement and why the
//! G-buffer stays the default. The visibility buffer needs `@builtin(primitive_index)` (wgpu's
//! `PRIMITIVE_INDEX`; Vulkan's geometryShader); without it the G-buffer is used and the renderer
//! logs why ([`crate::Renderer::visibility_unavailable`]).
//!
//! What this path does differently (and reports): a pixel keeps one surface, so a silhouette's
//! hole shows the background instead of the surface behind; the pixel depth offset is not
//! written (the depth test ran in the raster pass); draws whose method has no compute entry in
//! its row (the reference, whose work is geometry) are drawn by the forward pass on top, against
//! the G-buffer's depth; a frame of more than [`GBUFFER_MAX_DRAWS`] draws on the G-buffer takes
//! the forward path (its draw field has 16 bits).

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
/// The copy into the frame's format through a shader (the frame's format is not the result's).
pub const BLIT_PASS: &str = "blit";
/// The plain copy of the result into a frame of its own format (probe records).
pub const COPY_PASS: &str = "copy";

/// The G-buffer targets' format: 4 × 32-bit words each.
pub const GBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// The visibility buffer's target: the draw's index + 1 (0: no geometry) and the triangle.
pub const VISIBILITY_IDS: &str = "visibility ids";
/// The visibility buffer's raster pass.
pub const VISIBILITY_PASS: &str = "visibility";
/// The visibility buffer's format: 2 × 32-bit words.
pub const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;

/// What the compute path's raster pass keeps per pixel for the compute pass.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Attributes {
    /// Two `Rgba32Uint` targets (32 bytes a pixel): UV and its derivatives, normal, tangent,
    /// flags and the draw (`shaders/visibility.wgsl`); the position from depth.
    #[default]
    GBuffer,
    /// One `Rg32Uint` target (8 bytes a pixel): the draw and its triangle; the compute pass
    /// rebuilds the attributes from the mesh (needs `wgpu::Features::PRIMITIVE_INDEX`).
    Visibility,
}

impl Attributes {
    /// Both, in the order `--attributes` lists them.
    pub const ALL: [Attributes; 2] = [Attributes::GBuffer, Attributes::Visibility];

    /// The name on the command line and in reports.
    pub fn id(self) -> &'static str {
        match self {
            Attributes::GBuffer => "gbuffer",
            Attributes::Visibility => "visibility",
        }
    }

    /// The raster pass's name in the frame graph and in timings.
    pub fn raster_pass(self) -> &'static str {
        match self {
            Attributes::GBuffer => GBUFFER_PASS,
            Attributes::Visibility => VISIBILITY_PASS,
        }
    }
}

impl std::fmt::Display for Attributes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// A name that is no [`Attributes`] id.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown compute attributes `{0}` (expected gbuffer or visibility)")]
pub struct UnknownAttributes(pub String);

impl std::str::FromStr for Attributes {
    type Err = UnknownAttributes;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Attributes::ALL
            .into_iter()
            .find(|a| a.id() == text.trim())
            .ok_or_else(|| UnknownAttributes(text.to_owned()))
    }
}

/// The most draws a frame may have for the G-buffer: its draw field is the draw's index + 1 in
/// 16 bits (`gbuffer_pack` in `shaders/visibility.wgsl`). A frame with more takes the forward
/// path (the visibility buffer's draw field has 32 bits).
pub const GBUFFER_MAX_DRAWS: usize = 0xFFFF;

/// The storage buffers `cs_shade_visibility` binds: the draws' entries, the tile lists, the
/// mesh's vertices and indices, and the object slots (for each pixel's transform).
pub const VISIBILITY_STORAGE_BUFFERS: u32 = 5;

/// Why `device` cannot run the visibility buffer, if it cannot: it needs
/// `@builtin(primitive_index)` and one storage buffer more than WebGPU's downlevel minimum.
pub(crate) fn visibility_unavailable(device: &wgpu::Device) -> Option<String> {
    if !device.features().contains(wgpu::Features::PRIMITIVE_INDEX) {
        return Some(
            "the device lacks wgpu's PRIMITIVE_INDEX feature (Vulkan: geometryShader), which the \
             visibility buffer's @builtin(primitive_index) needs"
                .to_owned(),
        );
    }
    let storage = device.limits().max_storage_buffers_per_shader_stage;
    (storage < VISIBILITY_STORAGE_BUFFERS).then(|| {
        format!(
            "the device allows {storage} storage buffers a shader stage; the visibility buffer's \
             compute pass binds {VISIBILITY_STORAGE_BUFFERS}"
        )
    })
}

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
        attributes: Attributes,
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
            control: [u32::from(attributes == Attributes::Visibility), 0, mode, 0],
        }
    }
}

/// The WGSL mirror of `ComputeShadeUniform`, checked by a test against `compute.wgsl`.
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

/// Binding `binding` of group 3 in `compute.wgsl`: each number has one type whichever entry point
/// binds it (3, 4 the G-buffer's targets or the visibility buffer; 5 depth; 6 the output; 9 the
/// parameters; 10 the draws' entries; 11, 12, 13 the tile lists, counts and dispatch sizes; 14, 15
/// the mesh's vertices and indices).
fn group3_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    let texture = |sample_type| wgpu::BindingType::Texture {
        sample_type,
        view_dimension: wgpu::TextureViewDimension::D2,
        multisampled: false,
    };
    let buffer = |ty| wgpu::BindingType::Buffer {
        ty,
        has_dynamic_offset: false,
        min_binding_size: None,
    };
    let storage = |read_only| buffer(wgpu::BufferBindingType::Storage { read_only });
    let ty = match binding {
        3 | 4 => texture(wgpu::TextureSampleType::Uint),
        5 => texture(wgpu::TextureSampleType::Depth),
        6 => wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format: SHADED_FORMAT,
            view_dimension: wgpu::TextureViewDimension::D2,
        },
        9 => buffer(wgpu::BufferBindingType::Uniform),
        10 | 14 | 15 => storage(true),
        _ => storage(false),
    };
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

fn group3_layout(device: &wgpu::Device, label: &str, bindings: &[u32]) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = bindings.iter().map(|&b| group3_entry(b)).collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// Group 3 of `cs_shade`: the G-buffer, depth, the output, the parameters, the draws' entries,
/// the tile lists and counts.
pub(crate) fn compute_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    group3_layout(
        device,
        "compute shading layout",
        &[3, 4, 5, 6, 9, 10, 11, 12],
    )
}

/// Group 3 of `cs_shade_visibility`: the visibility buffer (at the G-buffer's binding 4), the
/// output, the parameters, the draws' entries, the tile lists, and the batch's mesh: its vertices
/// and indices as storage (14, 15). No tile counts and no depth: with the mesh and the object
/// slots (group 1) that is [`VISIBILITY_STORAGE_BUFFERS`] storage buffers a stage, the fewest the
/// pass can work with.
pub(crate) fn visibility_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    group3_layout(
        device,
        "visibility shading layout",
        &[4, 6, 9, 10, 11, 14, 15],
    )
}

/// Group 3 of `cs_tiles` and `cs_tile_args` (the only groups they use): the G-buffer's draw
/// field (or the visibility buffer) and depth, the output (for the background), the parameters,
/// the draws' entries and the tile lists (with their flags), counts and dispatch sizes.
pub(crate) fn tiles_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    group3_layout(
        device,
        "compute tiles layout",
        &[4, 5, 6, 9, 10, 11, 12, 13],
    )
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
    /// What [`prepare`](Self::prepare) compiles for and the frame's passes use (the renderer
    /// sets it per frame: the G-buffer wherever the visibility buffer cannot run).
    pub(crate) attributes: Attributes,
    /// The visibility buffer's raster per vertex layout.
    visibility: HashMap<VertexLayout, wgpu::RenderPipeline>,
    visibility_module: Option<wgpu::ShaderModule>,
    /// `cs_shade_visibility` per method, effects and vertex layout.
    visibility_shade: HashMap<(ShadingMethod, Effects, VertexLayout), wgpu::ComputePipeline>,
    /// The compute compositions per method and effects (`cs_shade` and `cs_shade_visibility`).
    modules: HashMap<(ShadingMethod, Effects), wgpu::ShaderModule>,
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
        let attributes = self.attributes;
        if attributes == Attributes::GBuffer {
            self.gbuffer.entry(key.layout).or_insert_with(|| {
                raster_pipeline(
                    device,
                    layouts,
                    (gbuffer_module, "fs_gbuffer", GBUFFER_FORMAT, 2),
                    depth,
                    key.layout,
                )
            });
        } else if !self.visibility.contains_key(&key.layout) {
            let module = self
                .visibility_module
                .get_or_insert_with(|| {
                    let composed = library.compose_visibility_raster();
                    device.create_shader_module(wgpu::ShaderModuleDescriptor {
                        label: Some("visibility raster"),
                        source: wgpu::ShaderSource::Wgsl(composed.text.into()),
                    })
                })
                .clone();
            let pipeline = raster_pipeline(
                device,
                layouts,
                (&module, "fs_visibility", VISIBILITY_FORMAT, 1),
                depth,
                key.layout,
            );
            self.visibility.insert(key.layout, pipeline);
        }
        let early = if early_exit { 1.0 } else { 0.0 };
        let constants = [("early_exit", early)];
        if self.tiles.is_none() {
            let module = self.module(device, library, ShadingMethod::Flat, Effects::NONE);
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
        let (entry, group) = match attributes {
            Attributes::GBuffer if self.shade.contains_key(&(key.method, effects)) => return,
            Attributes::Visibility
                if self
                    .visibility_shade
                    .contains_key(&(key.method, effects, key.layout)) =>
            {
                return;
            }
            Attributes::GBuffer => ("cs_shade", &layouts.compute),
            Attributes::Visibility => ("cs_shade_visibility", &layouts.visibility),
        };
        let module = self.module(device, library, key.method, effects);
        let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some(entry),
            bind_group_layouts: &[
                Some(&layouts.frame),
                Some(&layouts.object),
                Some(layouts.material(key.method)),
                Some(group),
            ],
            immediate_size: 0,
        });
        let tangents = if key.layout == VertexLayout::PositionNormalUvTangent {
            1.0
        } else {
            0.0
        };
        let visibility_constants = [("early_exit", early), ("visibility_tangents", tangents)];
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(&format!("{entry} ({})", key.method.id())),
            layout: Some(&layout),
            module: &module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions {
                constants: match attributes {
                    Attributes::GBuffer => &constants,
                    Attributes::Visibility => &visibility_constants,
                },
                ..Default::default()
            },
            cache: None,
        });
        match attributes {
            Attributes::GBuffer => {
                self.shade.insert((key.method, effects), pipeline);
            }
            Attributes::Visibility => {
                self.visibility_shade
                    .insert((key.method, effects, key.layout), pipeline);
            }
        }
    }

    /// The compute composition of `method` with `effects`, created on first use.
    fn module(
        &mut self,
        device: &wgpu::Device,
        library: &ShaderLibrary,
        method: ShadingMethod,
        effects: Effects,
    ) -> wgpu::ShaderModule {
        self.modules
            .entry((method, effects))
            .or_insert_with(|| {
                let composed = library.compose_compute(method, effects);
                device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(&format!("compute shading ({})", method.id())),
                    source: wgpu::ShaderSource::Wgsl(composed.text.into()),
                })
            })
            .clone()
    }

    /// Pipelines created so far (G-buffer rasters, shading dispatches, the tile pair, blits).
    pub(crate) fn count(&self) -> usize {
        self.gbuffer.len()
            + self.shade.len()
            + self.visibility.len()
            + self.visibility_shade.len()
            + self.blit.len()
            + 2 * usize::from(self.tiles.is_some())
    }

    /// The raster pipeline of `layout` for the attributes the frame uses.
    pub(crate) fn raster(&self, layout: VertexLayout) -> Option<&wgpu::RenderPipeline> {
        match self.attributes {
            Attributes::GBuffer => self.gbuffer.get(&layout),
            Attributes::Visibility => self.visibility.get(&layout),
        }
    }

    /// The shading pipeline of `key` for the attributes the frame uses.
    pub(crate) fn shade(&self, key: VariantKey) -> Option<&wgpu::ComputePipeline> {
        let effects = compute_effects(key);
        match self.attributes {
            Attributes::GBuffer => self.shade.get(&(key.method, effects)),
            Attributes::Visibility => self
                .visibility_shade
                .get(&(key.method, effects, key.layout)),
        }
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

/// The raster pass's pipeline: `layout`'s surface vertex stage, and `fragment` writing `targets`
/// targets of `format`.
fn raster_pipeline(
    device: &wgpu::Device,
    layouts: &BindLayouts,
    (module, fragment, format, targets): (&wgpu::ShaderModule, &str, wgpu::TextureFormat, usize),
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
        format,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    });
    let targets = vec![target; targets];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&format!("{fragment} / {layout:?}")),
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
            entry_point: Some(fragment),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &targets,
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
    /// What the raster pass kept.
    pub(crate) attributes: Attributes,
    /// Group 3 of `cs_shade` (the G-buffer).
    pub(crate) shade: Option<wgpu::BindGroup>,
    /// Group 3 of `cs_shade_visibility` per mesh (by index) its computed draws use.
    pub(crate) visibility: HashMap<usize, wgpu::BindGroup>,
    /// Group 3 of `cs_tiles` and `cs_tile_args`.
    pub(crate) tiles: wgpu::BindGroup,
    /// The blit's source binding (none where the result is copied: [`copies_into`]).
    pub(crate) blit: Option<wgpu::BindGroup>,
}

/// What the compute path's passes share, beside the frame context.
pub(crate) struct ComputeFrame<'a> {
    pub(crate) groups: &'a ComputeBindGroups,
    /// Per draw (by its index in the frame) its batch's bounds and tile segment
    /// (`compute_draws` in `compute.wgsl`; [`crate::compute_tiles::plan`]).
    pub(crate) draws: &'a [crate::compute_tiles::ComputeDraw],
    /// The tile lists' buffers (their counts are cleared and their dispatch sizes read here).
    pub(crate) tiles: &'a crate::compute_tiles::TileBuffers,
    /// The frame's size in pixels.
    pub(crate) size: (u32, u32),
}

/// Declares the compute path's raster pass (creating its targets — both G-buffer targets, or the
/// visibility buffer — and the depth buffer, which the compute pass reads) and its shading pass
/// (creating [`SHADED`]) in a `size` frame's graph. The caller adds what reads [`SHADED`]: the
/// frame's blit, or a compare view's pass; and the raster pass's node, [`raster_node`].
pub(crate) fn declare_passes(
    graph: &mut relief_graph::RenderGraph,
    size: (u32, u32),
    attributes: Attributes,
) {
    use relief_graph::{PassKind, TextureInfo};
    let sampled = wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
    let target = |format, label: &str| TextureInfo::new(size, format, sampled).with_label(label);
    let depth = TextureInfo::new(size, crate::renderer::DEPTH_FORMAT, sampled).with_label("depth");
    let mut shade = match attributes {
        Attributes::GBuffer => {
            graph
                .add_pass(GBUFFER_PASS, PassKind::Render)
                .creates(GBUFFER_A, target(GBUFFER_FORMAT, "gbuffer a"))
                .creates(GBUFFER_B, target(GBUFFER_FORMAT, "gbuffer b"))
                .creates(crate::frame::DEPTH, depth);
            graph
                .add_pass(SHADE_PASS, PassKind::Compute)
                .reads(GBUFFER_A)
                .reads(GBUFFER_B)
        }
        Attributes::Visibility => {
            graph
                .add_pass(VISIBILITY_PASS, PassKind::Render)
                .creates(VISIBILITY_IDS, target(VISIBILITY_FORMAT, "visibility ids"))
                .creates(crate::frame::DEPTH, depth);
            graph
                .add_pass(SHADE_PASS, PassKind::Compute)
                .reads(VISIBILITY_IDS)
        }
    };
    shade = shade.reads(crate::frame::DEPTH);
    shade.creates(
        SHADED,
        TextureInfo::new(
            size,
            SHADED_FORMAT,
            wgpu::TextureUsages::STORAGE_BINDING
                | wgpu::TextureUsages::TEXTURE_BINDING
                | wgpu::TextureUsages::COPY_SRC,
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

/// The raster pass's name and node for `attributes` (the frame's and the steps view's graphs).
pub(crate) fn raster_node<'a, 'o>(
    attributes: Attributes,
) -> (String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>) {
    (
        attributes.raster_pass().to_owned(),
        Box::new(RasterPass { attributes }),
    )
}

/// The thin raster pass: the G-buffer or the visibility buffer, and depth.
pub(crate) struct RasterPass {
    pub(crate) attributes: Attributes,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for RasterPass {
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
        let targets = match self.attributes {
            Attributes::GBuffer => vec![
                attachment(resources.view(GBUFFER_A)?),
                attachment(resources.view(GBUFFER_B)?),
            ],
            Attributes::Visibility => vec![attachment(resources.view(VISIBILITY_IDS)?)],
        };
        let name = self.attributes.raster_pass();
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(name),
            color_attachments: &targets,
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: resources.view(crate::frame::DEPTH)?,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        // One instanced call per run of consecutive draws of one mesh, submesh, material and
        // variant (`frame::batches`): the vertex stage reads each draw's transform at its
        // instance index (its slot), and the fragment stage its index from it (`draw_index`).
        for batch in crate::frame::batches(context.draws) {
            let draw = &batch[0];
            if !computed(draw) {
                continue;
            }
            let Some(pipeline) = context.pipelines.compute.raster(draw.key.layout) else {
                continue;
            };
            let mesh = &context.meshes[draw.mesh];
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            let instances = draw.slot()..draw.slot() + batch.len() as u32;
            match self.attributes {
                Attributes::GBuffer => {
                    for range in mesh.index_ranges(draw.submesh) {
                        pass.draw_indexed(range, 0, instances.clone());
                    }
                }
                // One call over the draw's span, so the primitive index (which restarts at each
                // instance) counts the triangles from its first (`ComputeDraw::tiles[2]`).
                Attributes::Visibility => {
                    if let Some(span) = index_span(&mesh.index_ranges(draw.submesh)) {
                        pass.draw_indexed(span, 0, instances);
                    }
                }
            }
        }
        Ok(())
    }
}

/// The one range holding `ranges` (a draw's submeshes). A mesh's submeshes cover its index list
/// (`relief_mesh::Mesh::submeshes`), so a draw of every submesh is the whole list and a draw of
/// one is its range: the span holds no index the draw does not draw.
pub(crate) fn index_span(ranges: &[std::ops::Range<u32>]) -> Option<std::ops::Range<u32>> {
    let start = ranges.iter().map(|r| r.start).min()?;
    let end = ranges.iter().map(|r| r.end).max()?;
    Some(start..end)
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
        if let Some(shade) = &frame.groups.shade {
            pass.set_bind_group(3, shade, &[]);
        }
        let visibility = frame.groups.attributes == Attributes::Visibility;
        // One dispatch per batch, at its first draw: its object block is the one the method
        // functions read (what they read of it is the batch's, `frame::batches`), and each pixel
        // finds its own draw in the G-buffer or the visibility buffer.
        for (index, draw) in context.draws.iter().enumerate() {
            let Some(entry) = frame.draws.get(index) else {
                continue;
            };
            if !computed(draw) || !entry.leads(index) || entry.is_empty() {
                continue;
            }
            let (Some(pipeline), Some(material)) = (
                context.pipelines.compute.shade(draw.key),
                context.materials[draw.material].bind_group(draw.key.method),
            ) else {
                continue;
            };
            if visibility {
                // The batch's mesh as storage.
                let Some(group) = frame.groups.visibility.get(&draw.mesh) else {
                    continue;
                };
                pass.set_bind_group(3, group, &[]);
            }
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

/// Whether the compute path's result reaches `target` by a plain copy, with no shader: it has the
/// result's format and takes copies (probe and step records; the lit colour's sRGB targets need
/// the blit's encode).
pub(crate) fn copies_into(target: &wgpu::Texture) -> bool {
    target.format() == SHADED_FORMAT
        && target.usage().contains(wgpu::TextureUsages::COPY_DST)
        && target.sample_count() == 1
        && target.mip_level_count() == 1
}

/// The compute path's result copied into a frame of its own format ([`copies_into`]): a
/// transfer, not a full-screen fragment pass, which matters where fragment work runs on a few
/// of the chip's units. Timed where the device can write timestamps between passes.
pub(crate) struct CopyPass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for CopyPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let source = resources.view(SHADED)?.texture();
        let target = resources.view(FRAME)?.texture();
        let end = context.timer.encoder_start(encoder, COPY_PASS);
        encoder.copy_texture_to_texture(
            source.as_image_copy(),
            target.as_image_copy(),
            wgpu::Extent3d {
                width: source.width().min(target.width()),
                height: source.height().min(target.height()),
                depth_or_array_layers: 1,
            },
        );
        context.timer.encoder_end(encoder, end);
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
            (None, Some(frame)) => match &frame.groups.blit {
                Some(blit) => blit,
                None => return Ok(()),
            },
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
