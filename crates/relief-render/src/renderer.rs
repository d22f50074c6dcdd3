use std::collections::HashMap;

use relief_graph::{PassKind, PassNode, RenderGraph, TextureInfo, TransientPool};
use relief_material::{Material, MaterialTextures, ParallaxParams, ShadingMethod};
use relief_mesh::Mesh;
use relief_mesh::displace::GridSteps;

use crate::RenderError;
use crate::compute_passes::{BlitPass, CopyPass, ShadePass};
use crate::compute_path::{
    Attributes, BLIT_PASS, COPY_PASS, ComputeFrame, ComputeShadeUniform, SHADE_PASS, SHADED,
    ShadedFormat, computed,
};
use crate::frame::{
    DEPTH, FRAME, FrameContext, OVERLAY_PASS, OverlayNode, OverlayPass, PreparedDraw, SHADOW_MAP,
    SHADOW_PASS, SURFACE_PASS, ShadowPass, SurfacePass,
};
use crate::gpu::GpuContext;
use crate::material::{GpuMaterial, Specular};
use crate::mesh::{GpuMesh, GridPattern};
use crate::method::ShadingPath;
use crate::method::{Fallback, FallbackReason, VertexStage, runnable, spec};
use crate::pipeline::{BindLayouts, PipelineCache, TargetFormats};
use crate::scene::{DrawItem, FrameScene, MaterialId, MeshId};
use crate::shader::ShaderLibrary;
use crate::shadow::ShadowResources;
use crate::timing::{PassTimer, PassTiming, TimingReadback};
use crate::uniforms::{FrameUniform, OBJECT_UNIFORM_STRIDE, ObjectUniform};
use crate::variant::{FragmentOutput, VariantKey};

/// The depth format of every surface pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

// A split view times two passes a strip (its picture and its records) besides the rest.
const MAX_TIMED_PASSES: u32 = 48;

/// The most sub-triangles one mesh's reference grid may have; denser grids are coarsened (and
/// [`FrameReport::reference_grid`] says so). 16.7 M triangles take about 1 s a frame on lavapipe.
pub const REFERENCE_TRIANGLE_BUDGET: u64 = 1 << 24;

/// The colour format of probe renderers: what each method computed, as 32-bit floats.
pub const PROBE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;

/// Where a frame is drawn.
pub struct FrameTarget<'a> {
    /// The colour view (a swapchain image or an offscreen texture) in the renderer's colour format.
    pub view: &'a wgpu::TextureView,
    /// Its size in pixels.
    pub size: (u32, u32),
}

/// What happened while drawing a frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameReport {
    /// Passes in the order they ran.
    pub passes: Vec<String>,
    /// Passes the graph culled because no output needed them.
    pub culled: Vec<String>,
    /// The pipeline variants the draws used, in draw order, without repeats.
    pub variants: Vec<VariantKey>,
    /// Methods that could not run on some mesh or material (no tangent frame, a map the method
    /// needs missing), the method used instead and why, each once.
    pub degraded: Vec<Fallback>,
    /// GPU time of each pass, when the device supports timestamp queries.
    pub timings: Vec<PassTiming>,
    /// The compare view's figures per strip (empty in the single view): the newest the GPU has
    /// finished, this frame's when timings are read back blocking.
    pub view_stats: Vec<crate::views::ViewStat>,
    /// The reference grid's steps per triangle side, for each mesh drawn as the reference (the
    /// density asked for and what the triangle budget allowed).
    pub reference_grid: Vec<GridSteps>,
    /// CPU time the calling thread spent on this frame, by stage (single view only).
    pub cpu: CpuTimes,
    /// Draw calls recorded into the surface (or G-buffer) pass (single view only).
    pub draw_calls: usize,
    /// On the compute path, how its draws' shading was dispatched, one dispatch per batch: over
    /// listed tiles or over their bounds (single view only).
    pub compute_tiles: crate::compute_tiles::TileUse,
}

/// CPU time of one frame's stages on the calling thread, in milliseconds; the GPU's own work is
/// not in it (`relief bench-scene` reports these). Zero in the compare views.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpuTimes {
    /// Resolving draws (pipelines, materials, object uniforms), the light's shadow bounds, and
    /// building and compiling the frame graph with its transients.
    pub prepare_ms: f64,
    /// Encoding the passes into a command buffer.
    pub record_ms: f64,
    /// Handing the command buffer to the queue and collecting pass timings.
    pub submit_ms: f64,
}

impl CpuTimes {
    /// The three stages together.
    pub fn total_ms(&self) -> f64 {
        self.prepare_ms + self.record_ms + self.submit_ms
    }
}

/// Where [`Renderer::retain_resources`] moved the meshes and materials it kept.
#[derive(Clone, Debug, Default)]
pub struct ResourceRemap {
    meshes: Vec<Option<usize>>,
    materials: Vec<Option<usize>>,
}

impl ResourceRemap {
    /// The new id of `mesh`, or `None` when it was dropped.
    pub fn mesh(&self, mesh: MeshId) -> Option<MeshId> {
        self.meshes.get(mesh.0).copied().flatten().map(MeshId)
    }

    /// The new id of `material`, or `None` when it was dropped.
    pub fn material(&self, material: MaterialId) -> Option<MaterialId> {
        self.materials
            .get(material.0)
            .copied()
            .flatten()
            .map(MaterialId)
    }
}

/// Draws [`FrameScene`]s: owns GPU meshes, materials, the pipeline cache and the frame graph.
pub struct Renderer {
    pub(crate) layouts: BindLayouts,
    pub(crate) pipelines: PipelineCache,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) frame_uniform: wgpu::Buffer,
    pub(crate) frame_bind_group: wgpu::BindGroup,
    pub(crate) shadow: ShadowResources,
    pub(crate) objects: ObjectUniforms,
    pub(crate) meshes: Vec<GpuMesh>,
    pub(crate) materials: Vec<GpuMaterial>,
    pub(crate) patterns: HashMap<u32, GridPattern>,
    pub(crate) transients: TransientPool,
    pub(crate) timer: PassTimer,
    pub(crate) timing_readback: TimingReadback,
    pub(crate) path: ShadingPath,
    /// Which methods the compute path shades ([`Renderer::set_compute_scope`]).
    pub(crate) compute_scope: crate::compute_path::ComputeScope,
    /// The compute path's raster attributes as asked for ([`Renderer::set_compute_attributes`]).
    pub(crate) attributes: Attributes,
    /// Why this device cannot run the visibility buffer, if it cannot.
    pub(crate) visibility_unavailable: Option<String>,
    /// Whether the warning that a frame had too many draws for the G-buffer was given.
    pub(crate) warned_gbuffer_draws: bool,
    /// The largest storage buffer binding, which a mesh must fit for the visibility buffer.
    pub(crate) max_storage_binding: u64,
    pub(crate) compute_uniform: wgpu::Buffer,
    /// The compare views' pipelines and buffers, made the first time one is shown.
    pub(crate) views: Option<Box<crate::views::ViewResources>>,
    /// Uploaded images by content: materials with the same maps share their GPU textures.
    pub(crate) texture_share: crate::texture::TextureShare,
    /// The compute pass's per-draw bounds and tile lists (`compute_draws` and the tile buffers
    /// in `compute.wgsl`), grown on demand.
    pub(crate) compute_tiles: crate::compute_tiles::TileBuffers,
    /// A CPU copy of the object buffer's blocks, slot by slot, and what each slot was built
    /// from: a slot whose inputs did not change since it was last written (a static object) is
    /// neither rebuilt nor uploaded again. Cleared when the buffer is replaced.
    pub(crate) object_scratch: Vec<u8>,
    pub(crate) object_inputs: Vec<Option<ObjectInputs>>,
}

/// What one object block is built from, and the batch tag it gave.
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct ObjectInputs {
    transform: glam::Mat4,
    grid_steps: u32,
    uv_length: f32,
    bounds: [f32; 4],
    index: u32,
    batch_tag: [u32; 2],
}

// `slot_matrix` (`visibility.wgsl`) reads the model and normal matrices of draw slot `i` as vec4s
// 16·i … 16·i + 7 of the same buffer bound as storage: the slot stride and the two matrices
// leading the block are part of that contract.
const _: () =
    assert!(OBJECT_UNIFORM_STRIDE == 16 * 16 && std::mem::size_of::<ObjectUniform>() <= 256);

/// A uniform buffer holding one transform per draw at a dynamic offset, grown on demand; the
/// same buffer is bound as storage for the surface vertex stages' instanced reads and the
/// visibility buffer's per-pixel ones.
pub(crate) struct ObjectUniforms {
    pub(crate) buffer: wgpu::Buffer,
    pub(crate) bind_group: wgpu::BindGroup,
    pub(crate) capacity: u64,
}

impl ObjectUniforms {
    fn new(device: &wgpu::Device, layout: &wgpu::BindGroupLayout, capacity: u64) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object transforms"),
            size: capacity * OBJECT_UNIFORM_STRIDE,
            usage: wgpu::BufferUsages::UNIFORM
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object transforms"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<ObjectUniform>() as u64),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: buffer.as_entire_binding(),
                },
            ],
        });
        Self {
            buffer,
            bind_group,
            capacity,
        }
    }
}

impl Renderer {
    /// Creates a renderer drawing into `color_format` targets with the bundled shader library.
    pub fn new(gpu: &GpuContext, color_format: wgpu::TextureFormat) -> Result<Self, RenderError> {
        Self::with_library(
            gpu,
            color_format,
            ShaderLibrary::bundled(),
            FragmentOutput::Shaded,
        )
    }

    /// Creates a renderer whose fragments write what each method computed (UV, height estimate,
    /// coverage) into [`PROBE_FORMAT`] targets instead of a colour.
    pub fn new_probe(gpu: &GpuContext) -> Result<Self, RenderError> {
        Self::with_library(
            gpu,
            PROBE_FORMAT,
            ShaderLibrary::bundled(),
            FragmentOutput::Probe,
        )
    }

    /// Creates a renderer with the given shader library, validated first.
    pub fn with_library(
        gpu: &GpuContext,
        color_format: wgpu::TextureFormat,
        library: ShaderLibrary,
        output: FragmentOutput,
    ) -> Result<Self, RenderError> {
        library.validate_all()?;
        let device = &gpu.device;
        let layouts = BindLayouts::new(device);
        let pipelines = PipelineCache::new(
            library,
            TargetFormats {
                color: color_format,
                depth: DEPTH_FORMAT,
            },
            output,
            crate::pipeline::early_exit_supported(&gpu.adapter.get_info()),
        );
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("material sampler"),
            address_mode_u: wgpu::AddressMode::Repeat,
            address_mode_v: wgpu::AddressMode::Repeat,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            mipmap_filter: wgpu::MipmapFilterMode::Linear,
            ..Default::default()
        });
        let frame_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &layouts.frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniform.as_entire_binding(),
            }],
        });
        let objects = ObjectUniforms::new(device, &layouts.object, 16);
        let shadow = ShadowResources::new(device, &layouts);
        let timer = PassTimer::new(device, &gpu.queue, gpu.timestamps, MAX_TIMED_PASSES);
        Ok(Self {
            layouts,
            pipelines,
            sampler,
            frame_uniform,
            frame_bind_group,
            shadow,
            objects,
            meshes: Vec::new(),
            materials: Vec::new(),
            patterns: HashMap::new(),
            transients: TransientPool::new(),
            timer,
            timing_readback: TimingReadback::default(),
            path: ShadingPath::Forward,
            compute_scope: crate::compute_path::ComputeScope::default(),
            attributes: Attributes::default(),
            visibility_unavailable: crate::compute_path::visibility_unavailable(device),
            warned_gbuffer_draws: false,
            max_storage_binding: device.limits().max_storage_buffer_binding_size,
            compute_uniform: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("compute shading params"),
                size: std::mem::size_of::<ComputeShadeUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            views: None,
            texture_share: Default::default(),
            compute_tiles: crate::compute_tiles::TileBuffers::new(device),
            object_scratch: Vec::new(),
            object_inputs: Vec::new(),
        })
    }

    /// Replaces the shader library, keeping the current one if the new one does not validate.
    ///
    /// Compiled pipelines are dropped and rebuilt lazily from the new modules.
    pub fn reload_shaders(
        &mut self,
        gpu: &GpuContext,
        library: ShaderLibrary,
    ) -> Result<(), RenderError> {
        library.validate_all()?;
        // A layout error belongs to no single file: name the library's folder.
        let path = library
            .files
            .first()
            .and_then(|file| file.path.parent())
            .map(std::path::Path::to_path_buf)
            .unwrap_or_default();
        let mut candidate = PipelineCache::new(
            library,
            self.pipelines.formats(),
            self.pipelines.output(),
            self.pipelines.early_exit(),
        );
        // naga accepts a shader that reads a binding a method's layout lacks; wgpu would raise
        // that as a device error when the pipeline is first used. Compiling every variant now,
        // inside an error scope, turns it into an error while the old pipelines still work.
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        for key in VariantKey::all() {
            candidate.prepare(&gpu.device, &self.layouts, key);
        }
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Shader {
                path,
                message: error.to_string(),
            });
        }
        candidate.inherit_compiles(self.pipelines.compiles());
        self.pipelines = candidate;
        if let Some(views) = self.views.as_mut() {
            views.forget_pipelines();
        }
        Ok(())
    }

    /// Chooses the shading path: forward (a fragment shader per pixel) or compute (a G-buffer
    /// raster pass, then the methods in a compute pass). Draws whose method's row has no compute
    /// path are drawn forward on either.
    pub fn set_shading_path(&mut self, path: ShadingPath) {
        self.path = path;
    }

    /// The shading path in use.
    pub fn shading_path(&self) -> ShadingPath {
        self.path
    }

    /// Chooses which methods the compute path shades (every method it can by default); the
    /// others draw forward after its passes.
    pub fn set_compute_scope(&mut self, scope: crate::compute_path::ComputeScope) {
        self.compute_scope = scope;
    }

    /// Which methods the compute path shades.
    pub fn compute_scope(&self) -> crate::compute_path::ComputeScope {
        self.compute_scope
    }

    /// The path a draw of `method` takes: the compute path where it is chosen and its scope
    /// takes the method, else forward.
    pub fn path_of(&self, method: ShadingMethod) -> ShadingPath {
        self.compute_scope.path_of(self.path, method)
    }

    /// Takes `choice` (of `--path`, measured by `auto`): its path, its scope, and its raster
    /// attributes, or `asked` where it measured none.
    pub fn set_path_choice(&mut self, choice: &crate::path_choice::PathChoice, asked: Attributes) {
        self.set_shading_path(choice.path);
        self.set_compute_scope(choice.scope);
        self.set_compute_attributes(choice.attributes_or(asked));
    }

    /// Chooses what the compute path's raster pass keeps: the G-buffer (the default) or the
    /// visibility buffer. Where the device cannot run the visibility buffer
    /// ([`visibility_unavailable`](Self::visibility_unavailable)) the G-buffer is used, and a
    /// warning says why.
    pub fn set_compute_attributes(&mut self, attributes: Attributes) {
        // Once per change, not per frame: probes and benches set it before every frame.
        if attributes == Attributes::Visibility
            && attributes != self.attributes
            && let Some(why) = &self.visibility_unavailable
        {
            log::warn!("compute path: the G-buffer instead of the visibility buffer: {why}");
        }
        self.attributes = attributes;
    }

    /// The compute path's raster attributes as asked for.
    pub fn compute_attributes(&self) -> Attributes {
        self.attributes
    }

    /// The attributes this device runs of those asked for: the G-buffer where it cannot run the
    /// visibility buffer (a frame whose mesh exceeds a storage binding also falls back, per frame).
    pub fn runnable_attributes(&self) -> Attributes {
        match self.visibility_unavailable {
            Some(_) => Attributes::GBuffer,
            None => self.attributes,
        }
    }

    /// What the last compute-path frame's shading pass stored ([`ShadedFormat::for_frame`]).
    pub fn shaded_format(&self) -> ShadedFormat {
        self.pipelines.compute.shaded
    }

    /// Why the visibility buffer cannot run on this device (`None`: it can).
    pub fn visibility_unavailable(&self) -> Option<&str> {
        self.visibility_unavailable.as_deref()
    }

    /// The path a frame of `items` takes: the one chosen, but forward where the compute path's
    /// raster pass cannot tell its draws apart (more than
    /// [`GBUFFER_MAX_DRAWS`](crate::compute_path::GBUFFER_MAX_DRAWS) on the G-buffer), with a
    /// warning the first time.
    pub(crate) fn frame_path(&mut self, items: &[DrawItem]) -> ShadingPath {
        let too_many = items.len() > crate::compute_path::GBUFFER_MAX_DRAWS
            && self.frame_attributes(items) == Attributes::GBuffer;
        if self.path != ShadingPath::Compute || !too_many {
            return self.path;
        }
        if !self.warned_gbuffer_draws {
            self.warned_gbuffer_draws = true;
            log::warn!(
                "compute path: {} draws are more than the G-buffer's draw field holds ({}): these \
                 frames take the forward path (the visibility buffer holds them: --attributes \
                 visibility)",
                items.len(),
                crate::compute_path::GBUFFER_MAX_DRAWS
            );
        }
        ShadingPath::Forward
    }

    /// The attributes a frame of `items` uses: the visibility buffer when asked for, the device
    /// can run it and every mesh's buffers fit a storage binding; the G-buffer otherwise.
    pub(crate) fn frame_attributes(&self, items: &[DrawItem]) -> Attributes {
        if self.runnable_attributes() == Attributes::GBuffer {
            return Attributes::GBuffer;
        }
        let fits = items.iter().all(|item| {
            self.meshes.get(item.mesh.0).is_none_or(|mesh| {
                mesh.vertices.size() <= self.max_storage_binding
                    && mesh.indices.size() <= self.max_storage_binding
            })
        });
        if !fits {
            log::debug!(
                "compute path: a mesh is larger than a storage binding ({} bytes): the G-buffer this frame",
                self.max_storage_binding
            );
            return Attributes::GBuffer;
        }
        Attributes::Visibility
    }

    /// Chooses whether [`FrameReport::timings`] waits for this frame's GPU times (the default)
    /// or reports the newest finished ones without stalling (for interactive windows).
    pub fn set_timing_readback(&mut self, readback: TimingReadback) {
        self.timing_readback = readback;
    }

    /// The colour format this renderer draws into.
    pub fn color_format(&self) -> wgpu::TextureFormat {
        self.pipelines.formats().color
    }

    /// Uploads a mesh's vertex and index buffers.
    pub fn add_mesh(&mut self, gpu: &GpuContext, mesh: &Mesh) -> MeshId {
        self.meshes.push(GpuMesh::upload(&gpu.device, mesh));
        MeshId(self.meshes.len() - 1)
    }

    /// Registers a material; its textures are decoded now and uploaded when a method first needs them.
    pub fn add_material(
        &mut self,
        gpu: &GpuContext,
        material: &Material,
        label: &str,
    ) -> Result<MaterialId, RenderError> {
        let textures = MaterialTextures::load(material, label)?;
        let id = self.add_material_textures(gpu, textures, material.params, Specular::default());
        self.set_effects(id, material.effects)?;
        Ok(id)
    }

    /// Registers already decoded textures with their parameters.
    pub fn add_material_textures(
        &mut self,
        gpu: &GpuContext,
        textures: MaterialTextures,
        params: ParallaxParams,
        specular: Specular,
    ) -> MaterialId {
        self.materials.push(GpuMaterial::new(
            &gpu.device,
            &gpu.queue,
            textures,
            params,
            specular,
        ));
        MaterialId(self.materials.len() - 1)
    }

    /// Changes a material's method parameters (non-finite values become 0, counts are clamped
    /// to the shader's loop bounds).
    pub fn set_parallax(
        &mut self,
        gpu: &GpuContext,
        material: MaterialId,
        params: ParallaxParams,
    ) -> Result<(), RenderError> {
        let entry = self
            .materials
            .get_mut(material.0)
            .ok_or(RenderError::UnknownMaterial(material.0))?;
        entry.set_params(&gpu.queue, params);
        Ok(())
    }

    /// Turns a material's effects on or off (self-shadowing, silhouettes, depth offset). Methods
    /// ignore the effects their row does not support; the variant key says which ran.
    pub fn set_effects(
        &mut self,
        material: MaterialId,
        effects: relief_material::Effects,
    ) -> Result<(), RenderError> {
        let entry = self
            .materials
            .get_mut(material.0)
            .ok_or(RenderError::UnknownMaterial(material.0))?;
        entry.effects = effects;
        Ok(())
    }

    /// A material's effects.
    pub fn effects(&self, material: MaterialId) -> Option<relief_material::Effects> {
        self.materials.get(material.0).map(|entry| entry.effects)
    }

    /// A material's current parallax parameters.
    pub fn parallax(&self, material: MaterialId) -> Option<ParallaxParams> {
        self.materials.get(material.0).map(|entry| entry.params)
    }

    /// A material's CPU textures as registered: which slots it has and their sizes (what
    /// `method = "auto"` needs to know which methods it can run and how fine its texels are).
    pub fn material_textures(
        &self,
        material: MaterialId,
    ) -> Option<&relief_material::MaterialTextures> {
        self.materials.get(material.0).map(|entry| &entry.textures)
    }

    /// An uploaded mesh as it was given (the renderer keeps it for the reference's grid).
    pub fn mesh(&self, mesh: MeshId) -> Option<&Mesh> {
        self.meshes.get(mesh.0).map(|entry| entry.source())
    }

    /// The GPU buffers the loaded scene holds, by what they are and their bytes: each mesh's
    /// vertices and indices, and the object blocks (one 256-byte slot a draw, grown on demand).
    pub fn scene_buffers(&self) -> Vec<(String, u64)> {
        let mut buffers: Vec<(String, u64)> = self
            .meshes
            .iter()
            .map(|mesh| {
                (
                    format!("mesh {}: vertices and indices", mesh.name()),
                    mesh.vertices.size() + mesh.indices.size(),
                )
            })
            .collect();
        buffers.push(("object blocks".to_owned(), self.objects.buffer.size()));
        buffers
    }

    /// The compute path's per-frame buffers as the last frame on that path left them (grown on
    /// demand): the draws' entries, the tile lists, their counts and the dispatch sizes.
    pub fn compute_buffers(&self) -> Vec<(String, u64)> {
        let tiles = &self.compute_tiles;
        [
            ("compute draws", &tiles.draws),
            ("tile lists", &tiles.list),
            ("tile counts", &tiles.counts),
            ("tile dispatch sizes", &tiles.args),
        ]
        .into_iter()
        .map(|(name, buffer)| (name.to_owned(), buffer.size()))
        .collect()
    }

    /// The pipeline variants compiled so far.
    pub fn compiled_variants(&self) -> Vec<VariantKey> {
        self.pipelines.compiled()
    }

    /// The texture slots of `material` that are on the GPU.
    pub fn uploaded_textures(&self, material: MaterialId) -> Vec<relief_material::TextureSlot> {
        self.materials
            .get(material.0)
            .map(|entry| entry.gpu_textures.uploaded_slots())
            .unwrap_or_default()
    }

    /// The GPU memory of `material`'s own uploaded textures, per slot (bytes, all mip levels).
    pub fn texture_memory(&self, material: MaterialId) -> Vec<(relief_material::TextureSlot, u64)> {
        let Some(entry) = self.materials.get(material.0) else {
            return Vec::new();
        };
        entry
            .gpu_textures
            .uploaded_slots()
            .into_iter()
            .filter_map(|slot| {
                let image = entry.textures.image(slot)?;
                Some((
                    slot,
                    image.mips.iter().map(|level| level.len() as u64).sum(),
                ))
            })
            .collect()
    }

    /// The first material before `material` whose texture in `slot` is the same GPU texture
    /// (the same image, uploaded once and shared), if any.
    pub fn texture_shared_with(
        &self,
        material: MaterialId,
        slot: relief_material::TextureSlot,
    ) -> Option<MaterialId> {
        let own = self.materials.get(material.0)?;
        self.materials[..material.0]
            .iter()
            .position(|other| {
                crate::texture::TextureShare::same(&other.gpu_textures, &own.gpu_textures, slot)
            })
            .map(MaterialId)
    }

    /// The materials registered so far.
    pub fn material_ids(&self) -> Vec<MaterialId> {
        (0..self.materials.len()).map(MaterialId).collect()
    }

    /// Keeps only the meshes and materials listed and drops the rest (wgpu frees their buffers
    /// and textures once no submitted frame uses them), so replacing a scene does not leak the
    /// old one. The kept ones are renumbered: every id handed out before must go through the
    /// returned map, and an id that was not kept is gone. Pipelines are untouched.
    pub fn retain_resources(
        &mut self,
        meshes: &[MeshId],
        materials: &[MaterialId],
    ) -> ResourceRemap {
        fn compact<T>(items: &mut Vec<T>, keep: &[usize]) -> Vec<Option<usize>> {
            let mut map = vec![None; items.len()];
            let mut next = 0;
            let old = std::mem::take(items);
            for (index, item) in old.into_iter().enumerate() {
                if keep.contains(&index) {
                    map[index] = Some(next);
                    next += 1;
                    items.push(item);
                }
            }
            map
        }
        let mut mesh_keep: Vec<usize> = meshes.iter().map(|id| id.0).collect();
        mesh_keep.sort_unstable();
        mesh_keep.dedup();
        let mut material_keep: Vec<usize> = materials.iter().map(|id| id.0).collect();
        material_keep.sort_unstable();
        material_keep.dedup();
        ResourceRemap {
            meshes: compact(&mut self.meshes, &mesh_keep),
            materials: compact(&mut self.materials, &material_keep),
        }
    }

    /// How many textures (own images and neutral defaults) `material` has uploaded so far.
    pub fn texture_upload_count(&self, material: MaterialId) -> usize {
        self.materials
            .get(material.0)
            .map_or(0, |entry| entry.gpu_textures.upload_count())
    }

    /// Transient textures the frame graph has allocated since the renderer was made.
    pub fn transient_allocations(&self) -> usize {
        self.transients.allocations()
    }

    /// Draws `scene` into `target`, with `overlay` on top when given, and reports what ran.
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<FrameReport, RenderError> {
        let (width, height) = target.size;
        if width == 0 || height == 0 {
            // A minimised window has nothing to show; drawing into it would be a validation error.
            return Ok(FrameReport::default());
        }
        if scene.view != crate::views::ViewMode::Single {
            return self.render_view(gpu, scene, target, overlay);
        }
        let mut report = FrameReport::default();
        let started = std::time::Instant::now();
        self.reserve_objects(gpu, scene.draws.len());
        let path = self.frame_path(&scene.draws);
        // Before the compute pipelines are prepared: they are compiled for the result's format.
        // The format the frame is drawn in: its view's (an offscreen texture may be stored
        // without the sRGB suffix for the compute pass's writes and viewed with it).
        let frame_format = self.pipelines.formats().color;
        let shaded = ShadedFormat::for_target(
            self.pipelines.output(),
            target.view.texture(),
            gpu.device.features(),
        );
        self.pipelines.compute.shaded = shaded;
        let draws = self.prepare_group(
            gpu,
            scene,
            &scene.draws,
            0,
            FragmentOutput::Shaded,
            path,
            self.compute_scope,
            &mut report,
        )?;
        let aspect = width as f32 / height as f32;
        self.write_frame_uniform(gpu, scene, target.size);

        // Self-shadowing on real geometry needs a depth pass from the light; nothing else does.
        let shadowed = draws.iter().any(|draw| draw.key.uses_shadow_map());
        if shadowed {
            let bounds = self.shadow_bounds(scene, &draws);
            self.shadow.update(&gpu.queue, &scene.light, bounds);
        }

        // The compute path runs when chosen and some draw's method can take it.
        let compute = path == ShadingPath::Compute && draws.iter().any(computed);
        let forward_draws = !compute || draws.iter().any(|draw| !computed(draw));
        // A target that takes storage writes of the result's format is written by the shading
        // pass itself; one of the result's format up to sRGB takes a copy; others need the
        // blit's shader.
        let direct = compute && crate::compute_passes::written_into(target.view.texture(), shaded);
        let copy =
            compute && !direct && crate::compute_passes::copies_into(target.view.texture(), shaded);
        let rects = if compute {
            if !copy && !direct {
                self.pipelines
                    .compute
                    .prepare_blit(&gpu.device, self.pipelines.formats().color);
            }
            let uniform = ComputeShadeUniform::new(
                scene,
                aspect,
                self.pipelines.output(),
                self.pipelines.compute.attributes,
                shaded.encodes_srgb(frame_format),
            );
            gpu.queue
                .write_buffer(&self.compute_uniform, 0, bytemuck::bytes_of(&uniform));
            self.write_compute_draws(gpu, scene, &draws, target.size)
        } else {
            Vec::new()
        };

        let mut graph = RenderGraph::new();
        graph.import(FRAME);
        // The forward pass's own depth (the compute path's is declared with its passes).
        let depth_info = TextureInfo::new(
            target.size,
            DEPTH_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT,
        )
        .with_label("depth");
        if compute {
            crate::compute_path::declare_passes(
                &mut graph,
                target.size,
                self.pipelines.compute.attributes,
                shaded,
                direct,
            );
            if direct {
                // The shading pass wrote the frame.
            } else if copy {
                graph
                    .add_pass(COPY_PASS, PassKind::Copy)
                    .reads(SHADED)
                    .writes(FRAME);
            } else {
                graph
                    .add_pass(BLIT_PASS, PassKind::Render)
                    .reads(SHADED)
                    .writes(FRAME);
            }
        }
        if shadowed {
            crate::shadow::declare_pass(&mut graph);
        }
        if forward_draws {
            let mut surface = graph.add_pass(SURFACE_PASS, PassKind::Render);
            if shadowed {
                surface = surface.reads(SHADOW_MAP);
            }
            surface = if compute {
                // On top of the blit, against the G-buffer pass's depth.
                surface.reads(DEPTH).reads(FRAME)
            } else {
                surface.creates(DEPTH, depth_info)
            };
            surface.writes(FRAME);
        }
        if overlay.is_some() {
            graph
                .add_pass(OVERLAY_PASS, PassKind::Render)
                .reads(FRAME)
                .writes(FRAME);
        }
        graph.output(FRAME);
        let plan = graph.compile()?;
        self.transients.prepare(&gpu.device, &plan);
        let prepared = std::time::Instant::now();

        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        self.timer.begin_frame();
        {
            let mut resources = self.transients.resources(&plan);
            resources.insert(FRAME, target.view);
            let shadow_bind_group = match shadowed {
                true => Some(self.shadow.bind_group(
                    &gpu.device,
                    &self.layouts,
                    resources.view(SHADOW_MAP)?,
                )),
                false => None,
            };
            let mut direct_view = None;
            let compute_groups = if compute {
                let shaded = if direct {
                    // The frame's texture in the result's own format (its view may be sRGB).
                    direct_view.insert(target.view.texture().create_view(
                        &wgpu::TextureViewDescriptor {
                            label: Some("frame as the shading pass's storage"),
                            format: Some(shaded.texture_format()),
                            ..Default::default()
                        },
                    ))
                } else {
                    resources.view(SHADED)?
                };
                Some(self.compute_bind_groups(gpu, &resources, shaded, &draws, !copy && !direct)?)
            } else {
                None
            };
            let mut nodes: HashMap<String, Box<dyn PassNode<FrameContext<'_, '_>>>> =
                HashMap::new();
            nodes.insert(
                SURFACE_PASS.to_owned(),
                Box::new(SurfacePass {
                    after_compute: compute,
                }),
            );
            if compute {
                let (name, node) =
                    crate::compute_passes::raster_node(self.pipelines.compute.attributes);
                nodes.insert(name, node);
                nodes.insert(SHADE_PASS.to_owned(), Box::new(ShadePass));
                if direct {
                    // Nothing to bring the result to the frame.
                } else if copy {
                    nodes.insert(COPY_PASS.to_owned(), Box::new(CopyPass));
                } else {
                    nodes.insert(
                        BLIT_PASS.to_owned(),
                        Box::new(BlitPass {
                            name: BLIT_PASS,
                            source: None,
                        }),
                    );
                }
            }
            if shadowed {
                nodes.insert(SHADOW_PASS.to_owned(), Box::new(ShadowPass));
            }
            nodes.insert(OVERLAY_PASS.to_owned(), Box::new(OverlayNode));
            let [r, g, b] = scene.clear_color;
            // A probe's background is "no coverage": every channel 0.
            let clear_color = match self.pipelines.output() {
                FragmentOutput::Shaded => wgpu::Color { r, g, b, a: 1.0 },
                FragmentOutput::Probe | FragmentOutput::Steps => wgpu::Color::TRANSPARENT,
            };
            let mut context = FrameContext {
                shadow_frame_bind_group: &self.shadow.frame_bind_group,
                shadow_bind_group: shadow_bind_group.as_ref(),
                pipelines: &self.pipelines,
                meshes: &self.meshes,
                materials: &self.materials,
                draws: &draws,
                patterns: &self.patterns,
                frame_bind_group: &self.frame_bind_group,
                object_bind_group: &self.objects.bind_group,
                timer: &mut self.timer,
                overlay,
                clear_color,
                compute: compute_groups.as_ref().map(|groups| ComputeFrame {
                    groups,
                    draws: &rects,
                    tiles: &self.compute_tiles,
                    size: target.size,
                }),
            };
            relief_graph::execute(&plan, &mut nodes, &mut encoder, &resources, &mut context)?;
        }
        self.timer.resolve(&mut encoder);
        let commands = encoder.finish();
        let recorded = std::time::Instant::now();
        gpu.queue.submit([commands]);
        report.timings = self.timer.finish_frame(&gpu.device, self.timing_readback);
        let ms = |from: std::time::Instant, to: std::time::Instant| {
            to.duration_since(from).as_secs_f64() * 1000.0
        };
        report.cpu = CpuTimes {
            prepare_ms: ms(started, prepared),
            record_ms: ms(prepared, recorded),
            submit_ms: ms(recorded, std::time::Instant::now()),
        };
        report.draw_calls = crate::frame::draw_calls(&self.meshes, &draws, compute);
        report.compute_tiles = crate::compute_tiles::TileUse::of(&rects);
        report.passes = plan.order;
        report.culled = plan.culled;
        Ok(report)
    }

    /// World bounds of the draws that cast into the shadow map, grown by their relief's depth.
    pub(crate) fn shadow_bounds(
        &self,
        scene: &FrameScene,
        draws: &[PreparedDraw],
    ) -> (glam::Vec3, glam::Vec3) {
        let mut min = glam::Vec3::splat(f32::INFINITY);
        let mut max = glam::Vec3::splat(f32::NEG_INFINITY);
        for (draw, item) in draws.iter().zip(&scene.draws) {
            if !draw.key.uses_shadow_map() {
                continue;
            }
            let mesh = &self.meshes[draw.mesh];
            let material = &self.materials[draw.material];
            let params = &material.params;
            let bias = spec(draw.key.method).bias(params);
            let depth = bias.abs().max((params.scale + bias).abs()) * mesh.uv.uv_length;
            let (lo, hi) = (mesh.bounds.0 - depth, mesh.bounds.1 + depth);
            for corner in 0..8 {
                let p = glam::Vec3::new(
                    if corner & 1 == 0 { lo.x } else { hi.x },
                    if corner & 2 == 0 { lo.y } else { hi.y },
                    if corner & 4 == 0 { lo.z } else { hi.z },
                );
                let world = item.transform.transform_point3(p);
                if world.is_finite() {
                    min = min.min(world);
                    max = max.max(world);
                }
            }
        }
        if min.cmple(max).all() {
            (min, max)
        } else {
            (glam::Vec3::ZERO, glam::Vec3::ZERO)
        }
    }

    /// Compiles the pipelines, uploads the textures and writes the transforms the draws need.
    /// Grows the object uniforms to hold `draws` transforms (before any group is prepared: growing
    /// makes a new buffer, which would lose what earlier groups wrote).
    pub(crate) fn reserve_objects(&mut self, gpu: &GpuContext, draws: usize) {
        let needed = draws.max(1) as u64;
        if needed > self.objects.capacity {
            // The new buffer holds nothing yet: every slot must be written again.
            self.object_inputs.clear();
            self.objects = ObjectUniforms::new(
                &gpu.device,
                &self.layouts.object,
                needed.next_power_of_two(),
            );
        }
    }

    /// Writes the camera and light for a `size` target.
    pub(crate) fn write_frame_uniform(
        &self,
        gpu: &GpuContext,
        scene: &FrameScene,
        size: (u32, u32),
    ) {
        let aspect = size.0 as f32 / size.1.max(1) as f32;
        gpu.queue.write_buffer(
            &self.frame_uniform,
            0,
            bytemuck::bytes_of(&FrameUniform::new(&scene.camera, &scene.light, aspect)),
        );
    }

    /// Resolves `items` to draws whose object uniforms start at slot `base`, uploading what their
    /// methods sample and compiling their pipelines for `output` (the frame's own pipelines on
    /// `path` for shaded output, the compare views' record pipelines otherwise); on the compute
    /// path `scope` says which draws it shades.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn prepare_group(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        items: &[DrawItem],
        base: usize,
        output: FragmentOutput,
        path: ShadingPath,
        scope: crate::compute_path::ComputeScope,
        report: &mut FrameReport,
    ) -> Result<Vec<PreparedDraw>, RenderError> {
        if path == ShadingPath::Compute {
            // Before any compute pipeline is prepared: they are compiled for these attributes.
            self.pipelines.compute.attributes = self.frame_attributes(&scene.draws);
        }
        let mut draws = Vec::with_capacity(items.len());
        // Kept across frames: a fresh multi-megabyte buffer a frame costs page faults.
        let mut transforms = std::mem::take(&mut self.object_scratch);
        let mut inputs = std::mem::take(&mut self.object_inputs);
        let slots = base + items.len();
        if transforms.len() < slots * OBJECT_UNIFORM_STRIDE as usize {
            transforms.resize(slots * OBJECT_UNIFORM_STRIDE as usize, 0);
        }
        if inputs.len() < slots {
            inputs.resize(slots, None);
        }
        // The slots written this call (to upload), as a range.
        let mut dirty: Option<std::ops::Range<usize>> = None;
        // What the previous item resolved to: a run of copies of one object (the scene file's
        // instancing) resolves its variant, material binding and pipelines once.
        let mut last: Option<((usize, usize, ShadingMethod), VariantKey)> = None;
        for (index, item) in items.iter().enumerate() {
            let mesh = self
                .meshes
                .get_mut(item.mesh.0)
                .ok_or(RenderError::UnknownMesh(item.mesh.0))?;
            let material = self
                .materials
                .get_mut(item.material.0)
                .ok_or(RenderError::UnknownMaterial(item.material.0))?;
            let memo = (item.mesh.0, item.material.0, item.method);
            let repeat = last
                .filter(|(previous, _)| *previous == memo)
                .map(|(_, key)| key);
            let key = repeat.unwrap_or_else(|| {
                // A method needing a map the material lacks runs the best one it can.
                let (method, _) = runnable(item.method, |slot| material.textures.has(slot));
                VariantKey::new(method, mesh.has_tangents).with_effects(material.effects)
            });
            last = Some((memo, key));
            if repeat.is_none() {
                if let Some(requested) = key.degraded_from(item.method) {
                    let (_, missing_map) =
                        runnable(item.method, |slot| material.textures.has(slot));
                    // Without tangents no method but flat can run, whatever maps there are.
                    let why = match missing_map {
                        Some(why) if mesh.has_tangents => why,
                        _ => FallbackReason::NoTangents,
                    };
                    let fallback = Fallback {
                        requested,
                        used: key.method,
                        why,
                    };
                    if !report.degraded.contains(&fallback) {
                        report.degraded.push(fallback);
                    }
                }
                material.prepare(
                    &gpu.device,
                    &gpu.queue,
                    &self.layouts,
                    &self.sampler,
                    key.method,
                    &mut self.texture_share,
                );
            }
            let (mut grid_steps, mut uv_length, mut grid_runs) = (0, mesh.uv.uv_length, Vec::new());
            if spec(key.method).vertex == VertexStage::DisplacedGrid {
                let submeshes = mesh.index_ranges(item.submesh);
                let texels = material.height_texels();
                let density = material.params.grid_density;
                let grid = mesh.grid(&gpu.device);
                let steps = grid
                    .data
                    .steps_for(texels, density, REFERENCE_TRIANGLE_BUDGET);
                if !report.reference_grid.contains(&steps) {
                    report.reference_grid.push(steps);
                }
                grid_steps = steps.used;
                uv_length = grid.data.uv_length;
                let eye = item
                    .transform
                    .inverse()
                    .transform_point3(scene.camera.eye)
                    .to_array();
                let row = spec(key.method);
                let scale = material.params.scale;
                let bias = row.bias(&material.params);
                let margin = bias.abs().max((scale + bias).abs()) * uv_length;
                for range in submeshes {
                    grid_runs.extend(grid.data.visible_runs(
                        range.start / 3..range.end / 3,
                        eye,
                        margin,
                    ));
                }
                self.patterns
                    .entry(steps.used)
                    .or_insert_with(|| GridPattern::new(&gpu.device, steps.used));
            }
            match output {
                _ if repeat.is_some() => {}
                FragmentOutput::Shaded
                    if path == ShadingPath::Compute && scope.takes(key.method) =>
                {
                    self.pipelines
                        .prepare_compute(&gpu.device, &self.layouts, key);
                }
                FragmentOutput::Shaded => self.pipelines.prepare(&gpu.device, &self.layouts, key),
                FragmentOutput::Probe | FragmentOutput::Steps => {
                    if let Some(cache) = self.views.as_mut().and_then(|v| v.cache_for(output)) {
                        cache.prepare(&gpu.device, &self.layouts, key);
                    }
                }
            }
            if repeat.is_none() && key.uses_shadow_map() {
                self.pipelines
                    .prepare_shadow(&gpu.device, &self.layouts, key);
            }
            if repeat.is_none() && !report.variants.contains(&key) {
                report.variants.push(key);
            }
            let offset = (base + index) as u64 * OBJECT_UNIFORM_STRIDE;
            let bounds = [
                mesh.uv.min[0],
                mesh.uv.min[1],
                mesh.uv.max[0],
                mesh.uv.max[1],
            ];
            let slot = base + index;
            let mut built = ObjectInputs {
                transform: item.transform,
                grid_steps,
                uv_length,
                bounds,
                index: index as u32,
                batch_tag: [0; 2],
            };
            // NaN inputs never compare equal, so such a slot is always rebuilt.
            let known = inputs[slot].filter(|known| {
                let same = ObjectInputs {
                    batch_tag: known.batch_tag,
                    ..built
                };
                same == *known
            });
            let batch_tag = match known {
                Some(known) => known.batch_tag,
                None => {
                    let mut uniform =
                        ObjectUniform::new(item.transform, grid_steps, uv_length, bounds);
                    // The draw's index, for the compute path's G-buffer (exact in f32 below
                    // 2²⁴ draws).
                    uniform.grid[3] = index as f32;
                    // Its slot, so an instanced call of consecutive draws tells its draws apart
                    // (`draw_index` in `vertex.wgsl`).
                    uniform.orientation[1] = slot as f32;
                    let bytes = bytemuck::bytes_of(&uniform);
                    let at = slot * OBJECT_UNIFORM_STRIDE as usize;
                    transforms[at..at + bytes.len()].copy_from_slice(bytes);
                    built.batch_tag = [uniform.orientation[0].to_bits(), uniform.grid[2].to_bits()];
                    inputs[slot] = Some(built);
                    dirty = Some(match dirty {
                        Some(range) => range.start.min(slot)..range.end.max(slot + 1),
                        None => slot..slot + 1,
                    });
                    built.batch_tag
                }
            };
            draws.push(PreparedDraw {
                key,
                mesh: item.mesh.0,
                material: item.material.0,
                submesh: item.submesh,
                object_offset: offset as u32,
                grid_steps,
                grid_runs,
                batch_tag,
                computed: scope.path_of(path, key.method) == ShadingPath::Compute,
            });
        }
        if let Some(range) = dirty {
            let stride = OBJECT_UNIFORM_STRIDE as usize;
            gpu.queue.write_buffer(
                &self.objects.buffer,
                (range.start * stride) as u64,
                &transforms[range.start * stride..range.end * stride],
            );
        }
        self.object_scratch = transforms;
        self.object_inputs = inputs;
        Ok(draws)
    }
}
