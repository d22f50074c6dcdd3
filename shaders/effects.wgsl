// Per-material effects on top of a method's hit (relief_material::Effects). The generated glue
// of a variant calls these only when its material turned the effect on; otherwise the glue
// returns a constant and none of this code runs.

// Penumbra sharpness of the soft self-shadow: a blocker that rises above the ray towards the light
// by more than 1/SHADOW_SOFTNESS of the distance travelled (about 3.6° at 16) shadows fully.
const SHADOW_SOFTNESS: f32 = 16.0;

// The unit vector towards the light in tangent space at a surface point.
fn light_tangent_space(s: Surface) -> vec3<f32> {
    let to_light = light_direction(s.world_position, s.tbn.normal);
    return vec3<f32>(dot(to_light, s.tbn.tangent), dot(to_light, s.tbn.bitangent), dot(to_light, s.tbn.normal));
}

// Soft self-shadowing (Tatarchuk 2006): march from the surface point at the hit's UV towards the
// light up to the slab's top; the largest rise of the height field above that ray, relative to
// the distance travelled, gives the penumbra. 1 = lit, 0 = in shadow. A light at or below the
// face's plane is blocked by the face itself. Every loop runs method.shadow_steps
// (≤ MAX_SHADOW_STEPS) iterations.
fn soft_shadow(s: Surface, hit: Hit) -> f32 {
    let l = light_tangent_space(s);
    if !(l.z > 1e-4) {
        return 0.0;
    }
    let scale = height_scale();
    let bias = height_bias();
    let z_top = max(bias, scale + bias);
    let lod = footprint_lod(s);
    // Start on the surface at the hit's UV (the method's own z can sit a layer below it).
    let z0 = min(surface_z(hit.uv, s), z_top);
    let floor_cos = clamp(finite_or(method.min_view_cos, 0.05), 1e-3, 1.0);
    let uv_per_z = to_texture_space(l.xy) / max(l.z, floor_cos);
    let n = clamp(method.shadow_steps, 1u, MAX_SHADOW_STEPS);
    let dz = (z_top - z0) / f32(n);
    var blocked = 0.0;
    for (var i = 1u; i <= n; i = i + 1u) {
        let rise = dz * f32(i);
        let z = z0 + rise;
        let h = textureSampleLevel(height_map, material_sampler, hit.uv + rise * uv_per_z, lod).r;
        let above = scale * h + bias - z;
        // Distance along the ray in UV units, so the ratio is an angle's tangent.
        let travelled = max(rise / max(l.z, floor_cos), 1e-6);
        blocked = max(blocked, above / travelled);
    }
    return 1.0 - clamp(blocked * SHADOW_SOFTNESS, 0.0, 1.0);
}

// Silhouettes, for closed meshes: a hit whose UV left the mesh's UV bounds lies beyond the edge
// of the face. Faces stay two-sided: where a silhouette cuts a notch into an edge, the face
// behind it shows through from inside, as the reference's seam walls close its notches.
fn inside_silhouette(s: Surface, hit: Hit) -> bool {
    let uv = hit.uv;
    return all(uv >= object.uv_bounds.xy) && all(uv <= object.uv_bounds.zw);
}

// Pixel depth offset: the depth of the marched point. The eye ray meets the face at the pixel and
// reaches height z (UV units) after z / v.z along the view vector; object.world_uv_length is the world
// length of one UV unit.
fn marched_depth(s: Surface, hit: Hit, raster_depth: f32) -> f32 {
    let floor_cos = clamp(finite_or(method.min_view_cos, 0.05), 1e-3, 1.0);
    let along = finite_or(hit.z, 0.0) / max(s.view_ts.z, floor_cos) * object.world_uv_length;
    let point = s.world_position + view_direction(s.world_position) * along;
    let clip = frame.view_proj * vec4<f32>(point, 1.0);
    let depth = clip.z / clip.w;
    return select(raster_depth, clamp(depth, 0.0, 1.0), clip.w > 1e-6 && abs(depth) < 3.0e38);
}
