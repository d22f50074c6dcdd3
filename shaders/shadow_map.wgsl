// The shadow map: real shadows for real geometry. The reference draws the displaced surface, so
// its self-shadowing is a depth pass from the light (the frame graph's `shadow` pass, planned only
// when a material asks for self-shadowing on the reference) and a comparison here. The marching
// methods shadow through the height field instead (effects.wgsl's soft_shadow).

@group(3) @binding(0) var shadow_map: texture_depth_2d;
@group(3) @binding(1) var shadow_sampler: sampler_comparison;
@group(3) @binding(2) var<uniform> shadow: ShadowParams;

// 1 where the light reaches `world_position`, 0 where the shadow map holds something nearer the
// light; the comparison sampler's linear filter blends the four nearest texels (2×2 PCF).
// Points outside the light's frustum are lit.
fn shadow_map_visibility(world_position: vec3<f32>) -> f32 {
    let clip = shadow.light_view_proj * vec4<f32>(world_position, 1.0);
    if !(clip.w > 1e-6) {
        return 1.0;
    }
    let ndc = clip.xyz / clip.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || !(ndc.z <= 1.0) {
        return 1.0;
    }
    return textureSampleCompareLevel(shadow_map, shadow_sampler, uv, ndc.z - shadow.params.x);
}
