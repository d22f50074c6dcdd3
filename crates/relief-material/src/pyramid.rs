//! The height pyramid of the exact tracer: per cell of the bilinear surface, the largest and the
//! smallest height it reaches, and the same over every 2ᵏ × 2ᵏ block of cells.
//!
//! The surface every method describes is bilinear between texel centres: texel `(i, j)` sits at
//! `((i + 0.5)/w, (j + 0.5)/h)` and the patch between the centres of `(i, j)`, `(i + 1, j)`,
//! `(i, j + 1)` and `(i + 1, j + 1)` (wrapping at the edges, as the sampler repeats) is *cell*
//! `(i, j)`. A bilinear patch takes its extremes at its corners, so level 0 holds the largest and
//! smallest of those four texels; level `k` holds the extremes of the 2×2 cells of level `k − 1`
//! below it. A ray that stays above a cell's largest height cannot meet the surface there, which
//! is what lets the tracer cross open ground in large steps and never skip a cell that could
//! hold its intersection.
//!
//! Level 0 is padded to the next power of two in each direction, so that cell `c` at level `k`
//! is simply `c >> k` and every level is the GPU's own mip size (`max(1, size >> k)`). Padding
//! cells are empty (largest `−EMPTY`, smallest `+EMPTY`): they never raise a block's maximum
//! nor lower its minimum. The renderer builds the same pyramid on the GPU
//! (`relief_render`'s pyramid pass); this CPU build is what tests and the stability reference
//! compare it with.

use crate::HeightField;
use crate::texture::{TexelFormat, TextureImage, mip_count, mip_size};

/// What an empty (padding) cell holds: the largest height `−EMPTY`, the smallest `+EMPTY` (a
/// power of two, exact in f16, far outside every height).
pub const EMPTY: f32 = 32768.0;

/// The padded size of level 0 for a `width × height` height map: the next power of two of each.
pub fn padded_size(width: u32, height: u32) -> (u32, u32) {
    (
        width.max(1).next_power_of_two(),
        height.max(1).next_power_of_two(),
    )
}

/// The pyramid as `[max, min]` pairs per cell, one `Vec` per level (row-major, the padded sizes).
pub fn build_levels(heights: &HeightField) -> Vec<Vec<[f32; 2]>> {
    let (w, h) = (heights.width.max(1), heights.height.max(1));
    let (pw, ph) = padded_size(w, h);
    let texel = |x: u32, y: u32| -> f32 {
        let index = (y % h) as usize * w as usize + (x % w) as usize;
        heights.data.get(index).copied().unwrap_or(0.0)
    };
    let mut level0 = vec![[-EMPTY, EMPTY]; (pw * ph) as usize];
    for y in 0..h {
        for x in 0..w {
            let corners = [
                texel(x, y),
                texel(x + 1, y),
                texel(x, y + 1),
                texel(x + 1, y + 1),
            ];
            let max = corners.iter().copied().fold(f32::MIN, f32::max);
            let min = corners.iter().copied().fold(f32::MAX, f32::min);
            level0[(y * pw + x) as usize] = [max, min];
        }
    }
    let mut levels = vec![level0];
    for level in 1..mip_count(pw, ph) {
        let (lw, lh) = mip_size(pw, ph, level);
        let (cw, ch) = mip_size(pw, ph, level - 1);
        let below = &levels[level as usize - 1];
        let mut next = vec![[-EMPTY, EMPTY]; (lw * lh) as usize];
        for y in 0..lh {
            for x in 0..lw {
                let mut cell = [-EMPTY, EMPTY];
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (1, 1)] {
                    let (cx, cy) = (2 * x + dx, 2 * y + dy);
                    if cx < cw && cy < ch {
                        let child = below[(cy * cw + cx) as usize];
                        cell = [cell[0].max(child[0]), cell[1].min(child[1])];
                    }
                }
                next[(y * lw + x) as usize] = cell;
            }
        }
        levels.push(next);
    }
    levels
}

/// The pyramid as an `Rgba16Float` texture with its full (padded) mip chain: red the largest
/// height, green the smallest. Exact for heights that are f16 values (as uploaded heights are).
pub fn build(heights: &HeightField) -> TextureImage {
    let (pw, ph) = padded_size(heights.width, heights.height);
    let mips = build_levels(heights)
        .into_iter()
        .map(|level| {
            level
                .iter()
                .flat_map(|&[max, min]| {
                    [max, min, 0.0, 0.0]
                        .into_iter()
                        .flat_map(|value| half::f16::from_f32(value).to_le_bytes())
                })
                .collect()
        })
        .collect();
    TextureImage {
        width: pw,
        height: ph,
        format: TexelFormat::Rgba16Float,
        mips,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_zero_holds_the_extremes_of_each_cells_four_corners_with_wrapping() {
        // 3 × 2, padded to 4 × 2.
        let field = HeightField::new(3, 2, vec![0.1, 0.5, 0.2, 0.9, 0.0, 0.3]);
        let levels = build_levels(&field);
        assert_eq!(levels.len(), 3, "4×2, 2×1, 1×1");
        let l0 = &levels[0];
        // Cell (0, 0): texels (0,0) (1,0) (0,1) (1,1) = 0.1 0.5 0.9 0.0.
        assert_eq!(l0[0], [0.9, 0.0]);
        // Cell (2, 0) wraps to column 0: 0.2 0.1 0.3 0.9.
        assert_eq!(l0[2], [0.9, 0.1]);
        // Cell (2, 1) wraps in both directions: 0.3 0.9 0.2 0.1.
        assert_eq!(l0[4 + 2], [0.9, 0.1]);
        // Padding column 3 is empty.
        assert_eq!(l0[3], [-EMPTY, EMPTY]);
        // The top holds the whole map's extremes, untouched by the padding.
        assert_eq!(levels[2][0], [0.9, 0.0]);
    }

    #[test]
    fn every_level_bounds_the_bilinear_surface_over_its_cells() {
        // A non-square, non-power-of-two field of scattered values.
        let data = (0..37 * 21u32)
            .map(|i| (i.wrapping_mul(2_654_435_761) >> 8) as f32 / 16_777_216.0)
            .collect();
        let field = HeightField::new(37, 21, data);
        let levels = build_levels(&field);
        let (pw, _) = padded_size(37, 21);
        // Sample the bilinear surface densely and check each sample lies within the bounds of
        // every level's cell containing it.
        for sy in 0..(21 * 4) {
            for sx in 0..(37 * 4) {
                let (qx, qy) = (f64::from(sx) / 4.0 + 0.125, f64::from(sy) / 4.0 + 0.125);
                let (cx, cy) = (qx.floor() as u32, qy.floor() as u32);
                let (fx, fy) = (qx - f64::from(cx), qy - f64::from(cy));
                let t = |x: u32, y: u32| f64::from(field.data[((y % 21) * 37 + x % 37) as usize]);
                let value = (t(cx, cy) * (1.0 - fx) + t(cx + 1, cy) * fx) * (1.0 - fy)
                    + (t(cx, cy + 1) * (1.0 - fx) + t(cx + 1, cy + 1) * fx) * fy;
                for (k, level) in levels.iter().enumerate() {
                    let lw = (pw >> k).max(1);
                    let [max, min] = level[((cy >> k) * lw + (cx >> k)) as usize];
                    assert!(
                        value <= f64::from(max) + 1e-6 && value >= f64::from(min) - 1e-6,
                        "level {k} cell ({}, {}): {value} outside [{min}, {max}]",
                        cx >> k,
                        cy >> k
                    );
                }
            }
        }
    }

    #[test]
    fn the_texture_is_rgba16_float_at_the_padded_size_with_the_gpus_mip_count() {
        let image = build(&HeightField::new(348, 5, vec![0.5; 348 * 5]));
        assert_eq!((image.width, image.height), (512, 8));
        assert_eq!(image.format, TexelFormat::Rgba16Float);
        assert_eq!(image.mip_level_count(), 10);
        assert_eq!(image.mips[9].len(), 8);
        assert_eq!(image.mips[0].len(), 512 * 8 * 8);
    }
}
