// The raster floor (relief_render::raster_floor): what a render pass over a whole frame costs
// when its shaders do nothing, so the compute path's raster pass can be read against it. The
// module is composed after blit.wgsl, whose vs_blit draws the triangle that covers the viewport;
// the fragment entries store a value of each output's width (the visibility buffer's 8-byte ids,
// a 4-byte id, 8-bit colour). The depth-only pipeline has no fragment stage at all.

@fragment
fn fs_id32(@builtin(position) position: vec4<f32>) -> @location(0) u32 {
    // The pixel's own value, so no driver can fold the pass into a clear.
    return u32(position.x) ^ (u32(position.y) << 16u);
}

@fragment
fn fs_id64(@builtin(position) position: vec4<f32>) -> @location(0) vec2<u32> {
    return vec2<u32>(u32(position.x), u32(position.y));
}

@fragment
fn fs_color8(@builtin(position) position: vec4<f32>) -> @location(0) vec4<f32> {
    return vec4<f32>(fract(position.xy / 256.0), 0.5, 1.0);
}
