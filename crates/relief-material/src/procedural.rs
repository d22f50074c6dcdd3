//! Procedural, tileable rock: a cobblestone height field and a matching albedo.
//!
//! Everything is built from three small tileable noises over the UV square, written here rather
//! than pulled in: gradient (Perlin-style) noise summed into fbm, its zero contours for cracks, and
//! cellular (Worley) noise whose `F2 − F1` gives the crevices between stones. Each noise is
//! periodic in whole lattice cells per tile, so the results wrap seamlessly.

use image::{Rgb, RgbImage};

use crate::HeightField;
use crate::texture::{linear_to_srgb, srgb_to_linear};

fn hash(mut x: u32) -> u32 {
    x ^= x >> 16;
    x = x.wrapping_mul(0x7feb_352d);
    x ^= x >> 15;
    x = x.wrapping_mul(0x846c_a68b);
    x ^= x >> 16;
    x
}

fn hash2(x: u32, y: u32, seed: u32) -> u32 {
    hash(x ^ hash(y.wrapping_add(0x9e37_79b9) ^ hash(seed)))
}

fn unit(h: u32) -> f32 {
    (h >> 8) as f32 / (1u32 << 24) as f32
}

fn wrap(i: i64, period: u32) -> u32 {
    i.rem_euclid(i64::from(period)) as u32
}

fn fade(t: f32) -> f32 {
    t * t * t * (t * (t * 6.0 - 15.0) + 10.0)
}

fn smoothstep(e0: f32, e1: f32, x: f32) -> f32 {
    let t = ((x - e0) / (e1 - e0)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Gradient noise at lattice coordinates `(x, y)`, periodic with `period` cells; roughly `-1..1`.
fn gradient_noise(x: f32, y: f32, period: u32, seed: u32) -> f32 {
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (ix, iy) = (x0 as i64, y0 as i64);
    let corner = |dx: i64, dy: i64| {
        let angle =
            unit(hash2(wrap(ix + dx, period), wrap(iy + dy, period), seed)) * std::f32::consts::TAU;
        let (px, py) = (fx - dx as f32, fy - dy as f32);
        angle.cos() * px + angle.sin() * py
    };
    let (u, v) = (fade(fx), fade(fy));
    let top = corner(0, 0) + u * (corner(1, 0) - corner(0, 0));
    let bottom = corner(0, 1) + u * (corner(1, 1) - corner(0, 1));
    (top + v * (bottom - top)) * std::f32::consts::SQRT_2
}

/// Fractal sum of `octaves` gradient noises over UV, starting at `period` cells per tile and
/// doubling; roughly `-1..1`.
fn fbm(u: f32, v: f32, period: u32, octaves: u32, seed: u32) -> f32 {
    let (mut sum, mut amplitude, mut norm, mut p) = (0.0, 1.0, 0.0, period);
    for octave in 0..octaves {
        sum += amplitude
            * gradient_noise(
                u * p as f32,
                v * p as f32,
                p,
                seed.wrapping_add(octave * 7919),
            );
        norm += amplitude;
        amplitude *= 0.5;
        p *= 2;
    }
    sum / norm
}

/// Cellular noise with `cells × cells` jittered feature points per tile: the distances (in cell
/// units) to the nearest and second-nearest points, and the id of the nearest cell.
fn worley(u: f32, v: f32, cells: u32, seed: u32) -> (f32, f32, u32) {
    let (x, y) = (u * cells as f32, v * cells as f32);
    let (ix, iy) = (x.floor() as i64, y.floor() as i64);
    let (mut f1, mut f2, mut id) = (f32::MAX, f32::MAX, 0);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (cx, cy) = (ix + dx, iy + dy);
            let h = hash2(wrap(cx, cells), wrap(cy, cells), seed);
            let px = cx as f32 + 0.1 + 0.8 * unit(h);
            let py = cy as f32 + 0.1 + 0.8 * unit(hash(h));
            let d = ((px - x).powi(2) + (py - y).powi(2)).sqrt();
            if d < f1 {
                (f2, f1, id) = (f1, d, h);
            } else if d < f2 {
                f2 = d;
            }
        }
    }
    (f1, f2, id)
}

/// A tileable `size × size` rock height field: rounded cobbles of varying height separated by
/// crevices, with a rough, cracked surface. Values span exactly `0..=1` (white = high).
pub fn rock_height(size: u32, seed: u32) -> HeightField {
    let size = size.max(1);
    let mut field = HeightField::from_fn(size, size, |x, y| {
        let (u, v) = (
            (x as f32 + 0.5) / size as f32,
            (y as f32 + 0.5) / size as f32,
        );
        // Warp the cells so the stones are irregular rather than convex polygons.
        let wu = u + 0.035 * fbm(u, v, 4, 3, seed ^ 0x51);
        let wv = v + 0.035 * fbm(u, v, 4, 3, seed ^ 0xa7);
        let (f1, f2, id) = worley(wu, wv, 7, seed);
        let edge = f2 - f1;
        // 0 in the crevice, 1 on the stone; the rounded shoulder makes cobbles, not plateaus.
        let stone = smoothstep(0.0, 0.32, edge);
        let shoulder = 1.0 - (1.0 - stone).powi(3);
        let dome = shoulder * (0.72 + 0.28 * unit(hash(id))) * (1.0 - 0.45 * f1 * f1);
        let rough = fbm(u, v, 8, 6, seed ^ 0x3c3);
        // Long cracks along the zero contours of one noise, only where a mask allows them.
        let crack_line = smoothstep(
            0.975,
            0.998,
            1.0 - gradient_noise(u * 6.0, v * 6.0, 6, seed ^ 0x9f1).abs(),
        );
        let crack_mask = smoothstep(0.1, 0.4, fbm(u, v, 3, 2, seed ^ 0x5e5));
        let cracks = crack_line * crack_mask;
        let grit = fbm(u, v, 128, 2, seed ^ 0x77);
        dome + stone * (0.10 * rough - 0.10 * cracks) + 0.015 * grit + 0.03 * rough
    });
    field.normalize();
    field
}

/// A tileable field of thin pillars: square pillars 2–4 texels wide, of random heights, on a
/// regular lattice of `cells × cells` over a floor at 0 — vertical walls at every pillar's side,
/// the discontinuities that make marching methods step over thin features. White = high.
pub fn pillars(size: u32, cells: u32, seed: u32) -> HeightField {
    let size = size.max(1);
    let cells = cells.clamp(1, size);
    let pitch = size as f32 / cells as f32;
    HeightField::from_fn(size, size, |x, y| {
        let (cx, cy) = (
            (x as f32 / pitch).floor() as u32,
            (y as f32 / pitch).floor() as u32,
        );
        let id = cx.wrapping_mul(73_856_093) ^ cy.wrapping_mul(19_349_663) ^ seed;
        // Each pillar's width (2–4 texels) and height (0.3–1) from its cell's hash.
        let width = 2.0 + 2.0 * unit(hash(id ^ 0x1f));
        let height = 0.3 + 0.7 * unit(hash(id ^ 0x2e));
        let (lx, ly) = (
            x as f32 - cx as f32 * pitch - pitch * 0.5,
            y as f32 - cy as f32 * pitch - pitch * 0.5,
        );
        if lx.abs() < width * 0.5 && ly.abs() < width * 0.5 {
            height
        } else {
            0.0
        }
    })
}

/// A smooth, tileable sine field: `h = ½ + ¼·(sin 2πku + sin 2πkv)` with `k` periods across the
/// tile, in `[0, 1]`; no discontinuity anywhere, the easy case every method should get right.
pub fn sine_field(size: u32, periods: u32) -> HeightField {
    let size = size.max(1);
    let k = periods.max(1) as f32 * std::f32::consts::TAU;
    HeightField::from_fn(size, size, |x, y| {
        let (u, v) = (
            (x as f32 + 0.5) / size as f32,
            (y as f32 + 0.5) / size as f32,
        );
        0.5 + 0.25 * ((k * u).sin() + (k * v).sin())
    })
}

/// Separable box blur with wrapping edges, `radius` texels each way.
fn blur(field: &HeightField, radius: i64) -> HeightField {
    let (w, h) = (field.width, field.height);
    let span = (2 * radius + 1) as f32;
    let pass = |src: &HeightField, horizontal: bool| {
        HeightField::from_fn(w, h, |x, y| {
            (-radius..=radius)
                .map(|d| {
                    let (sx, sy) = if horizontal {
                        (i64::from(x) + d, i64::from(y))
                    } else {
                        (i64::from(x), i64::from(y) + d)
                    };
                    src.sample(sx, sy, true)
                })
                .sum::<f32>()
                / span
        })
    };
    pass(&pass(field, true), false)
}

/// An sRGB albedo for `height` (any height field, typically [`rock_height`]'s): greys and browns
/// varying slowly across the tile, speckled, darker in crevices and cavities and slightly paler
/// on exposed tops. Tileable when `height` is.
pub fn rock_albedo(height: &HeightField, seed: u32) -> RgbImage {
    let (w, h) = (height.width.max(1), height.height.max(1));
    let radius = i64::from(w.max(h) / 96).max(1);
    let blurred = blur(height, radius);
    let lin = |r: u8, g: u8, b: u8| [r, g, b].map(|c| srgb_to_linear(f32::from(c) / 255.0));
    let grey = lin(138, 134, 127);
    let brown = lin(132, 106, 82);
    let dark = lin(84, 78, 72);
    RgbImage::from_fn(w, h, |x, y| {
        let (u, v) = ((x as f32 + 0.5) / w as f32, (y as f32 + 0.5) / h as f32);
        let hv = height.get(x, y);
        let tint = smoothstep(-0.4, 0.5, fbm(u, v, 3, 4, seed ^ 0x1234));
        let mottling = smoothstep(-0.3, 0.6, fbm(u, v, 12, 3, seed ^ 0x4321));
        let speckle = fbm(u, v, 128, 2, seed ^ 0xabcd);
        let grain = fbm(u, v, 24, 3, seed ^ 0xbeef);
        let cavity = ((blurred.get(x, y) - hv) * 8.0).clamp(0.0, 1.0);
        let light = (0.22 + 0.78 * smoothstep(0.02, 0.45, hv))
            * (1.0 - 0.55 * cavity)
            * (1.0 + 0.15 * speckle + 0.12 * grain)
            + 0.08 * smoothstep(0.75, 1.0, hv);
        let colour: [f32; 3] = std::array::from_fn(|c| {
            let base = grey[c] + tint * (brown[c] - grey[c]);
            let base = base + mottling * 0.35 * (dark[c] - base);
            linear_to_srgb(base * light)
        });
        Rgb(colour.map(|c| (c * 255.0).round() as u8))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn noises_tile() {
        for &(u, v) in &[(0.0f32, 0.3f32), (0.37, 0.0)] {
            let a = fbm(u, v, 4, 4, 9);
            let b = fbm(u + 1.0, v + 1.0, 4, 4, 9);
            assert!((a - b).abs() < 1e-4, "fbm wraps");
            let (f1, f2, _) = worley(u, v, 7, 3);
            let (g1, g2, _) = worley(u + 1.0, v, 7, 3);
            assert!(
                (f1 - g1).abs() < 1e-4 && (f2 - g2).abs() < 1e-4,
                "worley wraps"
            );
        }
    }

    #[test]
    fn rock_height_spans_the_full_range_and_tiles() {
        let field = rock_height(64, 1);
        assert_eq!((field.width, field.height), (64, 64));
        let (lo, hi) = field.range();
        assert_eq!((lo, hi), (0.0, 1.0));
        // Opposite edges differ no more than neighbouring rows inside do.
        let seam: f32 = (0..64)
            .map(|x| (field.get(x, 0) - field.get(x, 63)).abs())
            .sum::<f32>()
            / 64.0;
        let inner: f32 = (0..64)
            .map(|x| (field.get(x, 31) - field.get(x, 32)).abs())
            .sum::<f32>()
            / 64.0;
        assert!(seam < 3.0 * inner + 0.02, "seam {seam} vs inner {inner}");
        // Different seeds give different rock; the same seed gives the same.
        assert_ne!(rock_height(32, 1), rock_height(32, 2));
        assert_eq!(rock_height(32, 5), rock_height(32, 5));
    }

    #[test]
    fn rock_albedo_is_darker_in_crevices() {
        let height = rock_height(64, 3);
        let albedo = rock_albedo(&height, 3);
        let mut low = (0.0, 0);
        let mut high = (0.0, 0);
        for (x, y, p) in albedo.enumerate_pixels() {
            let bucket = if height.get(x, y) < 0.2 {
                &mut low
            } else if height.get(x, y) > 0.6 {
                &mut high
            } else {
                continue;
            };
            bucket.0 += f32::from(p[0]) + f32::from(p[1]) + f32::from(p[2]);
            bucket.1 += 1;
        }
        assert!(low.1 > 0 && high.1 > 0);
        assert!(low.0 / (low.1 as f32) < 0.7 * high.0 / (high.1 as f32));
    }
}

#[cfg(test)]
mod stress_map_tests {
    use super::*;

    #[test]
    fn pillars_have_walls_and_a_floor_and_the_sine_field_is_smooth() {
        let field = pillars(128, 16, 3);
        let (lo, hi) = field.range();
        assert_eq!(lo, 0.0);
        assert!(hi > 0.3 && hi <= 1.0);
        let jumps = (1..128)
            .filter(|&x| (field.get(x, 4) - field.get(x - 1, 4)).abs() > 0.25)
            .count();
        assert!(jumps >= 8, "pillar walls along a row: {jumps}");
        let sine = sine_field(128, 4);
        let steepest = (1..128)
            .map(|x| (sine.get(x, 9) - sine.get(x - 1, 9)).abs())
            .fold(0.0f32, f32::max);
        // ¼·2πk/128 per texel at most: smooth.
        assert!(steepest < 0.06, "{steepest}");
        let (lo, hi) = sine.range();
        assert!(lo >= 0.0 && hi <= 1.0);
    }
}
