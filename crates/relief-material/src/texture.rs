//! CPU-side texture images with their full mip chains and their loaders (uploading them is the
//! renderer's business).
//!
//! Three kinds of image exist, one per [`TextureSlot`]:
//!
//! | slot   | format                          | mips averaged in            |
//! |--------|---------------------------------|-----------------------------|
//! | albedo | [`TexelFormat::Rgba8UnormSrgb`] | linear light (decoded sRGB) |
//! | normal | [`TexelFormat::Rgba8Unorm`]     | vector space, renormalised  |
//! | height | [`TexelFormat::R16Float`]       | height                      |
//! | cone   | [`TexelFormat::R32Float`]       | none: level 0 only          |
//!
//! Normal and height maps are never stored in an sRGB format: sampling a flat normal `(0.5, 0.5,
//! 1)` through sRGB decoding would return `(0.21, 0.21, 1)` and tilt it by about 39°. Heights are
//! kept in `R16Float` (filterable in core WebGPU, unlike the native-only `R16Unorm`), which keeps
//! 11 significant bits: 16-bit height PNGs are not squashed through 8 bits.
//!
//! Mip chains use a box filter with fractional footprints, so non-power-of-two sizes (348 → 174 →
//! 87 → 43 → …) are filtered without dropping the odd row or column.

use std::path::{Path, PathBuf};

use half::f16;
use image::DynamicImage;

use crate::{HeightConvention, HeightField, MaterialError, TextureSlot};

/// The widest cone stored: ratios are clamped to `C_MAX` UV units per unit height (a ray that
/// moves a whole tile while descending the full relief), and the 16-bit encoding spans `0..=C_MAX`.
pub const C_MAX: f32 = 1.0;

/// The texel format of a [`TextureImage`] (the renderer maps it to a GPU format).
// Not `#[non_exhaustive]`: the renderer maps every format to a GPU format exhaustively.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TexelFormat {
    /// 8-bit RGBA, sRGB-encoded colour, linear alpha. Albedo.
    Rgba8UnormSrgb,
    /// 8-bit RGBA, linear. Tangent-space normal maps (`n * 0.5 + 0.5`).
    Rgba8Unorm,
    /// One 16-bit float channel. Height maps.
    R16Float,
    /// One 32-bit float channel, read without filtering. Cone maps.
    R32Float,
    /// Four 16-bit float channels. The height pyramid: largest and smallest height (the other two
    /// unused). Heights are f16 values, so their extremes are exact in it; it is what every
    /// backend can write from a compute shader (GL has no two-channel storage formats).
    Rgba16Float,
}

impl TexelFormat {
    /// Bytes per texel.
    pub fn bytes_per_texel(self) -> u32 {
        match self {
            Self::Rgba8UnormSrgb | Self::Rgba8Unorm => 4,
            Self::R16Float => 2,
            Self::R32Float => 4,
            Self::Rgba16Float => 8,
        }
    }
}

/// Number of mip levels of a full chain: `floor(log2(max(width, height))) + 1`.
pub fn mip_count(width: u32, height: u32) -> u32 {
    let largest = width.max(height).max(1);
    32 - largest.leading_zeros()
}

/// Size of mip `level` of a `width × height` image: each level halves, rounding down, never below 1.
pub fn mip_size(width: u32, height: u32, level: u32) -> (u32, u32) {
    ((width >> level).max(1), (height >> level).max(1))
}

/// A texture on the CPU with its full mip chain, ready to upload.
#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    /// Width of level 0 in texels.
    pub width: u32,
    /// Height of level 0 in texels.
    pub height: u32,
    /// Texel format of every level.
    pub format: TexelFormat,
    /// Tightly packed texel rows of each level, level 0 first; [`mip_count`] levels.
    pub mips: Vec<Vec<u8>>,
}

/// The name errors give to images that did not come from a file.
fn in_memory() -> PathBuf {
    PathBuf::from("<in-memory>")
}

/// Bytes the pipeline allocates per texel of a decoded image at most: the decoded RGBA16 or
/// f32 pixels (16), the upload's RGBA8 or R16Float level 0 with its mips (4 × 4/3), the f32 height
/// field and the normal map baked from it (4 + 4), and the cone map and its bake's scratch
/// (4 + 8). A small file can decode to gigabytes (a 260 KB PNG of 16384² zeros): the budget is
/// counted on this, not on the file or the decoder's own buffer.
pub const PIPELINE_BYTES_PER_TEXEL: u64 = 42;

/// The default budget for one decoded image: 1 GiB of pipeline memory (about 5 000² texels).
pub const DEFAULT_IMAGE_BUDGET: u64 = 1 << 30;

/// The budget in force: `RELIEF_MAX_IMAGE_BYTES` when set to a number, else
/// [`DEFAULT_IMAGE_BUDGET`].
pub fn image_budget() -> u64 {
    std::env::var("RELIEF_MAX_IMAGE_BYTES")
        .ok()
        .and_then(|value| value.trim().parse().ok())
        .unwrap_or(DEFAULT_IMAGE_BUDGET)
}

/// Refuses a `width × height` image from `path` whose pipeline memory exceeds `budget`.
pub fn check_budget(
    path: &Path,
    width: u32,
    height: u32,
    budget: u64,
) -> Result<(), MaterialError> {
    let needed = u64::from(width)
        .saturating_mul(u64::from(height))
        .saturating_mul(PIPELINE_BYTES_PER_TEXEL);
    if needed > budget {
        return Err(MaterialError::OverBudget {
            path: path.to_owned(),
            width,
            height,
            needed,
            budget,
        });
    }
    Ok(())
}

/// Decodes an image file, naming the file in every error. The format is guessed from the content,
/// not the extension; an image whose pipeline memory would exceed [`image_budget`] is refused
/// from its header, before any pixel is decoded.
pub fn decode_image(path: impl AsRef<Path>) -> Result<DynamicImage, MaterialError> {
    decode_image_within(path, image_budget())
}

/// [`decode_image`] with an explicit budget in bytes of pipeline memory.
pub fn decode_image_within(
    path: impl AsRef<Path>,
    budget: u64,
) -> Result<DynamicImage, MaterialError> {
    let path = path.as_ref();
    let io_error = |source: std::io::Error| {
        if source.kind() == std::io::ErrorKind::NotFound {
            MaterialError::NotFound {
                path: path.to_owned(),
            }
        } else {
            MaterialError::Io {
                path: path.to_owned(),
                reason: source,
            }
        }
    };
    // Bounded: a FIFO, a device or a huge file is refused before the decoder opens it.
    relief_fs::check(path, relief_fs::Limit::Image).map_err(|error| {
        if error.is_not_found() {
            MaterialError::NotFound {
                path: path.to_owned(),
            }
        } else {
            MaterialError::Read(error)
        }
    })?;
    let open = || {
        image::ImageReader::open(path)
            .map_err(io_error)?
            .with_guessed_format()
            .map_err(io_error)
    };
    let decode_error = |source| match source {
        image::ImageError::IoError(source) => io_error(source),
        reason => MaterialError::Decode {
            path: path.to_owned(),
            reason,
        },
    };
    // The header alone gives the size: refuse before decoding a single row.
    let (width, height) = open()?.into_dimensions().map_err(decode_error)?;
    check_budget(path, width, height, budget)?;
    let reader = open()?;
    reader.decode().map_err(|source| match source {
        image::ImageError::IoError(source) => io_error(source),
        reason => MaterialError::Decode {
            path: path.to_owned(),
            reason,
        },
    })
}

/// Loads an albedo (base colour) image as sRGB RGBA8 with a mip chain averaged in linear light.
pub fn load_albedo(path: impl AsRef<Path>) -> Result<TextureImage, MaterialError> {
    Ok(TextureImage::albedo_from_image(&decode_image(path)?))
}

/// Loads a tangent-space normal map (OpenGL convention, +Y up) as linear RGBA8.
///
/// A greyscale image is refused with [`MaterialError::Unsupported`] rather than loaded: it has no
/// x/y/z channels, and is almost always a height map given to the wrong slot (bake a normal map
/// from it with `relief bake-normal`). A map whose average z is not positive is loaded with a
/// warning in the log: it is probably not a tangent-space map.
pub fn load_normal_map(path: impl AsRef<Path>) -> Result<TextureImage, MaterialError> {
    let path = path.as_ref();
    TextureImage::normal_from_image_named(&decode_image(path)?, path)
}

/// Loads a height map as one `R16Float` channel, white = high after applying `convention`.
///
/// 16-bit greyscale keeps its precision; 8-bit greyscale works too; colour images are converted to
/// luminance.
pub fn load_height_map(
    path: impl AsRef<Path>,
    convention: HeightConvention,
) -> Result<TextureImage, MaterialError> {
    Ok(TextureImage::height_from_image(
        &decode_image(path)?,
        convention,
    ))
}

/// What an image named by an MTL `map_Bump` / `bump` statement holds.
///
/// The statement names a bump (height) map by the MTL specification, but many OBJ exporters
/// write tangent-space normal maps there, so [`classify_bump`] decides by content.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BumpKind {
    /// A tangent-space normal map: use it as is.
    Normal,
    /// A height (bump) map, white = high: bake a normal map from it.
    Height,
}

/// The smallest mean blue (z, decoded to `0..=1`) of a tangent-space normal map.
const NORMAL_MIN_MEAN_BLUE: f64 = 0.6;
/// How far the mean red and green (x, y) of a tangent-space normal map may be from 0.5.
const NORMAL_MAX_XY_OFFSET: f64 = 0.1;

/// Tells a tangent-space normal map from a height map by content.
///
/// The rule: a greyscale image (one channel, with or without alpha) is a height map. A colour
/// image is a normal map when its mean blue is above 0.6 and its mean red and mean green are both
/// within 0.1 of 0.5 (channels read as linear `0..=1`): such a map's vectors point mostly out of
/// the surface and lean as much one way as the other. Anything else (for example a grey bump map
/// saved as RGB, where red = green = blue, so a mean above 0.6 puts red far from 0.5) is a height
/// map, read through its luminance.
pub fn classify_bump(image: &DynamicImage) -> BumpKind {
    if !image.color().has_color() {
        return BumpKind::Height;
    }
    let rgb = image.to_rgb32f();
    let count = (u64::from(rgb.width()) * u64::from(rgb.height())).max(1) as f64;
    let mut sum = [0.0f64; 3];
    for pixel in rgb.pixels() {
        for (s, &c) in sum.iter_mut().zip(pixel.0.iter()) {
            *s += f64::from(c);
        }
    }
    let [r, g, b] = sum.map(|s| s / count);
    if b > NORMAL_MIN_MEAN_BLUE
        && (r - 0.5).abs() < NORMAL_MAX_XY_OFFSET
        && (g - 0.5).abs() < NORMAL_MAX_XY_OFFSET
    {
        BumpKind::Normal
    } else {
        BumpKind::Height
    }
}

/// The textures an MTL `map_Bump` / `bump` file gives a material (see [`classify_bump`]).
#[derive(Clone, Debug, PartialEq)]
pub enum BumpMaps {
    /// The file is a tangent-space normal map.
    Normal(TextureImage),
    /// The file is a height map; `normal` was baked from it.
    Height {
        /// The height texture (white = high).
        height: TextureImage,
        /// The normal map derived from `height`.
        normal: TextureImage,
    },
}

/// Loads the file of an MTL `map_Bump` / `bump` statement, decided by content (see
/// [`classify_bump`]). A height map's normal map is baked with
/// [`normal_from_height`](crate::bake::normal_from_height) at `strength` (tiling, as MTL
/// textures usually are).
pub fn load_bump(path: impl AsRef<Path>, strength: f32) -> Result<BumpMaps, MaterialError> {
    let path = path.as_ref();
    let image = decode_image(path)?;
    Ok(match classify_bump(&image) {
        BumpKind::Normal => BumpMaps::Normal(TextureImage::normal_from_image_named(&image, path)?),
        BumpKind::Height => {
            let field = HeightField::from_image(&image, HeightConvention::Height);
            let baked = crate::bake::normal_from_height(&field, strength, true);
            BumpMaps::Height {
                height: TextureImage::from_height_field(&field),
                normal: TextureImage::normal_from_image_named(
                    &DynamicImage::ImageRgb8(baked),
                    path,
                )?,
            }
        }
    })
}

/// sRGB-encoded value in `0..=1` to linear light.
pub fn srgb_to_linear(v: f32) -> f32 {
    if v <= 0.04045 {
        v / 12.92
    } else {
        ((v + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear light in `0..=1` to an sRGB-encoded value.
pub fn linear_to_srgb(v: f32) -> f32 {
    let v = v.clamp(0.0, 1.0);
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

fn unorm8(v: f32) -> u8 {
    (v.clamp(0.0, 1.0) * 255.0).round() as u8
}

/// For each destination texel along one axis, the source texels it covers and their weights
/// (summing to 1). A destination texel covers `src / dst` source texels, fractionally at the ends.
fn box_weights(src: u32, dst: u32) -> Vec<Vec<(usize, f32)>> {
    let scale = f64::from(src) / f64::from(dst);
    (0..dst)
        .map(|d| {
            let start = f64::from(d) * scale;
            let end = start + scale;
            let mut weights = Vec::new();
            let mut s = start.floor() as usize;
            while (s as f64) < end && s < src as usize {
                let overlap = end.min(s as f64 + 1.0) - start.max(s as f64);
                if overlap > 1e-9 {
                    weights.push((s, (overlap / scale) as f32));
                }
                s += 1;
            }
            weights
        })
        .collect()
}

/// Box-filters `channels`-interleaved `src` (`sw × sh`) down to `dw × dh`, separably.
fn downsample(
    src: &[f32],
    channels: usize,
    (sw, sh): (u32, u32),
    (dw, dh): (u32, u32),
) -> Vec<f32> {
    let wx = box_weights(sw, dw);
    let wy = box_weights(sh, dh);
    let (sw, dw) = (sw as usize, dw as usize);
    // Horizontal pass: sh rows of dw texels.
    let mut horizontal = vec![0.0f32; dw * sh as usize * channels];
    for row in 0..sh as usize {
        for (dx, weights) in wx.iter().enumerate() {
            let out = &mut horizontal[(row * dw + dx) * channels..][..channels];
            for &(sx, w) in weights {
                let texel = &src[(row * sw + sx) * channels..][..channels];
                for (o, &t) in out.iter_mut().zip(texel) {
                    *o += w * t;
                }
            }
        }
    }
    // Vertical pass.
    let mut out = vec![0.0f32; dw * dh as usize * channels];
    for (dy, weights) in wy.iter().enumerate() {
        for &(sy, w) in weights {
            let src_row = &horizontal[sy * dw * channels..][..dw * channels];
            let dst_row = &mut out[dy * dw * channels..][..dw * channels];
            for (o, &t) in dst_row.iter_mut().zip(src_row) {
                *o += w * t;
            }
        }
    }
    out
}

/// Builds levels 1.. of a chain from `base` (level 0 in filter space), encoding each with `encode`.
fn build_chain(
    (width, height): (u32, u32),
    channels: usize,
    level0: Vec<u8>,
    base: Vec<f32>,
    encode: impl Fn(&[f32], &mut Vec<u8>),
) -> Vec<Vec<u8>> {
    let levels = mip_count(width, height);
    let mut mips = Vec::with_capacity(levels as usize);
    mips.push(level0);
    let mut current = base;
    for level in 1..levels {
        let next = downsample(
            &current,
            channels,
            mip_size(width, height, level - 1),
            mip_size(width, height, level),
        );
        let mut bytes = Vec::with_capacity(next.len() / channels * 4);
        for texel in next.chunks_exact(channels) {
            encode(texel, &mut bytes);
        }
        mips.push(bytes);
        current = next;
    }
    mips
}

fn encode_height(texel: &[f32], bytes: &mut Vec<u8>) {
    bytes.extend_from_slice(&f16::from_f32(texel[0]).to_le_bytes());
}

impl TextureImage {
    /// An albedo texture from a decoded image (its values are taken as sRGB-encoded).
    pub fn albedo_from_image(image: &DynamicImage) -> Self {
        let rgba = image.to_rgba8();
        let (width, height) = rgba.dimensions();
        let lut: Vec<f32> = (0..=255u8)
            .map(|v| srgb_to_linear(f32::from(v) / 255.0))
            .collect();
        let base = rgba
            .as_raw()
            .chunks_exact(4)
            .flat_map(|t| {
                [
                    lut[t[0] as usize],
                    lut[t[1] as usize],
                    lut[t[2] as usize],
                    f32::from(t[3]) / 255.0,
                ]
            })
            .collect();
        let mips = build_chain((width, height), 4, rgba.into_raw(), base, |t, bytes| {
            bytes.extend_from_slice(&[
                unorm8(linear_to_srgb(t[0])),
                unorm8(linear_to_srgb(t[1])),
                unorm8(linear_to_srgb(t[2])),
                unorm8(t[3]),
            ]);
        });
        Self {
            width,
            height,
            format: TexelFormat::Rgba8UnormSrgb,
            mips,
        }
    }

    /// A normal-map texture from a decoded image; see [`load_normal_map`] for what is refused.
    pub fn normal_from_image(image: &DynamicImage) -> Result<Self, MaterialError> {
        Self::normal_from_image_named(image, &in_memory())
    }

    fn normal_from_image_named(image: &DynamicImage, path: &Path) -> Result<Self, MaterialError> {
        if !image.color().has_color() {
            return Err(MaterialError::Unsupported {
                path: path.to_owned(),
                slot: TextureSlot::Normal,
                reason: "greyscale image has no x/y/z channels; it looks like a height map \
                         (derive a normal map from it with `relief bake-normal`)"
                    .into(),
            });
        }
        let level0 = image.to_rgba8();
        let (width, height) = level0.dimensions();
        // Filter in vector space, from the full-precision source (16-bit maps stay 16-bit here).
        let base: Vec<f32> = image
            .to_rgba32f()
            .into_raw()
            .chunks_exact(4)
            .flat_map(|t| [t[0] * 2.0 - 1.0, t[1] * 2.0 - 1.0, t[2] * 2.0 - 1.0, t[3]])
            .collect();
        let mean_z = base.chunks_exact(4).map(|t| f64::from(t[2])).sum::<f64>()
            / (base.len() / 4).max(1) as f64;
        if mean_z <= 0.0 {
            log::warn!(
                "normal map {} has mean z {mean_z:.2} <= 0: it is probably not a tangent-space normal map",
                path.display()
            );
        }
        let mips = build_chain((width, height), 4, level0.into_raw(), base, |t, bytes| {
            let n = glam::Vec3::new(t[0], t[1], t[2]).normalize_or(glam::Vec3::Z);
            bytes.extend_from_slice(&[
                unorm8(n.x * 0.5 + 0.5),
                unorm8(n.y * 0.5 + 0.5),
                unorm8(n.z * 0.5 + 0.5),
                unorm8(t[3]),
            ]);
        });
        Ok(Self {
            width,
            height,
            format: TexelFormat::Rgba8Unorm,
            mips,
        })
    }

    /// A height texture from a decoded image, keeping 16-bit precision where the image has it.
    pub fn height_from_image(image: &DynamicImage, convention: HeightConvention) -> Self {
        Self::from_height_field(&HeightField::from_image(image, convention))
    }

    /// A height texture from a height field (values in `0..=1`, white = high).
    pub fn from_height_field(field: &HeightField) -> Self {
        let (width, height) = (field.width, field.height);
        let level0 = field
            .data
            .iter()
            .flat_map(|&h| f16::from_f32(h).to_le_bytes())
            .collect();
        let mips = build_chain(
            (width, height),
            1,
            level0,
            field.data.clone(),
            encode_height,
        );
        Self {
            width,
            height,
            format: TexelFormat::R16Float,
            mips,
        }
    }

    /// A cone texture from `width × height` cone ratios (row-major, UV units per unit height):
    /// one level only, since the cone methods read it with `textureLoad` at level 0 (a filtered
    /// or averaged cone could be wider than the cones it blends, and step past the surface).
    /// Non-finite ratios become 0 (no step), the safe side.
    pub fn from_cone_ratios(width: u32, height: u32, ratios: &[f32]) -> Self {
        let level0 = ratios
            .iter()
            .flat_map(|&c| (if c.is_finite() { c.max(0.0) } else { 0.0 }).to_le_bytes())
            .collect();
        Self {
            width,
            height,
            format: TexelFormat::R32Float,
            mips: vec![level0],
        }
    }

    /// The 1×1 texture that leaves a surface unchanged for `slot`: white albedo, flat normal
    /// `(0.5, 0.5, 1)`, height 0, the widest cone.
    pub fn neutral(slot: TextureSlot) -> Self {
        let (format, texel) = match slot {
            TextureSlot::Albedo => (TexelFormat::Rgba8UnormSrgb, vec![255, 255, 255, 255]),
            TextureSlot::Normal => (TexelFormat::Rgba8Unorm, vec![128, 128, 255, 255]),
            TextureSlot::Height => (TexelFormat::R16Float, f16::ZERO.to_le_bytes().to_vec()),
            // A flat height field has nothing above it: the widest cone.
            TextureSlot::Cone => (TexelFormat::R32Float, C_MAX.to_le_bytes().to_vec()),
            // The pyramid of the neutral height 0: one cell, flat at 0.
            TextureSlot::Pyramid => (TexelFormat::Rgba16Float, vec![0; 8]),
        };
        Self {
            width: 1,
            height: 1,
            format,
            mips: vec![texel],
        }
    }

    /// Size of mip `level`.
    pub fn level_size(&self, level: u32) -> (u32, u32) {
        mip_size(self.width, self.height, level)
    }

    /// Number of mip levels held.
    pub fn mip_level_count(&self) -> u32 {
        self.mips.len() as u32
    }

    /// The bytes of texel `(x, y)` of mip `level`, if it exists.
    pub fn texel(&self, level: u32, x: u32, y: u32) -> Option<&[u8]> {
        let (w, h) = self.level_size(level);
        if x >= w || y >= h {
            return None;
        }
        let bpt = self.format.bytes_per_texel() as usize;
        self.mips
            .get(level as usize)?
            .get((y as usize * w as usize + x as usize) * bpt..)?
            .get(..bpt)
    }

    /// Mip `level` of a height texture decoded back to a [`HeightField`]; `None` for other formats.
    pub fn height_field(&self, level: u32) -> Option<HeightField> {
        if self.format != TexelFormat::R16Float {
            return None;
        }
        let (w, h) = self.level_size(level);
        let data = self
            .mips
            .get(level as usize)?
            .chunks_exact(2)
            .map(|b| f16::from_le_bytes([b[0], b[1]]).to_f32())
            .collect();
        Some(HeightField::new(w, h, data))
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn an_image_over_the_pipeline_budget_is_refused_from_its_header() {
        // A 2048² PNG of zeros is a few kilobytes on disk and 176 MB in the pipeline.
        let path = std::env::temp_dir().join(format!("relief-budget-{}.png", std::process::id()));
        image::GrayImage::new(2048, 2048)
            .save(&path)
            .expect("a PNG");
        let file_size = std::fs::metadata(&path).expect("written").len();
        assert!(file_size < 64 * 1024, "{file_size}");
        let error = decode_image_within(&path, 100 << 20).expect_err("over 100 MB");
        let message = error.to_string();
        assert!(
            message.contains("2048×2048")
                && message.contains(&format!("{}", 2048u64 * 2048 * PIPELINE_BYTES_PER_TEXEL))
                && message.contains("RELIEF_MAX_IMAGE_BYTES")
                && message.contains("relief-budget-"),
            "{message}"
        );
        assert!(
            decode_image_within(&path, 200 << 20).is_ok(),
            "under 200 MB it decodes"
        );
        let _ = std::fs::remove_file(&path);
    }

    use super::*;
    use image::{ImageBuffer, Luma, Rgb, RgbImage};

    #[test]
    fn a_truncated_image_says_what_went_wrong_once() {
        let path =
            std::env::temp_dir().join(format!("relief-truncated-{}.png", std::process::id()));
        let mut bytes = Vec::new();
        image::GrayImage::from_fn(64, 64, |x, y| image::Luma([(x * 4 + y) as u8]))
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .expect("a PNG");
        std::fs::write(&path, &bytes[..bytes.len() / 2]).expect("written");
        let error = super::decode_image(&path).expect_err("truncated");
        let chain = format!("{:#}", anyhow_like(&error));
        std::fs::remove_file(&path).ok();
        assert!(chain.contains("relief-truncated"), "{chain}");
        // The cause is in the message, not repeated by the error chain.
        assert_eq!(chain.matches("end of file").count(), 1, "{chain}");
    }

    /// The message with every source appended, as `anyhow`'s `{:#}` prints it.
    fn anyhow_like(error: &dyn std::error::Error) -> String {
        let mut text = error.to_string();
        let mut source = error.source();
        while let Some(cause) = source {
            text.push_str(&format!(": {cause}"));
            source = cause.source();
        }
        text
    }

    #[test]
    fn npot_chain_has_floor_sizes() {
        let field = HeightField::from_fn(348, 348, |x, y| ((x + y) % 7) as f32 / 7.0);
        let tex = TextureImage::from_height_field(&field);
        let sizes: Vec<u32> = (0..tex.mip_level_count())
            .map(|l| tex.level_size(l).0)
            .collect();
        assert_eq!(sizes, [348, 174, 87, 43, 21, 10, 5, 2, 1]);
        assert_eq!(mip_count(348, 348), 9);
        for (level, mip) in tex.mips.iter().enumerate() {
            let (w, h) = tex.level_size(level as u32);
            assert_eq!(mip.len(), (w * h * 2) as usize, "level {level}");
        }
        assert_eq!(mip_count(640, 1), 10);
        assert_eq!(mip_size(640, 1, 9), (1, 1));
    }

    #[test]
    fn box_filter_of_odd_sizes_preserves_the_mean() {
        for (src, dst) in [(87, 43), (5, 2), (3, 1), (2, 1), (1, 1)] {
            let weights = box_weights(src, dst);
            let total: f32 = weights.iter().flatten().map(|&(_, w)| w).sum();
            assert!((total - dst as f32).abs() < 1e-4, "{src}->{dst}: {total}");
        }
        let field = HeightField::from_fn(87, 87, |x, y| ((x * 31 + y * 17) % 11) as f32 / 10.0);
        let mean = field.data.iter().sum::<f32>() / field.data.len() as f32;
        let top = TextureImage::from_height_field(&field)
            .height_field(6)
            .expect("R16");
        assert_eq!((top.width, top.height), (1, 1));
        assert!(
            (top.data[0] - mean).abs() < 2e-3,
            "{} vs {mean}",
            top.data[0]
        );
    }

    #[test]
    fn normal_map_mips_are_renormalised() {
        // Alternating normals tilted ±45° in x: their plain average is (0, 0, 0.707).
        let image = RgbImage::from_fn(64, 64, |x, y| {
            if (x + y) % 2 == 0 {
                Rgb([218, 128, 218])
            } else {
                Rgb([37, 128, 218])
            }
        });
        let tex =
            TextureImage::normal_from_image(&DynamicImage::ImageRgb8(image)).expect("colour map");
        assert_eq!(tex.format, TexelFormat::Rgba8Unorm);
        for level in 1..tex.mip_level_count() {
            let (w, h) = tex.level_size(level);
            for (x, y) in [(0, 0), (w - 1, h - 1), (w / 2, h / 2)] {
                let t = tex.texel(level, x, y).expect("texel");
                let n = glam::Vec3::new(t[0] as f32, t[1] as f32, t[2] as f32) / 255.0 * 2.0 - 1.0;
                assert!(
                    (n.length() - 1.0).abs() < 0.02,
                    "level {level} ({x},{y}): |n| = {}",
                    n.length()
                );
                assert!(n.z > 0.99, "averaged normal points up: {n}");
            }
        }
    }

    #[test]
    fn greyscale_normal_map_is_refused() {
        let grey = DynamicImage::ImageLuma8(ImageBuffer::from_pixel(4, 4, Luma([128u8])));
        let err = TextureImage::normal_from_image(&grey).expect_err("greyscale");
        assert!(
            matches!(
                err,
                MaterialError::Unsupported {
                    slot: TextureSlot::Normal,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("height map"), "{err}");
    }

    #[test]
    fn srgb_albedo_mips_average_in_linear_light() {
        let checker = RgbImage::from_fn(8, 8, |x, y| {
            if (x + y) % 2 == 0 {
                Rgb([0, 0, 0])
            } else {
                Rgb([255; 3])
            }
        });
        let tex = TextureImage::albedo_from_image(&DynamicImage::ImageRgb8(checker.clone()));
        assert_eq!(tex.format, TexelFormat::Rgba8UnormSrgb);
        assert_eq!(
            tex.mips[0],
            DynamicImage::ImageRgb8(checker).to_rgba8().into_raw(),
            "level 0 kept exactly"
        );
        for level in 1..tex.mip_level_count() {
            let t = tex.texel(level, 0, 0).expect("texel");
            assert!(
                (187..=189).contains(&t[0]),
                "level {level}: {} (128 would mean sRGB averaging)",
                t[0]
            );
            assert_eq!(t[3], 255);
        }
    }

    #[test]
    fn srgb_round_trip_is_exact_for_8_bit() {
        for v in 0..=255u8 {
            assert_eq!(
                unorm8(linear_to_srgb(srgb_to_linear(f32::from(v) / 255.0))),
                v
            );
        }
    }

    #[test]
    fn neutral_textures() {
        let n = TextureImage::neutral(TextureSlot::Normal);
        assert_eq!(
            (n.width, n.height, n.format),
            (1, 1, TexelFormat::Rgba8Unorm)
        );
        assert_eq!(n.texel(0, 0, 0), Some(&[128u8, 128, 255, 255][..]));
        assert_eq!(
            TextureImage::neutral(TextureSlot::Albedo).texel(0, 0, 0),
            Some(&[255u8; 4][..])
        );
        let h = TextureImage::neutral(TextureSlot::Height)
            .height_field(0)
            .expect("R16");
        assert_eq!(h.data, vec![0.0]);
    }

    #[test]
    fn bump_files_are_told_apart_by_content() {
        let grey =
            DynamicImage::ImageLuma8(ImageBuffer::from_fn(8, 8, |x, _| Luma([x as u8 * 30])));
        assert_eq!(classify_bump(&grey), BumpKind::Height);
        // A bright grey bump map saved as RGB: blue is high but red is far from 0.5.
        let grey_rgb = DynamicImage::ImageRgb8(RgbImage::from_pixel(4, 4, Rgb([200, 200, 200])));
        assert_eq!(classify_bump(&grey_rgb), BumpKind::Height);
        let flat = DynamicImage::ImageRgb8(RgbImage::from_pixel(4, 4, Rgb([128, 128, 255])));
        assert_eq!(classify_bump(&flat), BumpKind::Normal);
        let tilted = DynamicImage::ImageRgb8(RgbImage::from_fn(4, 4, |x, _| {
            if x % 2 == 0 {
                Rgb([100, 140, 240])
            } else {
                Rgb([156, 116, 240])
            }
        }));
        assert_eq!(classify_bump(&tilted), BumpKind::Normal);
        // A colour photograph-like albedo is not a normal map.
        let red = DynamicImage::ImageRgb8(RgbImage::from_pixel(4, 4, Rgb([220, 40, 30])));
        assert_eq!(classify_bump(&red), BumpKind::Height);
    }
}
