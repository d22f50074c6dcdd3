//! The renderer: turns an extracted [`FrameScene`] into pixels with wgpu.
//!
//! It owns the GPU core ([`core`]: device, meshes, materials and textures, the method table and
//! the pipeline variants it derives, the shader library composed per method, the uniform blocks
//! mirrored into WGSL, bind layouts and the pipeline cache, the object buffer, pass timing,
//! offscreen targets), the two shading paths ([`forward`]: the surface and shadow passes;
//! [`compute`]: the raster pass, the compute shading pass and its tiles, and the path choice),
//! the compare views ([`views`]), and the [`Renderer`] composing them into one frame graph per
//! frame. Shared names, formats and limits are in [`names`], which imports nothing. It must not
//! know about windows, the ECS world, input or egui: the app extracts a [`FrameScene`] and may
//! hand in an [`OverlayPass`] that records on top of the frame.
//!
//! Imports point down: `names` ← `core` ← `forward`, `compute` ← `views` ← `renderer`; the
//! house test fails on any cycle. The old module paths (`relief_render::method`,
//! `relief_render::compute_path`, ...) are re-exported below.

pub mod compute;
pub mod core;
pub mod forward;
pub mod names;
mod renderer;
pub mod views;

use std::path::PathBuf;

pub use crate::compute::choice as path_choice;
pub use crate::compute::path as compute_path;
pub use crate::compute::tiles as compute_tiles;
pub use crate::core::{
    gpu, method, offscreen, pipeline, pyramid, scene, shader, texture, timing, uniforms, variant,
};
pub use crate::forward::shadow;
pub use crate::renderer::precompile;

pub use crate::core::draw::OverlayPass;
pub use crate::core::gpu::GpuContext;
pub use crate::core::material::Specular;
pub use crate::core::offscreen::{OffscreenTarget, Pixels};
pub use crate::core::pipeline::TargetFormats;
pub use crate::core::report::{CpuTimes, FrameReport, FrameTarget};
pub use crate::core::scene::{
    Camera, DrawItem, FrameScene, LightKind, MaterialId, MeshId, PointLight,
};
pub use crate::core::texture::{GpuTexture, upload as upload_texture, wgpu_format};
pub use crate::core::timing::{PassTimer, PassTiming, TimingReadback};
pub use crate::core::variant::{VariantKey, VertexLayout};
pub use crate::names::{
    DEPTH_FORMAT, FRAME, OFFSCREEN_FORMAT, OVERLAY_PASS, PROBE_FORMAT, REFERENCE_TRIANGLE_BUDGET,
    SURFACE_PASS,
};
pub use crate::renderer::{Renderer, ResourceRemap};

/// Everything that can go wrong while setting up or drawing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RenderError {
    /// No adapter matched (no GPU and no software driver installed).
    #[error(
        "no graphics adapter found ({0}); without a GPU install Mesa's lavapipe: apt-get install mesa-vulkan-drivers"
    )]
    NoAdapter(String),
    /// The adapter refused to open a device.
    #[error("could not open the graphics device: {0}")]
    NoDevice(String),
    /// A shader file failed to load, parse or validate.
    #[error("shader {}: {message}", path.display())]
    Shader {
        /// The shader file.
        path: PathBuf,
        /// What was wrong, with line and column where naga gave them.
        message: String,
    },
    /// A material's texture could not be loaded.
    #[error(transparent)]
    Material(#[from] relief_material::MaterialError),
    /// The frame graph was inconsistent.
    #[error(transparent)]
    Graph(#[from] relief_graph::GraphError),
    /// A draw named a mesh that was never added.
    #[error("mesh {0} was never added to the renderer")]
    UnknownMesh(usize),
    /// A draw named a material that was never added.
    #[error("material {0} was never added to the renderer")]
    UnknownMaterial(usize),
    /// A render target larger than the device supports was asked for.
    #[error("{width}×{height} is larger than this device's textures can be ({max}×{max} at most)")]
    TooLarge {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// The device's largest 2D texture side.
        max: u32,
    },
    /// Reading pixels or timings back from the GPU failed.
    #[error("reading back from the GPU failed: {0}")]
    Readback(String),
    /// The frame asked for what this device lacks.
    #[error("this device cannot {0}")]
    Unsupported(String),
}
