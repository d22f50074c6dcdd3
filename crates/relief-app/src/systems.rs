//! The systems of one frame and their order: input → update → extract → render.
//!
//! [`update_stage`] runs the input system, the method system (a method a key, a click or the
//! overlay asked for) and the update system; [`extract_stage`] runs the auto-method system and
//! then the extract system, whose [`FrameScene`] the renderer draws. Each system runs once a
//! frame, in this order; the app calls the two stages and nothing else.

use glam::{Quat, Vec3};
use hecs::World;
use relief_input::InputState;
use relief_material::ShadingMethod;
use relief_render::{Camera, DrawItem, FrameScene, PointLight};

use crate::components::{Light, OrbitCamera, Renderable, Selected, Shading, Spin, Transform};
use crate::settings::Settings;

/// Action names the app understands; the key map (`assets/keymap.toml`) binds them to keys.
pub mod actions {
    /// Prefix of the per-method actions: `shading.` + [`relief_material::ShadingMethod::id`].
    pub const SHADING_PREFIX: &str = "shading.";
    /// Steps to the next shading method (a click, as opposed to a drag).
    pub const SHADING_CYCLE: &str = "shading.cycle";
    /// Held while dragging to orbit the camera.
    pub const CAMERA_ORBIT: &str = "camera.orbit";
    /// Pauses or resumes spinning.
    pub const PAUSE: &str = "pause";
    /// Shows or hides the overlay.
    pub const OVERLAY_TOGGLE: &str = "overlay.toggle";
    /// Leaves the app.
    pub const QUIT: &str = "quit";
    /// Re-reads the surface shader from disk, keeping the old one if the new one is broken.
    pub const SHADER_RELOAD: &str = "shader.reload";
    /// Steps through the compare views: single → split → error → heat → single.
    pub const VIEW_CYCLE: &str = "view.cycle";
    /// Selects the object under the cursor (a click on nothing clears the selection).
    pub const SELECT: &str = "select";

    /// Every action name the app reacts to, so a key map can be checked for typos.
    pub fn known() -> Vec<String> {
        let fixed = [
            SHADING_CYCLE,
            CAMERA_ORBIT,
            PAUSE,
            OVERLAY_TOGGLE,
            QUIT,
            SHADER_RELOAD,
            VIEW_CYCLE,
            SELECT,
        ];
        let methods = relief_material::ShadingMethod::ALL
            .iter()
            .map(|method| format!("{SHADING_PREFIX}{}", method.id()));
        fixed
            .iter()
            .map(|name| (*name).to_owned())
            .chain(methods)
            .collect()
    }
}

/// Cursor travel (pixels) beyond which a press is a drag, not a click.
const CLICK_SLOP: f64 = 4.0;
/// Orbit speed in radians per pixel of drag.
const ORBIT_RADIANS_PER_PIXEL: f32 = 0.008;
/// Zoom factor per wheel line.
const ZOOM_PER_LINE: f32 = 0.9;

/// The first half of a frame, for a frame `dt` seconds long: this frame's input, then the
/// method it asked for (or the overlay did in the frame before), then animation.
pub fn update_stage(world: &mut World, input: &InputState, settings: &mut Settings, dt: f32) {
    input_system(world, input, settings);
    method_system(world, settings);
    update_system(world, settings, dt);
}

/// The second half before drawing, for a target `height_px` pixels tall: the auto-method
/// choices (they set the methods and step counts extract copies), then the extract.
pub fn extract_stage(
    world: &mut World,
    renderer: &mut relief_render::Renderer,
    gpu: &relief_render::GpuContext,
    settings: &Settings,
    height_px: u32,
) -> FrameScene {
    auto_method_system(world, renderer, gpu, height_px);
    extract_system(world, settings)
}

/// Turns this frame's actions into setting changes (a requested method among them, which
/// [`method_system`] applies) and camera moves.
pub fn input_system(world: &mut World, input: &InputState, settings: &mut Settings) {
    for &method in ShadingMethod::ALL {
        if input.just_pressed(&format!("{}{}", actions::SHADING_PREFIX, method.id())) {
            settings.requested_method = Some(method);
        }
    }
    let (dx, dy) = input.drag_delta(actions::CAMERA_ORBIT);
    let dragging = input.drag_distance(actions::CAMERA_ORBIT) >= CLICK_SLOP;
    if input.just_released(actions::SHADING_CYCLE) && !dragging {
        settings.requested_method = Some(settings.method.next());
    }
    if input.just_pressed(actions::PAUSE) {
        settings.paused = !settings.paused;
    }
    if input.just_pressed(actions::OVERLAY_TOGGLE) {
        settings.overlay_visible = !settings.overlay_visible;
    }
    if input.just_pressed(actions::QUIT) {
        settings.quit_requested = true;
    }
    if input.just_pressed(actions::SHADER_RELOAD) {
        settings.shader_reload_requested = true;
    }
    if input.just_pressed(actions::VIEW_CYCLE) {
        settings.view = settings.view.next();
    }
    if input.just_released(actions::SELECT) && input.drag_distance(actions::SELECT) < CLICK_SLOP {
        settings.pick_requested = input.cursor();
    }
    let wheel = input.wheel();
    for camera in world.query_mut::<&mut OrbitCamera>() {
        if dragging {
            camera.yaw -= dx as f32 * ORBIT_RADIANS_PER_PIXEL;
            camera.pitch = (camera.pitch + dy as f32 * ORBIT_RADIANS_PER_PIXEL).clamp(-1.5, 1.5);
        }
        if wheel.is_finite() && wheel != 0.0 {
            camera.distance = (camera.distance * ZOOM_PER_LINE.powf(wheel))
                .clamp(OrbitCamera::MIN_DISTANCE, OrbitCamera::MAX_DISTANCE);
        }
    }
}

/// Applies a requested method (a key, a click, the overlay) to the entities the user is looking
/// at: the selected ones, or every shaded entity when nothing is selected. Entities keep their
/// method otherwise, so a scene can show several methods side by side.
pub fn method_system(world: &mut World, settings: &mut Settings) {
    let Some(method) = settings.requested_method.take() else {
        return;
    };
    settings.method = method;
    let any_selected = world
        .query::<(&Shading, &Selected)>()
        .iter()
        .next()
        .is_some();
    for (shading, selected) in world.query_mut::<(&mut Shading, Option<&Selected>)>() {
        if !any_selected || selected.is_some() {
            shading.0 = method;
        }
    }
}

/// Advances animation by `dt` seconds.
pub fn update_system(world: &mut World, settings: &Settings, dt: f32) {
    if settings.paused || !dt.is_finite() {
        return;
    }
    for (transform, spin) in world.query_mut::<(&mut Transform, &Spin)>() {
        let axis = spin.axis.try_normalize().unwrap_or(Vec3::Y);
        transform.rotation = (Quat::from_axis_angle(axis, spin.radians_per_second * dt)
            * transform.rotation)
            .normalize();
    }
}

/// Copies what the renderer needs out of the world.
pub fn extract_system(world: &World, settings: &Settings) -> FrameScene {
    let camera = world
        .query::<&OrbitCamera>()
        .iter()
        .next()
        .map(|orbit| Camera {
            eye: orbit.eye(),
            target: orbit.target,
            fov_y: orbit.fov_y,
            // Clip planes follow the zoom so a 500-unit Cornell box and a unit cube both fit.
            near: (orbit.distance * 0.01).max(1e-4),
            far: orbit.distance * 20.0,
        })
        .unwrap_or(Camera {
            eye: Vec3::new(0.0, 0.0, 4.0),
            target: Vec3::ZERO,
            fov_y: 0.8,
            near: 0.05,
            far: 200.0,
        });
    let (sin, cos) = settings.light_angle.sin_cos();
    let light = world
        .query::<&Light>()
        .iter()
        .next()
        .copied()
        .unwrap_or(Light {
            color: Vec3::ONE,
            ambient: 0.08,
            reach: 1.0,
        });
    let offset = Vec3::new(
        settings.light_radius * sin,
        settings.light_height,
        settings.light_radius * cos,
    );
    // A directional light shines from where the point light would be, towards the target, so
    // the overlay's light controls turn it the same way.
    let directional = world
        .query::<(&Light, &crate::components::DirectionalLight)>()
        .iter()
        .next()
        .is_some();
    let light = PointLight {
        position: camera.target + light.reach * offset,
        color: light.color,
        ambient: light.ambient,
        kind: if directional {
            relief_render::LightKind::Directional { direction: -offset }
        } else {
            relief_render::LightKind::Point
        },
    };
    let draws = world
        .query::<(&Transform, &Renderable, Option<&Shading>)>()
        .iter()
        .map(|(transform, renderable, shading)| DrawItem {
            mesh: renderable.mesh,
            material: renderable.material,
            submesh: renderable.submesh,
            transform: transform.matrix(),
            method: shading.map_or(ShadingMethod::Flat, |shading| shading.0),
        })
        .collect();
    FrameScene {
        camera,
        light,
        draws,
        clear_color: [0.02, 0.02, 0.025],
        view: settings.view.mode(settings),
    }
}

/// `method = "auto"` (`docs/scenes.md`): for each entity marked
/// [`AutoMethod`](crate::components::AutoMethod), the cheapest method whose expected error at the
/// entity's view elevation and on-screen texel size is within its budget, from the world's
/// [`AutoMethodTable`](crate::components::AutoMethodTable). Runs each frame before extract, for a
/// target `height_px` pixels tall; sets the entity's [`Shading`] and
/// [`AutoChosen`](crate::components::AutoChosen). Auto entities ignore method keys: the next
/// frame chooses again.
///
/// Step counts belong to materials, which copies share: each material of an auto entity gets
/// the largest layer count and the largest cone-step count any of its entities' choices asks
/// for (more steps are never less accurate, so every copy stays within its budget).
pub fn auto_method_system(
    world: &mut World,
    renderer: &mut relief_render::Renderer,
    gpu: &relief_render::GpuContext,
    height_px: u32,
) {
    use crate::auto_method::{AutoQuery, Facings, Runnable, step_param, view_of};
    use crate::components::{AutoChosen, AutoMethod, AutoMethodTable};
    use relief_material::TextureSlot;
    use relief_render::method::Param;

    let Some(orbit) = world.query::<&OrbitCamera>().iter().next().copied() else {
        return;
    };
    let eye = orbit.eye();
    let mut chosen: Vec<(
        hecs::Entity,
        relief_render::MaterialId,
        crate::auto_method::AutoChoice,
    )> = Vec::new();
    {
        let mut tables = world.query::<&mut AutoMethodTable>();
        let Some(holder) = tables.iter().next() else {
            return;
        };
        let mut autos = world.query::<(hecs::Entity, &Transform, &Renderable, &AutoMethod)>();
        for (entity, transform, renderable, auto) in autos.iter() {
            let key = (renderable.mesh, renderable.submesh);
            let facings = match holder.facings.entry(key) {
                std::collections::hash_map::Entry::Occupied(known) => known.into_mut(),
                std::collections::hash_map::Entry::Vacant(slot) => {
                    let Some(mesh) = renderer.mesh(renderable.mesh) else {
                        continue;
                    };
                    slot.insert(Facings::of(mesh, renderable.submesh))
                }
            };
            let Some(textures) = renderer.material_textures(renderable.material) else {
                continue;
            };
            // Texels across one UV unit: the height map's (the map the error is measured in),
            // else the finest map the material has.
            let texels = [
                TextureSlot::Height,
                TextureSlot::Normal,
                TextureSlot::Albedo,
            ]
            .into_iter()
            .find_map(|slot| textures.image(slot))
            .map_or(1, |image| image.width.max(image.height).max(1));
            let relief_scale = renderer
                .parallax(renderable.material)
                .map_or(relief_material::ParallaxParams::DEFAULT_SCALE, |p| p.scale);
            let view = view_of(facings, transform.matrix(), eye, orbit.fov_y, height_px);
            let query = AutoQuery {
                elevation: view.elevation,
                pixels_per_texel: view.pixels_per_uv / texels as f32,
                relief_scale,
                budget_px: auto.budget_px,
            };
            if let Some(choice) = holder.table.choose(&query, Runnable::of(textures)) {
                chosen.push((entity, renderable.material, choice));
            }
        }
    }
    let mut steps: Vec<(relief_render::MaterialId, Option<u32>, Option<u32>)> = Vec::new();
    for &(entity, material, choice) in &chosen {
        if let Ok(mut shading) = world.get::<&mut Shading>(entity) {
            shading.0 = choice.method;
        }
        let _ = world.insert_one(entity, AutoChosen(choice));
        let index = match steps.iter().position(|(m, _, _)| *m == material) {
            Some(index) => index,
            None => {
                steps.push((material, None, None));
                steps.len() - 1
            }
        };
        if let (Some(n), Some(param)) = (choice.steps, step_param(choice.method)) {
            let entry = &mut steps[index];
            match param {
                Param::ConeSteps => entry.2 = entry.2.max(Some(n)),
                _ => entry.1 = entry.1.max(Some(n)),
            }
        }
    }
    for (material, layers, cone_steps) in steps {
        let Some(current) = renderer.parallax(material) else {
            continue;
        };
        let mut params = current;
        if let Some(n) = layers {
            params = params.with_steps(n);
        }
        if let Some(n) = cone_steps {
            params.cone_steps = n;
        }
        if params != current
            && let Err(error) = renderer.set_parallax(gpu, material, params)
        {
            log::warn!("{error}");
        }
    }
}

/// What `method = "auto"` chose for each auto entity in the last frame, in spawn order.
pub fn auto_choices(world: &World) -> Vec<(hecs::Entity, crate::auto_method::AutoChoice)> {
    let mut choices: Vec<(hecs::Entity, crate::auto_method::AutoChoice)> = world
        .query::<(hecs::Entity, &crate::components::AutoChosen)>()
        .iter()
        .map(|(entity, chosen)| (entity, chosen.0))
        .collect();
    choices.sort_by_key(|(entity, _)| entity.id());
    choices
}

#[cfg(test)]
mod tests {
    #[test]
    fn a_method_key_changes_only_the_selected_entities() {
        let mut world = World::new();
        let a = world.spawn((Shading(ShadingMethod::Flat), Selected));
        let b = world.spawn((Shading(ShadingMethod::Steep),));
        let mut settings = Settings::default();
        let mut state = input();
        state.handle(&InputEvent::Key {
            key: KeyCode::Digit6,
            pressed: true,
        });
        input_system(&mut world, &state, &mut settings);
        method_system(&mut world, &mut settings);
        let method = |e| world.get::<&Shading>(e).expect("shading").0;
        assert_eq!(method(a), ShadingMethod::Relief, "key 6 is relief mapping");
        assert_eq!(
            method(b),
            ShadingMethod::Steep,
            "unselected keeps its method"
        );
        world.remove_one::<Selected>(a).expect("selected");
        settings.requested_method = Some(ShadingMethod::Reference);
        method_system(&mut world, &mut settings);
        let method = |e| world.get::<&Shading>(e).expect("shading").0;
        assert_eq!(
            (method(a), method(b)),
            (ShadingMethod::Reference, ShadingMethod::Reference)
        );
    }

    use relief_input::InputEvent;
    use winit::keyboard::KeyCode;

    use super::*;

    fn input() -> InputState {
        InputState::new(crate::load_keymap(None).expect("default key map"))
    }

    fn camera(world: &World) -> OrbitCamera {
        *world
            .query::<&OrbitCamera>()
            .iter()
            .next()
            .expect("a camera")
    }

    #[test]
    fn the_wheel_zooms_within_limits_and_ignores_non_finite_input() {
        let mut world = World::new();
        world.spawn((OrbitCamera {
            target: Vec3::ZERO,
            distance: 3.0,
            yaw: 0.0,
            pitch: 0.0,
            fov_y: 0.8,
        },));
        let mut settings = Settings::default();
        let mut state = input();
        state.handle(&InputEvent::Wheel { lines: 1.0 });
        input_system(&mut world, &state, &mut settings);
        assert!(
            (camera(&world).distance - 2.7).abs() < 1e-5,
            "one line in zooms by 10%"
        );
        state.end_frame();
        state.handle(&InputEvent::Wheel { lines: f32::NAN });
        input_system(&mut world, &state, &mut settings);
        assert!(
            (camera(&world).distance - 2.7).abs() < 1e-5,
            "NaN scroll is ignored"
        );
        state.end_frame();
        state.handle(&InputEvent::Wheel { lines: -1000.0 });
        input_system(&mut world, &state, &mut settings);
        assert_eq!(camera(&world).distance, OrbitCamera::MAX_DISTANCE);
    }

    #[test]
    fn spinning_stops_while_paused_and_extraction_carries_the_method() {
        let mut world = World::new();
        let spin = Spin {
            axis: Vec3::Y,
            radians_per_second: 1.0,
        };
        let entity = world.spawn((Transform::default(), spin, Shading(ShadingMethod::Flat)));
        let mut settings = Settings::default();
        let mut state = input();
        state.handle(&InputEvent::Key {
            key: KeyCode::Digit2,
            pressed: true,
        });
        update_stage(&mut world, &state, &mut settings, 0.5);
        let turned = world.get::<&Transform>(entity).expect("transform").rotation;
        assert!(
            (turned.angle_between(Quat::IDENTITY) - 0.5).abs() < 1e-4,
            "half a second at 1 rad/s"
        );
        settings.paused = true;
        update_system(&mut world, &settings, 0.5);
        assert_eq!(
            world.get::<&Transform>(entity).expect("transform").rotation,
            turned
        );
        assert_eq!(
            world.get::<&Shading>(entity).expect("shading").0,
            ShadingMethod::NormalMapped
        );
        // Without a new request the entity keeps its own method, whatever the settings say.
        world.get::<&mut Shading>(entity).expect("shading").0 = ShadingMethod::Relief;
        state.end_frame();
        update_stage(&mut world, &state, &mut settings, 0.0);
        assert_eq!(
            world.get::<&Shading>(entity).expect("shading").0,
            ShadingMethod::Relief
        );
        // Entities without a renderable are not drawn; the camera falls back to a default.
        assert!(extract_system(&world, &settings).draws.is_empty());
    }
}
