// Fragment entry points, the same for every method: the composed module's `method_hit` and
// `method_normal` (generated from the method's row of the method table) do the method's work.

fn surface_at(input: VertexOutput, front_facing: bool) -> Surface {
    let tbn = tangent_frame(input, front_facing);
    let view_dir = view_direction(input.world_position);
    let view_ts = vec3<f32>(dot(view_dir, tbn.tangent), dot(view_dir, tbn.bitangent), dot(view_dir, tbn.normal));
    // Derivatives of the original UV, taken here in uniform control flow: the methods' UVs are
    // only piecewise smooth, and their loops cannot take implicit derivatives.
    return Surface(input.uv, dpdx(input.uv), dpdy(input.uv), tbn, view_ts, input.world_position, input.displaced_z);
}

// The lit colour.
@fragment
fn fs_shade(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    let normal = method_normal(s, hit.uv);
    return shade(albedo_at(hit.uv, s.ddx, s.ddy), normal, input.world_position);
}

// What the method computed, for `relief probe`: R, G = the UV it shaded with, B = its surface
// height z there, A = 1 (coverage; the clear colour is 0). Non-finite values are written as 0.
@fragment
fn fs_probe(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    return vec4<f32>(finite_or(hit.uv.x, 0.0), finite_or(hit.uv.y, 0.0), finite_or(hit.z, 0.0), 1.0);
}
