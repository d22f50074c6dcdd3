//! Baking a tangent-space normal map from a height field.
//!
//! # Convention and sign
//!
//! The texture covers UV `[0, 1]²` with `u = x / width` (columns, to the right) and
//! `v = 1 − y / height` (rows go *down* the image, OBJ `v` goes *up*). The surface is
//! `z(u, v) = strength · h(u, v)`, and its (unnormalised) normal is
//! `(−∂z/∂u, −∂z/∂v, 1)`. With image-space differences that is
//!
//! ```text
//! ∂z/∂u = strength · width  · ∂h/∂x
//! ∂z/∂v = −strength · height · ∂h/∂y        (y = row index, increasing downwards)
//! n     = normalize(−strength·width·∂h/∂x,  +strength·height·∂h/∂y,  1)
//! ```
//!
//! so the normal leans *downhill*: a ramp rising to the right (+x) gives `n.x < 0`, and a ramp
//! rising towards the top of the image (+v, −y) gives `n.y < 0`. Green therefore encodes +v, the
//! OpenGL (+Y up) convention. The map stores `n · 0.5 + 0.5`.
//!
//! `∂h/∂x` and `∂h/∂y` are central differences; edges wrap for tileable maps, or use one-sided
//! differences when `wrap` is false.

use image::{Rgb, RgbImage};

use crate::HeightField;

/// Computes the unit tangent-space normal at every texel (see the [module docs](self) for the
/// formula and sign), row-major.
///
/// `strength` is the height of a full `0 → 1` step of `h`, measured in units of the texture's
/// extent in UV (1 = as tall as the texture is wide). It is the same quantity as the parallax
/// scale `s` when the texture covers the UV square once, so a normal map baked with
/// `strength = s` matches the relief that parallax mapping with scale `s` displaces; it does not
/// depend on the texture's resolution.
pub fn normals_from_height(height: &HeightField, strength: f32, wrap: bool) -> Vec<glam::Vec3> {
    let (w, h) = (i64::from(height.width), i64::from(height.height));
    let (kx, ky) = (
        strength * height.width as f32,
        strength * height.height as f32,
    );
    let mut normals = Vec::with_capacity((w * h) as usize);
    for y in 0..h {
        for x in 0..w {
            let (x0, x1) = if wrap {
                (x - 1, x + 1)
            } else {
                ((x - 1).max(0), (x + 1).min(w - 1))
            };
            let (y0, y1) = if wrap {
                (y - 1, y + 1)
            } else {
                ((y - 1).max(0), (y + 1).min(h - 1))
            };
            let dhdx = if x1 > x0 {
                (height.sample(x1, y, wrap) - height.sample(x0, y, wrap)) / (x1 - x0) as f32
            } else {
                0.0
            };
            let dhdy = if y1 > y0 {
                (height.sample(x, y1, wrap) - height.sample(x, y0, wrap)) / (y1 - y0) as f32
            } else {
                0.0
            };
            normals.push(glam::Vec3::new(-kx * dhdx, ky * dhdy, 1.0).normalize());
        }
    }
    normals
}

/// Bakes a tangent-space normal map (OpenGL convention, +Y up, linear, `n · 0.5 + 0.5`) from
/// `height` (white = high). See [`normals_from_height`] for `strength`; `wrap` treats the map as
/// tileable (the differences at one edge read the opposite edge).
pub fn normal_from_height(height: &HeightField, strength: f32, wrap: bool) -> RgbImage {
    let normals = normals_from_height(height, strength, wrap);
    let encode = |c: f32| ((c * 0.5 + 0.5).clamp(0.0, 1.0) * 255.0).round() as u8;
    RgbImage::from_fn(height.width, height.height, |x, y| {
        let n = normals[y as usize * height.width as usize + x as usize];
        Rgb([encode(n.x), encode(n.y), encode(n.z)])
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn decode(p: &Rgb<u8>) -> glam::Vec3 {
        glam::Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32) / 255.0 * 2.0 - 1.0
    }

    #[test]
    fn ramp_rising_to_the_right_tilts_the_normal_to_minus_x() {
        let ramp = HeightField::from_fn(16, 16, |x, _| x as f32 / 15.0);
        let map = normal_from_height(&ramp, 0.5, false);
        let n = decode(map.get_pixel(8, 8));
        assert!(n.x < -0.3, "{n}");
        assert!(n.y.abs() < 0.01 && n.z > 0.5, "{n}");
        // Edge texels use one-sided differences, so the slope is the same there.
        assert!((decode(map.get_pixel(0, 8)).x - n.x).abs() < 0.01);
    }

    #[test]
    fn ramp_rising_towards_the_top_of_the_image_tilts_the_normal_to_minus_y() {
        // Row 0 is the top of the image: height is largest there.
        let ramp = HeightField::from_fn(16, 16, |_, y| 1.0 - y as f32 / 15.0);
        let map = normal_from_height(&ramp, 0.5, false);
        let n = decode(map.get_pixel(8, 8));
        assert!(
            n.y < -0.3,
            "green below 0.5 for a surface rising towards +v: {n}"
        );
        assert!(n.x.abs() < 0.01, "{n}");
        assert!(map.get_pixel(8, 8)[1] < 128);
    }

    #[test]
    fn flat_field_gives_the_flat_normal_and_strength_scales_the_tilt() {
        let flat = HeightField::from_fn(8, 8, |_, _| 0.3);
        assert!(
            normal_from_height(&flat, 1.0, true)
                .pixels()
                .all(|p| *p == Rgb([128, 128, 255]))
        );
        let ramp = HeightField::from_fn(32, 4, |x, _| x as f32 / 31.0);
        let weak = normals_from_height(&ramp, 0.01, false)[40];
        let strong = normals_from_height(&ramp, 0.1, false)[40];
        // Slope = strength · width · dh/dx = strength · 32 / 31.
        assert!(
            (-weak.x / weak.z - 0.01 * 32.0 / 31.0).abs() < 1e-4,
            "{weak}"
        );
        assert!(strong.x < weak.x);
    }

    #[test]
    fn wrapping_reads_the_opposite_edge() {
        // A single bump at x = 0: with wrap, texel 15 sees it as its right neighbour.
        let bump = HeightField::from_fn(16, 4, |x, _| if x == 0 { 1.0 } else { 0.0 });
        let wrapped = normals_from_height(&bump, 0.1, true);
        let clamped = normals_from_height(&bump, 0.1, false);
        assert!(
            wrapped[15].x < -0.5,
            "rising to the right across the seam: {}",
            wrapped[15]
        );
        assert!((clamped[15].x).abs() < 1e-6);
    }
}
