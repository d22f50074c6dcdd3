//! Materials and their textures: what a surface is made of, decoded on the CPU once and uploaded
//! to the GPU lazily, slot by slot, only when a shading method asks for it.

use std::path::PathBuf;
use std::sync::OnceLock;

use serde::{Deserialize, Serialize};

use crate::cone;
use crate::texture::{TextureImage, load_albedo, load_height_map, load_normal_map};
use crate::{Effects, HeightConvention, MaterialError, ShadingMethod, TextureSlot};

/// Parameters of the height-based methods, as data: what the user or a scene file sets. The
/// renderer turns them into each method's uniform block (clamped there to what its loops allow).
///
/// The surface they describe is written once in ARCHITECTURE.md: the height map `h ∈ [0, 1]`
/// puts the surface at `z = s·h + b` along the face normal, in UV units.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParallaxParams {
    /// `s`: the depth of the full height range, in UV units.
    pub scale: f32,
    /// `b`: the height of `h = 0`, in UV units. `None` takes the method's own default: `−s/2`
    /// for the tutorial's offset limiting, `−s` (the face is the top of the relief) for every
    /// marching method and the reference.
    pub bias: Option<f32>,
    /// Layers marched at a frontal view (`v.z = 1`).
    pub min_layers: u32,
    /// Layers marched at the most grazing view; the count in between follows `mix(max, min, v.z)`.
    pub max_layers: u32,
    /// Binary-search steps after the linear search (relief mapping).
    pub refine_steps: u32,
    /// The reference's grid density: quads per height-map texel along each axis (1 puts at most
    /// one texel under a quad edge).
    pub grid_density: f32,
    /// Cone steps of the cone-stepping methods (each one fetch of height and cone ratio).
    pub cone_steps: u32,
    /// Samples of the self-shadow march towards the light.
    pub shadow_steps: u32,
}

impl ParallaxParams {
    /// The default scale `s`: a relief 4% of the texture's width deep.
    pub const DEFAULT_SCALE: f32 = 0.04;
    /// Default frontal layer count (LearnOpenGL's 8).
    pub const DEFAULT_MIN_LAYERS: u32 = 8;
    /// Default grazing layer count (LearnOpenGL's 32).
    pub const DEFAULT_MAX_LAYERS: u32 = 32;
    /// Default binary refinement steps (Policarpo et al.'s 6).
    pub const DEFAULT_REFINE_STEPS: u32 = 6;
    /// Default cone steps. GPU Gems 3 ch. 18 uses 15 relaxed steps; these cones are narrower
    /// near steep walls (they may never let a ray leave the relief again, from any point of a
    /// texel's column), and at 20–30° views 16 steps leave rays short of the walls.
    pub const DEFAULT_CONE_STEPS: u32 = 32;
    /// Default self-shadow samples.
    pub const DEFAULT_SHADOW_STEPS: u32 = 16;

    /// Parameters with scale `s` and the centring bias `b = −s/2`.
    ///
    /// With `h ∈ [0, 1]`, `h·s − s/2` spans `[−s/2, +s/2]`: the mid-height surface stays where the
    /// geometry is, and the largest shift either way is half what `b = 0` would give, so the
    /// view-dependent swimming at the extremes of the height range is halved.
    pub fn centred(scale: f32) -> Self {
        Self {
            scale,
            bias: Some(-scale / 2.0),
            ..Self::default()
        }
    }

    /// Parameters with scale `s` and an explicit bias `b`.
    pub fn with_scale_bias(scale: f32, bias: f32) -> Self {
        Self {
            scale,
            bias: Some(bias),
            ..Self::default()
        }
    }

    /// The same parameters with `steps` as the maximum layer count (and the minimum no higher).
    #[must_use]
    pub fn with_steps(mut self, steps: u32) -> Self {
        self.max_layers = steps;
        self.min_layers = self.min_layers.min(steps);
        self
    }
}

impl Default for ParallaxParams {
    /// `s = 0.04` with each method's own bias, 8–32 layers, 6 refinement steps, one quad per texel,
    /// 32 cone steps, 16 shadow samples.
    fn default() -> Self {
        Self {
            scale: Self::DEFAULT_SCALE,
            bias: None,
            min_layers: Self::DEFAULT_MIN_LAYERS,
            max_layers: Self::DEFAULT_MAX_LAYERS,
            refine_steps: Self::DEFAULT_REFINE_STEPS,
            grid_density: 1.0,
            cone_steps: Self::DEFAULT_CONE_STEPS,
            shadow_steps: Self::DEFAULT_SHADOW_STEPS,
        }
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
    /// Effects on top of the method (self-shadowing, silhouettes, depth offset).
    pub effects: Effects,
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
            effects: Effects::NONE,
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
            // Derived from the height map, never given directly.
            TextureSlot::Cone | TextureSlot::Pyramid => None,
        }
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
        // Never reached: `Material::source` has no source for derived slots.
        (slot @ (TextureSlot::Cone | TextureSlot::Pyramid), _) => Ok(TextureImage::neutral(slot)),
    }
}

/// A material's textures, decoded on the CPU once. Uploading them is the renderer's business: it
/// uploads a slot the first time a method that samples it is drawn.
///
/// The cone map is derived from the height map the first time a cone method asks for it: loaded
/// from the cache next to a height file (`cone::cone_map_for`), baked otherwise. Materials never
/// drawn with a cone method never bake one.
#[derive(Debug, Clone)]
pub struct MaterialTextures {
    label: String,
    cpu: [Option<TextureImage>; 3],
    height_file: Option<(PathBuf, HeightConvention)>,
    cone: OnceLock<Option<TextureImage>>,
    pyramid: OnceLock<Option<TextureImage>>,
}

impl MaterialTextures {
    /// Decodes every texture the material names (all slots, so switching shading method later
    /// never touches the disk, except for a cone map's first use).
    pub fn load(material: &Material, label: impl Into<String>) -> Result<Self, MaterialError> {
        let mut cpu = [None, None, None];
        for slot in [
            TextureSlot::Albedo,
            TextureSlot::Normal,
            TextureSlot::Height,
        ] {
            if let Some(source) = material.source(slot) {
                cpu[slot.index()] = Some(convert(slot, source, material.height_convention)?);
            }
        }
        let mut textures = Self::from_images(label, cpu);
        if let Some(TextureSource::File(path)) = &material.height {
            textures.height_file = Some((path.clone(), material.height_convention));
        }
        Ok(textures)
    }

    /// Wraps already converted images, indexed albedo, normal, height.
    pub fn from_images(label: impl Into<String>, images: [Option<TextureImage>; 3]) -> Self {
        Self {
            label: label.into(),
            cpu: images,
            height_file: None,
            cone: OnceLock::new(),
            pyramid: OnceLock::new(),
        }
    }

    /// Names the file the height image came from, so a cone map derived later is taken from (and
    /// stored in) the cache beside it instead of being baked on every run.
    #[must_use]
    pub fn with_height_file(mut self, path: PathBuf, convention: HeightConvention) -> Self {
        self.height_file = Some((path, convention));
        self
    }

    /// The label used in GPU object names and messages.
    pub fn label(&self) -> &str {
        &self.label
    }

    /// Whether the material has its own image for `slot` (a cone map whenever it has heights).
    pub fn has(&self, slot: TextureSlot) -> bool {
        // Every slot named: a new slot derived from another must say where it comes from here.
        match slot {
            TextureSlot::Cone | TextureSlot::Pyramid => {
                self.cpu[TextureSlot::Height.index()].is_some()
            }
            TextureSlot::Albedo | TextureSlot::Normal | TextureSlot::Height => {
                self.cpu[slot.index()].is_some()
            }
        }
    }

    /// The CPU image of `slot`, if the material has one; the cone map is derived on first call.
    pub fn image(&self, slot: TextureSlot) -> Option<&TextureImage> {
        match slot {
            TextureSlot::Cone => self.cone.get_or_init(|| self.derive_cone()).as_ref(),
            // The CPU build: the renderer builds its own on the GPU from the uploaded heights;
            // this one is for references and for checking that build.
            TextureSlot::Pyramid => self
                .pyramid
                .get_or_init(|| {
                    let heights = self.cpu[TextureSlot::Height.index()].as_ref()?;
                    Some(crate::pyramid::build(&heights.height_field(0)?))
                })
                .as_ref(),
            TextureSlot::Albedo | TextureSlot::Normal | TextureSlot::Height => {
                self.cpu[slot.index()].as_ref()
            }
        }
    }

    /// Whether the cone map has been derived already (tests: only cone methods derive it).
    pub fn cone_derived(&self) -> bool {
        self.cone.get().is_some()
    }

    fn derive_cone(&self) -> Option<TextureImage> {
        let heights = self.cpu[TextureSlot::Height.index()].as_ref()?;
        if let Some((path, convention)) = &self.height_file {
            match cone::cone_map_for(path, *convention, true) {
                Ok((map, source)) => {
                    log::info!("{}: cone map {source:?}", self.label);
                    return Some(TextureImage::from_cone_ratios(
                        map.width, map.height, &map.ratio,
                    ));
                }
                Err(error) => log::warn!(
                    "{}: {error}; baking the cone map from the loaded heights instead",
                    self.label
                ),
            }
        }
        let field = heights.height_field(0)?;
        let map = cone::bake(&field, true);
        Some(TextureImage::from_cone_ratios(
            map.width, map.height, &map.ratio,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_params_centre_the_offset_range() {
        let p = ParallaxParams::centred(0.04);
        let bias = p.bias.expect("centred sets the bias");
        assert_eq!(p.scale, 0.04);
        assert_eq!(bias, -0.02);
        assert_eq!(0.0 * p.scale + bias, -(1.0 * p.scale + bias));
        assert_eq!(
            ParallaxParams::default().bias,
            None,
            "methods choose their own bias"
        );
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
