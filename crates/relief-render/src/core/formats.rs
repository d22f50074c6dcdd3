//! What the compute path's passes keep and store per pixel: the raster pass's [`Attributes`]
//! (G-buffer or visibility buffer) and the shading pass's result format ([`ShadedFormat`]). The
//! shader library composes the compute entry points for them and the pipeline cache compiles
//! per format, so they live below both; this module must never know how a frame uses them.

use crate::core::variant::FragmentOutput;
use crate::names::{GBUFFER_PASS, VISIBILITY_PASS};

/// What the compute path's raster pass keeps per pixel for the compute pass.
///
/// The visibility buffer is the default: it keeps a quarter of the G-buffer's bytes a pixel, and
/// where the raster pass's fragment work runs on a few of the chip's units that is what the pass
/// costs; on lavapipe the two are within a few per cent (`docs/gpu-timings.md`, "G-buffer or
/// visibility buffer"). Frames fall back to the G-buffer where the device lacks
/// `PRIMITIVE_INDEX` or a mesh exceeds a storage binding
/// ([`crate::Renderer::runnable_attributes`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Attributes {
    /// Two `Rgba32Uint` targets (32 bytes a pixel): UV and its derivatives, normal, tangent,
    /// flags and the draw (`shaders/visibility.wgsl`); the position from depth.
    GBuffer,
    /// One `Rg32Uint` target (8 bytes a pixel): the draw and its triangle; the compute pass
    /// rebuilds the attributes from the mesh (needs `wgpu::Features::PRIMITIVE_INDEX`).
    #[default]
    Visibility,
}

impl Attributes {
    /// Both, in the order `--attributes` lists them.
    pub const ALL: [Attributes; 2] = [Attributes::GBuffer, Attributes::Visibility];

    /// The name on the command line and in reports.
    pub fn id(self) -> &'static str {
        match self {
            Attributes::GBuffer => "gbuffer",
            Attributes::Visibility => "visibility",
        }
    }

    /// The raster pass's name in the frame graph and in timings.
    pub fn raster_pass(self) -> &'static str {
        match self {
            Attributes::GBuffer => GBUFFER_PASS,
            Attributes::Visibility => VISIBILITY_PASS,
        }
    }
}

impl std::fmt::Display for Attributes {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// A name that is no [`Attributes`] id.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown compute attributes `{0}` (expected gbuffer or visibility)")]
pub struct UnknownAttributes(pub String);

impl std::str::FromStr for Attributes {
    type Err = UnknownAttributes;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Attributes::ALL
            .into_iter()
            .find(|a| a.id() == text.trim())
            .ok_or_else(|| UnknownAttributes(text.to_owned()))
    }
}

/// Which raster writes the visibility buffer, as asked for (`--raster`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RasterChoice {
    /// The compute raster for frames of at most
    /// [`COMPUTE_RASTER_MAX_TRIANGLES`](crate::names::COMPUTE_RASTER_MAX_TRIANGLES) triangles
    /// whose draws are all computed, the hardware pass otherwise.
    #[default]
    Auto,
    /// Always the raster pipeline.
    Hardware,
    /// The compute raster wherever it can run (every draw computed), whatever the triangles.
    Compute,
}

impl RasterChoice {
    /// Every choice, in the order `--raster` lists them.
    pub const ALL: [RasterChoice; 3] = [Self::Auto, Self::Hardware, Self::Compute];

    /// The name on the command line and in reports.
    pub fn id(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Hardware => "hardware",
            Self::Compute => "compute",
        }
    }
}

impl std::fmt::Display for RasterChoice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
    }
}

/// A name that is no [`RasterChoice`] id.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown raster `{0}` (expected auto, hardware or compute)")]
pub struct UnknownRaster(pub String);

impl std::str::FromStr for RasterChoice {
    type Err = UnknownRaster;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|r| r.id() == text.trim())
            .ok_or_else(|| UnknownRaster(text.to_owned()))
    }
}

/// Which raster a frame's visibility buffer came from.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum Raster {
    /// The raster pipeline (`fs_visibility`, or the G-buffer's `fs_gbuffer`) with a depth buffer.
    #[default]
    Hardware,
    /// The compute raster (`crate::compute::raster`: `cs_raster_setup` and `cs_raster`).
    Compute,
}

impl Raster {
    /// Stable id for reports and `relief plan`.
    pub fn id(self) -> &'static str {
        match self {
            Self::Hardware => "hardware",
            Self::Compute => "compute",
        }
    }
}

/// Whether a whole-frame copy may write `target` (a swapchain texture configured without
/// `COPY_DST` may not).
pub(crate) fn takes_copies(target: &wgpu::Texture) -> bool {
    takes_whole_frame(target, wgpu::TextureUsages::COPY_DST)
}

/// Whether `target` is one single-sampled level that `usage` may write whole (a copy, or the
/// shading pass's storage writes).
pub(crate) fn takes_whole_frame(target: &wgpu::Texture, usage: wgpu::TextureUsages) -> bool {
    target.usage().contains(usage) && target.sample_count() == 1 && target.mip_level_count() == 1
}

/// What the compute pass stores per pixel: the records' exact floats, or the lit colour in the
/// frame's own 8 bits, so that the frame takes a plain copy instead of a full-screen fragment
/// pass, and the pass stores a quarter of the bytes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum ShadedFormat {
    /// `Rgba32Float`: probe and step records, and the lit colour for frames the 8-bit results do
    /// not copy into (other formats, targets without `COPY_DST`), which the blit then converts.
    #[default]
    Float,
    /// `Rgba8Unorm`: the lit colour of an `Rgba8Unorm` or `Rgba8UnormSrgb` frame, encoded to sRGB
    /// by the shader where the frame is sRGB (a storage texture cannot be sRGB, and a copy may go
    /// between formats that differ only in that), then copied.
    Rgba8,
    /// `Bgra8Unorm`: the same for a BGRA frame (the usual swapchain), where the device can store
    /// to BGRA (wgpu's `BGRA8UNORM_STORAGE`).
    Bgra8,
}

impl ShadedFormat {
    /// All of them, in the order of their discriminants.
    pub const ALL: [ShadedFormat; 3] = [
        ShadedFormat::Float,
        ShadedFormat::Rgba8,
        ShadedFormat::Bgra8,
    ];

    /// The storage texture's format.
    pub fn texture_format(self) -> wgpu::TextureFormat {
        match self {
            ShadedFormat::Float => wgpu::TextureFormat::Rgba32Float,
            ShadedFormat::Rgba8 => wgpu::TextureFormat::Rgba8Unorm,
            ShadedFormat::Bgra8 => wgpu::TextureFormat::Bgra8Unorm,
        }
    }

    /// The texel format's name in WGSL (`compute.wgsl`'s `ShadedOut` alias is generated from it).
    pub fn wgsl(self) -> &'static str {
        match self {
            ShadedFormat::Float => "rgba32float",
            ShadedFormat::Rgba8 => "rgba8unorm",
            ShadedFormat::Bgra8 => "bgra8unorm",
        }
    }

    /// Whether a device with `features` can store this format.
    pub fn storable(self, features: wgpu::Features) -> bool {
        self != ShadedFormat::Bgra8 || features.contains(wgpu::Features::BGRA8UNORM_STORAGE)
    }

    /// What a frame writing `output` into a `frame` target on a device with `features` stores:
    /// the lit colour of an 8-bit RGBA or BGRA frame in its 8 bits (BGRA where the device can
    /// store it), everything else as floats.
    pub fn for_frame(
        output: FragmentOutput,
        frame: wgpu::TextureFormat,
        features: wgpu::Features,
    ) -> ShadedFormat {
        if output != FragmentOutput::Shaded {
            return ShadedFormat::Float;
        }
        [ShadedFormat::Rgba8, ShadedFormat::Bgra8]
            .into_iter()
            .find(|shaded| shaded.copies_to(frame) && shaded.storable(features))
            .unwrap_or(ShadedFormat::Float)
    }

    /// What a frame writing `output` into `target` stores: [`Self::for_frame`], except that an
    /// 8-bit result is kept only where it is copied. The blit would read it back as linear 8-bit
    /// values and lose the dark tones an sRGB encode keeps, so a target that takes no copies gets
    /// the float result.
    pub(crate) fn for_target(
        output: FragmentOutput,
        target: &wgpu::Texture,
        features: wgpu::Features,
    ) -> ShadedFormat {
        match Self::for_frame(output, target.format(), features) {
            ShadedFormat::Rgba8 | ShadedFormat::Bgra8 if !takes_copies(target) => {
                ShadedFormat::Float
            }
            shaded => shaded,
        }
    }

    /// Whether the result reaches a `frame` target by a copy (it has the result's format, up to
    /// sRGB-ness) rather than the blit's shader.
    pub fn copies_to(self, frame: wgpu::TextureFormat) -> bool {
        frame.remove_srgb_suffix() == self.texture_format()
    }

    /// Whether the shader encodes the lit colour to sRGB before storing it (an sRGB frame's copy
    /// takes the bytes as they are, where a render pass would have encoded on write).
    pub fn encodes_srgb(self, frame: wgpu::TextureFormat) -> bool {
        self != ShadedFormat::Float && frame.is_srgb()
    }

    /// Bytes a pixel.
    pub fn bytes(self) -> u64 {
        match self {
            ShadedFormat::Float => 16,
            ShadedFormat::Rgba8 | ShadedFormat::Bgra8 => 4,
        }
    }
}
