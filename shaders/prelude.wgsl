// The shared prelude of every relief shader: bindings, the tangent frame, safe math, lighting,
// and the two structs every shading method speaks (`Surface` in, `Hit` out).
//
// The renderer composes one module per shading method: the uniform structs generated from their
// Rust mirrors, this file, every method family file (`flat.wgsl`, `march.wgsl`, ...), two glue
// functions naming the method's row of the method table, then `vertex.wgsl` and `fragment.wgsl`.
// A compute entry point can include the same files and call the same method functions.
//
// Conventions (ARCHITECTURE.md): UVs are in texture space (origin top-left, v down). The tangent
// frame is MikkTSpace's: T points along increasing u, B = T.w * cross(N, T) along increasing OBJ v,
// which is *decreasing* texture v. Normal maps are OpenGL style (+Y along B). Heights: white = high,
// and the surface lies at z = s·h + b along the normal, in UV units.

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var<uniform> material: MaterialParams;
@group(2) @binding(1) var material_sampler: sampler;
@group(2) @binding(2) var albedo_map: texture_2d<f32>;
@group(2) @binding(3) var normal_map: texture_2d<f32>;
@group(2) @binding(4) var height_map: texture_2d<f32>;
@group(2) @binding(5) var<uniform> method: MethodParams;
// Relaxed cone ratios (cone.wgsl), read with textureLoad only: R32Float is not filterable.
@group(2) @binding(6) var cone_map: texture_2d<f32>;
// The exact tracer's height pyramid (exact.wgsl): largest and smallest height per block of cells.
@group(2) @binding(7) var height_pyramid: texture_2d<f32>;

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // xyz: world tangent; w: handedness (zero when the layout has no tangents).
    @location(3) world_tangent: vec4<f32>,
    // The reference grid's displacement z = s·h + b at this point (UV units); 0 on flat surfaces.
    @location(4) displaced_z: f32,
    // The surface stages' instance index (the draw's object slot; 0 elsewhere): in an instanced
    // call of several draws, the compute path's raster pass tells them apart by it.
    @location(5) @interpolate(flat) instance: u32,
};

// A unit vector even from a zero or non-finite input, so one bad vertex cannot spread NaN.
fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let length_squared = dot(v, v);
    // NaN fails every comparison, so it lands in the fallback; the upper bound rejects infinities.
    if !(length_squared > 1e-20 && length_squared < 1e30) {
        return fallback;
    }
    return v * inverseSqrt(length_squared);
}

// `value` when it is a finite number, else `fallback` (NaN fails both comparisons).
fn finite_or(value: f32, fallback: f32) -> f32 {
    return select(fallback, value, abs(value) < 3.0e38);
}

struct TangentFrame {
    tangent: vec3<f32>,
    bitangent: vec3<f32>,
    normal: vec3<f32>,
};

// The interpolated normal, turned towards the viewer on back faces: surfaces are drawn
// two-sided, so an open OBJ (a Cornell box seen from outside) shades its inner walls correctly
// (closed meshes seen from outside skip their back faces: `hidden_back_face`, fragment.wgsl).
fn surface_normal(input: VertexOutput, front_facing: bool) -> vec3<f32> {
    let normal = safe_normalize(input.world_normal, vec3<f32>(0.0, 0.0, 1.0));
    let mirrored = object.handedness < 0.0;
    return select(-normal, normal, front_facing != mirrored);
}

// Re-orthogonalises the interpolated frame (Gram-Schmidt): interpolation shortens and skews it.
fn tangent_frame(input: VertexOutput, front_facing: bool) -> TangentFrame {
    var frame_out: TangentFrame;
    let normal = surface_normal(input, front_facing);
    let t = input.world_tangent.xyz;
    let projected = t - normal * dot(normal, t);
    let helper = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(normal.x) > 0.9);
    let fallback = normalize(cross(helper, normal));
    // A tangent (nearly) parallel to the normal leaves only rounding residue after the
    // projection (about 1e-8 of its length in f32): that residue is no direction, so below
    // 1e-4 of the tangent's length (0.006°) the fallback is taken.
    let usable = dot(projected, projected) > 1e-8 * dot(t, t);
    let tangent = select(fallback, safe_normalize(projected, fallback), usable);
    let handedness = select(1.0, -1.0, input.world_tangent.w < 0.0) * select(1.0, -1.0, object.handedness < 0.0);
    frame_out.normal = normal;
    frame_out.tangent = tangent;
    frame_out.bitangent = handedness * cross(normal, tangent);
    return frame_out;
}

fn view_direction(world_position: vec3<f32>) -> vec3<f32> {
    return safe_normalize(frame.camera_position.xyz - world_position, vec3<f32>(0.0, 0.0, 1.0));
}

// The unit vector from `world_position` towards the light (`fallback` where it has no
// direction). light_position.w is 1 for a point light at xyz and 0 for a directional light whose
// xyz is already the direction towards it, so one expression serves both.
fn light_direction(world_position: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    return safe_normalize(frame.light_position.xyz - world_position * frame.light_position.w, fallback);
}

// Blinn-Phong with a point or directional light and a little ambient; `albedo` is linear.
// `visibility` scales the light's direct part (1 = lit, 0 = in shadow; ambient stays).
fn shade(albedo: vec3<f32>, normal: vec3<f32>, world_position: vec3<f32>, visibility: f32) -> vec4<f32> {
    let light_dir = light_direction(world_position, normal);
    let view_dir = view_direction(world_position);
    let half_dir = safe_normalize(light_dir + view_dir, normal);
    // clamp() of a NaN is implementation-defined in WGSL: read a non-finite visibility as lit.
    let lit_share = clamp(finite_or(visibility, 1.0), 0.0, 1.0);
    let diffuse = max(dot(normal, light_dir), 0.0) * lit_share;
    // pow is exp2(y·log2 x) on GPUs: an infinite exponent at the highlight's peak is 0·∞.
    let exponent = clamp(finite_or(material.specular.x, 32.0), 1.0, 1e4);
    let specular = select(0.0, pow(max(dot(normal, half_dir), 0.0), exponent), diffuse > 0.0) * lit_share;
    let ambient = frame.light_color.a;
    let lit = albedo * (ambient + diffuse * frame.light_color.rgb)
        + frame.light_color.rgb * specular * material.specular.y;
    return vec4<f32>(lit, 1.0);
}

fn albedo_at(uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>) -> vec3<f32> {
    return textureSampleGrad(albedo_map, material_sampler, uv, ddx, ddy).rgb * material.base_color.rgb;
}

// The normal map's tangent-space normal, brought into world space through the TBN frame.
fn mapped_normal(tbn: TangentFrame, uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>) -> vec3<f32> {
    let encoded = textureSampleGrad(normal_map, material_sampler, uv, ddx, ddy).xyz;
    let n = encoded * 2.0 - 1.0;
    return safe_normalize(tbn.tangent * n.x + tbn.bitangent * n.y + tbn.normal * n.z, tbn.normal);
}

// What a shading method is given: the rasterised point of the face, with the UV derivatives taken
// once before any loop (fetches inside loops pass them explicitly: implicit derivatives are
// undefined in non-uniform control flow, and naga does not check uniformity).
struct Surface {
    uv: vec2<f32>,
    ddx: vec2<f32>,
    ddy: vec2<f32>,
    tbn: TangentFrame,
    // The unit vector towards the eye in tangent space: x along T, y along B, z along N.
    view_ts: vec3<f32>,
    world_position: vec3<f32>,
    displaced_z: f32,
};

// The Surface of an interpolated point with the UV derivatives given (the fragment stage takes
// them with dpdx/dpdy; compute entry points pass their own).
fn surface_from(input: VertexOutput, front_facing: bool, ddx: vec2<f32>, ddy: vec2<f32>) -> Surface {
    let tbn = tangent_frame(input, front_facing);
    let view_dir = view_direction(input.world_position);
    let view_ts = vec3<f32>(dot(view_dir, tbn.tangent), dot(view_dir, tbn.bitangent), dot(view_dir, tbn.normal));
    return Surface(input.uv, ddx, ddy, tbn, view_ts, input.world_position, input.displaced_z);
}

// What a shading method found: the UV to shade with, its estimate of the surface height z there
// (UV units), and how many loop iterations it took.
struct Hit {
    uv: vec2<f32>,
    z: f32,
    steps: u32,
};

// The largest |s| and |b| the shaders take, in UV units: a relief a thousand texture widths deep.
// Beyond it the march's z·d overflows f32 at grazing views (s ≈ 1.7e37 did).
const MAX_RELIEF: f32 = 1000.0;

// The method's scale and bias with non-finite values replaced by 0 and magnitudes clamped to
// MAX_RELIEF (the CPU sanitises them too; this keeps a shader fed by anything else finite).
fn height_scale() -> f32 {
    return clamp(finite_or(method.scale, 0.0), -MAX_RELIEF, MAX_RELIEF);
}

fn height_bias() -> f32 {
    return clamp(finite_or(method.bias, 0.0), -MAX_RELIEF, MAX_RELIEF);
}

// The mip level of the height map that the original UV's footprint selects, as the material
// sampler would (isotropic: the longer derivative, in texels), fractional. 0 where the map is
// magnified or the derivatives are not numbers.
fn footprint_lod(s: Surface) -> f32 {
    let size = vec2<f32>(textureDimensions(height_map, 0));
    let dx = s.ddx * size;
    let dy = s.ddy * size;
    let rho2 = max(dot(dx, dx), dot(dy, dy));
    return select(0.0, 0.5 * log2(rho2), rho2 > 1.0 && rho2 < 3.0e38);
}

// The level the marches fetch their heights at, taken once per pixel: the footprint's, rounded
// down to a whole level. The loops sample with it (textureSampleLevel), which GPUs run faster
// than a fetch with explicit gradients, and a whole level is one bilinear fetch where a fraction
// blends two (twice the filtering); the heights come from the finer level, the truth's side.
// The soft shadow keeps the footprint's own level: it starts on the surface as surface_z filters
// it, and must march the same heights.
fn height_lod(s: Surface) -> f32 {
    return floor(footprint_lod(s));
}

// The surface height z = s·h + b at `uv`, with the explicit gradients of the original UV.
fn surface_z(uv: vec2<f32>, s: Surface) -> f32 {
    let h = textureSampleGrad(height_map, material_sampler, uv, s.ddx, s.ddy).r;
    return height_scale() * h + height_bias();
}

// Tangent-space directions → texture-space UV directions: B points to decreasing texture v.
fn to_texture_space(v: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(v.x, -v.y);
}

// What the entry points store, shared by the fragment and compute paths. `method_light`,
// `method_keep` and `method_normal` are the variant's glue: constants where an effect is off.

// The lit colour (linear).
fn shaded(s: Surface, hit: Hit) -> vec4<f32> {
    let normal = method_normal(s, hit.uv);
    return shade(albedo_at(hit.uv, s.ddx, s.ddy), normal, s.world_position, method_light(s, hit));
}

// The probe record: R, G = the UV the method shaded with, B = its height z there, A = coverage
// and light, 0.5 + 0.5·visibility (1 without self-shadowing; 0 is no coverage). Non-finite
// values are written as 0.
fn probe_record(s: Surface, hit: Hit) -> vec4<f32> {
    let light = clamp(finite_or(method_light(s, hit), 1.0), 0.0, 1.0);
    return vec4<f32>(finite_or(hit.uv.x, 0.0), finite_or(hit.uv.y, 0.0), finite_or(hit.z, 0.0), 0.5 + 0.5 * light);
}

// The loop iterations of the hit (R), the light's visibility (G), coverage (A = 1).
fn steps_record(s: Surface, hit: Hit) -> vec4<f32> {
    return vec4<f32>(f32(hit.steps), clamp(finite_or(method_light(s, hit), 1.0), 0.0, 1.0), 0.0, 1.0);
}
