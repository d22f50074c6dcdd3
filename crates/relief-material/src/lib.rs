//! Materials: what a surface is made of and how it is shaded.
//!
//! This crate owns the textures of a material (albedo in sRGB; normal and height maps always in
//! linear formats), its parameters (parallax scale and bias), the [`ShadingMethod`], and the
//! [`VariantKey`] that names the render-pipeline variant built from the method and the mesh's
//! vertex layout. It loads images with `image`, builds mip chains and uploads them to wgpu once,
//! lazily, only for the textures the chosen method reads. It must not know about meshes, passes,
//! pipelines or shaders: the renderer maps a [`VariantKey`] to shader entry points.

mod key;
mod method;

pub use key::{VariantKey, VertexLayout};
pub use method::{ShadingMethod, TextureSlot};
