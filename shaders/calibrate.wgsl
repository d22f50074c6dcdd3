// The texel-fetch calibration pass (relief_render::calibrate): a known number of bilinear fetches
// from an R16Float height texture, in the pattern of a parallax march, so the compute shading
// pass can be compared with what this adapter's texture units can do at all.
//
// Each invocation starts at its own point of the texture (neighbouring invocations read
// neighbouring texels, as neighbouring pixels of a face do), then walks in a direction that turns
// slowly across the grid (as the view ray does across a face). Every step's length depends on the
// height just fetched (0.5 to 1.5 texels), so each fetch waits for the one before, as a march's
// does. The trip count is uniform: lavapipe cannot take texture fetches in loops whose lanes
// diverge (ARCHITECTURE.md), and a uniform count is what makes the fetch total exact.

struct Calibrate {
    // x, y: invocations per row and column; z: fetches per invocation; w: unused.
    grid: vec4<u32>,
};

@group(0) @binding(0) var heights: texture_2d<f32>;
@group(0) @binding(1) var heights_sampler: sampler;
@group(0) @binding(2) var<uniform> calibrate: Calibrate;
@group(0) @binding(3) var<storage, read_write> sink: array<f32>;

@compute @workgroup_size(8, 8)
fn cs_calibrate(@builtin(global_invocation_id) id: vec3<u32>) {
    let grid = calibrate.grid.xy;
    if id.x >= grid.x || id.y >= grid.y {
        return;
    }
    let texel = 1.0 / vec2<f32>(textureDimensions(heights, 0));
    var uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(grid);
    let turn = 6.2831853 * (f32(id.x) / f32(grid.x) + 0.5 * f32(id.y) / f32(grid.y));
    let step = vec2<f32>(cos(turn), sin(turn)) * texel;
    var sum = 0.0;
    let n = calibrate.grid.z;
    for (var i = 0u; i < n; i = i + 1u) {
        let h = textureSampleLevel(heights, heights_sampler, uv, 0.0).r;
        sum = sum + h;
        uv = uv + step * (0.5 + h);
    }
    // Heights are never negative, so this store never happens; the compiler cannot know that,
    // so it keeps every fetch, and the pass writes no memory that would share the time.
    if sum < 0.0 {
        sink[0] = sum;
    }
}
