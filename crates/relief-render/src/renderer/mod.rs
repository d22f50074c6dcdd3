//! The renderer: one [`Renderer`] composing the GPU core ([`crate::core`]) and the paths
//! ([`crate::forward`], [`crate::compute`], [`crate::views`]) into one frame graph per frame
//! ([`frame`]). It owns the settings that pick a path (the shading path, the compute scope and
//! attributes), the public API for meshes and materials ([`assets`]), compiling a scene's
//! pipelines ahead of its frames ([`precompile`]) and `--path auto`'s measurement ([`choose`]).

mod assets;
mod choose;
mod frame;
pub mod precompile;

use relief_material::ShadingMethod;

use crate::RenderError;
use crate::compute::choice::PathChoice;
use crate::compute::frame::ComputePath;
use crate::compute::path::ComputeScope;
use crate::core::formats::{Attributes, ShadedFormat};
use crate::core::gpu::GpuContext;
use crate::core::method::ShadingPath;
use crate::core::pipeline::{BindLayouts, PipelineCache, TargetFormats, early_exit_supported};
use crate::core::resources::GpuCore;
use crate::core::scene::{MaterialId, MeshId};
use crate::core::shader::ShaderLibrary;
use crate::core::timing::TimingReadback;
use crate::core::variant::{FragmentOutput, VariantKey};
use crate::forward::shadow::ShadowResources;
use crate::names::{DEPTH_FORMAT, PROBE_FORMAT};
use crate::views::ViewResources;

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

/// Draws [`FrameScene`](crate::FrameScene)s: the GPU core (meshes, materials, pipelines, the
/// object buffer), the forward path's shadow map, the compute path's state and the compare
/// views' resources, composed into one frame graph per frame.
pub struct Renderer {
    pub(crate) core: GpuCore,
    pub(crate) shadow: ShadowResources,
    pub(crate) compute: ComputePath,
    /// The compare views' pipelines and buffers, made the first time one is shown.
    pub(crate) views: Option<Box<ViewResources>>,
    pub(crate) path: ShadingPath,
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
            early_exit_supported(&gpu.adapter.get_info()),
        );
        let shadow = ShadowResources::new(device, &layouts);
        Ok(Self {
            core: GpuCore::new(gpu, layouts, pipelines),
            shadow,
            compute: ComputePath::new(device),
            views: None,
            path: ShadingPath::Forward,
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
            self.core.pipelines.formats(),
            self.core.pipelines.output(),
            self.core.pipelines.early_exit(),
        );
        // naga accepts a shader that reads a binding a method's layout lacks; wgpu would raise
        // that as a device error when the pipeline is first used. Compiling every variant now,
        // inside an error scope, turns it into an error while the old pipelines still work.
        let scope = gpu.device.push_error_scope(wgpu::ErrorFilter::Validation);
        for key in VariantKey::all() {
            candidate.prepare(&gpu.device, &self.core.layouts, key);
        }
        if let Some(error) = pollster::block_on(scope.pop()) {
            return Err(RenderError::Shader {
                path,
                message: error.to_string(),
            });
        }
        candidate.inherit_compiles(self.core.pipelines.compiles());
        self.core.pipelines = candidate;
        if let Some(views) = self.views.as_mut() {
            views.forget_pipelines();
        }
        Ok(())
    }

    /// Chooses the shading path: forward (a fragment shader per pixel) or compute (a raster pass
    /// keeping the visibility buffer or a G-buffer, then the methods in a compute pass). Draws whose method's row has no compute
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
    pub fn set_compute_scope(&mut self, scope: ComputeScope) {
        self.compute.scope = scope;
    }

    /// Which methods the compute path shades.
    pub fn compute_scope(&self) -> ComputeScope {
        self.compute.scope
    }

    /// The path a draw of `method` takes: the compute path where it is chosen and its scope
    /// takes the method, else forward.
    pub fn path_of(&self, method: ShadingMethod) -> ShadingPath {
        self.compute.scope.path_of(self.path, method)
    }

    /// Takes `choice` (of `--path`, measured by `auto`): its path, its scope, and its raster
    /// attributes, or `asked` where it measured none.
    pub fn set_path_choice(&mut self, choice: &PathChoice, asked: Attributes) {
        self.set_shading_path(choice.path);
        self.set_compute_scope(choice.scope);
        self.set_compute_attributes(choice.attributes_or(asked));
    }

    /// Chooses what the compute path's raster pass keeps: the visibility buffer (the default) or
    /// the G-buffer. Where the device cannot run the visibility buffer
    /// ([`visibility_unavailable`](Self::visibility_unavailable)) the G-buffer is used, and a
    /// warning says why.
    pub fn set_compute_attributes(&mut self, attributes: Attributes) {
        self.compute.set_attributes(attributes);
    }

    /// The compute path's raster attributes as asked for.
    pub fn compute_attributes(&self) -> Attributes {
        self.compute.attributes
    }

    /// Chooses which raster writes the compute path's visibility buffer: `auto` (the default)
    /// takes the compute raster for frames small enough, `hardware` always the raster pipeline,
    /// `compute` the compute raster wherever it can run ([`crate::compute::raster`]).
    pub fn set_compute_raster(&mut self, choice: crate::compute::raster::RasterChoice) {
        self.compute.raster_choice = choice;
    }

    /// The raster choice as asked for.
    pub fn compute_raster(&self) -> crate::compute::raster::RasterChoice {
        self.compute.raster_choice
    }

    /// The attributes this device runs of those asked for: the G-buffer where it cannot run the
    /// visibility buffer (a frame whose mesh exceeds a storage binding also falls back, per frame).
    pub fn runnable_attributes(&self) -> Attributes {
        self.compute.runnable_attributes()
    }

    /// What the last compute-path frame's shading pass stored ([`ShadedFormat::for_frame`]).
    pub fn shaded_format(&self) -> ShadedFormat {
        self.core.pipelines.compute.shaded
    }

    /// Why the visibility buffer cannot run on this device (`None`: it can).
    pub fn visibility_unavailable(&self) -> Option<&str> {
        self.compute.visibility_unavailable.as_deref()
    }

    /// Chooses whether [`FrameReport::timings`](crate::FrameReport::timings) waits for this
    /// frame's GPU times (the default) or reports the newest finished ones without stalling (for
    /// interactive windows).
    pub fn set_timing_readback(&mut self, readback: TimingReadback) {
        self.core.timing_readback = readback;
    }

    /// The colour format this renderer draws into.
    pub fn color_format(&self) -> wgpu::TextureFormat {
        self.core.pipelines.formats().color
    }
}
