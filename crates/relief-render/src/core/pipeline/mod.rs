//! Bind-group layouts and the lazily filled pipeline cache, both derived from the method table.

use std::collections::{BTreeMap, HashMap};

use relief_material::{Effects, ShadingMethod, TextureSlot};

mod compute;

pub use compute::ComputeLayouts;
pub(crate) use compute::ComputePipelines;

use crate::core::formats::ShadedFormat;
use crate::core::method::spec;
use crate::core::shader::ShaderLibrary;
use crate::core::variant::{
    DrawPart, FragmentOutput, METHOD_PARAMS_BINDING, VariantKey, texture_binding,
    vertex_buffer_layout, vertex_entry,
};

/// Colour and depth formats every surface pipeline renders into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetFormats {
    /// The colour attachment's format (an sRGB format for shaded output, so shading happens in
    /// linear space; `Rgba32Float` for probes).
    pub color: wgpu::TextureFormat,
    /// The depth attachment's format.
    pub depth: wgpu::TextureFormat,
}

/// Bind group layouts shared by all variants, plus one material layout per shading method that
/// holds only the textures that method samples.
pub struct BindLayouts {
    /// Group 0: per-frame camera and light.
    pub frame: wgpu::BindGroupLayout,
    /// Group 1: per-object transform, addressed with a dynamic offset.
    pub object: wgpu::BindGroupLayout,
    /// Group 3 of variants that read the shadow map: the depth texture, its comparison sampler
    /// and the light's view.
    pub shadow: wgpu::BindGroupLayout,
    /// Group 3 of the compute path's passes, per format of the result they store (those the
    /// device can store).
    compute: HashMap<ShadedFormat, ComputeLayouts>,
    materials: HashMap<ShadingMethod, wgpu::BindGroupLayout>,
}

/// Every stage a shared binding may be read from: the raster stages and the compute shading path.
const ALL_STAGES: wgpu::ShaderStages =
    wgpu::ShaderStages::VERTEX_FRAGMENT.union(wgpu::ShaderStages::COMPUTE);

fn uniform_entry(binding: u32, dynamic: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: ALL_STAGES,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

impl BindLayouts {
    /// Creates the layouts for every method of the table.
    pub fn new(device: &wgpu::Device) -> Self {
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame layout"),
            entries: &[uniform_entry(0, false)],
        });
        let object = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object layout"),
            entries: &[
                uniform_entry(0, true),
                // The same blocks as storage, every draw's slot at once: the surface vertex
                // stages read theirs at the instance index, so a batch is one draw call, and the
                // visibility buffer's compute pass its pixel's, so a batch is one dispatch.
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::VERTEX.union(wgpu::ShaderStages::COMPUTE),
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Storage { read_only: true },
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
            ],
        });
        let shadow = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("shadow map layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Depth,
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                    count: None,
                },
                uniform_entry(2, false),
            ],
        });
        let compute = ShadedFormat::ALL
            .into_iter()
            .filter(|shaded| shaded.storable(device.features()))
            .map(|shaded| (shaded, ComputeLayouts::new(device, shaded)))
            .collect();
        let materials = ShadingMethod::ALL
            .iter()
            .map(|&method| {
                let row = spec(method);
                let mut entries = vec![
                    uniform_entry(0, false),
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: ALL_STAGES,
                        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                        count: None,
                    },
                    uniform_entry(METHOD_PARAMS_BINDING, false),
                ];
                entries.extend(row.textures.iter().map(|&slot| wgpu::BindGroupLayoutEntry {
                    binding: texture_binding(slot),
                    visibility: if row.samples_in_vertex_stage(slot) {
                        ALL_STAGES
                    } else {
                        wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE
                    },
                    ty: wgpu::BindingType::Texture {
                        // Cone ratios and the pyramid are read with `textureLoad`, never
                        // filtered (32-bit floats).
                        sample_type: wgpu::TextureSampleType::Float {
                            filterable: !matches!(slot, TextureSlot::Cone | TextureSlot::Pyramid),
                        },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                }));
                let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(&format!("material layout ({})", method.id())),
                    entries: &entries,
                });
                (method, layout)
            })
            .collect();
        Self {
            frame,
            object,
            shadow,
            compute,
            materials,
        }
    }

    /// The material layout for `method`.
    pub fn material(&self, method: ShadingMethod) -> &wgpu::BindGroupLayout {
        // Every method was inserted in `new`, so the lookup cannot miss.
        &self.materials[&method]
    }

    /// Group 3 of the compute path's passes storing `shaded` (none where the device cannot store
    /// it: [`ShadedFormat::storable`]).
    pub fn compute(&self, shaded: ShadedFormat) -> Option<&ComputeLayouts> {
        self.compute.get(&shaded)
    }
}

/// Render pipelines compiled on first use and cached by variant and draw part; one shader module
/// per method and effect set, composed from the library on first use too.
pub struct PipelineCache {
    library: ShaderLibrary,
    modules: HashMap<(ShadingMethod, Effects), wgpu::ShaderModule>,
    formats: TargetFormats,
    output: FragmentOutput,
    early_exit: bool,
    pipelines: BTreeMap<(VariantKey, DrawPart), wgpu::RenderPipeline>,
    /// The surface pipeline of each variant that [may cull](VariantKey::may_cull), with the
    /// rasteriser dropping back faces: a closed mesh seen from outside (not mirrored) draws with
    /// it, so its hidden back faces cost no fragment work at all.
    culled: BTreeMap<VariantKey, wgpu::RenderPipeline>,
    shadow_pipelines: BTreeMap<(VariantKey, DrawPart), wgpu::RenderPipeline>,
    /// The compute shading path's pipelines: its G-buffer raster per vertex layout, its shading
    /// per method and effects, and the blit per target.
    pub(crate) compute: ComputePipelines,
    /// Render pipelines this cache (and the caches it replaced) created, beside the compute
    /// path's, which [`PipelineCache::compiles`] adds.
    compiles: usize,
}

/// Whether marching loops may leave early on this adapter. lavapipe (Mesa's software Vulkan)
/// smashes its stack on texture fetches in loops whose lanes diverge; there every pixel runs the
/// loop to the uniform layer bound instead (same result, more fetches).
pub fn early_exit_supported(adapter: &wgpu::AdapterInfo) -> bool {
    !(adapter.name.contains("llvmpipe") || adapter.driver.contains("llvmpipe"))
}

impl PipelineCache {
    /// A cache drawing with `library`, which must already have passed
    /// [`ShaderLibrary::validate_all`].
    pub fn new(
        library: ShaderLibrary,
        formats: TargetFormats,
        output: FragmentOutput,
        early_exit: bool,
    ) -> Self {
        Self {
            library,
            modules: HashMap::new(),
            formats,
            output,
            early_exit,
            pipelines: BTreeMap::new(),
            culled: BTreeMap::new(),
            shadow_pipelines: BTreeMap::new(),
            compute: ComputePipelines::default(),
            compiles: 0,
        }
    }

    /// Pipelines (render and compute) created so far, including those of the caches this one
    /// replaced (see [`inherit_compiles`](Self::inherit_compiles)).
    pub fn compiles(&self) -> usize {
        self.compiles + self.compute.count()
    }

    /// Carries the compile count of the cache this one replaces (a shader reload), so the count
    /// never goes down.
    pub fn inherit_compiles(&mut self, count: usize) {
        self.compiles += count;
    }

    /// The shader library the pipelines are compiled from.
    pub(crate) fn library(&self) -> &ShaderLibrary {
        &self.library
    }

    /// The formats the pipelines render into.
    pub fn formats(&self) -> TargetFormats {
        self.formats
    }

    /// What the fragment stage writes.
    pub fn output(&self) -> FragmentOutput {
        self.output
    }

    /// Whether marching loops leave as soon as a pixel has its hit.
    pub fn early_exit(&self) -> bool {
        self.early_exit
    }

    /// Compiles (once) the compute path's shading dispatch for `key` (its raster pass:
    /// [`prepare_raster`](Self::prepare_raster)).
    pub fn prepare_compute(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        key: VariantKey,
    ) {
        let early_exit = self.early_exit;
        self.compute
            .prepare(device, layouts, &self.library, early_exit, key);
    }

    /// Compiles (once) the raster pass a compute frame takes: `raster`'s, for draws of `layout`.
    pub(crate) fn prepare_raster(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        raster: crate::core::formats::Raster,
        (layout, cull): (crate::core::variant::VertexLayout, Option<wgpu::Face>),
    ) {
        if raster == crate::core::formats::Raster::Compute {
            self.compute
                .prepare_compute_raster(device, layouts, &self.library);
            return;
        }
        let depth = self.formats.depth;
        let gbuffer_key = VariantKey::new(
            ShadingMethod::Flat,
            layout == crate::core::variant::VertexLayout::PositionNormalUvTangent,
        );
        let gbuffer_module = self.module(device, gbuffer_key).clone();
        self.compute.prepare_raster(
            device,
            layouts,
            &self.library,
            (&gbuffer_module, depth),
            (layout, cull),
        );
    }

    fn module(&mut self, device: &wgpu::Device, key: VariantKey) -> &wgpu::ShaderModule {
        let library = &self.library;
        self.modules
            .entry((key.method, key.effects))
            .or_insert_with(|| {
                let composed = library.compose_with(key.method, key.effects);
                device.create_shader_module(wgpu::ShaderModuleDescriptor {
                    label: Some(&format!(
                        "shaders ({} {})",
                        key.method.id(),
                        key.effects.ids().join("+")
                    )),
                    source: wgpu::ShaderSource::Wgsl(composed.text.into()),
                })
            })
    }

    /// Compiles (once) the depth-only pipelines that draw `key`'s geometry into the shadow map.
    pub fn prepare_shadow(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        key: VariantKey,
    ) {
        for &part in key.parts() {
            if self.shadow_pipelines.contains_key(&(key, part)) {
                continue;
            }
            let depth = self.formats.depth;
            let module = self.module(device, key);
            log::debug!("compiling shadow pipeline {key:?} {part:?}");
            let pipeline = create_shadow_pipeline(device, module, layouts, depth, key, part);
            self.shadow_pipelines.insert((key, part), pipeline);
            self.compiles += 1;
        }
    }

    /// The shadow-pass pipeline for `key`'s `part` if [`prepare_shadow`](Self::prepare_shadow)
    /// compiled it.
    pub fn shadow_pipeline(
        &self,
        key: VariantKey,
        part: DrawPart,
    ) -> Option<&wgpu::RenderPipeline> {
        self.shadow_pipelines.get(&(key, part))
    }

    /// Compiles (once) every pipeline `key` draws with.
    pub fn prepare(&mut self, device: &wgpu::Device, layouts: &BindLayouts, key: VariantKey) {
        for job in key_jobs(key) {
            if self.has(job) {
                continue;
            }
            let (formats, output, early_exit) = (self.formats, self.output, self.early_exit);
            let module = self.module(device, key);
            log::debug!("compiling pipeline variant {key:?} {job:?}");
            let constants = [("early_exit", if early_exit { 1.0 } else { 0.0 })];
            let pipeline =
                create_pipeline(device, module, layouts, (formats, output, &constants), job);
            self.insert(job, pipeline);
        }
    }

    fn has(&self, (key, part, culled): PipelineJob) -> bool {
        match culled {
            true => self.culled.contains_key(&key),
            false => self.pipelines.contains_key(&(key, part)),
        }
    }

    fn insert(&mut self, (key, part, culled): PipelineJob, pipeline: wgpu::RenderPipeline) {
        match culled {
            true => self.culled.insert(key, pipeline),
            false => self.pipelines.insert((key, part), pipeline),
        };
        self.compiles += 1;
    }

    /// Compiles (once) every pipeline of `keys` as [`prepare`](Self::prepare) would, the render
    /// pipelines on up to `threads` threads at once. The shader modules are created first, on
    /// this thread (naga parsing and wgpu's module creation); the pipelines, where a driver does
    /// its compiling, are then created concurrently: `wgpu::Device` is `Send + Sync` and Vulkan
    /// allows pipeline creation from several threads.
    pub fn prepare_parallel(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        keys: &[VariantKey],
        threads: usize,
    ) {
        let mut jobs: Vec<PipelineJob> = Vec::new();
        for &key in keys {
            for job in key_jobs(key) {
                if !self.has(job) && !jobs.contains(&job) {
                    self.module(device, key);
                    jobs.push(job);
                }
            }
        }
        if jobs.is_empty() {
            return;
        }
        let (formats, output, early_exit) = (self.formats, self.output, self.early_exit);
        let constants = [("early_exit", if early_exit { 1.0 } else { 0.0 })];
        let modules = &self.modules;
        let build = |&job: &PipelineJob| {
            log::debug!("compiling pipeline variant {job:?}");
            let key = job.0;
            let module = &modules[&(key.method, key.effects)];
            let pipeline =
                create_pipeline(device, module, layouts, (formats, output, &constants), job);
            (job, pipeline)
        };
        let threads = threads.clamp(1, jobs.len());
        let built: Vec<_> = if threads == 1 {
            jobs.iter().map(build).collect()
        } else {
            // A shared cursor rather than fixed chunks: variants differ a lot in cost (the
            // reference's grid parts, the marching loops), so idle threads take the next one.
            let next = std::sync::atomic::AtomicUsize::new(0);
            std::thread::scope(|scope| {
                let workers: Vec<_> = (0..threads)
                    .map(|_| {
                        scope.spawn(|| {
                            let mut done = Vec::new();
                            loop {
                                let index = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                                let Some(job) = jobs.get(index) else {
                                    break done;
                                };
                                done.push(build(job));
                            }
                        })
                    })
                    .collect();
                workers
                    .into_iter()
                    .flat_map(|worker| match worker.join() {
                        Ok(done) => done,
                        // A panic in wgpu on a worker is the same bug it would be here.
                        Err(panic) => std::panic::resume_unwind(panic),
                    })
                    .collect()
            })
        };
        for (job, pipeline) in built {
            self.insert(job, pipeline);
        }
    }

    /// The pipeline for `key`'s `part` if [`prepare`](Self::prepare) compiled it.
    pub fn compiled_pipeline(
        &self,
        key: VariantKey,
        part: DrawPart,
    ) -> Option<&wgpu::RenderPipeline> {
        self.pipelines.get(&(key, part))
    }

    /// The pipeline a forward draw of `key`'s `part` records with where a raster pass may drop
    /// `cull` faces (`PreparedDraw::cull`): the back-face-culled surface pipeline for back faces,
    /// else the two-sided one (a mirrored closed mesh keeps it; the fragment stage discards its
    /// hidden faces: `hidden_back_face`).
    pub(crate) fn forward_pipeline(
        &self,
        key: VariantKey,
        part: DrawPart,
        cull: Option<wgpu::Face>,
    ) -> Option<&wgpu::RenderPipeline> {
        let culled = (part == DrawPart::Surface && cull == Some(wgpu::Face::Back))
            .then(|| self.culled.get(&key))
            .flatten();
        culled.or_else(|| self.compiled_pipeline(key, part))
    }

    /// The variants compiled so far, in key order.
    pub fn compiled(&self) -> Vec<VariantKey> {
        let mut keys: Vec<VariantKey> = self.pipelines.keys().map(|(key, _)| *key).collect();
        keys.dedup();
        keys
    }
}

/// One render pipeline to compile: a variant's part, and whether it is the back-face-culled
/// surface pipeline.
type PipelineJob = (VariantKey, DrawPart, bool);

/// The pipelines of `key`: each of its parts, and the culled surface where it may cull.
fn key_jobs(key: VariantKey) -> impl Iterator<Item = PipelineJob> {
    let culled = key.may_cull().then_some((key, DrawPart::Surface, true));
    key.parts()
        .iter()
        .map(move |&part| (key, part, false))
        .chain(culled)
}

fn create_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layouts: &BindLayouts,
    (formats, output, constants): (TargetFormats, FragmentOutput, &[(&str, f64)]),
    (key, part, culled): PipelineJob,
) -> wgpu::RenderPipeline {
    let label = format!(
        "{} {} / {:?} / {part:?}{}",
        key.method.id(),
        key.effects.ids().join("+"),
        key.layout,
        if culled { " / culled" } else { "" }
    );
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&label),
        bind_group_layouts: &[
            Some(&layouts.frame),
            Some(&layouts.object),
            Some(layouts.material(key.method)),
            key.uses_shadow_map().then_some(&layouts.shadow),
        ],
        immediate_size: 0,
    });
    let stage = SurfaceStage {
        module,
        key,
        part,
        depth: formats.depth,
        bias: wgpu::DepthBiasState::default(),
        cull: culled.then_some(wgpu::Face::Back),
    };
    let targets = [Some(wgpu::ColorTargetState {
        format: formats.color,
        blend: None,
        write_mask: wgpu::ColorWrites::ALL,
    })];
    let fragment = wgpu::FragmentState {
        module,
        entry_point: Some(output.entry(key)),
        compilation_options: wgpu::PipelineCompilationOptions {
            constants,
            ..Default::default()
        },
        targets: &targets,
    };
    surface_pipeline(device, &label, &layout, stage, Some(fragment))
}

/// What the pipelines that rasterise a mesh surface share (the frame's, the shadow map's and the
/// compute path's raster pass): the variant's vertex stage for `part`, and a depth test that
/// writes into `depth` with `bias`.
pub(crate) struct SurfaceStage<'a> {
    pub(crate) module: &'a wgpu::ShaderModule,
    pub(crate) key: VariantKey,
    pub(crate) part: DrawPart,
    pub(crate) depth: wgpu::TextureFormat,
    pub(crate) bias: wgpu::DepthBiasState,
    /// The faces the rasteriser drops (none: two-sided).
    pub(crate) cull: Option<wgpu::Face>,
}

/// A surface pipeline: `stage`'s vertex stage, depth test and culling, with `fragment`
/// (none for depth only).
pub(crate) fn surface_pipeline(
    device: &wgpu::Device,
    label: &str,
    layout: &wgpu::PipelineLayout,
    stage: SurfaceStage<'_>,
    fragment: Option<wgpu::FragmentState<'_>>,
) -> wgpu::RenderPipeline {
    let buffers = [Some(vertex_buffer_layout(stage.key, stage.part))];
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module: stage.module,
            entry_point: Some(vertex_entry(stage.key, stage.part)),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &buffers,
        },
        primitive: wgpu::PrimitiveState {
            // Two-sided unless the stage says otherwise: OBJ scenes are often open (walls seen
            // from behind), and the shader turns back-face normals towards the viewer.
            cull_mode: stage.cull,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: stage.depth,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: stage.bias,
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment,
        multiview_mask: None,
        cache: None,
    })
}

/// The compute pipeline of `entry` in `module` over the bind group layouts `groups` (a `None`
/// group is one the entry does not use).
pub(crate) fn compute_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    entry: &str,
    groups: &[Option<&wgpu::BindGroupLayout>],
) -> wgpu::ComputePipeline {
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(entry),
        bind_group_layouts: groups,
        immediate_size: 0,
    });
    device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some(entry),
        layout: Some(&layout),
        module,
        entry_point: Some(entry),
        compilation_options: wgpu::PipelineCompilationOptions::default(),
        cache: None,
    })
}

/// Slope-scaled bias of the shadow pass: the displaced surface is steep in places, and a constant
/// bias alone would either leave acne on the slopes or detach shadows on the flats.
const SHADOW_DEPTH_BIAS: wgpu::DepthBiasState = wgpu::DepthBiasState {
    constant: 2,
    slope_scale: 2.0,
    clamp: 0.0,
};

fn create_shadow_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layouts: &BindLayouts,
    depth: wgpu::TextureFormat,
    key: VariantKey,
    part: DrawPart,
) -> wgpu::RenderPipeline {
    let label = format!("shadow {} / {part:?}", key.method.id());
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&label),
        bind_group_layouts: &[
            Some(&layouts.frame),
            Some(&layouts.object),
            Some(layouts.material(key.method)),
        ],
        immediate_size: 0,
    });
    let stage = SurfaceStage {
        module,
        key,
        part,
        depth,
        bias: SHADOW_DEPTH_BIAS,
        cull: None,
    };
    // Depth only: nothing but the rasteriser runs per pixel.
    surface_pipeline(device, &label, &layout, stage, None)
}
