//! Picking: which object a click lands on. A ray from the eye through the clicked pixel is
//! intersected with each object's bounding box in the object's own space (so rotated and
//! non-uniformly scaled boxes are exact boxes, not world-aligned approximations); the nearest hit
//! becomes the only [`Selected`] entity, and a click on nothing clears the selection. Method keys
//! then apply to the selection (see [`crate::systems::method_system`]).

use glam::{Mat4, Vec3};
use hecs::World;
use relief_render::Camera;

use crate::components::{Renderable, Selected, Transform};

/// The world-space ray through pixel `cursor` of a `size` frame seen by `camera`: its origin on
/// the near plane and its unit direction; `None` for an empty frame or a degenerate camera.
pub fn cursor_ray(camera: &Camera, cursor: (f64, f64), size: (u32, u32)) -> Option<(Vec3, Vec3)> {
    if size.0 == 0 || size.1 == 0 || !cursor.0.is_finite() || !cursor.1.is_finite() {
        return None;
    }
    let aspect = size.0 as f32 / size.1 as f32;
    let clip_from_world = camera.view_projection(aspect);
    let world_from_clip = clip_from_world.inverse();
    let ndc_x = (cursor.0 as f32 / size.0 as f32) * 2.0 - 1.0;
    let ndc_y = 1.0 - (cursor.1 as f32 / size.1 as f32) * 2.0;
    let near = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 0.0));
    let far = world_from_clip.project_point3(Vec3::new(ndc_x, ndc_y, 1.0));
    let direction = (far - near).try_normalize()?;
    near.is_finite().then_some((near, direction))
}

/// The distance along the ray to where it enters the box `[min, max]`, if it meets it ahead.
fn ray_box(origin: Vec3, direction: Vec3, min: Vec3, max: Vec3) -> Option<f32> {
    let inverse = direction.recip();
    let t0 = (min - origin) * inverse;
    let t1 = (max - origin) * inverse;
    // NaN (a zero direction component with the origin on a slab's plane) must not win a min/max.
    let near = t0.min(t1).max_element();
    let far = t0.max(t1).min_element();
    (near <= far && far >= 0.0 && near.is_finite()).then_some(near.max(0.0))
}

/// Which of `candidates` — (id, object → world matrix, object-space box) — the ray
/// `origin + t·direction` meets first.
pub fn pick<Id: Copy>(
    candidates: impl IntoIterator<Item = (Id, Mat4, (Vec3, Vec3))>,
    (origin, direction): (Vec3, Vec3),
) -> Option<Id> {
    let mut best: Option<(f32, Id)> = None;
    for (id, matrix, (min, max)) in candidates {
        let determinant = matrix.determinant();
        // Flattened (or NaN) transforms have no inverse: nothing to pick there.
        if !determinant.is_finite() || determinant.abs() <= 1e-12 {
            continue;
        }
        let object_from_world = matrix.inverse();
        let local_origin = object_from_world.transform_point3(origin);
        let local_end = object_from_world.transform_point3(origin + direction);
        let Some(t) = ray_box(local_origin, local_end - local_origin, min, max) else {
            continue;
        };
        // `t` is in units of the transformed direction, whose world length is 1: comparable.
        if best.is_none_or(|(closest, _)| t < closest) {
            best = Some((t, id));
        }
    }
    best.map(|(_, id)| id)
}

/// The renderables of `world` as [`pick`] candidates, each box from `bounds`.
pub fn candidates(
    world: &World,
    bounds: impl Fn(&Renderable) -> Option<(Vec3, Vec3)>,
) -> Vec<(hecs::Entity, Mat4, (Vec3, Vec3))> {
    world
        .query::<(hecs::Entity, &Transform, &Renderable)>()
        .iter()
        .filter_map(|(entity, transform, renderable)| {
            Some((entity, transform.matrix(), bounds(renderable)?))
        })
        .collect()
}

/// Makes `hit` the selection (empty: nothing selected); returns how many are selected.
pub fn select(world: &mut World, hit: &[hecs::Entity]) -> usize {
    let selected: Vec<hecs::Entity> = world
        .query::<(hecs::Entity, &Selected)>()
        .iter()
        .map(|(entity, _)| entity)
        .collect();
    for entity in selected {
        let _ = world.remove_one::<Selected>(entity);
    }
    hit.iter()
        .filter(|&&entity| world.insert_one(entity, Selected).is_ok())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_nearest_box_under_the_cursor_is_picked_and_nothing_elsewhere() {
        let unit = (Vec3::splat(-0.5), Vec3::splat(0.5));
        let at = |x: f32, z: f32| Mat4::from_translation(Vec3::new(x, 0.0, z));
        let boxes = [
            ("left", at(-1.5, 0.0), unit),
            ("right far", at(1.5, -3.0), unit),
            ("right near", at(1.5, 0.0), unit),
            // Rotated 45° about Y: its corner reaches x = 4.0 + 0.707, beyond its axis box.
            (
                "turned",
                Mat4::from_translation(Vec3::new(4.0, 0.0, 0.0))
                    * Mat4::from_rotation_y(std::f32::consts::FRAC_PI_4),
                unit,
            ),
            ("flat", Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0)), unit),
        ];
        let camera = Camera {
            eye: Vec3::new(0.0, 0.0, 6.0),
            target: Vec3::ZERO,
            fov_y: 0.8,
            near: 0.1,
            far: 100.0,
        };
        let size = (400, 300);
        let project = |p: Vec3| {
            let clip = camera.view_projection(400.0 / 300.0) * p.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            (
                f64::from((ndc.x + 1.0) * 0.5 * 400.0),
                f64::from((1.0 - ndc.y) * 0.5 * 300.0),
            )
        };
        let ray = |p| cursor_ray(&camera, project(p), size).expect("a ray");
        assert_eq!(pick(boxes, ray(Vec3::new(-1.5, 0.0, 0.0))), Some("left"));
        // Both right boxes lie under this pixel: the nearer wins.
        assert_eq!(
            pick(boxes, ray(Vec3::new(1.5, 0.0, 0.0))),
            Some("right near")
        );
        assert_eq!(pick(boxes, ray(Vec3::new(0.0, 2.0, 0.0))), None);
        // The turned box's corner, outside where an unturned box would be.
        assert_eq!(pick(boxes, ray(Vec3::new(4.65, 0.0, 0.0))), Some("turned"));
        assert_eq!(pick(boxes, ray(Vec3::new(4.0, 1.2, 0.0))), None);
        // A box scaled flat to nothing is never picked (no inverse).
        assert_eq!(pick(boxes, ray(Vec3::new(0.0, 0.0, 0.0))), None);

        let mut world = World::new();
        let (a, b) = (world.spawn((1u8,)), world.spawn((2u8,)));
        assert_eq!(select(&mut world, &[a]), 1);
        assert_eq!(select(&mut world, &[b]), 1);
        assert!(world.get::<&Selected>(a).is_err() && world.get::<&Selected>(b).is_ok());
        assert_eq!(select(&mut world, &[]), 0);
        assert!(cursor_ray(&camera, (f64::NAN, 0.0), size).is_none());
        assert!(cursor_ray(&camera, (1.0, 1.0), (0, 10)).is_none());
    }
}
