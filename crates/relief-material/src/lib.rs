//! Materials: what a surface is made of and how it is shaded.
//!
//! This crate owns what a surface is made of, as data: the textures of a material (albedo in
//! sRGB; normal and height maps always in linear formats) decoded with `image` into CPU mip
//! chains, its parameters ([`ParallaxParams`]: scale, bias, layer counts, refinement, grid
//! density), and the [`ShadingMethod`] it is drawn with. It must never know about wgpu, GPUs,
//! meshes, passes, pipelines or shaders (Bevy's `bevy_mesh` rule): uploading, bind groups and
//! pipeline variants belong to `relief-render`, which also keeps the one table of what each
//! method samples and runs.
//!
//! Modules: [`texture`] (CPU images, mip chains, loaders, upload), [`material`] (materials and
//! their lazily uploaded textures), [`bake`] (normal maps from height fields), [`procedural`]
//! (tileable rock height and albedo), and [`HeightField`] with its [`HeightConvention`].

pub mod bake;
mod cache;
pub mod cone;
mod effects;
pub mod embedded;
mod error;
mod height;
pub mod material;
mod method;
pub mod procedural;
pub mod pyramid;
pub mod texture;

pub use cache::TextureCache;
pub use cone::{ConeMap, ConeSource, cone_map_for};
pub use effects::{Effects, UnknownEffect};
pub use error::MaterialError;
pub use height::{HeightConvention, HeightField};
pub use material::{Material, MaterialTextures, ParallaxParams, TextureSource};
pub use method::{ShadingMethod, TextureSlot};
pub use texture::{
    TexelFormat, TextureImage, check_budget, decode_image, decode_image_within, image_budget,
    load_albedo, load_height_map, load_normal_map,
};
