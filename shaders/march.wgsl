// The marching family: steep parallax, parallax occlusion mapping and relief mapping walk the
// view ray through the relief slab z ∈ [min(b, s+b), max(b, s+b)] and stop at the first sample
// below the surface z = s·h + b. They differ only in what they do with the last two samples.
//
// The ray: a point of the view ray at height z above the face lies at uv + z·d, with
// d = (v.x, −v.y) / v.z in texture space. The march runs from the slab's top (t = 0) to its bottom
// (t = 1); the bottom is below every surface point (h ≥ 0), so the march always ends in a hit.
//
// Grazing guard: v.z is replaced by method.min_view_cos when smaller (or not a number), so
// |d| ≤ 1 / min_view_cos and the UV moves at most max(|b|, |s + b|) / min_view_cos from the
// entry point. Back-facing and zero-length view vectors therefore march as the most grazing
// allowed view; the result is finite and bounded, never NaN.
//
// Every loop has a uniform trip bound (the method's max_layers or refine_steps, themselves
// capped by the constants MAX_LAYERS and MAX_REFINE_STEPS), and its fetch is written out in the
// loop body at the mip level of the original UV's footprint (`height_lod`). A pixel's own layer
// count saturates inside the loop rather than ending it; with `early_exit` a pixel leaves the
// loop once it has its hit.
// Why: lavapipe (Mesa 22.3, the CI adapter) smashes its stack on texture fetches in loops whose
// lanes diverge (a data-dependent break or trip count, or a fetch inside a function called from
// the loop), so the renderer sets `early_exit = false` there; GPUs keep it.

override early_exit: bool = true;

struct Ray {
    entry_uv: vec2<f32>,
    // Texture-space UV offset per unit of height z.
    uv_per_z: vec2<f32>,
    z_top: f32,
    z_bottom: f32,
    // The guarded cos of the view angle, used for the layer count.
    view_cos: f32,
};

fn relief_ray(s: Surface) -> Ray {
    let raw = s.view_ts.z;
    let floor_cos = clamp(finite_or(method.min_view_cos, 0.05), 1e-3, 1.0);
    let view_cos = select(floor_cos, min(raw, 1.0), raw > floor_cos);
    let scale = height_scale();
    let bias = height_bias();
    return Ray(
        s.uv,
        to_texture_space(s.view_ts.xy) / view_cos,
        max(bias, scale + bias),
        min(bias, scale + bias),
        view_cos,
    );
}

fn ray_z(ray: Ray, t: f32) -> f32 {
    return mix(ray.z_top, ray.z_bottom, t);
}

fn ray_uv(ray: Ray, t: f32) -> vec2<f32> {
    return ray.entry_uv + ray_z(ray, t) * ray.uv_per_z;
}

// Layers to march: few at frontal views, the maximum at grazing ones (LearnOpenGL's
// mix(max, min, v.z)), never more than the compile-time bound MAX_LAYERS.
fn layer_count(ray: Ray) -> u32 {
    let lo = f32(clamp(method.min_layers, 1u, MAX_LAYERS));
    let hi = f32(clamp(method.max_layers, 1u, MAX_LAYERS));
    let n = mix(max(hi, lo), lo, clamp(ray.view_cos, 0.0, 1.0));
    return clamp(u32(round(n)), 1u, MAX_LAYERS);
}

// The linear search shared by the family: the first layer at or below the surface, with the
// parameters and clearances of it and the layer before.
struct Bracket {
    t_above: f32,
    clearance_above: f32,
    t_below: f32,
    clearance_below: f32,
    steps: u32,
};

fn linear_search(ray: Ray, s: Surface) -> Bracket {
    let n = layer_count(ray);
    let bound = max(clamp(method.max_layers, 1u, MAX_LAYERS), clamp(method.min_layers, 1u, MAX_LAYERS));
    let dt = 1.0 / f32(n);
    let entry_uv = ray.entry_uv;
    let uv_per_z = ray.uv_per_z;
    let z_top = ray.z_top;
    let z_bottom = ray.z_bottom;
    let lod = height_lod(s);
    let scale = height_scale();
    let bias = height_bias();
    if early_exit {
        return first_layer_below(ray, n, lod);
    }
    var t_above = 0.0;
    var clearance_above = 0.0;
    var t_below = 1.0;
    var clearance_below = 0.0;
    var steps = n + 1u;
    var found = false;
    for (var i = 0u; i <= bound; i = i + 1u) {
        let k = min(i, n);
        let t = f32(k) * dt;
        let z = mix(z_top, z_bottom, t);
        let h = textureSampleLevel(height_map, material_sampler, entry_uv + z * uv_per_z, lod).r;
        let clearance = z - (scale * h + bias);
        // The last layer is the slab's bottom, below every surface point; counting it as a hit
        // even when rounding leaves it a hair above keeps the bracket well defined.
        let below = clearance <= 0.0 || k == n;
        if below && !found {
            t_below = t;
            clearance_below = clearance;
            steps = k + 1u;
            if k == 0u {
                // The ray meets the surface at the top of the slab: nothing above to refine with.
                t_above = t;
                clearance_above = clearance;
            }
        }
        if !below && !found {
            t_above = t;
            clearance_above = clearance;
        }
        found = found || below;
        if early_exit && found {
            break;
        }
    }
    return Bracket(t_above, clearance_above, t_below, clearance_below, steps);
}

// linear_search where loops may leave early: the same layers and arithmetic, marched until the
// first one at or below the surface (the slab's bottom, layer n, always is), keeping only the
// layer before it. Fewer values live across the loop than in the uniform-trip form below, which
// costs less where fragment work runs on a few units; stepping the height and UV by constant
// increments instead of mix() bought nothing more (docs/gpu-timings.md has both measurements).
fn first_layer_below(ray: Ray, n: u32, lod: f32) -> Bracket {
    let dt = 1.0 / f32(n);
    let scale = height_scale();
    let bias = height_bias();
    var k = 0u;
    var t = 0.0;
    var clearance = ray.z_top - (scale * textureSampleLevel(height_map, material_sampler, ray.entry_uv + ray.z_top * ray.uv_per_z, lod).r + bias);
    var t_above = t;
    var clearance_above = clearance;
    loop {
        if clearance <= 0.0 || k >= n {
            break;
        }
        t_above = t;
        clearance_above = clearance;
        k = k + 1u;
        t = f32(k) * dt;
        let z = mix(ray.z_top, ray.z_bottom, t);
        clearance = z - (scale * textureSampleLevel(height_map, material_sampler, ray.entry_uv + z * ray.uv_per_z, lod).r + bias);
    }
    return Bracket(t_above, clearance_above, t, clearance, k + 1u);
}

// Steep parallax: the first layer below the surface wins (staircase artefacts between layers).
fn steep_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    let b = linear_search(ray, s);
    return Hit(ray_uv(ray, b.t_below), ray_z(ray, b.t_below), b.steps);
}

// Parallax occlusion mapping: intersect the straight line through the last two samples with the
// surface (linear interpolation of the clearance between the layers).
fn occlusion_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    let b = linear_search(ray, s);
    let span = b.clearance_above - b.clearance_below;
    let w = select(0.0, b.clearance_above / span, span > 1e-12);
    let t = mix(b.t_above, b.t_below, clamp(w, 0.0, 1.0));
    return Hit(ray_uv(ray, t), ray_z(ray, t), b.steps);
}

// Relief mapping: after the linear search, halve the bracket method.refine_steps times.
fn relief_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    let b = linear_search(ray, s);
    var above = b.t_above;
    var below = b.t_below;
    let refine = min(method.refine_steps, MAX_REFINE_STEPS);
    let scale = height_scale();
    let bias = height_bias();
    let entry_uv = ray.entry_uv;
    let uv_per_z = ray.uv_per_z;
    let z_top = ray.z_top;
    let z_bottom = ray.z_bottom;
    let lod = height_lod(s);
    for (var i = 0u; i < refine; i = i + 1u) {
        let mid = 0.5 * (above + below);
        let z = mix(z_top, z_bottom, mid);
        let h = textureSampleLevel(height_map, material_sampler, entry_uv + z * uv_per_z, lod).r;
        let is_below = z - (scale * h + bias) <= 0.0;
        below = select(below, mid, is_below);
        above = select(mid, above, is_below);
    }
    let t = 0.5 * (above + below);
    return Hit(ray_uv(ray, t), ray_z(ray, t), b.steps + refine);
}
