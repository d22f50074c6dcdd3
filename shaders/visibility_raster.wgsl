// The compute shading path's visibility-buffer raster pass (compute_path::Attributes::Visibility):
// depth plus, per pixel, the draw's index + 1 (0: no geometry) and the triangle's index within
// the draw call, 8 bytes a pixel against the G-buffer's 32. The vertex stage is vs_surface or
// vs_surface_tangent; this stage reads only their flat instance index (nothing is interpolated)
// and does nothing else. cs_shade_visibility (compute.wgsl) fetches the triangle again and interpolates.
//
// Composed only where the device has wgpu's PRIMITIVE_INDEX feature (Vulkan: geometryShader),
// after an `enable primitive_index;` the composition puts first.

@fragment
fn fs_visibility(input: VertexOutput, @builtin(primitive_index) triangle: u32) -> @location(0) vec2<u32> {
    // The primitive index restarts at each instance of an instanced call.
    return vec2<u32>(draw_index(input) + 1u, triangle);
}
