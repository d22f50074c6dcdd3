//! Materials: what a surface is made of and how it is shaded.
//!
//! This crate owns the textures of a material (albedo in sRGB; normal and height maps always in
//! linear formats), its parameters (parallax scale and bias), the [`ShadingMethod`], and the
//! [`VariantKey`] that names the render-pipeline variant built from the method and the mesh's
//! vertex layout. It loads images with `image`, builds mip chains and uploads them to wgpu once,
//! lazily, only for the textures the chosen method reads. It must not know about meshes, passes,
//! pipelines or shaders: the renderer maps a [`VariantKey`] to shader entry points.
//!
//! Modules: [`texture`] (CPU images, mip chains, loaders, upload), [`material`] (materials and
//! their lazily uploaded textures), [`bake`] (normal maps from height fields), [`procedural`]
//! (tileable rock height and albedo), and [`HeightField`] with its [`HeightConvention`].

pub mod bake;
mod error;
mod height;
mod key;
pub mod material;
mod method;
pub mod procedural;
pub mod texture;

pub use error::MaterialError;
pub use height::{HeightConvention, HeightField};
pub use key::{VariantKey, VertexLayout};
pub use material::{Material, MaterialTextures, ParallaxParams, TextureSource};
pub use method::{ShadingMethod, TextureSlot};
pub use texture::{
    GpuTexture, TexelFormat, TextureImage, decode_image, load_albedo, load_height_map,
    load_normal_map,
};
