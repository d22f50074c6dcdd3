// The compute path's last pass: the compute pass's Rgba32Float result into the frame's own format
// (an sRGB swapchain or offscreen target encodes on write; probe targets take the floats as they
// are). One full-screen triangle, one texel load per pixel, no filtering.

@group(0) @binding(0) var blit_source: texture_2d<f32>;

@vertex
fn vs_blit(@builtin(vertex_index) index: u32) -> @builtin(position) vec4<f32> {
    let x = f32((index << 1u) & 2u) * 2.0 - 1.0;
    let y = f32(index & 2u) * 2.0 - 1.0;
    return vec4<f32>(x, y, 0.0, 1.0);
}

@fragment
fn fs_blit(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return textureLoad(blit_source, vec2<i32>(position.xy), 0);
}
