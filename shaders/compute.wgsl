// The compute shading path: one invocation per pixel rebuilds the fragment stage's input from the
// G-buffer and the depth buffer, then runs exactly what fs_shade, fs_probe and fs_steps run — the
// same method, effect and lighting functions — and stores the result.
//
// Which pixels each draw's dispatch visits: cs_tiles reads the depth (and where something was
// drawn, the G-buffer) once per pixel, writes the background where no draw covered it, and lists
// per draw the 8×8 tiles holding its pixels;
// cs_tile_args turns the lists' lengths into indirect dispatch sizes; then one cs_shade dispatch
// per draw (its material, method and object are its bind groups; object.grid.w is its index)
// runs over its own tiles only. A draw whose tile segment did not fit the frame's budget
// (ComputeDraw.tiles.y == 0) is dispatched over its projected bounds instead.

struct ComputeShade {
    // World ← clip, for the pixel's position from its depth.
    inverse_view_proj: mat4x4<f32>,
    // The colour of pixels no draw covered (linear RGBA; probes: 0).
    background: vec4<f32>,
    // z: what to store (0 lit colour, 1 probe record, 2 loop iterations); x, y, w: unused.
    control: vec4<u32>,
};

@group(3) @binding(3) var gbuffer_a: texture_2d<u32>;
@group(3) @binding(4) var gbuffer_b: texture_2d<u32>;
@group(3) @binding(5) var gbuffer_depth: texture_depth_2d;
@group(3) @binding(6) var shaded_out: texture_storage_2d<rgba32float, write>;
@group(3) @binding(9) var<uniform> compute_shade: ComputeShade;
// Per draw, by its index in the frame (the G-buffer's draw field − 1).
struct ComputeDraw {
    // The pixels the draw can cover, [x0, y0, x1, y1): its projected bounds.
    rect: vec4<u32>,
    // x: the first entry of its segment of tile_list, y: the segment's capacity (0: no segment,
    // dispatched over rect); z, w: unused.
    tiles: vec4<u32>,
};

// Tiles are numbered in rows of this many workgroups of an indirect dispatch (its x size), so a
// 4K frame's 129 600 tiles stay within the 65 535 workgroups a dimension may have.
const TILE_ROW: u32 = 256u;

@group(3) @binding(10) var<storage, read> compute_draws: array<ComputeDraw>;
// Each draw's segment, two words per tile of its bounds: at 2·(first + n) its n-th covered tile,
// packed x | y << 16; at 2·(first + slot) + 1 whether the tile at that slot of its bounds (row by
// row) is listed yet. Written by cs_tiles after the frame's clear; atomics because of the flags
// (WebGPU allows four storage buffers a stage).
@group(3) @binding(11) var<storage, read_write> tile_list: array<atomic<u32>>;
// Each draw's number of covered tiles (may exceed its capacity only if its bounds were wrong).
@group(3) @binding(12) var<storage, read_write> tile_counts: array<atomic<u32>>;
// Per draw the indirect dispatch size (x, y, z) of its cs_shade (bound to cs_tile_args only: a
// dispatch may not read the buffer that sizes it).
@group(3) @binding(13) var<storage, read_write> tile_args: array<u32>;

// The G-buffer's draw field: the draw's index + 1, 0 where no geometry was drawn (visibility.wgsl).
fn gbuffer_draw(b: vec4<u32>) -> u32 {
    return b.z >> 16u;
}

// Lists `pixel`'s tile for draw `draw` (its index + 1) once: a flag per tile of the draw's bounds.
fn list_tile(pixel: vec2<u32>, draw: u32) {
    if draw == 0u || draw > arrayLength(&compute_draws) {
        return;
    }
    let index = draw - 1u;
    let entry = compute_draws[index];
    // The tile's place among the tiles of the draw's bounds, row by row.
    let tile = pixel / 8u;
    let first = entry.rect.xy / 8u;
    let row = (entry.rect.z + 7u) / 8u - first.x;
    if entry.tiles.y == 0u || any(tile < first) || tile.x - first.x >= row {
        return;
    }
    let slot = (tile.y - first.y) * row + (tile.x - first.x);
    let flag = 2u * (entry.tiles.x + slot) + 1u;
    if slot >= entry.tiles.y || atomicLoad(&tile_list[flag]) != 0u {
        return;
    }
    if atomicExchange(&tile_list[flag], 1u) != 0u {
        return;
    }
    let n = atomicAdd(&tile_counts[index], 1u);
    if n < entry.tiles.y {
        atomicStore(&tile_list[2u * (entry.tiles.x + n)], tile.x | (tile.y << 16u));
    }
}

// One invocation per row of a tile (8 pixels): id.x is the tile's column, id.y the pixel row.
// Eight pixels an invocation, because lavapipe pays per invocation and a GPU still gets one per
// 8 pixels (a million at 4K); no workgroup memory or barrier (lavapipe runs barriers slowly).
@compute @workgroup_size(8, 8)
fn cs_tiles(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(gbuffer_b);
    if id.y >= size.y || id.x * 8u >= size.x {
        return;
    }
    var last = 0u;
    for (var i = 0u; i < 8u; i++) {
        let xy = vec2<u32>(id.x * 8u + i, id.y);
        if xy.x < size.x {
            let pixel = vec2<i32>(xy);
            // The depth test is Less against a clear of 1: only drawn pixels are nearer. Depth is
            // a quarter of the G-buffer texel, and most pixels of most frames are background.
            if textureLoad(gbuffer_depth, pixel, 0) >= 1.0 {
                textureStore(shaded_out, pixel, compute_shade.background);
            } else {
                let draw = gbuffer_draw(textureLoad(gbuffer_b, pixel, 0));
                if draw != last {
                    list_tile(xy, draw);
                    last = draw;
                }
            }
        }
    }
}

// One invocation per draw: its listed tiles as an indirect dispatch of rows of TILE_ROW.
@compute @workgroup_size(64)
fn cs_tile_args(@builtin(global_invocation_id) id: vec3<u32>) {
    let index = id.x;
    if index >= arrayLength(&compute_draws) || (index + 1u) * 3u > arrayLength(&tile_args) {
        return;
    }
    let count = min(atomicLoad(&tile_counts[index]), compute_draws[index].tiles.y);
    tile_args[index * 3u] = min(count, TILE_ROW);
    tile_args[index * 3u + 1u] = (count + TILE_ROW - 1u) / TILE_ROW;
    tile_args[index * 3u + 2u] = 1u;
}

@compute @workgroup_size(8, 8)
fn cs_shade(@builtin(global_invocation_id) id: vec3<u32>, @builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let size = textureDimensions(gbuffer_depth);
    let index = u32(max(object.grid.w, 0.0));
    let entry = compute_draws[min(index, arrayLength(&compute_draws) - 1u)];
    var xy: vec2<u32>;
    if entry.tiles.y > 0u {
        // Over the draw's listed tiles (uniform per dispatch: the branch does not diverge).
        let n = group.y * TILE_ROW + group.x;
        if n >= min(atomicLoad(&tile_counts[index]), entry.tiles.y) {
            return;
        }
        let tile = atomicLoad(&tile_list[2u * (entry.tiles.x + n)]);
        xy = vec2<u32>(tile & 0xffffu, tile >> 16u) * 8u + local.xy;
        if any(xy >= size) {
            return;
        }
    } else {
        xy = entry.rect.xy + id.xy;
        if xy.x >= min(entry.rect.z, size.x) || xy.y >= min(entry.rect.w, size.y) {
            return;
        }
    }
    let pixel = vec2<i32>(xy);
    let b = textureLoad(gbuffer_b, pixel, 0);
    // Another draw's pixel, or the background (cs_tiles wrote it).
    if gbuffer_draw(b) != index + 1u {
        return;
    }
    let depth = textureLoad(gbuffer_depth, pixel, 0);
    // The pixel centre in normalised device coordinates (wgpu: y up, depth 0..1).
    let ndc = vec2<f32>((f32(xy.x) + 0.5) / f32(size.x) * 2.0 - 1.0, 1.0 - (f32(xy.y) + 0.5) / f32(size.y) * 2.0);
    let world = compute_shade.inverse_view_proj * vec4<f32>(ndc, depth, 1.0);
    let a = textureLoad(gbuffer_a, pixel, 0);
    let g = gbuffer_unpack(a, b, world.xyz / world.w);
    let s = surface_from(g.input, g.front_facing, g.ddx, g.ddy);
    let hit = method_hit(s);
    var out: vec4<f32>;
    if !method_keep(s, hit) {
        // A silhouette's hole: this path keeps one surface a pixel, so what lies behind it shows
        // as the background.
        out = compute_shade.background;
    } else if compute_shade.control.z == 1u {
        out = probe_record(s, hit);
    } else if compute_shade.control.z == 2u {
        out = steps_record(s, hit);
    } else {
        out = shaded(s, hit);
    }
    textureStore(shaded_out, pixel, out);
}
