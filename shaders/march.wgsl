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

// How far the ray at parameter t is above the surface (positive above, ≤ 0 at or below).
fn ray_clearance(ray: Ray, t: f32, s: Surface) -> f32 {
    return ray_z(ray, t) - surface_z(ray_uv(ray, t), s);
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
    let dt = 1.0 / f32(n);
    var bracket = Bracket(0.0, 0.0, 1.0, 0.0, n + 1u);
    var previous_t = 0.0;
    var previous_clearance = 0.0;
    for (var i = 0u; i <= MAX_LAYERS; i = i + 1u) {
        if i > n {
            break;
        }
        let t = f32(i) * dt;
        let clearance = ray_clearance(ray, t, s);
        // The last layer is the slab's bottom, below every surface point; counting it as a hit
        // even when rounding leaves it a hair above keeps the bracket well defined.
        if clearance <= 0.0 || i == n {
            bracket = Bracket(previous_t, previous_clearance, t, clearance, i + 1u);
            if i == 0u {
                // The ray meets the surface at the top of the slab: nothing above to refine with.
                bracket.t_above = t;
                bracket.clearance_above = clearance;
            }
            break;
        }
        previous_t = t;
        previous_clearance = clearance;
    }
    return bracket;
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
    for (var i = 0u; i < MAX_REFINE_STEPS; i = i + 1u) {
        if i >= refine {
            break;
        }
        let mid = 0.5 * (above + below);
        if ray_clearance(ray, mid, s) <= 0.0 {
            below = mid;
        } else {
            above = mid;
        }
    }
    let t = 0.5 * (above + below);
    return Hit(ray_uv(ray, t), ray_z(ray, t), b.steps + refine);
}
