//! Cones checked by the truth: how often a cone step of `cone` or `cone_relief` passes through
//! the surface — the ray is above it where the step starts and where it ends, and below it
//! somewhere between (it crossed a wall) — found with the exact tracer's f64 grid walk on each
//! step. A relaxed cone must never let a cone step do that (`relief_material::cone` explains
//! why its cones do not); the march's floor steps, one layer long where the cone is narrower,
//! may, as the linear search may, and are counted apart.
//!
//! The march is the shader's (`shaders/cone.wgsl`) in f64 from random views: the clearance from
//! the bilinear surface, the ratio of the texel under the sample, `Δt = c·clearance / (w + c)`,
//! never shorter than one layer. Nothing of the GPU enters: this checks the cones, not a
//! device.

use glam::{DVec2, DVec3};
use relief_material::cone::ConeMap;
use relief_material::{HeightField, ParallaxParams};
use serde::Serialize;

use crate::probe::raycast::Heights;
use crate::stability::cases::SplitMix;
use crate::stability::exact::trace_between;

/// What the check counted on one map.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ConeCheck {
    /// Views marched.
    pub rays: usize,
    /// Steps as long as the cone allowed (longer than a layer).
    pub cone_steps: usize,
    /// Of those, steps that passed through the surface.
    pub cone_crossings: usize,
    /// Steps the layer floor lengthened.
    pub floor_steps: usize,
    /// Of those, steps that passed through the surface.
    pub floor_crossings: usize,
    /// The longest crossing cone step's overshoot: from where the ray first met the surface to
    /// the step's end, in texels of UV (0 when none crossed).
    pub worst_cone_overshoot_texels: f64,
}

/// Marches `rays` random views (elevations 5°–80°, any azimuth, `seed`) over `heights` with
/// the relaxed cones `cones` at relief depth `scale` and the layer and step counts of `params`.
pub fn check(
    heights: &HeightField,
    cones: &ConeMap,
    scale: f64,
    params: &ParallaxParams,
    (rays, seed): (usize, u64),
) -> ConeCheck {
    let field = Heights {
        width: heights.width,
        height: heights.height,
        data: heights.data.clone(),
    };
    let mut rng = SplitMix(seed);
    let mut out = ConeCheck {
        rays,
        ..ConeCheck::default()
    };
    for _ in 0..rays {
        let uv = DVec2::new(rng.range(0.0, 1.0), rng.range(0.0, 1.0));
        let (e, a) = (
            rng.range(5.0, 80.0).to_radians(),
            rng.range(0.0, 360.0).to_radians(),
        );
        let view = DVec3::new(e.cos() * a.cos(), e.cos() * a.sin(), e.sin());
        march(&field, heights, cones, (uv, view), scale, params, &mut out);
    }
    out
}

/// One view's march, its steps counted into `out`.
fn march(
    field: &Heights,
    heights: &HeightField,
    cones: &ConeMap,
    (uv0, view): (DVec2, DVec3),
    scale: f64,
    params: &ParallaxParams,
    out: &mut ConeCheck,
) {
    // The face is the relief's top (b = −s): at t the ray is 1 − t above h = 0, in height units.
    let d = DVec2::new(view.x, -view.y) / view.z;
    let uv = |t: f64| uv0 - t * scale * d;
    let size = DVec2::new(f64::from(heights.width), f64::from(heights.height));
    let ray = (uv0 * size - 0.5, -scale * d * size);
    let w = d.length() * scale;
    let lo = f64::from(params.min_layers.max(1));
    let hi = f64::from(params.max_layers.max(1)).max(lo);
    let min_dt = 1.0 / (hi * (1.0 - view.z) + lo * view.z).round().max(1.0);
    let clearance = |t: f64| {
        let p = uv(t);
        (1.0 - t) - field.sample(p.x, p.y)
    };
    let texels = size.max_element();
    let mut t = 0.0;
    for _ in 0..params.cone_steps.max(1) {
        let here = clearance(t);
        if here <= 0.0 {
            return;
        }
        let c = cone_at(cones, uv(t));
        let reach = w + c;
        let dt = if reach > 1e-12 {
            c * here / reach
        } else {
            here
        };
        let floor = dt < min_dt;
        let next = (t + dt.max(min_dt)).min(1.0);
        let crossed = clearance(next) > 0.0
            && trace_between(heights, ray, false, (t, next), u64::MAX)
                .is_some_and(|hit| hit.found && hit.t < next);
        if floor {
            out.floor_steps += 1;
            out.floor_crossings += usize::from(crossed);
        } else {
            out.cone_steps += 1;
            if crossed {
                out.cone_crossings += 1;
                let first = trace_between(heights, ray, false, (t, next), u64::MAX)
                    .map_or(next, |hit| hit.t);
                out.worst_cone_overshoot_texels = out
                    .worst_cone_overshoot_texels
                    .max((next - first) * w * texels);
            }
        }
        t = next;
        if t >= 1.0 {
            return;
        }
    }
}

/// The ratio of the texel under `uv` (repeat addressing), UV units per unit height.
fn cone_at(cones: &ConeMap, uv: DVec2) -> f64 {
    let (w, h) = (cones.width.max(1), cones.height.max(1));
    let wrap = |coordinate: f64, size: u32| {
        let position = (coordinate - coordinate.floor()) * f64::from(size);
        (position.floor() as u32).min(size - 1)
    };
    let (x, y) = (wrap(uv.x, w), wrap(uv.y, h));
    cones
        .ratio
        .get(y as usize * w as usize + x as usize)
        .map_or(0.0, |&c| f64::from(c.max(0.0)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cones_wider_than_the_truth_allows_are_caught() {
        // Thin walls on a low floor; every cone claims the widest opening, so steps from the
        // floor's open ground run straight through the walls.
        let field = relief_material::procedural::pillars(32, 4, 1);
        let wide = ConeMap {
            width: 32,
            height: 32,
            wrap: true,
            ratio: vec![1.0; 32 * 32],
        };
        let params = ParallaxParams::default();
        let wrong = check(&field, &wide, 0.04, &params, (400, 3));
        assert!(wrong.cone_crossings > 0, "{wrong:?}");
        // The baked relaxed cones never let a cone step through.
        let baked = relief_material::cone::bake(&field, true);
        let right = check(&field, &baked, 0.04, &params, (400, 3));
        assert!(right.cone_steps > 100, "{right:?}");
        assert_eq!(right.cone_crossings, 0, "{right:?}");
    }
}
