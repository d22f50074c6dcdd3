//! Relaxed cone maps for cone-step mapping (Policarpo & Oliveira, GPU Gems 3 ch. 18): per texel,
//! the widest upward cone standing on the surface there that holds no point where a descending
//! ray could leave the solid, so a ray can step to the cone's side in one go.
//!
//! # The definition (what the cone shaders rely on)
//!
//! Distances are in texels, heights `h` in `[0, 1]` (1 = high); NaN heights count as 0 and
//! heights outside `[0, 1]` are clamped. A map is W × H. The surface `S` is what the sampler
//! reads from mip 0: bilinear between texel centres, with repeat addressing when the map is
//! tileable (`wrap`, the default: the field is periodic, as the renderer's sampler repeats) and
//! clamped to the edge when it is not. A **cell** is the square between four neighbouring texel
//! centres; `S` is bilinear on it and never higher than its highest corner `H_C`. The march
//! fetches the cone of the texel `p` containing the ray's UV (`textureLoad`), and measures its
//! clearance from `S` there, so its apex `x0` can be any point of `p`'s square (centre ± 0.5
//! texel), at height `S(x0)`. For an apex texel `p`:
//!
//! - `L_p` is the lowest point of `S` over `p`'s square (the minimum over its centre, 4 edge
//!   midpoints and 4 corners, since `S` is bilinear on each quarter). Every apex in `p` is at
//!   least this high.
//! - **Far field.** Every cell other than the 4 that hold `p`'s square (with wrap: every
//!   periodic image `+ (kW, lH)` of every cell, those 4 included once shifted) *counts* when
//!   `H_C > L_p` and `S` can fall away over it for a ray from `p`'s square: along x, a ray can
//!   move +x when the cell reaches right of the square's left edge (and −x when it reaches left of
//!   its right edge), and `S` decreases along +x somewhere in the cell when one of its two
//!   x-edges descends in +x; likewise along y; the cell counts when, on some axis, a possible
//!   direction has a descending edge. Its constraint is `k(p, C) = D(p, C) / (H_C − L_p)`, `D` the
//!   exact distance between `p`'s square and the cell. Without wrap, the cells are those of the
//!   clamped surface over the map (its half-texel border included).
//! - **Near field.** Over the 4 cells around `p` (its 3 × 3 texels), `G` bounds the slope of `S`
//!   (the hypotenuse of the largest |x difference| and the largest |y difference| between
//!   neighbouring texels) and `Δ` bounds how much a directional slope varies (the hypotenuse of
//!   the ranges of the x and of the y differences): `k_near(p) = 1 / min(G, Δ)`, infinite when
//!   the 3 × 3 texels are level.
//! - `c_texels(p) = min(C_MAX · max(W, H), k_near(p), min over counted cells of k(p, C))`, with
//!   [`C_MAX`] = 1.
//! - The stored ratio is in UV units per unit height: `c(p) = c_texels(p) / max(W, H)`, in
//!   `[0, C_MAX]` (for non-square maps a circle of `r` texels is an ellipse in UV; its inscribed
//!   circle has radius `r / max(W, H)`).
//! - Search radius: every far constraint is at least `D / (1 − L_p)`, so cells farther than
//!   `C_MAX · max(W, H) · (1 − L_p)` cannot win, and with wrap an image shifted by `k` periods
//!   is at least `(|k| − 1)·W − 0.5` texels away: `⌊(R + 0.5) / W⌋ + 1` periods each way are
//!   searched (2 for a square map and a low apex).
//!
//! Why this is enough: a ray that leaves the solid at `y` does so where `S` falls along the
//! ray's direction at least as fast as the ray descends, at a height above its apex. If `y` is in
//! a far cell, `|y − x0| ≥ D` and `S(y) − S(x0) ≤ H_C − L_p`, and the cell passes the fall test.
//! If `y` is in the near field, so is the segment from `x0` (the 4 cells form a convex square
//! around `p`'s); along it `S` rose from `x0` to `y` at a rate of at most `G`, and, as the slope
//! along the ray is negative at `y` and varies by at most `Δ`, at most `Δ`. Either way
//! `|y − x0| ≥ c_texels · (S(y) − S(x0))`: every exit point lies outside (at worst on) the cone.
//! A cone step ends on the cone's side, so it never crosses an exit: the ray may enter the solid
//! within a step but never enters and leaves again, and once the march lands below the surface
//! the first intersection lies within its last step. Excluding only exit points, where
//! conservative cones exclude every surface point, is what makes the cones *relaxed*. The
//! guarantee is for the exact bilinear surface of the baked heights; GPU filtering (`R16Float`
//! heights, fixed-point filter weights) differs from it by a small fraction of a texel. Without
//! wrap it holds while the ray is over the map.
//!
//! Why not texel centres alone, as in GPU Gems: the first version of this definition counted a
//! texel `q ≠ p` when `h_q > h_p` and some 8-neighbour beyond it was lower, with
//! `k = max(|q − p| − 0.5, 0) / (h_q − h_p)`. The CPU march in this module's tests (exactly the
//! shader's) found it stepping through the surface: on an 8-texel checkerboard from apexes in a
//! white texel whose bilinear surface is lower than its centre (so `L_p`, not `h_p`), on a 1-texel
//! checkerboard over the apex texel's own peak, and on the rock over bumps between texel
//! centres (hence the near field and the cells).
//!
//! The map does not depend on the relief depth `s`: in `(u, v, h)` space a cone of ratio `c` is,
//! at depth `s`, a cone of ratio `c / s` (half-angle `atan(c / s)`).
//!
//! # Baking, encoding, caching
//!
//! [`bake`] is exact and fast (a max-mip pyramid searched nearest-first, apexes in parallel);
//! [`bake_brute_force`] is the O(texels²) reference it is tested against bit for bit (both
//! compute constraints in f64 and round the ratio down to f32). Files are 16-bit greyscale PNGs
//! holding `floor(sqrt(c / C_MAX) · 65535)` (the square root spends precision on narrow cones,
//! as GPU Gems 3 does; rounding down means decoding never widens a cone). [`cone_map_for`]
//! caches a height map's cone map next to it, named by the hash of its heights.

use std::io::Write as _;
use std::path::{Path, PathBuf};

use image::{DynamicImage, ImageBuffer, Luma};
use rayon::prelude::*;

use crate::texture::decode_image;
use crate::{HeightConvention, HeightField, MaterialError};

/// The widest cone stored; it is part of the cone slot's texel format, so it lives with the
/// other formats in [`crate::texture`].
pub use crate::texture::C_MAX;

/// Bumped whenever the definition or the encoding changes, so cached files of an older
/// definition are never mistaken for current ones (it is part of the cache file's hash).
/// 1: texel-centre constraints (unsafe, see the module documentation); 2: cells and near field.
const FORMAT_VERSION: u32 = 2;

/// A relaxed cone map: one cone ratio per texel of its height map.
#[derive(Clone, Debug, PartialEq)]
pub struct ConeMap {
    /// Width in texels (the height map's).
    pub width: u32,
    /// Height in texels (the height map's).
    pub height: u32,
    /// Whether the map was baked as tileable (periodic). Image files do not record it.
    pub wrap: bool,
    /// `width * height` ratios, row-major from the top-left texel, in UV units per unit height,
    /// each in `0..=C_MAX`.
    pub ratio: Vec<f32>,
}

/// Summary statistics of a cone map's ratios (UV units per unit height).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeStats {
    /// The narrowest cone.
    pub min: f32,
    /// The widest cone.
    pub max: f32,
    /// The mean ratio.
    pub mean: f32,
    /// The median ratio (the lower middle value for an even count).
    pub median: f32,
}

/// Where [`cone_map_for`] got its map from.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConeSource {
    /// A valid cached file, loaded.
    Cached(PathBuf),
    /// Baked now and written to this cache file.
    Baked(PathBuf),
    /// Baked now; no cache folder could be written (the reason says why for each).
    BakedNotCached(String),
}

impl ConeMap {
    /// The ratio at texel `(x, y)`.
    ///
    /// # Panics
    /// If the texel is outside the map.
    pub fn get(&self, x: u32, y: u32) -> f32 {
        assert!(
            x < self.width && y < self.height,
            "texel ({x}, {y}) outside the cone map"
        );
        self.ratio[y as usize * self.width as usize + x as usize]
    }

    /// The same map marked as baked with or without wrap (files do not record it).
    pub fn with_wrap(mut self, wrap: bool) -> Self {
        self.wrap = wrap;
        self
    }

    /// Minimum, maximum, mean and median ratio; all zero for an empty map.
    pub fn stats(&self) -> ConeStats {
        if self.ratio.is_empty() {
            return ConeStats {
                min: 0.0,
                max: 0.0,
                mean: 0.0,
                median: 0.0,
            };
        }
        let mut sorted = self.ratio.clone();
        sorted.sort_unstable_by(f32::total_cmp);
        let mean = sorted.iter().map(|&c| f64::from(c)).sum::<f64>() / sorted.len() as f64;
        ConeStats {
            min: sorted[0],
            max: sorted[sorted.len() - 1],
            mean: mean as f32,
            median: sorted[(sorted.len() - 1) / 2],
        }
    }

    /// Encodes the map as 16-bit greyscale: `floor(sqrt(c / C_MAX) · 65535)`. The square root
    /// spends the precision on narrow cones, where a step's length is most sensitive to it; the
    /// floor means decoding never gives a wider cone than the one baked.
    pub fn to_luma16(&self) -> ImageBuffer<Luma<u16>, Vec<u16>> {
        let raw = self.ratio.iter().map(|&c| encode(c)).collect();
        // The buffer has exactly width * height samples, so this cannot fail.
        ImageBuffer::from_raw(self.width, self.height, raw)
            .unwrap_or_else(|| ImageBuffer::new(self.width, self.height))
    }

    /// The map as it reads back from its 16-bit encoding (every ratio rounded down to a code).
    pub fn quantized(&self) -> Self {
        Self {
            ratio: self.ratio.iter().map(|&c| decode(encode(c))).collect(),
            ..self.clone()
        }
    }

    /// Reads a cone map from a decoded image, which must be 16-bit single-channel; `path` names it
    /// in errors. The map is marked as tileable (files do not record wrap; see
    /// [`with_wrap`](Self::with_wrap)).
    pub fn decode(image: &DynamicImage, path: &Path) -> Result<Self, MaterialError> {
        let DynamicImage::ImageLuma16(luma) = image else {
            return Err(MaterialError::ConeMapFormat {
                path: path.to_owned(),
                found: format!("{:?}", image.color()),
            });
        };
        Ok(Self {
            width: luma.width(),
            height: luma.height(),
            wrap: true,
            ratio: luma.as_raw().iter().map(|&s| decode(s)).collect(),
        })
    }

    /// Loads a cone map file and checks that it is `expected_size` (its height map's size).
    pub fn load(path: impl AsRef<Path>, expected_size: (u32, u32)) -> Result<Self, MaterialError> {
        let path = path.as_ref();
        let map = Self::decode(&decode_image(path)?, path)?;
        if (map.width, map.height) != expected_size {
            return Err(MaterialError::ConeMapSize {
                path: path.to_owned(),
                found: (map.width, map.height),
                expected: expected_size,
            });
        }
        Ok(map)
    }
}

/// The 16-bit code of ratio `c`: the largest code that does not decode to more than `c`.
fn encode(c: f32) -> u16 {
    let c = if c.is_nan() { 0.0 } else { c.clamp(0.0, C_MAX) };
    let code = ((f64::from(c) / f64::from(C_MAX)).sqrt() * 65535.0).floor();
    let mut code = code.clamp(0.0, 65535.0) as u16;
    // Rounding in the square root can land a code off either way: settle on the largest code
    // that decodes to at most `c`, so decoding never widens and re-encoding a decoded map is exact.
    while code > 0 && decode(code) > c {
        code -= 1;
    }
    while code < u16::MAX && decode(code + 1) <= c {
        code += 1;
    }
    code
}

/// The ratio of a 16-bit code: `(s / 65535)² · C_MAX`.
fn decode(code: u16) -> f32 {
    let s = f64::from(code) / 65535.0;
    round_down(s * s * f64::from(C_MAX))
}

/// `v` as the largest `f32` not above it, so converting a bound never loosens it.
fn round_down(v: f64) -> f32 {
    let f = v as f32;
    if f64::from(f) > v { f.next_down() } else { f }
}

/// Cell flags: the bilinear surface over the cell decreases somewhere when moving along +x, −x,
/// +y or −y.
const FALLS_POS_X: u8 = 1;
const FALLS_NEG_X: u8 = 2;
const FALLS_POS_Y: u8 = 4;
const FALLS_NEG_Y: u8 = 8;

/// The baker's view of a height field: sanitised heights and the cells of the bilinear surface.
///
/// Cell `(a, b)` is the square between the texel centres `(cx, cy)`, `(cx + 1, cy)`,
/// `(cx, cy + 1)` and `(cx + 1, cy + 1)` with `cx = a + origin`, `cy = b + origin`. With wrap
/// there are W × H cells (origin 0, corners wrapped); without, (W + 1) × (H + 1) (origin −1,
/// corners clamped), which also covers the half-texel border the sampler clamps.
struct Prepared {
    width: usize,
    height: usize,
    wrap: bool,
    /// Heights in `0..=1`; NaN became 0.
    heights: Vec<f32>,
    cells_w: usize,
    cells_h: usize,
    origin: i64,
    /// The highest corner of each cell (the bilinear surface never rises above it).
    cell_max: Vec<f32>,
    /// `FALLS_*` flags of each cell.
    cell_falls: Vec<u8>,
}

impl Prepared {
    fn new(field: &HeightField, wrap: bool) -> Self {
        let (width, height) = (field.width as usize, field.height as usize);
        let heights: Vec<f32> = field
            .data
            .iter()
            .map(|&h| if h.is_nan() { 0.0 } else { h.clamp(0.0, 1.0) })
            .collect();
        let (extra, origin) = if wrap { (0, 0) } else { (1, -1) };
        let (cells_w, cells_h) = if width * height == 0 {
            (0, 0)
        } else {
            (width + extra, height + extra)
        };
        let mut prepared = Self {
            width,
            height,
            wrap,
            heights,
            cells_w,
            cells_h,
            origin,
            cell_max: Vec::with_capacity(cells_w * cells_h),
            cell_falls: Vec::with_capacity(cells_w * cells_h),
        };
        for b in 0..cells_h {
            for a in 0..cells_w {
                let (cx, cy) = (a as i64 + origin, b as i64 + origin);
                let h00 = prepared.filtered(cx, cy);
                let h10 = prepared.filtered(cx + 1, cy);
                let h01 = prepared.filtered(cx, cy + 1);
                let h11 = prepared.filtered(cx + 1, cy + 1);
                // ∂S/∂x over the cell is a convex combination of the two x differences, ∂S/∂y
                // of the two y differences.
                let (top, bottom) = (h10 - h00, h11 - h01);
                let (left, right) = (h01 - h00, h11 - h10);
                let mut falls = 0;
                if top.min(bottom) < 0.0 {
                    falls |= FALLS_POS_X;
                }
                if top.max(bottom) > 0.0 {
                    falls |= FALLS_NEG_X;
                }
                if left.min(right) < 0.0 {
                    falls |= FALLS_POS_Y;
                }
                if left.max(right) > 0.0 {
                    falls |= FALLS_NEG_Y;
                }
                prepared.cell_max.push(h00.max(h10).max(h01).max(h11));
                prepared.cell_falls.push(falls);
            }
        }
        prepared
    }

    /// The height at texel `(x, y)` as the sampler reads it: wrapped (repeat), or clamped.
    fn filtered(&self, x: i64, y: i64) -> f32 {
        let (w, h) = (self.width as i64, self.height as i64);
        let (x, y) = if self.wrap {
            (x.rem_euclid(w), y.rem_euclid(h))
        } else {
            (x.clamp(0, w - 1), y.clamp(0, h - 1))
        };
        self.heights[(y * w + x) as usize]
    }

    /// Texels per unit height of the widest cone: `C_MAX · max(W, H)`.
    fn cap(&self) -> f64 {
        f64::from(C_MAX) * self.width.max(self.height) as f64
    }

    /// `L_p`: the lowest point of the bilinear surface over texel `(x, y)`'s square. The surface
    /// is bilinear on each quarter of the square, so its minimum is at one of the 9 corners of
    /// the quarters: the centre, the 4 edge midpoints and the 4 corners.
    fn apex_height(&self, x: usize, y: usize) -> f64 {
        let (x, y) = (x as i64, y as i64);
        let h = |dx: i64, dy: i64| f64::from(self.filtered(x + dx, y + dy));
        let centre = h(0, 0);
        let mut lowest = centre;
        for (sx, sy) in [(-1, -1), (1, -1), (-1, 1), (1, 1)] {
            let (across, down, diagonal) = (h(sx, 0), h(0, sy), h(sx, sy));
            lowest = lowest
                .min(0.5 * (centre + across))
                .min(0.5 * (centre + down))
                .min(0.25 * (centre + across + down + diagonal));
        }
        lowest
    }

    /// The near-field constraint of texel `(x, y)`: `1 / min(G, Δ)` over its 4 cells (infinite
    /// when the 3×3 texels are level).
    fn near_constraint(&self, x: usize, y: usize) -> f64 {
        let (x, y) = (x as i64, y as i64);
        let h = |dx: i64, dy: i64| f64::from(self.filtered(x + dx, y + dy));
        let (mut x_lo, mut x_hi, mut y_lo, mut y_hi) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        let mut first = true;
        for r in -1..=1 {
            for s in [-1, 0] {
                let along_x = h(s + 1, r) - h(s, r);
                let along_y = h(r, s + 1) - h(r, s);
                if first {
                    (x_lo, x_hi, y_lo, y_hi) = (along_x, along_x, along_y, along_y);
                    first = false;
                }
                (x_lo, x_hi) = (x_lo.min(along_x), x_hi.max(along_x));
                (y_lo, y_hi) = (y_lo.min(along_y), y_hi.max(along_y));
            }
        }
        let steepest = x_lo.abs().max(x_hi.abs()).hypot(y_lo.abs().max(y_hi.abs()));
        let variation = (x_hi - x_lo).hypot(y_hi - y_lo);
        let rise = steepest.min(variation);
        if rise > 0.0 {
            1.0 / rise
        } else {
            f64::INFINITY
        }
    }

    /// How many whole periods each way an image of a cell can be shifted and still constrain an
    /// apex at `apex` height (0 without wrap). Every far constraint is at least `D / (1 − apex)`,
    /// so cells farther than `cap · (1 − apex)` cannot beat the cap; an image shifted by `k`
    /// periods is at least `(|k| − 1)·W − 0.5` texels from the apex's square.
    fn periods(&self, apex: f64) -> (i64, i64) {
        if !self.wrap {
            return (0, 0);
        }
        let radius = self.cap() * (1.0 - apex);
        let reach = |period: usize| ((radius + 0.5) / period as f64).floor() as i64 + 1;
        (reach(self.width), reach(self.height))
    }

    /// The cone ratio in UV units per unit height from the smallest constraint in texels.
    fn finish(&self, best: f64) -> f32 {
        round_down(best / self.width.max(self.height) as f64)
    }
}

/// Distance along one axis from the apex's square to a cell at offset `d` (cell corner minus
/// apex texel): the square spans `−0.5..0.5`, the cell `d..d + 1`.
fn gap(d: i64) -> f64 {
    (d as f64 - 0.5).max(-(d as f64) - 1.5).max(0.0)
}

/// The smallest [`gap`] over the offsets `d0..=d1`.
fn range_gap(d0: i64, d1: i64) -> f64 {
    if d0 > 0 {
        gap(d0)
    } else if d1 < -1 {
        gap(d1)
    } else {
        0.0
    }
}

/// Which `FALLS_*` flags can make a ray from the apex's square leave the solid in cells at
/// offsets `dx0..=dx1`, `dy0..=dy1`: moving +x is possible when some cell reaches right of the
/// square's left edge, and so on.
fn allowed(dx0: i64, dx1: i64, dy0: i64, dy1: i64) -> u8 {
    let mut flags = 0;
    if dx1 >= -1 {
        flags |= FALLS_POS_X;
    }
    if dx0 <= 0 {
        flags |= FALLS_NEG_X;
    }
    if dy1 >= -1 {
        flags |= FALLS_POS_Y;
    }
    if dy0 <= 0 {
        flags |= FALLS_NEG_Y;
    }
    flags
}

/// The 4 cells at offsets −1 and 0 each way hold the apex's square: the near field.
fn is_near(dx: i64, dy: i64) -> bool {
    (-1..=0).contains(&dx) && (-1..=0).contains(&dy)
}

/// The far constraint of a cell at axis distances `(gx, gy)` whose highest corner is `top`.
///
/// The distances are multiples of 0.5, so the sum of squares is exact and the correctly rounded
/// square root and division are monotonic: a bound computed from smaller distances and a higher
/// top is never above the constraint of any cell it bounds (`hypot` promises no such thing), and
/// both bakers agree bit for bit.
fn constraint(gx: f64, gy: f64, apex: f64, top: f32) -> f64 {
    (gx * gx + gy * gy).sqrt() / (f64::from(top) - apex)
}

/// Bakes the cone map by comparing every apex with every cell (and, with wrap, its periodic
/// images): O(texels²). The reference [`bake`] is tested against, and the benchmark's baseline;
/// use [`bake`] for anything else.
pub fn bake_brute_force(field: &HeightField, wrap: bool) -> ConeMap {
    let prepared = Prepared::new(field, wrap);
    let (w, h) = (prepared.width, prepared.height);
    let (cw, ch, origin) = (prepared.cells_w, prepared.cells_h, prepared.origin);
    let mut ratio = vec![0.0f32; w * h];
    ratio
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each(|(py, row)| {
            for (px, out) in row.iter_mut().enumerate() {
                let apex = prepared.apex_height(px, py);
                let mut best = prepared.cap().min(prepared.near_constraint(px, py));
                let (kx, ky) = prepared.periods(apex);
                for ly in -ky..=ky {
                    for lx in -kx..=kx {
                        for b in 0..ch {
                            for a in 0..cw {
                                let dx = a as i64 + origin + lx * w as i64 - px as i64;
                                let dy = b as i64 + origin + ly * h as i64 - py as i64;
                                let top = prepared.cell_max[b * cw + a];
                                let falls = prepared.cell_falls[b * cw + a];
                                if is_near(dx, dy)
                                    || f64::from(top) <= apex
                                    || falls & allowed(dx, dx, dy, dy) == 0
                                {
                                    continue;
                                }
                                best = best.min(constraint(gap(dx), gap(dy), apex, top));
                            }
                        }
                    }
                }
                *out = prepared.finish(best);
            }
        });
    ConeMap {
        width: field.width,
        height: field.height,
        wrap,
        ratio,
    }
}

/// Nodes at this level or below are scanned cell by cell rather than split further.
const LEAF_LEVEL: usize = 2;

/// A max-mip pyramid over the cells, one maximum per `FALLS_*` flag (of the cells that have it),
/// so a node is skipped when none of its cells can fall the ways a ray from the apex can go.
struct Pyramid {
    /// `(width, height, maxima)` of levels 1 and up (level 0 is the cells themselves); −1 where
    /// no cell of the node has the flag.
    levels: Vec<(usize, usize, Vec<[f32; 4]>)>,
}

impl Pyramid {
    fn new(prepared: &Prepared) -> Self {
        let (cw, ch) = (prepared.cells_w, prepared.cells_h);
        let mut levels: Vec<(usize, usize, Vec<[f32; 4]>)> = Vec::new();
        let (mut lw, mut lh) = (cw, ch);
        while lw > 1 || lh > 1 {
            let (nw, nh) = (lw.div_ceil(2), lh.div_ceil(2));
            let mut max = vec![[-1.0f32; 4]; nw * nh];
            for y in 0..lh {
                for x in 0..lw {
                    let below = match levels.last() {
                        Some((_, _, below)) => below[y * lw + x],
                        None => {
                            let (top, falls) = (
                                prepared.cell_max[y * cw + x],
                                prepared.cell_falls[y * cw + x],
                            );
                            std::array::from_fn(|i| if falls & (1 << i) != 0 { top } else { -1.0 })
                        }
                    };
                    let cell = &mut max[(y / 2) * nw + x / 2];
                    for (m, b) in cell.iter_mut().zip(below) {
                        *m = m.max(b);
                    }
                }
            }
            levels.push((nw, nh, max));
            (lw, lh) = (nw, nh);
        }
        Self { levels }
    }

    /// The number of levels including level 0.
    fn depth(&self) -> usize {
        self.levels.len() + 1
    }
}

/// A node of the search: pyramid level, node coordinates, and the period shift of its image.
#[derive(Clone, Copy)]
struct Node {
    level: usize,
    x: usize,
    y: usize,
    shift_x: i64,
    shift_y: i64,
}

/// The fast baker: the prepared field and its pyramid, shared by the threads.
struct Baker {
    prepared: Prepared,
    pyramid: Pyramid,
}

impl Baker {
    fn new(field: &HeightField, wrap: bool) -> Self {
        let prepared = Prepared::new(field, wrap);
        let pyramid = Pyramid::new(&prepared);
        Self { prepared, pyramid }
    }

    /// The offsets of `node`'s cells from apex `(px, py)`: `(dx0, dx1, dy0, dy1)`.
    fn offsets(&self, node: &Node, px: i64, py: i64) -> (i64, i64, i64, i64) {
        let p = &self.prepared;
        let size = 1usize << node.level;
        let x1 = ((node.x + 1) * size).min(p.cells_w) - 1;
        let y1 = ((node.y + 1) * size).min(p.cells_h) - 1;
        let base_x = p.origin + node.shift_x - px;
        let base_y = p.origin + node.shift_y - py;
        (
            (node.x * size) as i64 + base_x,
            x1 as i64 + base_x,
            (node.y * size) as i64 + base_y,
            y1 as i64 + base_y,
        )
    }

    /// A lower bound of every far constraint inside `node` (level ≥ 1) on the apex `(px, py)` at
    /// `apex` height, or `None` when none of its cells can count.
    fn bound(&self, node: &Node, px: i64, py: i64, apex: f64) -> Option<f64> {
        let (lw, _, maxima) = &self.pyramid.levels[node.level - 1];
        let (dx0, dx1, dy0, dy1) = self.offsets(node, px, py);
        let flags = allowed(dx0, dx1, dy0, dy1);
        let top = maxima[node.y * lw + node.x]
            .iter()
            .enumerate()
            .filter(|&(i, _)| flags & (1 << i) != 0)
            .fold(-1.0f32, |m, (_, &v)| m.max(v));
        if f64::from(top) <= apex {
            return None;
        }
        // Distances and a height that bound every cell's, so never above any cell's constraint.
        Some(constraint(
            range_gap(dx0, dx1),
            range_gap(dy0, dy1),
            apex,
            top,
        ))
    }

    /// The smallest constraint on apex `(px, py)`, in texels per unit height, capped.
    fn cone_texels(&self, px: usize, py: usize, stack: &mut Vec<(f64, Node)>) -> f64 {
        let p = &self.prepared;
        let (w, h) = (p.width, p.height);
        let apex = p.apex_height(px, py);
        let mut best = p.cap().min(p.near_constraint(px, py));
        if apex >= 1.0 || p.cells_w * p.cells_h == 0 {
            return best;
        }
        let (ipx, ipy) = (px as i64, py as i64);
        // Of a cell's periodic images, the one nearest the apex along an axis is within one
        // period of it, and every image farther along that axis has the same top and a larger
        // gap, so a larger constraint: images beyond ±1 period never win. Searching them made
        // thin strips quadratic (a 16384×1 map's cone reaches thousands of periods in y).
        let (kx, ky) = p.periods(apex);
        let (kx, ky) = (kx.min(1), ky.min(1));
        let top = self.pyramid.depth() - 1;
        stack.clear();
        for ly in -ky..=ky {
            for lx in -kx..=kx {
                let node = Node {
                    level: top,
                    x: 0,
                    y: 0,
                    shift_x: lx * w as i64,
                    shift_y: ly * h as i64,
                };
                if top == 0 {
                    stack.push((0.0, node));
                } else if let Some(bound) = self.bound(&node, ipx, ipy, apex) {
                    stack.push((bound, node));
                }
            }
        }
        // Smallest bound last, so it is searched first.
        stack.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
        while let Some((bound, node)) = stack.pop() {
            if bound >= best {
                continue;
            }
            if node.level <= LEAF_LEVEL {
                let size = 1usize << node.level;
                let (dx0, _, dy0, _) = self.offsets(&node, ipx, ipy);
                for b in node.y * size..((node.y + 1) * size).min(p.cells_h) {
                    let dy = dy0 + (b - node.y * size) as i64;
                    for a in node.x * size..((node.x + 1) * size).min(p.cells_w) {
                        let dx = dx0 + (a - node.x * size) as i64;
                        let top = p.cell_max[b * p.cells_w + a];
                        if f64::from(top) <= apex || is_near(dx, dy) {
                            continue;
                        }
                        let k = constraint(gap(dx), gap(dy), apex, top);
                        if k < best
                            && p.cell_falls[b * p.cells_w + a] & allowed(dx, dx, dy, dy) != 0
                        {
                            best = k;
                        }
                    }
                }
                continue;
            }
            let (cw, ch) = if node.level == 1 {
                (p.cells_w, p.cells_h)
            } else {
                let (cw, ch, _) = &self.pyramid.levels[node.level - 2];
                (*cw, *ch)
            };
            let mut children = [(0.0, node); 4];
            let mut count = 0;
            for cy in node.y * 2..(node.y * 2 + 2).min(ch) {
                for cx in node.x * 2..(node.x * 2 + 2).min(cw) {
                    let child = Node {
                        level: node.level - 1,
                        x: cx,
                        y: cy,
                        ..node
                    };
                    let bound = if child.level == 0 {
                        Some(0.0)
                    } else {
                        self.bound(&child, ipx, ipy, apex)
                    };
                    if let Some(b) = bound
                        && b < best
                    {
                        children[count] = (b, child);
                        count += 1;
                    }
                }
            }
            let children = &mut children[..count];
            children.sort_unstable_by(|a, b| b.0.total_cmp(&a.0));
            stack.extend_from_slice(children);
        }
        best
    }

    /// The stored ratio of apex `(px, py)`, in UV units per unit height.
    fn ratio(&self, px: usize, py: usize, stack: &mut Vec<(f64, Node)>) -> f32 {
        self.prepared.finish(self.cone_texels(px, py, stack))
    }
}

/// Bakes the relaxed cone map of `field` (tileable when `wrap`), fast: a max-mip pyramid searched
/// nearest-first per apex, apexes in parallel. Gives exactly what [`bake_brute_force`] gives.
pub fn bake(field: &HeightField, wrap: bool) -> ConeMap {
    let baker = Baker::new(field, wrap);
    let w = baker.prepared.width;
    let mut ratio = vec![0.0f32; w * baker.prepared.height];
    ratio
        .par_chunks_mut(w.max(1))
        .enumerate()
        .for_each_init(Vec::new, |stack, (py, row)| {
            for (px, out) in row.iter_mut().enumerate() {
                *out = baker.ratio(px, py, stack);
            }
        });
    ConeMap {
        width: field.width,
        height: field.height,
        wrap,
        ratio,
    }
}

/// The FNV-1a 64 hash naming a cone map's cache file: the format version, the size, wrap and
/// every height's bit pattern (after the height convention is applied).
pub fn content_hash(field: &HeightField, wrap: bool) -> u64 {
    use std::hash::Hasher as _;
    let mut hasher = fnv::FnvHasher::default();
    // Little-endian bytes written explicitly: `write_u32` would hash native-endian bytes.
    hasher.write(&FORMAT_VERSION.to_le_bytes());
    hasher.write(&field.width.to_le_bytes());
    hasher.write(&field.height.to_le_bytes());
    hasher.write(&[u8::from(wrap)]);
    for &h in &field.data {
        hasher.write(&h.to_bits().to_le_bytes());
    }
    hasher.finish()
}

/// The cache file name of the cone map of `height_path` with content hash `hash`:
/// `<stem>.cone-<16 lowercase hex digits>.png`.
pub fn cache_file_name(height_path: &Path, hash: u64) -> String {
    let stem = height_path
        .file_stem()
        .map_or_else(|| "height".into(), |stem| stem.to_string_lossy());
    format!("{stem}.cone-{hash:016x}.png")
}

/// The folders [`cone_map_for`] caches in, in order: the height map's own folder, then
/// `$XDG_CACHE_HOME/relief` (when set to an absolute path) or else `$HOME/.cache/relief`.
pub fn cache_dirs(height_path: &Path) -> Vec<PathBuf> {
    let own = height_path
        .parent()
        .filter(|dir| !dir.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let mut dirs = vec![own.to_owned()];
    let xdg = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .filter(|dir| dir.is_absolute());
    let home = || std::env::var_os("HOME").map(|home| PathBuf::from(home).join(".cache"));
    if let Some(base) = xdg.or_else(home) {
        dirs.push(base.join("relief"));
    }
    dirs
}

/// The cone map of the height map at `height_path` (read with `convention`, tileable when
/// `wrap`), from its cache file when one is valid, else baked and cached.
///
/// The cache file is `<stem>.cone-<hash>.png` ([`cache_file_name`], [`content_hash`]), looked
/// for in each of [`cache_dirs`]; when none is valid the map is baked and written atomically to
/// the first folder that takes it. A cached file that does not decode is baked again and
/// replaced, with a warning. When no folder takes it the map is returned anyway
/// ([`ConeSource::BakedNotCached`], with a warning). Errors are the height map's only.
///
/// The map returned is always the one the file holds (quantised to 16 bits), so a cached and a
/// freshly baked map are identical.
pub fn cone_map_for(
    height_path: &Path,
    convention: HeightConvention,
    wrap: bool,
) -> Result<(ConeMap, ConeSource), MaterialError> {
    cone_map_in(height_path, convention, wrap, &cache_dirs(height_path))
}

/// [`cone_map_for`] with the cache folders given.
fn cone_map_in(
    height_path: &Path,
    convention: HeightConvention,
    wrap: bool,
    dirs: &[PathBuf],
) -> Result<(ConeMap, ConeSource), MaterialError> {
    let field = HeightField::from_image(&decode_image(height_path)?, convention);
    let name = cache_file_name(height_path, content_hash(&field, wrap));
    let size = (field.width, field.height);
    for dir in dirs {
        let path = dir.join(&name);
        if !path.is_file() {
            continue;
        }
        match ConeMap::load(&path, size) {
            Ok(map) => return Ok((map.with_wrap(wrap), ConeSource::Cached(path))),
            Err(error) => log::warn!("cached cone map is unusable ({error}); baking it again"),
        }
    }
    let map = bake(&field, wrap).quantized();
    let mut reasons = Vec::new();
    for dir in dirs {
        match write_cache(dir, &name, &map) {
            Ok(path) => return Ok((map, ConeSource::Baked(path))),
            Err(error) => reasons.push(format!("{}: {error}", dir.display())),
        }
    }
    let reason = if reasons.is_empty() {
        "no cache folder".to_owned()
    } else {
        reasons.join("; ")
    };
    log::warn!(
        "the cone map of {} could not be cached ({reason}); it will be baked again next time",
        height_path.display()
    );
    Ok((map, ConeSource::BakedNotCached(reason)))
}

/// Writes `map` as `dir/name` atomically: a temporary file in `dir`, renamed into place, so a
/// reader never sees half a file under the cache's name.
fn write_cache(dir: &Path, name: &str, map: &ConeMap) -> std::io::Result<PathBuf> {
    std::fs::create_dir_all(dir)?;
    let mut png = std::io::Cursor::new(Vec::new());
    DynamicImage::ImageLuma16(map.to_luma16())
        .write_to(&mut png, image::ImageFormat::Png)
        .map_err(std::io::Error::other)?;
    let path = dir.join(name);
    let temp = temp_path(dir, name);
    let written = (|| {
        let mut file = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)?;
        file.write_all(png.get_ref())?;
        file.sync_all()?;
        std::fs::rename(&temp, &path)
    })();
    if written.is_err() {
        // Best effort: the error that matters is the one returned.
        let _ = std::fs::remove_file(&temp);
    }
    written.map(|()| path)
}

/// A temporary file name in `dir` unique to this process and call.
fn temp_path(dir: &Path, name: &str) -> PathBuf {
    use std::sync::atomic::{AtomicU64, Ordering};
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    dir.join(format!(".{name}.{}-{n}.partial", std::process::id()))
}

#[cfg(test)]
mod tests;
