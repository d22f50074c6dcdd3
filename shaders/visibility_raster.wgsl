// The compute shading path's visibility-buffer raster pass (compute_path::Attributes::Visibility):
// depth plus, per pixel, the draw's index + 1 (0: no geometry) and the triangle's index within
// the draw call, 8 bytes a pixel against the G-buffer's 32. The vertex stage is vs_surface or
// vs_surface_tangent; this stage reads none of their outputs (nothing is interpolated) and does
// nothing else. cs_shade_visibility (compute.wgsl) fetches the triangle again and interpolates.
//
// Composed only where the device has wgpu's PRIMITIVE_INDEX feature (Vulkan: geometryShader),
// after an `enable primitive_index;` the composition puts first.

@fragment
fn fs_visibility(@builtin(primitive_index) triangle: u32) -> @location(0) vec2<u32> {
    // object.grid.w carries the draw's index in the frame (set by the renderer).
    return vec2<u32>(u32(max(object.grid.w, 0.0)) + 1u, triangle);
}
