// The exact tracer's height pyramid (relief_material::pyramid describes it; exact.wgsl reads it),
// built on the GPU from the uploaded height map: one dispatch per level. Red holds a cell's
// largest height, green its smallest (f16 like the heights, so exact); padding cells (level 0 is
// padded to powers of two) are empty, below every ray and above none.
const EMPTY: f32 = 32768.0;

@group(0) @binding(0) var source: texture_2d<f32>;
@group(0) @binding(1) var level_out: texture_storage_2d<rgba16float, write>;

// Level 0: cell (i, j) is the bilinear patch between the texels (i, j), (i+1, j), (i, j+1) and
// (i+1, j+1), wrapping as the sampler repeats; a patch's extremes are at its corners.
@compute @workgroup_size(8, 8)
fn cs_pyramid_base(@builtin(global_invocation_id) id: vec3<u32>) {
    let out_size = textureDimensions(level_out);
    if any(id.xy >= out_size) {
        return;
    }
    let size = textureDimensions(source, 0);
    var cell = vec2<f32>(-EMPTY, EMPTY);
    if all(id.xy < size) {
        let next = (id.xy + vec2<u32>(1u)) % size;
        let a = textureLoad(source, id.xy, 0).r;
        let b = textureLoad(source, vec2<u32>(next.x, id.y), 0).r;
        let c = textureLoad(source, vec2<u32>(id.x, next.y), 0).r;
        let d = textureLoad(source, next, 0).r;
        cell = vec2<f32>(max(max(a, b), max(c, d)), min(min(a, b), min(c, d)));
    }
    textureStore(level_out, id.xy, vec4<f32>(cell, 0.0, 0.0));
}

// Level k: the extremes of the 2×2 cells of level k − 1 below each cell (those that exist: a
// level of width 1 has one column). `source` views levels 0 to k − 1 and the last is read.
@compute @workgroup_size(8, 8)
fn cs_pyramid_level(@builtin(global_invocation_id) id: vec3<u32>) {
    let out_size = textureDimensions(level_out);
    if any(id.xy >= out_size) {
        return;
    }
    let level = i32(textureNumLevels(source)) - 1;
    let below = textureDimensions(source, level);
    var cell = vec2<f32>(-EMPTY, EMPTY);
    for (var k = 0u; k < 4u; k = k + 1u) {
        let child = id.xy * 2u + vec2<u32>(k & 1u, k >> 1u);
        if all(child < below) {
            let v = textureLoad(source, child, level).rg;
            cell = vec2<f32>(max(cell.x, v.x), min(cell.y, v.y));
        }
    }
    textureStore(level_out, id.xy, vec4<f32>(cell, 0.0, 0.0));
}
