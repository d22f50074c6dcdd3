// The filter probe (relief_lab::stability::filter): one invocation per swept position fetches
// the x-weight, y-weight and value textures through the material sampler at mip 0, so the
// stability reference's bound on a filtered height is what this adapter's texture unit does.
@group(0) @binding(0) var weights_x: texture_2d<f32>;
@group(0) @binding(1) var weights_y: texture_2d<f32>;
@group(0) @binding(2) var values: texture_2d<f32>;
@group(0) @binding(3) var linear: sampler;
@group(0) @binding(4) var<storage, read> positions: array<vec2<f32>>;
@group(0) @binding(5) var<storage, read_write> fetched: array<vec4<f32>>;

@compute @workgroup_size(64)
fn cs_filter(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&positions) {
        return;
    }
    let uv = positions[id.x];
    fetched[id.x] = vec4<f32>(
        textureSampleLevel(weights_x, linear, uv, 0.0).r,
        textureSampleLevel(weights_y, linear, uv, 0.0).r,
        textureSampleLevel(values, linear, uv, 0.0).r,
        0.0,
    );
}
