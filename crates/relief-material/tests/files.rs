//! Loading texture files: precision, conventions, error messages and the shared Bevy test images.
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageBuffer, Luma};
use relief_material::{
    HeightConvention, MaterialError, TexelFormat, TextureSlot, load_albedo, load_height_map,
    load_normal_map,
};

const BEVY: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../../shared/testdata/bevy/assets/textures/parallax_example"
);

/// The shared test images, or `None` (after saying what is missing) when they are absent outside CI.
fn bevy_textures() -> Option<PathBuf> {
    let dir = PathBuf::from(BEVY);
    let missing: Vec<_> = ["cube_color.png", "cube_normal.png", "cube_depth.png"]
        .into_iter()
        .filter(|name| !dir.join(name).is_file())
        .collect();
    if missing.is_empty() {
        return Some(dir);
    }
    let message = format!(
        "shared test images missing from {}: {}",
        dir.display(),
        missing.join(", ")
    );
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("{message} (CI=true: the shared test data must be provisioned)");
    }
    eprintln!("skipping: {message}");
    None
}

fn save_luma16(path: &Path, width: u32, height: u32, f: impl Fn(u32, u32) -> u16) {
    let image: ImageBuffer<Luma<u16>, Vec<u16>> =
        ImageBuffer::from_fn(width, height, |x, y| Luma([f(x, y)]));
    DynamicImage::ImageLuma16(image).save(path).unwrap();
}

#[test]
fn a_16_bit_height_png_keeps_more_than_256_levels() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ramp16.png");
    // A smooth ramp over 4096 texels: 8 bits would leave 256 levels.
    save_luma16(&path, 4096, 1, |x, _| (x * 16) as u16);
    let texture = load_height_map(&path, HeightConvention::Height).unwrap();
    assert_eq!(texture.format, TexelFormat::R16Float);
    let field = texture.height_field(0).unwrap();
    let mut levels: Vec<u32> = field.data.iter().map(|v| v.to_bits()).collect();
    levels.sort_unstable();
    levels.dedup();
    assert!(
        levels.len() > 256,
        "only {} distinct levels survived",
        levels.len()
    );
    assert!((field.data[4095] - 65520.0 / 65535.0).abs() < 1e-3);
}

#[test]
fn an_8_bit_height_png_loads_and_a_depth_map_inverts() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ramp8.png");
    let image: ImageBuffer<Luma<u8>, Vec<u8>> =
        ImageBuffer::from_fn(256, 2, |x, _| Luma([x as u8]));
    image.save(&path).unwrap();
    let height = load_height_map(&path, HeightConvention::Height)
        .unwrap()
        .height_field(0)
        .unwrap();
    let depth = load_height_map(&path, HeightConvention::Depth)
        .unwrap()
        .height_field(0)
        .unwrap();
    assert_eq!((height.width, height.height), (256, 2));
    assert_eq!(height.data[0], 0.0);
    assert_eq!(height.data[255], 1.0);
    assert_eq!(depth.data[0], 1.0);
    assert_eq!(depth.data[255], 0.0);
    for (h, d) in height.data.iter().zip(&depth.data) {
        assert!((h + d - 1.0).abs() < 1e-3, "depth = 1 - height: {h} {d}");
    }
}

#[test]
fn a_missing_file_is_named() {
    let path = Path::new("/nonexistent/relief/rock_normal.png");
    let err = load_normal_map(path).unwrap_err();
    assert!(matches!(err, MaterialError::NotFound { .. }), "{err:?}");
    assert!(
        err.to_string()
            .contains("/nonexistent/relief/rock_normal.png"),
        "{err}"
    );
}

#[test]
fn a_corrupt_file_is_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.png");
    // A PNG signature followed by garbage.
    std::fs::write(&path, b"\x89PNG\r\n\x1a\n this is not a png at all").unwrap();
    let err = load_albedo(&path).unwrap_err();
    assert!(matches!(err, MaterialError::Decode { .. }), "{err:?}");
    assert!(err.to_string().contains("broken.png"), "{err}");
    // Not an image at all.
    let text = dir.path().join("notes.png");
    std::fs::write(&text, "hello").unwrap();
    let err = load_albedo(&text).unwrap_err();
    assert!(err.to_string().contains("notes.png"), "{err}");
}

#[test]
fn a_greyscale_file_is_refused_as_a_normal_map() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("height_as_normal.png");
    save_luma16(&path, 8, 8, |x, y| ((x + y) * 1000) as u16);
    let err = load_normal_map(&path).unwrap_err();
    assert!(
        matches!(
            err,
            MaterialError::Unsupported {
                slot: TextureSlot::Normal,
                ..
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("height_as_normal.png"), "{err}");
}

#[test]
fn bevy_parallax_textures_load_with_the_right_formats() {
    let Some(dir) = bevy_textures() else { return };

    let depth = load_height_map(dir.join("cube_depth.png"), HeightConvention::Depth).unwrap();
    assert_eq!(
        (depth.width, depth.height, depth.format),
        (348, 348, TexelFormat::R16Float)
    );
    let sizes: Vec<u32> = (0..depth.mip_level_count())
        .map(|l| depth.level_size(l).0)
        .collect();
    assert_eq!(sizes, [348, 174, 87, 43, 21, 10, 5, 2, 1]);
    // Loaded as height, the depth map inverts: the two conventions sum to one everywhere.
    let as_depth = load_height_map(dir.join("cube_depth.png"), HeightConvention::Height).unwrap();
    let (h, d) = (
        depth.height_field(0).unwrap(),
        as_depth.height_field(0).unwrap(),
    );
    assert!(
        h.data
            .iter()
            .zip(&d.data)
            .all(|(a, b)| (a + b - 1.0).abs() < 1e-3)
    );
    let (lo, hi) = h.range();
    assert!(hi > lo, "the depth map is not constant");

    let normal = load_normal_map(dir.join("cube_normal.png")).unwrap();
    assert_eq!(
        (normal.width, normal.height, normal.format),
        (348, 348, TexelFormat::Rgba8Unorm)
    );
    assert_eq!(normal.mip_level_count(), 9);
    // A tangent-space map: blue dominates on average.
    let mean_blue = normal.mips[0]
        .chunks_exact(4)
        .map(|t| f64::from(t[2]))
        .sum::<f64>()
        / (348.0 * 348.0);
    assert!(mean_blue > 200.0, "mean blue {mean_blue}");

    let color = load_albedo(dir.join("cube_color.png")).unwrap();
    assert_eq!(
        (color.width, color.height, color.format),
        (640, 640, TexelFormat::Rgba8UnormSrgb)
    );
    assert_eq!(color.mip_level_count(), 10);
}

#[test]
fn baking_bevys_depth_map_agrees_in_sign_with_bevys_normal_map() {
    let Some(dir) = bevy_textures() else { return };
    let depth = relief_material::decode_image(dir.join("cube_depth.png")).unwrap();
    let height = relief_material::HeightField::from_image(&depth, HeightConvention::Depth);
    let baked = relief_material::bake::normals_from_height(&height, 0.1, false);
    let reference = relief_material::decode_image(dir.join("cube_normal.png"))
        .unwrap()
        .to_rgb8();
    // Correlate the tilts (x and y separately) where the reference is tilted.
    let (mut xx, mut yy, mut counted) = (0.0f64, 0.0f64, 0);
    for (n, p) in baked.iter().zip(reference.pixels()) {
        let r = [p[0], p[1]].map(|c| f64::from(c) / 255.0 * 2.0 - 1.0);
        if r[0].abs() > 0.2 || r[1].abs() > 0.2 {
            xx += f64::from(n.x) * r[0];
            yy += f64::from(n.y) * r[1];
            counted += 1;
        }
    }
    assert!(counted > 1000, "the reference has tilted texels");
    assert!(
        xx > 0.0 && yy > 0.0,
        "x agreement {xx}, y agreement {yy}: a flipped channel"
    );
}
