//! The compute path's pipelines and their group-3 layouts: its raster pass per vertex layout
//! (G-buffer or visibility buffer), its shading dispatch per method, effects and result format,
//! the tile pair and the blit. Compiled here, beside the render pipelines, because they come from
//! the same shader library and method table; what a frame records with them is `crate::compute`.

use std::collections::HashMap;

use relief_material::{Effects, ShadingMethod};

use crate::core::formats::{Attributes, ShadedFormat};
use crate::core::pipeline::{BindLayouts, SurfaceStage, surface_pipeline};
use crate::core::shader::ShaderLibrary;
use crate::core::variant::{DrawPart, VariantKey, VertexLayout};
use crate::names::{GBUFFER_FORMAT, VISIBILITY_FORMAT};

/// Binding `binding` of group 3 in `compute.wgsl`: each number has one type whichever entry point
/// binds it (3, 4 the G-buffer's targets or the visibility buffer; 5 depth; 6 the output; 9 the
/// parameters; 10 the draws' entries; 11, 12, 13 the tile lists, counts and dispatch sizes; 14, 15
/// the mesh's vertices and indices).
fn group3_entry(binding: u32, shaded: ShadedFormat) -> wgpu::BindGroupLayoutEntry {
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
            format: shaded.texture_format(),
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

fn group3_layout(
    device: &wgpu::Device,
    label: &str,
    bindings: &[u32],
    shaded: ShadedFormat,
) -> wgpu::BindGroupLayout {
    let entries: Vec<_> = bindings.iter().map(|&b| group3_entry(b, shaded)).collect();
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some(label),
        entries: &entries,
    })
}

/// Group 3 of the compute path's passes for one [`ShadedFormat`] (binding 6, the result, has it).
pub struct ComputeLayouts {
    /// `cs_shade`: the G-buffer, depth, the output, the parameters, the draws' entries, the tile
    /// lists and counts.
    pub shade: wgpu::BindGroupLayout,
    /// `cs_shade_visibility`: the visibility buffer (at the G-buffer's binding 4), the output, the
    /// parameters, the draws' entries, the tile lists, and the batch's mesh: its vertices and
    /// indices as storage (14, 15). No tile counts and no depth: with the mesh and the object
    /// slots (group 1) that is [`VISIBILITY_STORAGE_BUFFERS`](crate::names::VISIBILITY_STORAGE_BUFFERS) storage buffers a stage, the fewest
    /// the pass can work with.
    pub visibility: wgpu::BindGroupLayout,
    /// `cs_tiles` and `cs_tile_args` (the only groups they use): the G-buffer's draw field (or the
    /// visibility buffer), the output (for the background), the parameters, the draws'
    /// entries and the tile lists (with their flags), counts and dispatch sizes.
    pub tiles: wgpu::BindGroupLayout,
}

impl ComputeLayouts {
    pub(crate) fn new(device: &wgpu::Device, shaded: ShadedFormat) -> Self {
        let layout = |label, bindings: &[u32]| group3_layout(device, label, bindings, shaded);
        Self {
            shade: layout("compute shading layout", &[3, 4, 5, 6, 9, 10, 11, 12]),
            visibility: layout("visibility shading layout", &[4, 6, 9, 10, 11, 14, 15]),
            tiles: layout("compute tiles layout", &[4, 6, 9, 10, 11, 12, 13]),
        }
    }
}

const BLIT_SHADER: &str = include_str!("../../../../../shaders/blit.wgsl");

/// The compute path's pipelines, compiled on first use.
#[derive(Default)]
pub(crate) struct ComputePipelines {
    /// The G-buffer's raster per vertex layout and culled faces.
    gbuffer: HashMap<(VertexLayout, Option<wgpu::Face>), wgpu::RenderPipeline>,
    shade: HashMap<(ShadingMethod, Effects, ShadedFormat), wgpu::ComputePipeline>,
    /// `cs_tiles` and `cs_tile_args` (from the flat method's composition: they use no method).
    tiles: HashMap<ShadedFormat, (wgpu::ComputePipeline, wgpu::ComputePipeline)>,
    blit: HashMap<wgpu::TextureFormat, wgpu::RenderPipeline>,
    blit_layout: Option<wgpu::BindGroupLayout>,
    /// What [`prepare`](Self::prepare) compiles for and the frame's passes use (the renderer
    /// sets it per frame: the G-buffer wherever the visibility buffer cannot run).
    pub(crate) attributes: Attributes,
    /// What the shading pass stores, set with the attributes: the frame's lit colour in 8 bits
    /// or records as floats ([`ShadedFormat::for_frame`]; the steps view stores floats).
    pub(crate) shaded: ShadedFormat,
    /// The visibility buffer's raster per vertex layout and culled faces.
    visibility: HashMap<(VertexLayout, Option<wgpu::Face>), wgpu::RenderPipeline>,
    visibility_module: Option<wgpu::ShaderModule>,
    /// `cs_shade_visibility` per method, effects and vertex layout.
    visibility_shade:
        HashMap<(ShadingMethod, Effects, VertexLayout, ShadedFormat), wgpu::ComputePipeline>,
    /// The compute raster (`shaders/raster_compute.wgsl`), compiled where a frame takes it.
    compute_raster: Option<ComputeRasterPipelines>,
    /// The compute compositions per method, effects and result format (`cs_shade` and
    /// `cs_shade_visibility`).
    modules: HashMap<(ShadingMethod, Effects, ShadedFormat), wgpu::ShaderModule>,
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
        early_exit: bool,
        key: VariantKey,
    ) {
        let attributes = self.attributes;
        let early = if early_exit { 1.0 } else { 0.0 };
        let constants = [("early_exit", early)];
        let shaded = self.shaded;
        // No layout where the device cannot store the format (`for_frame` never picks it there).
        let Some(group3) = layouts.compute(shaded) else {
            return;
        };
        if !self.tiles.contains_key(&shaded) {
            let module = self.module(device, library, ShadingMethod::Flat, Effects::NONE);
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("compute tiles"),
                bind_group_layouts: &[None, None, None, Some(&group3.tiles)],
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
            self.tiles
                .insert(shaded, (pipeline("cs_tiles"), pipeline("cs_tile_args")));
        }
        let effects = compute_effects(key);
        let (entry, group) = match attributes {
            Attributes::GBuffer if self.shade.contains_key(&(key.method, effects, shaded)) => {
                return;
            }
            Attributes::Visibility
                if self
                    .visibility_shade
                    .contains_key(&(key.method, effects, key.layout, shaded)) =>
            {
                return;
            }
            Attributes::GBuffer => ("cs_shade", &group3.shade),
            Attributes::Visibility => ("cs_shade_visibility", &group3.visibility),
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
                self.shade.insert((key.method, effects, shaded), pipeline);
            }
            Attributes::Visibility => {
                self.visibility_shade
                    .insert((key.method, effects, key.layout, shaded), pipeline);
            }
        }
    }

    /// Compiles (once) the hardware raster pass of the frame's attributes for `layout`, dropping
    /// `cull` faces (the back faces of closed meshes seen from outside: `PreparedDraw::cull`).
    pub(crate) fn prepare_raster(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        library: &ShaderLibrary,
        (gbuffer_module, depth): (&wgpu::ShaderModule, wgpu::TextureFormat),
        (layout, cull): (VertexLayout, Option<wgpu::Face>),
    ) {
        if self.attributes == Attributes::GBuffer {
            self.gbuffer.entry((layout, cull)).or_insert_with(|| {
                raster_pipeline(
                    device,
                    layouts,
                    (gbuffer_module, "fs_gbuffer", GBUFFER_FORMAT, 2),
                    depth,
                    (layout, cull),
                )
            });
        } else if !self.visibility.contains_key(&(layout, cull)) {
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
                (layout, cull),
            );
            self.visibility.insert((layout, cull), pipeline);
        }
    }

    /// Compiles (once) the compute raster's two pipelines and their group-3 layouts.
    pub(crate) fn prepare_compute_raster(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        library: &ShaderLibrary,
    ) {
        if self.compute_raster.is_none() {
            self.compute_raster = Some(ComputeRasterPipelines::new(device, layouts, library));
        }
    }

    /// The compute raster's setup and tile pipelines, once prepared.
    pub(crate) fn compute_raster(
        &self,
    ) -> Option<(&wgpu::ComputePipeline, &wgpu::ComputePipeline)> {
        self.compute_raster.as_ref().map(|r| (&r.setup, &r.tiles))
    }

    /// The compute raster's group-3 layouts (setup, tiles), once prepared.
    pub(crate) fn compute_raster_layouts(
        &self,
    ) -> Option<(&wgpu::BindGroupLayout, &wgpu::BindGroupLayout)> {
        self.compute_raster
            .as_ref()
            .map(|r| (&r.setup_layout, &r.tiles_layout))
    }

    /// The compute composition of `method` with `effects` storing [`Self::shaded`], created on
    /// first use.
    fn module(
        &mut self,
        device: &wgpu::Device,
        library: &ShaderLibrary,
        method: ShadingMethod,
        effects: Effects,
    ) -> wgpu::ShaderModule {
        let shaded = self.shaded;
        self.modules
            .entry((method, effects, shaded))
            .or_insert_with(|| {
                let composed = library.compose_compute(method, effects, shaded);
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
            + 2 * self.tiles.len()
            + 2 * usize::from(self.compute_raster.is_some())
    }

    /// `cs_tiles` and `cs_tile_args` for the frame's result format.
    pub(crate) fn tiles(&self) -> Option<&(wgpu::ComputePipeline, wgpu::ComputePipeline)> {
        self.tiles.get(&self.shaded)
    }

    /// The raster pipeline of `layout` dropping `cull` faces for the attributes the frame uses;
    /// the two-sided one where that was not compiled (the compare views compile only it).
    pub(crate) fn raster(
        &self,
        layout: VertexLayout,
        cull: Option<wgpu::Face>,
    ) -> Option<&wgpu::RenderPipeline> {
        let pipelines = match self.attributes {
            Attributes::GBuffer => &self.gbuffer,
            Attributes::Visibility => &self.visibility,
        };
        pipelines
            .get(&(layout, cull))
            .or_else(|| pipelines.get(&(layout, None)))
    }

    /// The shading pipeline of `key` for the attributes and result format the frame uses.
    pub(crate) fn shade(&self, key: VariantKey) -> Option<&wgpu::ComputePipeline> {
        let effects = compute_effects(key);
        match self.attributes {
            Attributes::GBuffer => self.shade.get(&(key.method, effects, self.shaded)),
            Attributes::Visibility => {
                self.visibility_shade
                    .get(&(key.method, effects, key.layout, self.shaded))
            }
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
    (layout, cull): (VertexLayout, Option<wgpu::Face>),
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
    let stage = SurfaceStage {
        module,
        key,
        part: DrawPart::Surface,
        depth,
        bias: wgpu::DepthBiasState::default(),
        cull,
    };
    let fragment_state = wgpu::FragmentState {
        module,
        entry_point: Some(fragment),
        compilation_options: wgpu::PipelineCompilationOptions::default(),
        targets: &targets,
    };
    let label = format!("{fragment} / {layout:?} / cull {cull:?}");
    surface_pipeline(
        device,
        &label,
        &pipeline_layout,
        stage,
        Some(fragment_state),
    )
}

/// The compute raster's pipelines: `cs_raster_setup` (groups 0, 1 and its group 3 per mesh) and
/// `cs_raster` (group 3 only).
struct ComputeRasterPipelines {
    setup: wgpu::ComputePipeline,
    tiles: wgpu::ComputePipeline,
    setup_layout: wgpu::BindGroupLayout,
    tiles_layout: wgpu::BindGroupLayout,
}

impl ComputeRasterPipelines {
    fn new(device: &wgpu::Device, layouts: &BindLayouts, library: &ShaderLibrary) -> Self {
        let storage = |read_only| wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        };
        let ty = |binding| match binding {
            20 | 21 => storage(true),
            22 | 23 => storage(false),
            24 => wgpu::BindingType::StorageTexture {
                access: wgpu::StorageTextureAccess::WriteOnly,
                format: VISIBILITY_FORMAT,
                view_dimension: wgpu::TextureViewDimension::D2,
            },
            _ => wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Uniform,
                has_dynamic_offset: true,
                min_binding_size: None,
            },
        };
        let layout = |label, bindings: &[u32]| {
            let entries: Vec<_> = bindings
                .iter()
                .map(|&binding| wgpu::BindGroupLayoutEntry {
                    binding,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: ty(binding),
                    count: None,
                })
                .collect();
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &entries,
            })
        };
        let setup_layout = layout("raster setup layout", &[20, 21, 22, 23, 25]);
        let tiles_layout = layout("raster tiles layout", &[22, 23, 24]);
        let composed = library.compose_compute_raster();
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("compute raster"),
            source: wgpu::ShaderSource::Wgsl(composed.text.into()),
        });
        let pipeline = |entry: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
            crate::core::pipeline::compute_pipeline(device, &module, entry, groups)
        };
        let setup = pipeline(
            "cs_raster_setup",
            &[
                Some(&layouts.frame),
                Some(&layouts.object),
                None,
                Some(&setup_layout),
            ],
        );
        let tiles = pipeline("cs_raster", &[None, None, None, Some(&tiles_layout)]);
        Self {
            setup,
            tiles,
            setup_layout,
            tiles_layout,
        }
    }
}
