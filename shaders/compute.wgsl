// The compute shading path: one invocation per pixel rebuilds the fragment stage's input from the
// G-buffer and the depth buffer, then runs exactly what fs_shade, fs_probe and fs_steps run — the
// same method, effect and lighting functions — and stores the result. One dispatch per draw
// over its projected bounds (its material, method and object are its bind groups;
// object.grid.w is its index); a pixel belongs to the draw whose index the G-buffer holds, and
// the first draw's dispatch, over the whole frame, writes the pixels no draw covered.

struct ComputeShade {
    // World ← clip, for the pixel's position from its depth.
    inverse_view_proj: mat4x4<f32>,
    // The colour of pixels no draw covered (linear RGBA; probes: 0).
    background: vec4<f32>,
    // z: what to store (0 lit colour, 1 probe record, 2 loop iterations); x, y, w: unused.
    control: vec4<u32>,
};

@group(3) @binding(3) var gbuffer_a: texture_2d<u32>;
@group(3) @binding(4) var gbuffer_b: texture_2d<u32>;
@group(3) @binding(5) var gbuffer_depth: texture_depth_2d;
@group(3) @binding(6) var shaded_out: texture_storage_2d<rgba32float, write>;
@group(3) @binding(9) var<uniform> compute_shade: ComputeShade;
// Per draw (by object.grid.w) the pixels its dispatch covers, [x0, y0, x1, y1): its projected
// bounds, so N small objects cost their own pixels rather than N whole frames. The first
// computed draw's rectangle is the whole frame: it alone writes the background.
@group(3) @binding(10) var<storage, read> draw_rects: array<vec4<u32>>;

@compute @workgroup_size(8, 8)
fn cs_shade(@builtin(global_invocation_id) id: vec3<u32>) {
    let size = textureDimensions(gbuffer_depth);
    let index = u32(max(object.grid.w, 0.0));
    let rect = draw_rects[min(index, arrayLength(&draw_rects) - 1u)];
    let xy = rect.xy + id.xy;
    if xy.x >= min(rect.z, size.x) || xy.y >= min(rect.w, size.y) {
        return;
    }
    let pixel = vec2<i32>(xy);
    let b = textureLoad(gbuffer_b, pixel, 0);
    let draw = b.z >> 16u;
    if draw == 0u {
        textureStore(shaded_out, pixel, compute_shade.background);
        return;
    }
    if draw != index + 1u {
        return;
    }
    let depth = textureLoad(gbuffer_depth, pixel, 0);
    // The pixel centre in normalised device coordinates (wgpu: y up, depth 0..1).
    let ndc = vec2<f32>((f32(xy.x) + 0.5) / f32(size.x) * 2.0 - 1.0, 1.0 - (f32(xy.y) + 0.5) / f32(size.y) * 2.0);
    let world = compute_shade.inverse_view_proj * vec4<f32>(ndc, depth, 1.0);
    let a = textureLoad(gbuffer_a, pixel, 0);
    let g = gbuffer_unpack(a, b, world.xyz / world.w);
    let s = surface_from(g.input, g.front_facing, g.ddx, g.ddy);
    let hit = method_hit(s);
    var out: vec4<f32>;
    if !method_keep(s, hit) {
        // A silhouette's hole: this path keeps one surface a pixel, so what lies behind it shows
        // as the background.
        out = compute_shade.background;
    } else if compute_shade.control.z == 1u {
        out = probe_record(s, hit);
    } else if compute_shade.control.z == 2u {
        out = steps_record(s, hit);
    } else {
        out = shaded(s, hit);
    }
    textureStore(shaded_out, pixel, out);
}
