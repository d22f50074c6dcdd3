// The compute shading path: one invocation per pixel rebuilds the fragment stage's input from the
// G-buffer and the depth buffer, then runs exactly what fs_shade, fs_probe and fs_steps run — the
// same method, effect and lighting functions — and stores the result.
//
// Which pixels each draw's dispatch visits: cs_tiles reads the draw field of the G-buffer or the
// visibility buffer once per pixel, writes the background where no draw covered it, and lists
// per draw the 8×8 tiles holding its pixels;
// cs_tile_args turns the lists' lengths into indirect dispatch sizes; then one cs_shade dispatch
// per batch runs over the batch's tiles only. A batch is what the raster pass draws as one
// instanced call (consecutive draws of one mesh, material and variant, frame::batches): its
// material and method are the dispatch's bind groups, and its first draw's object block
// (object.draw_index its index) holds what the method functions read of the object, the same for
// every draw of the batch. A batch whose tile segment did not fit the frame's budget
// (ComputeDraw.tiles.y == 0) is dispatched over its projected bounds instead.

struct ComputeShade {
    // World ← clip, for the pixel's position from its depth.
    inverse_view_proj: mat4x4<f32>,
    // The colour of pixels no draw covered, as stored (sRGB-encoded on the CPU where control.y
    // says so: once, not per pixel; probes: 0).
    background: vec4<f32>,
    // x: the raster pass's attributes (0 the G-buffer, 1 the visibility buffer: binding 4 holds
    // the draw's index + 1 and the triangle, visibility_raster.wgsl); y: 1 to encode the lit
    // colour to sRGB before storing it (an 8-bit result copied into an sRGB frame, which a
    // render pass would have encoded on write); z: what to store (0 lit colour, 1 probe record,
    // 2 loop iterations); w: unused.
    control: vec4<u32>,
};

@group(3) @binding(3) var gbuffer_a: texture_2d<u32>;
// The G-buffer's second target, or the visibility buffer (control.x == 1).
@group(3) @binding(4) var gbuffer_b: texture_2d<u32>;
@group(3) @binding(5) var gbuffer_depth: texture_depth_2d;
// The result: Rgba32Float for records (and frames the blit converts), Rgba8Unorm or Bgra8Unorm
// for the lit colour of 8-bit frames of that layout, which take a copy (ShadedOut is generated
// with the format: compute_path::ShadedFormat).
@group(3) @binding(6) var shaded_out: ShadedOut;
@group(3) @binding(9) var<uniform> compute_shade: ComputeShade;
// Per draw, by its index in the frame (the G-buffer's draw field − 1).
struct ComputeDraw {
    // The pixels the draw's batch can cover, [x0, y0, x1, y1): the union of its draws'
    // projected bounds.
    rect: vec4<u32>,
    // x: the first entry of the batch's segment of tile_list, y: the segment's capacity (0: no
    // segment, dispatched over rect); z: the first triangle of its index range (the visibility
    // buffer's triangle index counts from it); w: the batch's first draw's index + 1, the
    // dispatch that shades the draw (0: not shaded here).
    tiles: vec4<u32>,
};

// Tiles are numbered in rows of this many workgroups of an indirect dispatch (its x size), so a
// 4K frame's 129 600 tiles stay within the 65 535 workgroups a dimension may have.
const TILE_ROW: u32 = 256u;

@group(3) @binding(10) var<storage, read> compute_draws: array<ComputeDraw>;
// Each batch's segment, two words per tile of its bounds: at 2·(first + n) its n-th covered tile,
// packed x | y << 16 | TILE_LISTED (0: not listed, so the shading passes need not read the counts,
// which leaves cs_shade_visibility's fourth storage buffer for the mesh); at 2·(first + slot) + 1
// whether the tile at that slot of its bounds (row by row) is listed yet. Written by cs_tiles
// after the frame's clear; atomics because of the flags (WebGPU allows four storage buffers a
// stage).
@group(3) @binding(11) var<storage, read_write> tile_list: array<atomic<u32>>;
// Each batch's number of covered tiles, at its first draw's index (may exceed its capacity only
// if its bounds were wrong).
@group(3) @binding(12) var<storage, read_write> tile_counts: array<atomic<u32>>;
// Per draw the indirect dispatch size (x, y, z) of its batch's cs_shade, at the batch's first
// draw (bound to cs_tile_args only: a dispatch may not read the buffer that sizes it).
@group(3) @binding(13) var<storage, read_write> tile_args: array<u32>;

// Marks a tile_list entry as written: a tile's column is below 2¹⁵ (textures are narrower than
// 2¹⁸ pixels), so bit 15 is free.
const TILE_LISTED: u32 = 0x8000u;

// The G-buffer's draw field: the draw's index + 1, 0 where no geometry was drawn (visibility.wgsl);
// the visibility buffer's first word (visibility_raster.wgsl).
fn gbuffer_draw(b: vec4<u32>) -> u32 {
    if compute_shade.control.x == 1u {
        return b.x;
    }
    return b.z >> 16u;
}

// Lists `pixel`'s tile for draw `draw`'s (its index + 1) batch once: a flag per tile of the
// batch's bounds.
fn list_tile(pixel: vec2<u32>, draw: u32) {
    if draw == 0u || draw > arrayLength(&compute_draws) {
        return;
    }
    let entry = compute_draws[draw - 1u];
    if entry.tiles.w == 0u {
        return;
    }
    let index = entry.tiles.w - 1u;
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
        atomicStore(&tile_list[2u * (entry.tiles.x + n)], tile.x | (tile.y << 16u) | TILE_LISTED);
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
            // Both rasters store draw 0 where nothing was drawn (the raster pass clears to it, the
            // compute raster writes every pixel), so the draw field alone tells background.
            let draw = gbuffer_draw(textureLoad(gbuffer_b, pixel, 0));
            if draw == 0u {
                textureStore(shaded_out, pixel, compute_shade.background);
            } else if draw != last {
                list_tile(xy, draw);
                last = draw;
            }
        }
    }
}

// One invocation per draw: a batch's listed tiles (at its first draw; the others have none) as
// an indirect dispatch of rows of TILE_ROW.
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

// The pixel invocation `id` (of workgroup `group`, at `local` in it) of the dispatch of the batch
// whose first draw is `index` shades: xy, and z = 1 when there is one (z = 0: past the batch's
// tiles or the frame).
fn draw_pixel(index: u32, id: vec3<u32>, group: vec3<u32>, local: vec3<u32>, size: vec2<u32>) -> vec3<u32> {
    let entry = compute_draws[min(index, arrayLength(&compute_draws) - 1u)];
    var xy: vec2<u32>;
    if entry.tiles.y > 0u {
        // Over the batch's listed tiles (uniform per dispatch: the branch does not diverge). The
        // dispatch has rows of TILE_ROW: entries past the listed ones are 0.
        let n = group.y * TILE_ROW + group.x;
        if n >= entry.tiles.y {
            return vec3<u32>(0u);
        }
        let tile = atomicLoad(&tile_list[2u * (entry.tiles.x + n)]);
        if tile == 0u {
            return vec3<u32>(0u);
        }
        xy = vec2<u32>(tile & (TILE_LISTED - 1u), tile >> 16u) * 8u + local.xy;
        if any(xy >= size) {
            return vec3<u32>(0u);
        }
    } else {
        xy = entry.rect.xy + id.xy;
        if xy.x >= min(entry.rect.z, size.x) || xy.y >= min(entry.rect.w, size.y) {
            return vec3<u32>(0u);
        }
    }
    return vec3<u32>(xy, 1u);
}

// Whether the draw `draw` (its index + 1, from the raster pass) is one of the batch whose first
// draw is `index`: otherwise the pixel is another batch's, or the background (cs_tiles wrote it).
fn in_batch(draw: u32, index: u32) -> bool {
    return draw != 0u && draw <= arrayLength(&compute_draws) && compute_draws[draw - 1u].tiles.w == index + 1u;
}

// The pixel centre `p` (pixels) in normalised device coordinates (wgpu: y up).
fn pixel_ndc(p: vec2<f32>, size: vec2<u32>) -> vec2<f32> {
    return vec2<f32>(p.x / f32(size.x) * 2.0 - 1.0, 1.0 - p.y / f32(size.y) * 2.0);
}

// What fs_shade, fs_probe and fs_steps run on the fragment input `input`, stored at `pixel`.
fn shade_store(pixel: vec2<i32>, input: VertexOutput, front_facing: bool, ddx: vec2<f32>, ddy: vec2<f32>) {
    let s = surface_from(input, front_facing, ddx, ddy);
    let hit = method_hit(s);
    var out: vec4<f32>;
    if !method_keep(s, hit) {
        // A silhouette's hole: this path keeps one surface a pixel, so what lies behind it shows
        // as the background (already in the stored encoding).
        textureStore(shaded_out, pixel, compute_shade.background);
        return;
    } else if compute_shade.control.z == 1u {
        out = probe_record(s, hit);
    } else if compute_shade.control.z == 2u {
        out = steps_record(s, hit);
    } else {
        out = shaded(s, hit);
    }
    store_shaded(pixel, out);
}

// sRGB's transfer function (IEC 61966-2-1), as an sRGB target applies it on write.
fn srgb_encode(linear: vec3<f32>) -> vec3<f32> {
    let c = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    return select(1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055, c * 12.92, c <= vec3<f32>(0.0031308));
}

fn store_shaded(pixel: vec2<i32>, value: vec4<f32>) {
    if compute_shade.control.y == 1u {
        textureStore(shaded_out, pixel, vec4<f32>(srgb_encode(value.rgb), value.a));
    } else {
        textureStore(shaded_out, pixel, value);
    }
}

@compute @workgroup_size(8, 8)
fn cs_shade(@builtin(global_invocation_id) id: vec3<u32>, @builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let size = textureDimensions(gbuffer_depth);
    let index = object.draw_index;
    let at = draw_pixel(index, id, group, local, size);
    if at.z == 0u {
        return;
    }
    let xy = at.xy;
    let pixel = vec2<i32>(xy);
    let b = textureLoad(gbuffer_b, pixel, 0);
    if !in_batch(gbuffer_draw(b), index) {
        return;
    }
    let depth = textureLoad(gbuffer_depth, pixel, 0);
    let ndc = pixel_ndc(vec2<f32>(xy) + 0.5, size);
    let world = compute_shade.inverse_view_proj * vec4<f32>(ndc, depth, 1.0);
    let a = textureLoad(gbuffer_a, pixel, 0);
    let g = gbuffer_unpack(a, b, world.xyz / world.w);
    shade_store(pixel, g.input, g.front_facing, g.ddx, g.ddy);
}

// The visibility buffer's compute pass: the batch's mesh as storage (three vec4 a vertex: position
// and normal.x; normal.yz and uv; tangent — relief_mesh::Vertex; u32 indices), so each pixel
// fetches its triangle again, and its draw's transform from object_slots. cs_shade_visibility
// binds no tile_counts and no depth: with compute_draws, tile_list, these two and object_slots it
// uses five storage buffers, one more than WebGPU's downlevel minimum (the renderer asks for
// five where the adapter has them and keeps the G-buffer where it has not).
@group(3) @binding(14) var<storage, read> mesh_vertices: array<vec4<f32>>;
@group(3) @binding(15) var<storage, read> mesh_indices: array<u32>;
// Whether the draw's vertex layout has tangents (vs_surface_tangent); without (vs_surface) the
// stage is handed a zero tangent, and so is this pass.
override visibility_tangents: bool = true;

// Vertex `index` of the batch's mesh through the vertex stage's own transform, with the model
// and normal matrices of object slot `slot` (the pixel's draw).
fn visibility_vertex(index: u32, slot: u32) -> VertexOutput {
    let at = index * 3u;
    let a = mesh_vertices[at];
    let b = mesh_vertices[at + 1u];
    let tangent = select(vec4<f32>(0.0), mesh_vertices[at + 2u], visibility_tangents);
    return transform_vertex_by(slot_matrix(slot, 0u), slot_matrix(slot, 4u), a.xyz, vec3<f32>(a.w, b.xy), b.zw, tangent, 0.0);
}

// The barycentrics (of p1 and p2: y, z; x = 1 − y − z) where the ray through the pixel point `p`
// (pixels) meets the plane of the world triangle p0 p1 p2, and in w the sign of the determinant:
// positive when the triangle winds counter-clockwise on screen (front facing: wgpu's default
// front face). Outside the triangle they extrapolate, as the hardware's neighbouring pixels of a
// quad do for derivatives.
fn ray_barycentrics(p: vec2<f32>, size: vec2<u32>, p0: vec3<f32>, p1: vec3<f32>, p2: vec3<f32>) -> vec4<f32> {
    let ndc = pixel_ndc(p, size);
    // Two points of the pixel's ray: at the near plane and half way in depth (depth 1 may be at
    // infinity).
    let near = compute_shade.inverse_view_proj * vec4<f32>(ndc, 0.0, 1.0);
    let mid = compute_shade.inverse_view_proj * vec4<f32>(ndc, 0.5, 1.0);
    let origin = near.xyz / near.w;
    let direction = mid.xyz / mid.w - origin;
    // Möller–Trumbore without its range tests: the barycentrics do not depend on the length of
    // `direction`.
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let q = cross(direction, e2);
    let det = dot(e1, q);
    // An edge-on triangle covers no pixel centre; keep the division finite anyway.
    let safe = select(min(det, -1e-30), max(det, 1e-30), det >= 0.0);
    let t = origin - p0;
    let u = dot(t, q) / safe;
    let r = cross(t, e1);
    let v = dot(direction, r) / safe;
    return vec4<f32>(1.0 - u - v, u, v, sign(det));
}

fn interpolate(v0: VertexOutput, v1: VertexOutput, v2: VertexOutput, b: vec3<f32>) -> VertexOutput {
    var out: VertexOutput;
    // As gbuffer_unpack: no stage after this reads the clip position.
    out.clip_position = vec4<f32>(0.0);
    out.world_position = v0.world_position * b.x + v1.world_position * b.y + v2.world_position * b.z;
    out.world_normal = v0.world_normal * b.x + v1.world_normal * b.y + v2.world_normal * b.z;
    out.uv = v0.uv * b.x + v1.uv * b.y + v2.uv * b.z;
    out.world_tangent = v0.world_tangent * b.x + v1.world_tangent * b.y + v2.world_tangent * b.z;
    out.displaced_z = 0.0;
    return out;
}

fn interpolate_uv(v0: VertexOutput, v1: VertexOutput, v2: VertexOutput, b: vec4<f32>) -> vec2<f32> {
    return v0.uv * b.x + v1.uv * b.y + v2.uv * b.z;
}

@compute @workgroup_size(8, 8)
fn cs_shade_visibility(@builtin(global_invocation_id) id: vec3<u32>, @builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>) {
    let size = textureDimensions(gbuffer_b);
    let index = object.draw_index;
    let at = draw_pixel(index, id, group, local, size);
    if at.z == 0u {
        return;
    }
    let xy = at.xy;
    let pixel = vec2<i32>(xy);
    let ids = textureLoad(gbuffer_b, pixel, 0).xy;
    if !in_batch(ids.x, index) {
        return;
    }
    let entry = compute_draws[ids.x - 1u];
    let first = 3u * (entry.tiles.z + ids.y);
    // The batch's draws have consecutive indices and slots (frame::batches): the first one's slot
    // is object.slot.
    let slot = object.slot + (ids.x - 1u - index);
    let v0 = visibility_vertex(mesh_indices[first], slot);
    let v1 = visibility_vertex(mesh_indices[first + 1u], slot);
    let v2 = visibility_vertex(mesh_indices[first + 2u], slot);
    let p0 = v0.world_position;
    let p1 = v1.world_position;
    let p2 = v2.world_position;
    let centre = vec2<f32>(xy) + 0.5;
    let b = ray_barycentrics(centre, size, p0, p1, p2);
    // dpdx and dpdy as the hardware takes them across a 2×2 quad (fine derivatives): the
    // difference to the pixel's horizontal and vertical partners, the left or upper one
    // subtracted, on the triangle's plane extended.
    let partner = vec2<f32>(xy ^ vec2<u32>(1u)) + 0.5;
    let step = select(vec2<f32>(-1.0), vec2<f32>(1.0), (xy & vec2<u32>(1u)) == vec2<u32>(0u));
    let uv = interpolate_uv(v0, v1, v2, b);
    let bx = ray_barycentrics(vec2<f32>(partner.x, centre.y), size, p0, p1, p2);
    let by = ray_barycentrics(vec2<f32>(centre.x, partner.y), size, p0, p1, p2);
    let ddx = (interpolate_uv(v0, v1, v2, bx) - uv) * step.x;
    let ddy = (interpolate_uv(v0, v1, v2, by) - uv) * step.y;
    shade_store(pixel, interpolate(v0, v1, v2, b.xyz), b.w > 0.0, ddx, ddy);
}
