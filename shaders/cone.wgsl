// The cone-stepping family (Policarpo & Oliveira, "Relaxed Cone Stepping for Relief Mapping",
// GPU Gems 3 ch. 18): instead of fixed layers, each step moves the ray as far as the relaxed cone
// above the texel under it allows. The cone map (`relief_material::cone`) stores per texel the
// cone's ratio c: horizontal UV distance per unit of height h, so its radius at height h' above
// the apex is c·(h' − h). A relaxed cone contains no point where a descending ray could leave the
// relief, so a step may end inside the relief but never beyond the first intersection: the last
// two points always bracket it.
//
// The march runs in height units: t ∈ [0, 1] from the slab's top to its bottom, the ray's height
// is 1 − t and its UV moves w = s·|d| per unit of t (d = the view ray's UV per unit z, as in
// march.wgsl). The clearance above the surface is (1 − t) − h. A cone step from there reaches
// the cone's side after Δt = c·clearance / (w + c) (a frontal ray, w = 0, lands on the surface).
//
// Bounds: method.cone_steps iterations (≤ MAX_CONE_STEPS), a uniform trip count; the ratio is
// read with textureLoad at level 0 from the texel that contains the UV (filtering could blend
// two cones into a wider one). s ≤ 0 turns the relief upside down, which the cone map does not
// describe: the cone methods then shade the plane z = max(b, s + b) (finite, bounded).

struct ConeMarch {
    // The last point above the surface and its clearance (height units).
    t_above: f32,
    clearance_above: f32,
    // The first point at or below the surface (t = 1 when none was reached).
    t_below: f32,
    clearance_below: f32,
    // Where the march stopped, and whether it reached the surface.
    t_end: f32,
    found: bool,
    steps: u32,
};

// The texel of the cone map under `uv`, with the sampler's repeat addressing.
fn cone_texel(uv: vec2<f32>) -> vec2<i32> {
    let size = textureDimensions(cone_map, 0);
    let wrapped = fract(vec2<f32>(finite_or(uv.x, 0.0), finite_or(uv.y, 0.0)));
    let texel = min(vec2<u32>(wrapped * vec2<f32>(size)), size - vec2<u32>(1u));
    return vec2<i32>(texel);
}

fn cone_march(ray: Ray, s: Surface) -> ConeMarch {
    let scale = height_scale();
    let bias = height_bias();
    let entry_uv = ray.entry_uv;
    let uv_per_z = ray.uv_per_z;
    let z_top = ray.z_top;
    let lod = height_lod(s);
    // UV distance moved per unit of t.
    let w = length(uv_per_z) * max(scale, 0.0);
    let n = clamp(method.cone_steps, 1u, MAX_CONE_STEPS);
    // The floor: no step shorter than one layer of the marching family at this view
    // (layer_count: min_layers frontal to max_layers grazing), so the march brackets the surface
    // at least as fast as parallax occlusion mapping's linear search and strides further where
    // the cones are wide. A cone step never passes through the relief; a floor step, taken only
    // where the cone is narrower than a layer, can step over a feature thinner than a layer, as
    // the linear search can.
    let min_dt = 1.0 / f32(layer_count(ray));
    var march = ConeMarch(0.0, 1.0, 1.0, 0.0, 0.0, false, 0u);
    var t = 0.0;
    for (var i = 0u; i < n; i = i + 1u) {
        let uv = entry_uv + (z_top - t * scale) * uv_per_z;
        let h = textureSampleLevel(height_map, material_sampler, uv, lod).r;
        let c = max(textureLoad(cone_map, cone_texel(uv), 0).r, 0.0);
        let clearance = (1.0 - t) - h;
        if !march.found {
            march.steps = i + 1u;
            if clearance <= 0.0 {
                march.found = true;
                march.t_below = t;
                march.clearance_below = clearance;
            } else {
                march.t_above = t;
                march.clearance_above = clearance;
                let reach = w + c;
                let dt = select(clearance, c * clearance / reach, reach > 1e-12);
                t = min(t + max(dt, min_dt), 1.0);
            }
        }
        if early_exit && march.found {
            break;
        }
    }
    march.t_end = select(t, march.t_below, march.found);
    return march;
}

fn cone_hit_at(ray: Ray, t: f32, steps: u32) -> Hit {
    return Hit(ray_uv(ray, t), ray_z(ray, t), steps);
}

// Cone steps, then the secant between the last point above and the first below (no extra fetch),
// as parallax occlusion mapping does between its last two layers.
fn cone_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    if height_scale() <= 0.0 {
        return cone_hit_at(ray, 0.0, 0u);
    }
    let m = cone_march(ray, s);
    let span = m.clearance_above - m.clearance_below;
    let weight = select(0.0, m.clearance_above / span, span > 1e-12);
    let t = select(m.t_end, mix(m.t_above, m.t_below, clamp(weight, 0.0, 1.0)), m.found);
    return cone_hit_at(ray, t, m.steps);
}

// Cone steps, then method.refine_steps halvings of the bracket [last above, first below].
fn cone_relief_hit(s: Surface) -> Hit {
    let ray = relief_ray(s);
    if height_scale() <= 0.0 {
        return cone_hit_at(ray, 0.0, 0u);
    }
    let m = cone_march(ray, s);
    let scale = height_scale();
    let entry_uv = ray.entry_uv;
    let uv_per_z = ray.uv_per_z;
    let z_top = ray.z_top;
    let lod = height_lod(s);
    var above = m.t_above;
    var below = m.t_below;
    let refine = min(method.refine_steps, MAX_REFINE_STEPS);
    for (var i = 0u; i < refine; i = i + 1u) {
        let mid = 0.5 * (above + below);
        let h = textureSampleLevel(height_map, material_sampler, entry_uv + (z_top - mid * scale) * uv_per_z, lod).r;
        let is_below = (1.0 - mid) - h <= 0.0;
        below = select(below, mid, is_below);
        above = select(mid, above, is_below);
    }
    let t = select(m.t_end, 0.5 * (above + below), m.found);
    return cone_hit_at(ray, t, m.steps + select(0u, refine, m.found));
}
