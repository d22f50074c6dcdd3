//! The renderer: turns an extracted [`FrameScene`] into pixels with wgpu.
//!
//! It owns the method table ([`method`]: one row per shading method, from which bindings,
//! pipelines, shader glue, overlay lists, key defaults and docs tables are generated), GPU
//! meshes (and the reference's displaced-grid instances) and materials (textures uploaded per
//! slot on first use), the pipeline-variant cache ([`variant::VariantKey`], compiled on first
//! use), the shader library from `shaders/` composed per method ([`shader`]), the uniform blocks
//! mirrored into WGSL ([`uniforms`]), the frame's render graph (surface pass, optional overlay
//! pass), GPU pass timing with timestamp queries, and offscreen targets for headless rendering
//! and probes. It must not know about windows, the ECS world, input or egui: the app extracts a
//! [`FrameScene`] and may hand in an [`OverlayPass`] that records on top of the frame.

mod compute_frame;
mod compute_passes;
pub mod compute_path;
pub mod compute_tiles;
mod frame;
mod gpu;
pub mod harness;
mod material;
mod mesh;
pub mod method;
mod offscreen;
pub mod path_choice;
mod pipeline;
pub mod precompile;
mod renderer;
mod scene;
pub mod shader;
pub mod shadow;
mod texture;
mod timing;
pub mod uniforms;
pub mod variant;
pub mod views;

use std::path::PathBuf;

pub use frame::{FRAME, OVERLAY_PASS, OverlayPass, SURFACE_PASS};
pub use gpu::GpuContext;
pub use material::Specular;
pub use offscreen::{OFFSCREEN_FORMAT, OffscreenTarget, Pixels};
pub use pipeline::TargetFormats;
pub use renderer::{
    CpuTimes, DEPTH_FORMAT, FrameReport, FrameTarget, PROBE_FORMAT, REFERENCE_TRIANGLE_BUDGET,
    Renderer, ResourceRemap,
};
pub use scene::{Camera, DrawItem, FrameScene, LightKind, MaterialId, MeshId, PointLight};
pub use texture::{GpuTexture, upload as upload_texture, wgpu_format};
pub use timing::{PassTimer, PassTiming, TimingReadback};
pub use variant::{VariantKey, VertexLayout};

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
