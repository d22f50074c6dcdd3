//! Errors of loading and preparing material textures.

use std::path::PathBuf;

use crate::TextureSlot;

/// Why a material texture could not be loaded or prepared. Every file error names the file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MaterialError {
    /// The texture file does not exist.
    #[error("texture file {} not found", path.display())]
    NotFound {
        /// The file that was asked for.
        path: PathBuf,
    },
    /// The file exists but could not be read.
    // What the operating system said is in the text and not chained as a `source` (a field
    // named `source` would be), so a message printed with its causes says it once.
    #[error("could not read texture file {}: {reason}", path.display())]
    Io {
        /// The file that was read.
        path: PathBuf,
        /// What the operating system said.
        reason: std::io::Error,
    },
    /// The file is not a regular file, or larger than its limit (see `docs/limits.md`).
    #[error(transparent)]
    Read(relief_fs::ReadError),
    /// The file is not an image the decoder understands (corrupt, truncated, unknown format).
    // The decoder's message is in the text and not chained as a `source` (a field named
    // `source` would be): `image` errors repeat their inner error in their own message, so a
    // chained report printed it three times.
    #[error("could not decode image {}: {reason}", path.display())]
    Decode {
        /// The file that was decoded.
        path: PathBuf,
        /// What the decoder said.
        reason: image::ImageError,
    },
    /// The image's texels would cost more memory in the pipeline (mips, float copies, bakes)
    /// than the budget for decoded images (`RELIEF_MAX_IMAGE_BYTES`, docs/limits.md).
    #[error(
        "image {} is {width}×{height}: about {needed} bytes once decoded, mipmapped and baked, above the {budget}-byte budget for one image (set RELIEF_MAX_IMAGE_BYTES to change it)",
        path.display()
    )]
    OverBudget {
        /// The file.
        path: PathBuf,
        /// Its size in texels.
        width: u32,
        /// See `width`.
        height: u32,
        /// What the pipeline would allocate for it, bytes.
        needed: u64,
        /// The budget in force, bytes.
        budget: u64,
    },
    /// The image decoded but cannot serve the slot it was given to.
    #[error("image {} cannot be used as a {slot:?} texture: {reason}", path.display())]
    Unsupported {
        /// The file (or `<in-memory>` for procedural images).
        path: PathBuf,
        /// The slot the image was meant for.
        slot: TextureSlot,
        /// What is wrong with it.
        reason: String,
    },
    /// A cone map file is not 16-bit single-channel (cone maps are written as 16-bit grey PNGs).
    #[error(
        "cone map {} must be a 16-bit greyscale image, but it is {found}",
        path.display()
    )]
    ConeMapFormat {
        /// The cone map file.
        path: PathBuf,
        /// What it is instead (the decoder's colour type).
        found: String,
    },
    /// A cone map's size differs from its height map's.
    #[error(
        "cone map {} is {}x{} texels but its height map is {}x{}",
        path.display(),
        found.0,
        found.1,
        expected.0,
        expected.1
    )]
    ConeMapSize {
        /// The cone map file.
        path: PathBuf,
        /// Its size.
        found: (u32, u32),
        /// The height map's size.
        expected: (u32, u32),
    },
    /// The material has no image for a slot that was requested without a default.
    #[error("the material has no {slot:?} texture")]
    MissingSlot {
        /// The slot that was requested.
        slot: TextureSlot,
    },
}
