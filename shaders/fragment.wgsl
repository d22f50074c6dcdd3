// Fragment entry points, the same for every method: the composed module's `method_hit` and
// `method_normal` (generated from the method's row of the method table) do the method's work.

// A back face of a closed mesh seen from outside its bounds (`object.cull_back`): always hidden
// behind the mesh's front faces, so it is discarded before the method runs instead of being
// shaded and overdrawn. Open meshes, silhouettes and eyes inside the bounds keep both sides.
fn hidden_back_face(front_facing: bool) -> bool {
    return object.cull_back != 0u && front_facing == (object.handedness < 0.0);
}

fn surface_at(input: VertexOutput, front_facing: bool) -> Surface {
    // Derivatives of the original UV, taken here in uniform control flow: the methods' UVs are
    // only piecewise smooth, and their loops cannot take implicit derivatives.
    return surface_from(input, front_facing, dpdx(input.uv), dpdy(input.uv));
}

// The lit colour, the probe record and the steps record come from the prelude (`shaded`,
// `probe_record`, `steps_record`): the compute path stores the same values.

@fragment
fn fs_shade(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    if hidden_back_face(front_facing) {
        discard;
    }
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    if !method_keep(s, hit) {
        discard;
    }
    return shaded(s, hit);
}

struct DepthFragment {
    @location(0) color: vec4<f32>,
    @builtin(frag_depth) depth: f32,
};

// fs_shade with the pixel depth offset: the depth of the marched point (variants with the
// `depth_offset` effect only, since writing depth turns off early depth testing).
@fragment
fn fs_shade_depth(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> DepthFragment {
    if hidden_back_face(front_facing) {
        discard;
    }
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    if !method_keep(s, hit) {
        discard;
    }
    return DepthFragment(shaded(s, hit), marched_depth(s, hit, input.clip_position.z));
}

// What the method computed, for `relief probe`: R, G = the UV it shaded with, B = its surface
// height z there, A = coverage and light: 0.5 + 0.5·visibility of the light (1 without
// self-shadowing; the clear colour 0 means no coverage). Non-finite values are written as 0.
@fragment
fn fs_probe(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    if hidden_back_face(front_facing) {
        discard;
    }
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    if !method_keep(s, hit) {
        discard;
    }
    return probe_record(s, hit);
}

// How hard the method worked, for `relief probe` and the accuracy report: R = the loop iterations
// of its hit (layers, cone steps and refinements; 0 for methods without a loop), G = the light's
// visibility, A = 1 (coverage; the clear colour is 0).
@fragment
fn fs_steps(input: VertexOutput, @builtin(front_facing) front_facing: bool) -> @location(0) vec4<f32> {
    if hidden_back_face(front_facing) {
        discard;
    }
    let s = surface_at(input, front_facing);
    let hit = method_hit(s);
    if !method_keep(s, hit) {
        discard;
    }
    return steps_record(s, hit);
}
