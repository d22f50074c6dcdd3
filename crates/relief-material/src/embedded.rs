//! Images a mesh file carries inside itself (a glTF `data:` URI or a GLB buffer view), decoded
//! from memory under the same memory budget as image files, and normal maps scaled as glTF's
//! `normalTexture.scale` asks. `name` stands for the file in every message
//! (`scene.glb#image0`).

use std::io::Cursor;
use std::path::Path;

use image::DynamicImage;

use crate::texture::{TextureImage, check_budget, image_budget};
use crate::{HeightConvention, MaterialError, TextureSlot};

/// Decodes an encoded image (PNG, JPEG, …, guessed from the content) held in memory; the size
/// is read from the header and checked against [`image_budget`] before any pixel is decoded.
pub fn decode_image_bytes(name: &Path, bytes: &[u8]) -> Result<DynamicImage, MaterialError> {
    let decode_error = |reason| MaterialError::Decode {
        path: name.to_owned(),
        reason,
    };
    let reader = || {
        image::ImageReader::new(Cursor::new(bytes))
            .with_guessed_format()
            .map_err(|e| decode_error(image::ImageError::IoError(e)))
    };
    let (width, height) = reader()?.into_dimensions().map_err(decode_error)?;
    check_budget(name, width, height, image_budget())?;
    reader()?.decode().map_err(decode_error)
}

/// A tangent-space normal map with x and y multiplied by `scale` and each texel renormalised:
/// glTF's `normalize((sample * 2 - 1) * vec3(scale, scale, 1))`, done once on the CPU.
pub fn scale_normals(image: &DynamicImage, scale: f32) -> DynamicImage {
    let mut rgba = image.to_rgba32f();
    for texel in rgba.pixels_mut() {
        let n = glam::Vec3::new(
            (texel[0] * 2.0 - 1.0) * scale,
            (texel[1] * 2.0 - 1.0) * scale,
            texel[2] * 2.0 - 1.0,
        )
        .normalize_or(glam::Vec3::Z);
        texel[0] = n.x * 0.5 + 0.5;
        texel[1] = n.y * 0.5 + 0.5;
        texel[2] = n.z * 0.5 + 0.5;
    }
    DynamicImage::ImageRgba32F(rgba)
}

/// The texture of `slot` (albedo, normal or height) from a decoded image; a normal map is
/// first scaled by `normal_scale` (1 leaves it as it is).
pub fn texture_for_slot(
    slot: TextureSlot,
    image: &DynamicImage,
    normal_scale: f32,
    name: &Path,
) -> Result<TextureImage, MaterialError> {
    match slot {
        TextureSlot::Normal if normal_scale != 1.0 => {
            TextureImage::normal_from_image(&scale_normals(image, normal_scale))
        }
        TextureSlot::Normal => TextureImage::normal_from_image(image),
        TextureSlot::Height => Ok(TextureImage::height_from_image(
            image,
            HeightConvention::Height,
        )),
        TextureSlot::Albedo => Ok(TextureImage::albedo_from_image(image)),
        other => Err(MaterialError::Unsupported {
            path: name.to_owned(),
            slot: other,
            reason: "is derived from the height map, never read from a file".into(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png(image: &DynamicImage) -> Vec<u8> {
        let mut bytes = Vec::new();
        image
            .write_to(&mut Cursor::new(&mut bytes), image::ImageFormat::Png)
            .expect("encode");
        bytes
    }

    #[test]
    fn embedded_bytes_decode_and_garbage_names_the_image() {
        let red =
            DynamicImage::ImageRgb8(image::RgbImage::from_pixel(3, 2, image::Rgb([255, 0, 0])));
        let decoded = decode_image_bytes(Path::new("a.glb#image0"), &png(&red)).expect("decodes");
        assert_eq!((decoded.width(), decoded.height()), (3, 2));
        let error =
            decode_image_bytes(Path::new("a.glb#image1"), b"not an image").expect_err("garbage");
        assert!(error.to_string().contains("a.glb#image1"), "{error}");
    }

    #[test]
    fn a_normal_scale_tilts_the_normals_by_it() {
        // (0.6, 0, 0.8) scaled by 0.5 in x: (0.3, 0, 0.8) renormalised.
        let texel = [0.8f32, 0.5, 0.9, 1.0];
        let image =
            DynamicImage::ImageRgba32F(image::Rgba32FImage::from_pixel(1, 1, image::Rgba(texel)));
        let scaled = scale_normals(&image, 0.5).to_rgba32f();
        let expected = glam::Vec3::new(0.3, 0.0, 0.8).normalize();
        let got = scaled.get_pixel(0, 0);
        assert!((got[0] * 2.0 - 1.0 - expected.x).abs() < 1e-5, "{got:?}");
        assert!((got[2] * 2.0 - 1.0 - expected.z).abs() < 1e-5, "{got:?}");
    }
}
