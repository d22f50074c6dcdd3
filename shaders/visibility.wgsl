// The object blocks again, as storage: one 256-byte slot per draw of the frame (the stride of
// the dynamic uniform offsets, `OBJECT_UNIFORM_STRIDE`), read by the surface vertex stages at
// their instance index, so consecutive draws of one mesh, material and variant are one instanced
// draw call, and by the visibility buffer's compute pass at the pixel's draw, so one dispatch
// shades such a batch. Each slot starts with the `Object` block's model and normal matrices
// (4 vec4 each).
@group(1) @binding(1) var<storage, read> object_slots: array<vec4<f32>>;
const OBJECT_SLOT_VEC4S: u32 = 16u;

fn slot_matrix(slot: u32, first: u32) -> mat4x4<f32> {
    let at = slot * OBJECT_SLOT_VEC4S + first;
    return mat4x4<f32>(object_slots[at], object_slots[at + 1u], object_slots[at + 2u], object_slots[at + 3u]);
}

// The vertex stage's transform of one surface vertex (vs_surface, vs_surface_tangent, the
// reference's grid through transform_vertex), here among the shared functions because the
// visibility buffer's compute pass (cs_shade_visibility) transforms the triangle's vertices with
// it again: both paths interpolate the same per-vertex values.
fn transform_vertex_by(model: mat4x4<f32>, normal_matrix: mat4x4<f32>, position: vec3<f32>, normal: vec3<f32>, uv: vec2<f32>, tangent: vec4<f32>, displaced_z: f32) -> VertexOutput {
    var out: VertexOutput;
    let world = model * vec4<f32>(position, 1.0);
    out.clip_position = frame.view_proj * world;
    out.world_position = world.xyz;
    out.world_normal = (normal_matrix * vec4<f32>(normal, 0.0)).xyz;
    out.uv = uv;
    out.world_tangent = vec4<f32>((model * vec4<f32>(tangent.xyz, 0.0)).xyz, tangent.w);
    out.displaced_z = displaced_z;
    return out;
}

// The compute shading path's G-buffer: what the thin raster pass (gbuffer.wgsl) keeps of each
// pixel so the compute pass (compute.wgsl) can rebuild the fragment stage's input exactly enough
// to run the same method functions. Two Rgba32Uint targets, 32 bytes a pixel (WebGPU's default
// colour-attachment budget); the world position comes back from the depth buffer.
//
// A: uv.x, uv.y (f32 bits: UVs of tiled floors need all 24 bits), dpdx(uv) and dpdy(uv) as two
//    f16 pairs (mip selection needs their size, not their last bits).
// B: the interpolated normal and tangent, normalised and octahedron-encoded in 2 × 16-bit snorm
//    each (about 5e-5 rad); flags: bit 0 front facing, bit 1 negative tangent handedness, bit 2
//    the vertex tangent was usable (non-zero, finite), bits 16–31 the draw's index + 1 (0: no
//    geometry).

fn oct_wrap(v: vec2<f32>) -> vec2<f32> {
    return (1.0 - abs(v.yx)) * select(vec2<f32>(-1.0), vec2<f32>(1.0), v >= vec2<f32>(0.0));
}

// A unit vector (zero or non-finite input: +Z) in the octahedral square [−1, 1]².
fn oct_encode(n: vec3<f32>) -> vec2<f32> {
    let unit = safe_normalize(n, vec3<f32>(0.0, 0.0, 1.0));
    let p = unit.xy / (abs(unit.x) + abs(unit.y) + abs(unit.z));
    return select(oct_wrap(p), p, unit.z >= 0.0);
}

fn oct_decode(e: vec2<f32>) -> vec3<f32> {
    var n = vec3<f32>(e.x, e.y, 1.0 - abs(e.x) - abs(e.y));
    let t = clamp(-n.z, 0.0, 1.0);
    n.x = n.x + select(t, -t, n.x >= 0.0);
    n.y = n.y + select(t, -t, n.y >= 0.0);
    return normalize(n);
}

const GBUFFER_FRONT: u32 = 1u;
const GBUFFER_LEFT_HANDED: u32 = 2u;
const GBUFFER_HAS_TANGENT: u32 = 4u;

fn gbuffer_pack(input: VertexOutput, front_facing: bool, ddx: vec2<f32>, ddy: vec2<f32>, draw: u32) -> array<vec4<u32>, 2> {
    let a = vec4<u32>(bitcast<u32>(input.uv.x), bitcast<u32>(input.uv.y), pack2x16float(ddx), pack2x16float(ddy));
    let t = input.world_tangent.xyz;
    let t_len = dot(t, t);
    let has_tangent = t_len > 1e-20 && t_len < 1e30;
    var flags = select(0u, GBUFFER_FRONT, front_facing);
    flags = flags | select(0u, GBUFFER_LEFT_HANDED, input.world_tangent.w < 0.0);
    flags = flags | select(0u, GBUFFER_HAS_TANGENT, has_tangent);
    flags = flags | ((draw + 1u) << 16u);
    let b = vec4<u32>(pack2x16snorm(oct_encode(input.world_normal)), pack2x16snorm(oct_encode(t)), flags, 0u);
    return array<vec4<u32>, 2>(a, b);
}

struct GBufferPixel {
    input: VertexOutput,
    front_facing: bool,
    ddx: vec2<f32>,
    ddy: vec2<f32>,
    // The draw's index + 1; 0 where no geometry was drawn.
    draw: u32,
};

// The fragment input rebuilt from the G-buffer and the pixel's world position.
fn gbuffer_unpack(a: vec4<u32>, b: vec4<u32>, world_position: vec3<f32>) -> GBufferPixel {
    var input: VertexOutput;
    input.clip_position = vec4<f32>(0.0);
    input.world_position = world_position;
    input.uv = vec2<f32>(bitcast<f32>(a.x), bitcast<f32>(a.y));
    input.world_normal = oct_decode(unpack2x16snorm(b.x));
    let flags = b.z;
    let has_tangent = (flags & GBUFFER_HAS_TANGENT) != 0u;
    let handed = select(1.0, -1.0, (flags & GBUFFER_LEFT_HANDED) != 0u);
    // A mesh without tangents hands the fragment stage (0, 0, 0, 0): keep that, so the tangent
    // frame takes the same fallback on both paths.
    input.world_tangent = select(vec4<f32>(0.0), vec4<f32>(oct_decode(unpack2x16snorm(b.y)), handed), has_tangent);
    input.displaced_z = 0.0;
    return GBufferPixel(input, (flags & GBUFFER_FRONT) != 0u, unpack2x16float(a.z), unpack2x16float(a.w), flags >> 16u);
}
