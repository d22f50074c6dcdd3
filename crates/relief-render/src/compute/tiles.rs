//! Which pixels the compute path's shading dispatches visit (`cs_tiles`, `cs_tile_args` and
//! `cs_shade` in `shaders/compute.wgsl`).
//!
//! Why tiles: a dispatch over a draw's projected bounds still visits the pixels of its box that
//! the draw does not cover (a cube's box holds about twice the cube), and before tiles the first
//! draw's dispatch covered the whole frame to write the background. Now one pass reads each
//! pixel's depth (and its G-buffer draw field where something was drawn), writes the background
//! where nothing was and lists, per draw, the 8×8 tiles holding its pixels, with a flag per tile
//! of the draw's bounds so each is listed once; each draw's shading dispatch is indirect, over
//! its list.
//!
//! What a dispatch shades: a batch, the draws the raster pass draws as one instanced call
//! (`frame::batches`: consecutive draws of one mesh, material and variant). Its draws share the
//! pipeline and bind groups, and the shading pass tells them apart per pixel (the G-buffer's or
//! the visibility buffer's draw index), so a field of a thousand instanced cubes is one dispatch,
//! not a thousand.
//!
//! Where lists live: each batch owns a segment of one buffer, as long as its bounds (the union
//! of its draws') hold tiles, known on the CPU before the frame, so nothing is sized on the GPU.
//! Batches whose segments do not fit [`BUDGET_FRAMES`] frames' worth of tiles (many objects with
//! a corner behind the eye, whose bounds are the whole frame) are dispatched over their bounds.

use bytemuck::{Pod, Zeroable};

/// The side of a tile in pixels (`cs_tiles`' and `cs_shade`'s workgroups are 8×8).
pub const TILE: u32 = 8;

/// The tile lists hold at most this many frames' worth of tiles in all.
pub const BUDGET_FRAMES: u32 = 4;

/// One draw's entry of `compute_draws` (`ComputeDraw` in `compute.wgsl`): its batch's bounds and
/// segment, and which dispatch shades it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Pod, Zeroable)]
pub struct ComputeDraw {
    /// The pixels the draw's batch can cover, `[x0, y0, x1, y1)`: the union of its draws'
    /// projected bounds.
    pub rect: [u32; 4],
    /// `[first entry, capacity, first triangle, leader]`: the batch's tile segment (capacity 0:
    /// no segment — not computed, empty, or over the budget — dispatched over `rect` when
    /// computed), the first triangle of the draw's index span, which the visibility buffer's
    /// triangle index counts from (set by the renderer after [`plan`]), and the index + 1 of the
    /// batch's first draw, whose dispatch shades the draw (0: not computed).
    pub tiles: [u32; 4],
}

impl ComputeDraw {
    /// Whether the draw's batch has a tile segment (an indirect dispatch over its listed tiles).
    pub fn listed(&self) -> bool {
        self.tiles[1] > 0
    }

    /// Whether the draw at `index` of the frame leads its batch: the batch's dispatch is
    /// recorded at it.
    pub fn leads(&self, index: usize) -> bool {
        self.tiles[3] as usize == index + 1
    }

    /// Whether its bounds hold any pixel.
    pub fn is_empty(&self) -> bool {
        let [x0, y0, x1, y1] = self.rect;
        x1 <= x0 || y1 <= y0
    }
}

pub use crate::core::report::TileUse;

impl TileUse {
    /// The use of `draws` (batches without pixels are not dispatched and not counted).
    pub fn of(draws: &[ComputeDraw]) -> Self {
        let mut used = Self::default();
        for (index, draw) in draws.iter().enumerate() {
            if draw.tiles[3] == 0 || draw.is_empty() {
                continue;
            }
            used.draws += 1;
            if !draw.leads(index) {
                continue;
            }
            if draw.listed() {
                used.listed += 1;
                used.capacity += draw.tiles[1];
            } else {
                used.by_bounds += 1;
            }
        }
        used
    }
}

/// The tiles of `rect` (those it overlaps).
fn rect_tiles([x0, y0, x1, y1]: [u32; 4]) -> u32 {
    if x1 <= x0 || y1 <= y0 {
        return 0;
    }
    (x1.div_ceil(TILE) - x0 / TILE) * (y1.div_ceil(TILE) - y0 / TILE)
}

/// The smallest rectangle holding `a` and `b` (an empty one holds nothing).
fn union([ax0, ay0, ax1, ay1]: [u32; 4], b: [u32; 4]) -> [u32; 4] {
    if ax1 <= ax0 || ay1 <= ay0 {
        return b;
    }
    let [bx0, by0, bx1, by1] = b;
    if bx1 <= bx0 || by1 <= by0 {
        return [ax0, ay0, ax1, ay1];
    }
    [ax0.min(bx0), ay0.min(by0), ax1.max(bx1), ay1.max(by1)]
}

/// Each draw's entry for a `size` frame from its pixel rectangle (`None`: not computed) and the
/// frame's batches (consecutive ranges of draws, each shaded by one dispatch): per batch with a
/// computed draw a segment as long as the tiles of its draws' union, in draw order, while the
/// total stays within [`BUDGET_FRAMES`] frames of tiles. Draws outside every batch are not
/// computed.
pub fn plan(
    rects: &[Option<[u32; 4]>],
    batches: impl IntoIterator<Item = std::ops::Range<usize>>,
    size: (u32, u32),
) -> Vec<ComputeDraw> {
    let budget = BUDGET_FRAMES * size.0.div_ceil(TILE) * size.1.div_ceil(TILE);
    let mut next = 0_u32;
    let mut entries = vec![ComputeDraw::default(); rects.len()];
    for batch in batches {
        let Some(members) = rects.get(batch.clone()) else {
            continue;
        };
        let Some(rect) = members.iter().flatten().copied().reduce(union) else {
            continue;
        };
        let capacity = rect_tiles(rect);
        let fits = capacity > 0 && next + capacity <= budget;
        let [first, capacity] = if fits {
            next += capacity;
            [next - capacity, capacity]
        } else {
            [0, 0]
        };
        let leader = batch.start as u32 + 1;
        for (entry, member) in entries[batch].iter_mut().zip(members) {
            if member.is_some() {
                *entry = ComputeDraw {
                    rect,
                    tiles: [first, capacity, 0, leader],
                };
            }
        }
    }
    entries
}

/// The GPU side of the tile lists, grown on demand.
pub(crate) struct TileBuffers {
    /// `compute_draws`: one [`ComputeDraw`] per draw of the frame.
    pub(crate) draws: wgpu::Buffer,
    /// `tile_list`: the segments, two words per tile (the listed tile, a flag), cleared before
    /// `cs_tiles`.
    pub(crate) list: wgpu::Buffer,
    /// `tile_counts`: tiles listed per draw, cleared before each frame's `cs_tiles`.
    pub(crate) counts: wgpu::Buffer,
    /// `tile_args`: each draw's indirect dispatch size.
    pub(crate) args: wgpu::Buffer,
}

fn buffer(
    device: &wgpu::Device,
    label: &str,
    bytes: u64,
    usage: wgpu::BufferUsages,
) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: bytes.max(16),
        usage: usage | wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    })
}

impl TileBuffers {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        Self::sized(device, 16, 1024)
    }

    fn sized(device: &wgpu::Device, draws: u64, tiles: u64) -> Self {
        use wgpu::BufferUsages as U;
        Self {
            draws: buffer(device, "compute draws", draws * 32, U::COPY_DST),
            list: buffer(device, "tile lists", tiles * 8, U::COPY_DST),
            counts: buffer(device, "tile counts", draws * 4, U::COPY_DST),
            args: buffer(device, "tile dispatch sizes", draws * 12, U::INDIRECT),
        }
    }

    /// Uploads `draws`, replacing the buffers first where they are too small. Returns whether
    /// they were replaced (bind groups made before are stale).
    pub(crate) fn write(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        draws: &[ComputeDraw],
    ) -> bool {
        let tiles = draws
            .iter()
            .map(|d| u64::from(d.tiles[0]) + u64::from(d.tiles[1]))
            .max()
            .unwrap_or(0);
        let count = draws.len() as u64;
        let grow = count * 32 > self.draws.size() || tiles * 8 > self.list.size();
        if grow {
            *self = Self::sized(
                device,
                count.max(16).next_power_of_two(),
                tiles.max(1024).next_power_of_two(),
            );
        }
        if !draws.is_empty() {
            queue.write_buffer(&self.draws, 0, bytemuck::cast_slice(draws));
        }
        grow
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One batch per draw.
    fn singles(n: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
        (0..n).map(|i| i..i + 1)
    }

    #[test]
    fn segments_follow_draw_order_and_skip_draws_without_pixels() {
        let draws = plan(
            &[
                Some([0, 0, 16, 8]),
                None,
                Some([5, 5, 5, 20]),
                Some([7, 9, 17, 17]),
            ],
            singles(4),
            (64, 64),
        );
        assert_eq!(draws[0].tiles, [0, 2, 0, 1]);
        assert_eq!(draws[1], ComputeDraw::default());
        assert!(draws[2].is_empty() && !draws[2].listed());
        // x tiles 0..3, y tiles 1..3: a rectangle off the grid overlaps 3 × 2 tiles.
        assert_eq!(draws[3].tiles, [2, 6, 0, 4]);
        assert_eq!(draws[3].rect, [7, 9, 17, 17]);
        let used = TileUse::of(&draws);
        assert_eq!((used.listed, used.by_bounds, used.draws), (2, 0, 2));
    }

    #[test]
    fn draws_past_the_budget_keep_their_bounds_without_a_segment() {
        // Each draw's bounds are the whole 32×32 frame (16 tiles); the budget holds 4 of them.
        let full = Some([0, 0, 32, 32]);
        let draws = plan(&[full; 6], singles(6), (32, 32));
        let listed: Vec<bool> = draws.iter().map(ComputeDraw::listed).collect();
        assert_eq!(listed, [true, true, true, true, false, false]);
        assert_eq!(draws[3].tiles, [48, 16, 0, 4]);
        assert_eq!(draws[5].rect, [0, 0, 32, 32]);
        let used = TileUse::of(&draws);
        assert_eq!((used.listed, used.by_bounds, used.capacity), (4, 2, 64));
    }

    #[test]
    fn a_batch_shares_one_segment_over_its_draws_union() {
        // Two batches: draws 0..3 (one of them without pixels) and draw 3 alone.
        let rects = [
            Some([0, 0, 8, 8]),
            Some([40, 16, 48, 24]),
            Some([9, 9, 9, 9]),
            Some([0, 0, 16, 16]),
        ];
        let draws = plan(&rects, [0..3, 3..4], (64, 64));
        // The union [0, 0, 48, 24) holds 6 × 3 tiles; every draw of the batch carries it.
        for draw in &draws[..3] {
            assert_eq!(draw.rect, [0, 0, 48, 24]);
            assert_eq!(draw.tiles, [0, 18, 0, 1]);
        }
        assert_eq!(draws[3].tiles, [18, 4, 0, 4]);
        assert!(draws[0].leads(0) && !draws[1].leads(1) && draws[3].leads(3));
        let used = TileUse::of(&draws);
        assert_eq!(
            (used.listed, used.by_bounds, used.capacity, used.draws),
            (2, 0, 22, 4)
        );
    }
}
