// The visibility buffer written by compute instead of the raster pipeline (the compute raster,
// crate::compute::raster): the same ids as fs_visibility (visibility_raster.wgsl) — per pixel
// the draw's index + 1 (0: no geometry) and the triangle's index in its draw's index span —
// nearest first, ties to the lower draw and triangle as the depth test's Less keeps the first
// drawn. Why: where fragment work runs on a few of the chip's units and compute on all of them,
// a frame of few triangles rasterises faster as per-pixel edge tests in compute than through
// the fixed-function pass (docs/gpu-timings.md has the measurement).
//
// Two entry points:
// - cs_raster_setup, one dispatch per batch (its mesh bound): an invocation per triangle and
//   instance transforms the triangle, drops what is off screen, edge-on, behind the near plane or
//   a culled back face, and appends its record: the perspective-correct edge functions and the
//   depth plane over NDC, its pixel bounds and its ids.
// - cs_raster, a workgroup per 16×16 tile: the records whose bounds meet the tile are gathered
//   in workgroup memory 256 at a time, then each invocation tests its pixel against them.
//
// Homogeneous rasterisation (Olano & Greer 1997): with the clip-space vertices' (x, y, w) as the
// columns of M, the pixel's NDC point p = (x, y, 1) gives μ = M⁻¹p, and the pixel's ray meets
// the triangle in front of the eye exactly where every μ ≥ 0 (and not all 0); its NDC depth is
// (z₀, z₁, z₂)·μ. No clipping is needed, and a triangle crossing the eye's plane is exact too.

// Per batch (a uniform at a dynamic offset, one 256-byte block a batch): x the first triangle of
// the batch's index span, y its triangles, z its draws (instances), w the record capacity.
struct RasterBatch {
    span: vec4<u32>,
    // x, y: the frame's size in pixels.
    size: vec4<u32>,
};

@group(3) @binding(20) var<storage, read> raster_vertices: array<vec4<f32>>;
@group(3) @binding(21) var<storage, read> raster_indices: array<u32>;
// Four vec4 a visible triangle: rows 0–2 the edge functions (μ₀, μ₁, μ₂ = row · (x, y, 1) in
// NDC) with the pixel bounds' corners in row 0's and row 1's w (x | y << 16, [lo, hi)), the
// draw's index + 1 in row 2's w; row 3 the depth plane and the triangle's index.
@group(3) @binding(22) var<storage, read_write> raster_triangles: array<vec4<f32>>;
// [0]: the records appended this frame (cleared before the pass).
@group(3) @binding(23) var<storage, read_write> raster_count: array<atomic<u32>>;
@group(3) @binding(24) var raster_ids: texture_storage_2d<rg32uint, write>;
@group(3) @binding(25) var<uniform> raster_batch: RasterBatch;

// Clip-space position of vertex `index` of the batch's mesh under object slot `slot`.
fn raster_clip(index: u32, slot: u32) -> vec4<f32> {
    let position = raster_vertices[index * 3u].xyz;
    return frame.view_proj * (slot_matrix(slot, 0u) * vec4<f32>(position, 1.0));
}

// The pixel bounds [lo, hi) of the part of the triangle in front of the near plane (clip z ≥ 0,
// where w ≥ near > 0): the triangle clipped by that plane, its corners projected.
fn raster_bounds(c: array<vec4<f32>, 3>, size: vec2<f32>) -> vec4<f32> {
    var lo = vec2<f32>(3.0e38);
    var hi = vec2<f32>(-3.0e38);
    for (var k = 0u; k < 3u; k++) {
        let a = c[k];
        let b = c[(k + 1u) % 3u];
        var points = array<vec4<f32>, 2>(a, a);
        var n = 0u;
        if a.z >= 0.0 {
            n = 1u;
        }
        if (a.z >= 0.0) != (b.z >= 0.0) {
            points[n] = mix(a, b, a.z / (a.z - b.z));
            n += 1u;
        }
        for (var i = 0u; i < n; i++) {
            let q = points[i];
            let ndc = q.xy / max(q.w, 1e-30);
            let pixel = vec2<f32>((ndc.x * 0.5 + 0.5) * size.x, (0.5 - ndc.y * 0.5) * size.y);
            lo = min(lo, pixel);
            hi = max(hi, pixel);
        }
    }
    // One pixel wider each way: the bounds only cull, the edge functions decide.
    return vec4<f32>(clamp(floor(lo) - 1.0, vec2<f32>(0.0), size), clamp(ceil(hi) + 1.0, vec2<f32>(0.0), size));
}

fn finite(v: f32) -> bool {
    return abs(v) <= 3.4e38;
}

@compute @workgroup_size(64)
fn cs_raster_setup(@builtin(workgroup_id) group: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let span = raster_batch.span;
    let n = (group.y * groups.x + group.x) * 64u + lane;
    if span.y == 0u || n >= span.y * span.z {
        return;
    }
    let triangle = n % span.y;
    let instance = n / span.y;
    let slot = object.slot + instance;
    let first = 3u * (span.x + triangle);
    let c = array<vec4<f32>, 3>(
        raster_clip(raster_indices[first], slot),
        raster_clip(raster_indices[first + 1u], slot),
        raster_clip(raster_indices[first + 2u], slot),
    );
    // Wholly outside one plane of the view volume (also what is not finite: NaN fails every test).
    var outside = false;
    for (var axis = 0u; axis < 2u; axis++) {
        outside = outside || (c[0][axis] > c[0].w && c[1][axis] > c[1].w && c[2][axis] > c[2].w);
        outside = outside || (c[0][axis] < -c[0].w && c[1][axis] < -c[1].w && c[2][axis] < -c[2].w);
    }
    outside = outside || (c[0].z < 0.0 && c[1].z < 0.0 && c[2].z < 0.0);
    outside = outside || (c[0].z > c[0].w && c[1].z > c[1].w && c[2].z > c[2].w);
    let m = mat3x3<f32>(c[0].xyw, c[1].xyw, c[2].xyw);
    let det = determinant(m);
    if outside || !(abs(det) > 0.0) || !finite(det) {
        return;
    }
    // Counter-clockwise in NDC (det > 0) is front facing, wgpu's default; a mirroring transform
    // flips it (fragment.wgsl's hidden_back_face).
    if object.cull_back != 0u && (det > 0.0) == (object.handedness < 0.0) {
        return;
    }
    // M⁻¹ = adj(M) / det: its rows are the edge functions over (x, y, 1).
    let e0 = cross(m[1], m[2]) / det;
    let e1 = cross(m[2], m[0]) / det;
    let e2 = cross(m[0], m[1]) / det;
    let z = vec3<f32>(c[0].z, c[1].z, c[2].z);
    let depth = z.x * e0 + z.y * e1 + z.z * e2;
    let size = vec2<f32>(raster_batch.size.xy);
    let bounds = vec4<u32>(raster_bounds(c, size));
    if bounds.x >= bounds.z || bounds.y >= bounds.w || !all(abs(depth) <= vec3<f32>(3.4e38)) {
        return;
    }
    let at = atomicAdd(&raster_count[0], 1u);
    if at >= span.w {
        return;
    }
    let draw = object.draw_index + instance + 1u;
    raster_triangles[4u * at] = vec4<f32>(e0, bitcast<f32>(bounds.x | (bounds.y << 16u)));
    raster_triangles[4u * at + 1u] = vec4<f32>(e1, bitcast<f32>(bounds.z | (bounds.w << 16u)));
    raster_triangles[4u * at + 2u] = vec4<f32>(e2, bitcast<f32>(draw));
    raster_triangles[4u * at + 3u] = vec4<f32>(depth, bitcast<f32>(triangle));
}

const RASTER_TILE: u32 = 16u;
const RASTER_BATCH: u32 = 256u;

var<workgroup> raster_total: u32;
var<workgroup> raster_listed: atomic<u32>;
var<workgroup> raster_listed_n: u32;
var<workgroup> raster_list: array<u32, 256>;

fn unpack_corner(v: f32) -> vec2<u32> {
    let bits = bitcast<u32>(v);
    return vec2<u32>(bits & 0xffffu, bits >> 16u);
}

@compute @workgroup_size(16, 16)
fn cs_raster(@builtin(workgroup_id) group: vec3<u32>, @builtin(local_invocation_id) local: vec3<u32>, @builtin(local_invocation_index) lane: u32) {
    let size = textureDimensions(raster_ids);
    let tile_lo = group.xy * RASTER_TILE;
    let tile_hi = tile_lo + RASTER_TILE;
    let xy = tile_lo + local.xy;
    let ndc = vec3<f32>(
        (f32(xy.x) + 0.5) / f32(size.x) * 2.0 - 1.0,
        1.0 - (f32(xy.y) + 0.5) / f32(size.y) * 2.0,
        1.0,
    );
    var best_depth = 1.0;
    var best = vec2<u32>(0u);
    if lane == 0u {
        raster_total = min(atomicLoad(&raster_count[0]), arrayLength(&raster_triangles) / 4u);
    }
    let total = workgroupUniformLoad(&raster_total);
    for (var base = 0u; base < total; base += RASTER_BATCH) {
        if lane == 0u {
            atomicStore(&raster_listed, 0u);
        }
        workgroupBarrier();
        let index = base + lane;
        if index < total {
            let lo = unpack_corner(raster_triangles[4u * index].w);
            let hi = unpack_corner(raster_triangles[4u * index + 1u].w);
            if all(lo < tile_hi) && all(hi > tile_lo) {
                raster_list[atomicAdd(&raster_listed, 1u)] = index;
            }
        }
        workgroupBarrier();
        if lane == 0u {
            raster_listed_n = atomicLoad(&raster_listed);
        }
        let listed = workgroupUniformLoad(&raster_listed_n);
        for (var k = 0u; k < listed; k++) {
            let at = 4u * raster_list[k];
            let r0 = raster_triangles[at];
            let r1 = raster_triangles[at + 1u];
            let r2 = raster_triangles[at + 2u];
            let mu = vec3<f32>(dot(r0.xyz, ndc), dot(r1.xyz, ndc), dot(r2.xyz, ndc));
            if any(mu < vec3<f32>(0.0)) || mu.x + mu.y + mu.z <= 0.0 {
                continue;
            }
            let r3 = raster_triangles[at + 3u];
            let depth = dot(r3.xyz, ndc);
            let ids = vec2<u32>(bitcast<u32>(r2.w), bitcast<u32>(r3.w));
            // The depth test's Less against a clear of 1, and the first drawn on a tie.
            let nearer = depth < best_depth || (depth == best_depth && best.x != 0u && (ids.x < best.x || (ids.x == best.x && ids.y < best.y)));
            if depth >= 0.0 && nearer {
                best_depth = depth;
                best = ids;
            }
        }
        workgroupBarrier();
    }
    if all(xy < size) {
        textureStore(raster_ids, vec2<i32>(xy), vec4<u32>(best, 0u, 0u));
    }
}
