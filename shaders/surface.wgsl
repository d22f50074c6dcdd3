// Surface shading for every relief shading method.
//
// One vertex entry point per vertex layout and one fragment entry point per shading method:
// `relief-render`'s variant table names them, so a pipeline binds exactly the textures its
// entry point reads and nothing else.
//
// Conventions (ARCHITECTURE.md): UVs are in texture space (origin top-left, v down). The tangent
// frame is MikkTSpace's: T points along increasing u, B = T.w * cross(N, T) along increasing OBJ v,
// which is *decreasing* texture v. Normal maps are OpenGL style (+Y along B). Heights: white = high.

struct Frame {
    view_proj: mat4x4<f32>,
    camera_position: vec4<f32>,
    // xyz: world position of the point light.
    light_position: vec4<f32>,
    // rgb: light colour; a: ambient strength.
    light_color: vec4<f32>,
};

struct Object {
    model: mat4x4<f32>,
    // Inverse-transpose of the model matrix, so normals stay perpendicular under non-uniform scale.
    normal_matrix: mat4x4<f32>,
    // x: +1, or -1 when the model matrix mirrors (negative determinant). A mirror flips the
    // screen winding of every triangle and the sign of cross(N, T).
    orientation: vec4<f32>,
};

struct MaterialParams {
    base_color: vec4<f32>,
    // x: parallax scale s, y: parallax bias b, z: specular exponent, w: specular strength.
    parallax_and_specular: vec4<f32>,
};

@group(0) @binding(0) var<uniform> frame: Frame;
@group(1) @binding(0) var<uniform> object: Object;
@group(2) @binding(0) var<uniform> material: MaterialParams;
@group(2) @binding(1) var material_sampler: sampler;
@group(2) @binding(2) var albedo_map: texture_2d<f32>;
@group(2) @binding(3) var normal_map: texture_2d<f32>;
@group(2) @binding(4) var height_map: texture_2d<f32>;

struct VertexInput {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
};

struct VertexOutput {
    @builtin(position) clip_position: vec4<f32>,
    @location(0) world_position: vec3<f32>,
    @location(1) world_normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
    // xyz: world tangent; w: handedness (zero when the layout has no tangents).
    @location(3) world_tangent: vec4<f32>,
};

fn transform_vertex(input: VertexInput, tangent: vec4<f32>) -> VertexOutput {
    var out: VertexOutput;
    let world = object.model * vec4<f32>(input.position, 1.0);
    out.clip_position = frame.view_proj * world;
    out.world_position = world.xyz;
    out.world_normal = (object.normal_matrix * vec4<f32>(input.normal, 0.0)).xyz;
    out.uv = input.uv;
    out.world_tangent = vec4<f32>((object.model * vec4<f32>(tangent.xyz, 0.0)).xyz, tangent.w);
    return out;
}

@vertex
fn vs_position_normal_uv(input: VertexInput) -> VertexOutput {
    return transform_vertex(input, vec4<f32>(0.0));
}

@vertex
fn vs_position_normal_uv_tangent(input: VertexInput, @location(3) tangent: vec4<f32>) -> VertexOutput {
    return transform_vertex(input, tangent);
}

// A unit vector even from a zero or non-finite input, so one bad vertex cannot spread NaN.
fn safe_normalize(v: vec3<f32>, fallback: vec3<f32>) -> vec3<f32> {
    let length_squared = dot(v, v);
    // NaN fails every comparison, so it lands in the fallback; the upper bound rejects infinities.
    if !(length_squared > 1e-20 && length_squared < 1e30) {
        return fallback;
    }
    return v * inverseSqrt(length_squared);
}

struct TangentFrame {
    tangent: vec3<f32>,
    bitangent: vec3<f32>,
    normal: vec3<f32>,
};

// The interpolated normal, turned towards the viewer on back faces: surfaces are drawn
// two-sided, so an open OBJ (a Cornell box seen from outside) shades its inner walls correctly.
fn surface_normal(input: VertexOutput, front_facing: bool) -> vec3<f32> {
    let normal = safe_normalize(input.world_normal, vec3<f32>(0.0, 0.0, 1.0));
    let mirrored = object.orientation.x < 0.0;
    return select(-normal, normal, front_facing != mirrored);
}

// Re-orthogonalises the interpolated frame (Gram-Schmidt): interpolation shortens and skews it.
fn tangent_frame(input: VertexOutput, front_facing: bool) -> TangentFrame {
    var frame_out: TangentFrame;
    let normal = surface_normal(input, front_facing);
    let projected = input.world_tangent.xyz - normal * dot(normal, input.world_tangent.xyz);
    let helper = select(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), abs(normal.x) > 0.9);
    let tangent = safe_normalize(projected, normalize(cross(helper, normal)));
    let handedness = select(1.0, -1.0, input.world_tangent.w < 0.0) * select(1.0, -1.0, object.orientation.x < 0.0);
    frame_out.normal = normal;
    frame_out.tangent = tangent;
    frame_out.bitangent = handedness * cross(normal, tangent);
    return frame_out;
}

fn view_direction(world_position: vec3<f32>) -> vec3<f32> {
    return safe_normalize(frame.camera_position.xyz - world_position, vec3<f32>(0.0, 0.0, 1.0));
}

// Blinn-Phong with a point light and a little ambient; `albedo` is linear.
fn shade(albedo: vec3<f32>, normal: vec3<f32>, world_position: vec3<f32>) -> vec4<f32> {
    let to_light = frame.light_position.xyz - world_position;
    let light_dir = safe_normalize(to_light, normal);
    let view_dir = view_direction(world_position);
    let half_dir = safe_normalize(light_dir + view_dir, normal);
    let diffuse = max(dot(normal, light_dir), 0.0);
    let exponent = max(material.parallax_and_specular.z, 1.0);
    let specular = select(0.0, pow(max(dot(normal, half_dir), 0.0), exponent), diffuse > 0.0);
    let ambient = frame.light_color.a;
    let lit = albedo * (ambient + diffuse * frame.light_color.rgb)
        + frame.light_color.rgb * specular * material.parallax_and_specular.w;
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

// Offset limiting (Welsh 2004): t_n = t_0 + (h·s + b)·v.xy, with v the unit view vector in tangent
// space. There is deliberately no division by v.z: that keeps the offset bounded at grazing angles.
// The result is in texture space, so the bitangent component flips sign (B points to decreasing v).
fn parallax_offset_uv(tbn: TangentFrame, view_dir: vec3<f32>, uv: vec2<f32>, ddx: vec2<f32>, ddy: vec2<f32>) -> vec2<f32> {
    let view_tangent_space = vec3<f32>(dot(view_dir, tbn.tangent), dot(view_dir, tbn.bitangent), dot(view_dir, tbn.normal));
    let height = textureSampleGrad(height_map, material_sampler, uv, ddx, ddy).r;
    let scaled = height * material.parallax_and_specular.x + material.parallax_and_specular.y;
    return uv + scaled * vec2<f32>(view_tangent_space.x, -view_tangent_space.y);
}

@fragment
fn fs_flat(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let normal = surface_normal(input, front_facing);
    let ddx = dpdx(input.uv);
    let ddy = dpdy(input.uv);
    return shade(albedo_at(input.uv, ddx, ddy), normal, input.world_position);
}

@fragment
fn fs_normal_mapped(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let tbn = tangent_frame(input, front_facing);
    let ddx = dpdx(input.uv);
    let ddy = dpdy(input.uv);
    let normal = mapped_normal(tbn, input.uv, ddx, ddy);
    return shade(albedo_at(input.uv, ddx, ddy), normal, input.world_position);
}

@fragment
fn fs_parallax_offset(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let tbn = tangent_frame(input, front_facing);
    // Derivatives of the original UV: the offset UV is only piecewise smooth, and later methods
    // sample inside loops where implicit derivatives are undefined.
    let ddx = dpdx(input.uv);
    let ddy = dpdy(input.uv);
    let uv = parallax_offset_uv(tbn, view_direction(input.world_position), input.uv, ddx, ddy);
    let normal = mapped_normal(tbn, uv, ddx, ddy);
    return shade(albedo_at(uv, ddx, ddy), normal, input.world_position);
}
