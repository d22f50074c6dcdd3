//! Materials and their textures: what a surface is made of, decoded on the CPU once and uploaded
//! to the GPU lazily, slot by slot, only when a shading method asks for it.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::texture::{GpuTexture, TextureImage, load_albedo, load_height_map, load_normal_map};
use crate::{HeightConvention, MaterialError, ShadingMethod, TextureSlot};

/// Parameters of parallax mapping with offset limiting: `t_n = t_0 + (h·scale + bias)·v.xy`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParallaxParams {
    /// `s`: how far, in UV units, the full height range shifts the texture coordinate.
    pub scale: f32,
    /// `b`: constant added to the scaled height before it shifts the coordinate.
    pub bias: f32,
}

impl ParallaxParams {
    /// The default scale `s`: a relief 4% of the texture's width deep.
    pub const DEFAULT_SCALE: f32 = 0.04;

    /// Parameters with scale `s` and the centring bias `b = −s/2`.
    ///
    /// With `h ∈ [0, 1]`, `h·s − s/2` spans `[−s/2, +s/2]`: the mid-height surface stays where the
    /// geometry is, and the largest shift either way is half what `b = 0` would give, so the
    /// view-dependent swimming at the extremes of the height range is halved.
    pub fn centred(scale: f32) -> Self {
        Self {
            scale,
            bias: -scale / 2.0,
        }
    }
}

impl Default for ParallaxParams {
    /// `s = 0.04`, `b = −0.02`: a relief 4% of the texture's width deep, centred (see
    /// [`ParallaxParams::centred`]).
    fn default() -> Self {
        Self::centred(Self::DEFAULT_SCALE)
    }
}

/// Where a texture comes from.
#[derive(Clone, Debug)]
pub enum TextureSource {
    /// An image file (PNG or JPEG), decoded on [`MaterialTextures::load`].
    File(PathBuf),
    /// An image already in memory (procedural data), converted by the slot's rules.
    Image(image::DynamicImage),
    /// A texture already converted, with its mip chain; used as is.
    Prepared(TextureImage),
}

impl From<PathBuf> for TextureSource {
    fn from(path: PathBuf) -> Self {
        Self::File(path)
    }
}

impl From<&std::path::Path> for TextureSource {
    fn from(path: &std::path::Path) -> Self {
        Self::File(path.to_owned())
    }
}

impl From<&str> for TextureSource {
    fn from(path: &str) -> Self {
        Self::File(path.into())
    }
}

/// What a surface is made of and how it is shaded.
#[derive(Clone, Debug)]
pub struct Material {
    /// Base colour (sRGB).
    pub albedo: TextureSource,
    /// Tangent-space normal map (OpenGL convention, +Y up), if the material has one.
    pub normal: Option<TextureSource>,
    /// Height map, if the material has one.
    pub height: Option<TextureSource>,
    /// How the height image's grey levels read; applies to [`TextureSource::File`] and
    /// [`TextureSource::Image`] heights (a prepared texture is already white = high).
    pub height_convention: HeightConvention,
    /// Parallax scale and bias.
    pub params: ParallaxParams,
    /// The shading method.
    pub method: ShadingMethod,
}

impl Material {
    /// A flat-shaded material with only an albedo and default parallax parameters.
    pub fn new(albedo: impl Into<TextureSource>) -> Self {
        Self {
            albedo: albedo.into(),
            normal: None,
            height: None,
            height_convention: HeightConvention::Height,
            params: ParallaxParams::default(),
            method: ShadingMethod::Flat,
        }
    }

    /// Adds a normal map.
    pub fn with_normal(mut self, normal: impl Into<TextureSource>) -> Self {
        self.normal = Some(normal.into());
        self
    }

    /// Adds a height map read with `convention`.
    pub fn with_height(
        mut self,
        height: impl Into<TextureSource>,
        convention: HeightConvention,
    ) -> Self {
        self.height = Some(height.into());
        self.height_convention = convention;
        self
    }

    /// Sets the shading method.
    pub fn with_method(mut self, method: ShadingMethod) -> Self {
        self.method = method;
        self
    }

    /// The source of `slot`, if the material has one.
    pub fn source(&self, slot: TextureSlot) -> Option<&TextureSource> {
        match slot {
            TextureSlot::Albedo => Some(&self.albedo),
            TextureSlot::Normal => self.normal.as_ref(),
            TextureSlot::Height => self.height.as_ref(),
        }
    }
}

const SLOTS: [TextureSlot; 3] = [
    TextureSlot::Albedo,
    TextureSlot::Normal,
    TextureSlot::Height,
];

fn index(slot: TextureSlot) -> usize {
    match slot {
        TextureSlot::Albedo => 0,
        TextureSlot::Normal => 1,
        TextureSlot::Height => 2,
    }
}

fn convert(
    slot: TextureSlot,
    source: &TextureSource,
    convention: HeightConvention,
) -> Result<TextureImage, MaterialError> {
    match (slot, source) {
        (_, TextureSource::Prepared(image)) => Ok(image.clone()),
        (TextureSlot::Albedo, TextureSource::File(path)) => load_albedo(path),
        (TextureSlot::Normal, TextureSource::File(path)) => load_normal_map(path),
        (TextureSlot::Height, TextureSource::File(path)) => load_height_map(path, convention),
        (TextureSlot::Albedo, TextureSource::Image(image)) => {
            Ok(TextureImage::albedo_from_image(image))
        }
        (TextureSlot::Normal, TextureSource::Image(image)) => {
            TextureImage::normal_from_image(image)
        }
        (TextureSlot::Height, TextureSource::Image(image)) => {
            Ok(TextureImage::height_from_image(image, convention))
        }
    }
}

/// A material's textures: decoded CPU images, each uploaded to the GPU at most once, on the first
/// request for its slot. Slots nobody asks for are never uploaded.
#[derive(Debug)]
pub struct MaterialTextures {
    label: String,
    cpu: [Option<TextureImage>; 3],
    gpu: [Option<GpuTexture>; 3],
    defaults: [Option<GpuTexture>; 3],
    uploads: usize,
}

impl MaterialTextures {
    /// Decodes every texture the material names (all slots, so switching shading method later
    /// never touches the disk). Nothing is uploaded yet.
    pub fn load(material: &Material, label: impl Into<String>) -> Result<Self, MaterialError> {
        let mut cpu = [None, None, None];
        for slot in SLOTS {
            if let Some(source) = material.source(slot) {
                cpu[index(slot)] = Some(convert(slot, source, material.height_convention)?);
            }
        }
        Ok(Self::from_images(label, cpu))
    }

    /// Wraps already converted images, indexed albedo, normal, height.
    pub fn from_images(label: impl Into<String>, images: [Option<TextureImage>; 3]) -> Self {
        Self {
            label: label.into(),
            cpu: images,
            gpu: [None, None, None],
            defaults: [None, None, None],
            uploads: 0,
        }
    }

    /// Whether the material has its own image for `slot`.
    pub fn has(&self, slot: TextureSlot) -> bool {
        self.cpu[index(slot)].is_some()
    }

    /// The CPU image of `slot`, if the material has one.
    pub fn image(&self, slot: TextureSlot) -> Option<&TextureImage> {
        self.cpu[index(slot)].as_ref()
    }

    /// The GPU texture of `slot`, uploading it on the first request.
    ///
    /// Fails with [`MaterialError::MissingSlot`] when the material has no image for the slot; use
    /// [`gpu_or_default`](Self::gpu_or_default) to get a neutral texture instead.
    pub fn gpu(
        &mut self,
        slot: TextureSlot,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> Result<&GpuTexture, MaterialError> {
        let i = index(slot);
        let image = self.cpu[i]
            .as_ref()
            .ok_or(MaterialError::MissingSlot { slot })?;
        if self.gpu[i].is_none() {
            self.uploads += 1;
        }
        Ok(self.gpu[i].get_or_insert_with(|| {
            image.upload(device, queue, &format!("{} {slot:?}", self.label))
        }))
    }

    /// The GPU texture of `slot`, or, when the material has no image for it, a 1×1 neutral
    /// texture ([`TextureImage::neutral`]: white albedo, flat normal, height 0), uploaded once.
    ///
    /// A neutral height of 0 with a non-zero bias still shifts UVs by `b·v.xy`; methods that read
    /// height are meant for materials that have one.
    pub fn gpu_or_default(
        &mut self,
        slot: TextureSlot,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
    ) -> &GpuTexture {
        let i = index(slot);
        if let Some(image) = &self.cpu[i] {
            if self.gpu[i].is_none() {
                self.uploads += 1;
            }
            return self.gpu[i].get_or_insert_with(|| {
                image.upload(device, queue, &format!("{} {slot:?}", self.label))
            });
        }
        if self.defaults[i].is_none() {
            self.uploads += 1;
        }
        self.defaults[i].get_or_insert_with(|| {
            TextureImage::neutral(slot).upload(
                device,
                queue,
                &format!("{} default {slot:?}", self.label),
            )
        })
    }

    /// Uploads (if not yet uploaded) every texture `method` samples, with neutral defaults for
    /// slots the material lacks.
    pub fn prepare(&mut self, method: ShadingMethod, device: &wgpu::Device, queue: &wgpu::Queue) {
        for &slot in method.texture_slots() {
            self.gpu_or_default(slot, device, queue);
        }
    }

    /// The slots whose own image is on the GPU, in slot order (neutral defaults not included).
    pub fn uploaded_slots(&self) -> Vec<TextureSlot> {
        SLOTS
            .into_iter()
            .filter(|&slot| self.gpu[index(slot)].is_some())
            .collect()
    }

    /// How many textures (own images and neutral defaults) have been uploaded in total.
    pub fn upload_count(&self) -> usize {
        self.uploads
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_params_centre_the_offset_range() {
        let p = ParallaxParams::default();
        assert_eq!(p.scale, 0.04);
        assert_eq!(p.bias, -0.02);
        assert_eq!(0.0 * p.scale + p.bias, -(1.0 * p.scale + p.bias));
    }

    #[test]
    fn loading_decodes_only_the_named_slots() {
        let albedo = image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
            4,
            4,
            image::Rgb([10, 20, 30]),
        ));
        let height = crate::procedural::rock_height(16, 1);
        let material = Material::new(TextureSource::Image(albedo)).with_height(
            TextureSource::Prepared(TextureImage::from_height_field(&height)),
            HeightConvention::Height,
        );
        let textures = MaterialTextures::load(&material, "test").expect("in-memory sources");
        assert!(textures.has(TextureSlot::Albedo) && textures.has(TextureSlot::Height));
        assert!(!textures.has(TextureSlot::Normal));
        assert!(textures.uploaded_slots().is_empty());
        assert_eq!(textures.upload_count(), 0);
    }

    #[test]
    fn a_missing_file_fails_the_load_naming_it() {
        let material = Material::new("/nonexistent/relief/albedo.png");
        let err = MaterialTextures::load(&material, "test").expect_err("missing");
        assert!(
            err.to_string().contains("/nonexistent/relief/albedo.png"),
            "{err}"
        );
    }
}
