//! Input drives the pipeline variant: synthetic events in, the next frame's pipeline out.

use relief::app::headless::render_to_pixels;
use relief::app::{App, OrbitCamera};
use relief::input::{InputEvent, MouseButton};
use relief::material::ShadingMethod;
use relief::render::OffscreenTarget;
use relief::render::VariantKey;
use relief::render::shader::ShaderLibrary;
use winit::keyboard::KeyCode;

use super::support::demo_app;

fn frame_variants(app: &mut App) -> Vec<VariantKey> {
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    render_to_pixels(app, &target).expect("frame renders");
    app.last_report().variants.clone()
}

fn key(app: &mut App, key: KeyCode) {
    app.handle_input(&InputEvent::Key { key, pressed: true });
    app.handle_input(&InputEvent::Key {
        key,
        pressed: false,
    });
}

#[test]
fn pressing_2_draws_the_next_frame_with_the_normal_mapping_pipeline() {
    let Some(mut app) = demo_app() else { return };
    key(&mut app, KeyCode::Digit1);
    assert_eq!(
        frame_variants(&mut app),
        vec![VariantKey::new(ShadingMethod::Flat, true)]
    );
    key(&mut app, KeyCode::Digit2);
    assert_eq!(
        frame_variants(&mut app),
        vec![VariantKey::new(ShadingMethod::NormalMapped, true)]
    );
    key(&mut app, KeyCode::Digit3);
    assert_eq!(
        frame_variants(&mut app),
        vec![VariantKey::new(ShadingMethod::ParallaxOffset, true)]
    );
    assert_eq!(
        app.renderer.compiled_variants().len(),
        ShadingMethod::ALL.len(),
        "every method's variant compiled once, when the cube loaded (tests/cases/precompile.rs)"
    );
}

fn orbit_yaw(app: &App) -> f32 {
    app.world
        .query::<&OrbitCamera>()
        .iter()
        .next()
        .expect("a camera")
        .yaw
}

#[test]
fn a_click_cycles_the_mode_and_a_drag_orbits_instead() {
    let Some(mut app) = demo_app() else { return };
    app.set_method(ShadingMethod::Flat);
    let press = InputEvent::MouseButton {
        button: MouseButton::Left,
        pressed: true,
    };
    let release = InputEvent::MouseButton {
        button: MouseButton::Left,
        pressed: false,
    };
    app.handle_input(&InputEvent::CursorMoved { x: 100.0, y: 100.0 });
    app.handle_input(&press);
    app.handle_input(&release);
    assert_eq!(
        frame_variants(&mut app),
        vec![VariantKey::new(ShadingMethod::NormalMapped, true)]
    );

    let yaw_before = orbit_yaw(&app);
    app.handle_input(&press);
    app.update(0.0);
    app.handle_input(&InputEvent::CursorMoved { x: 160.0, y: 110.0 });
    app.update(0.0);
    app.handle_input(&release);
    assert_eq!(
        frame_variants(&mut app),
        vec![VariantKey::new(ShadingMethod::NormalMapped, true)],
        "a drag must not cycle the mode"
    );
    assert!(
        (orbit_yaw(&app) - yaw_before).abs() > 0.1,
        "a drag must orbit the camera"
    );
}

#[test]
fn space_pauses_f1_hides_the_overlay_and_escape_quits() {
    let Some(mut app) = demo_app() else { return };
    assert!(!app.settings.paused && app.settings.overlay_visible && !app.settings.quit_requested);
    key(&mut app, KeyCode::Space);
    key(&mut app, KeyCode::F1);
    key(&mut app, KeyCode::Escape);
    app.update(0.016);
    assert!(app.settings.paused && !app.settings.overlay_visible && app.settings.quit_requested);
}

/// Writes the shader library, with `file` replaced by `text`, into its own folder and makes it
/// the app's reloadable library; returns the path of `file`.
fn use_shader_dir(app: &mut App, folder: &str, file: &str, text: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(folder);
    std::fs::create_dir_all(&dir).expect("temp dir");
    for shader in ShaderLibrary::bundled().files {
        let name = shader.path.file_name().expect("a file name");
        std::fs::write(dir.join(name), &shader.text).expect("write the shader");
    }
    let path = dir.join(file);
    std::fs::write(&path, text).expect("write the shader");
    app.set_shader_path(dir);
    path
}

fn bundled(file: &str) -> String {
    ShaderLibrary::bundled()
        .file_mut(file)
        .map(|file| file.text.clone())
        .expect("a library file")
}

#[test]
fn r_reloads_the_shader_and_a_broken_edit_keeps_the_old_one() {
    let Some(mut app) = demo_app() else { return };
    let good = bundled("fragment.wgsl");
    let path = use_shader_dir(
        &mut app,
        "shader-reload",
        "fragment.wgsl",
        &good.replace("fn fs_shade(", "fn fs_shade_renamed("),
    );
    app.set_method(ShadingMethod::NormalMapped);
    let target = OffscreenTarget::new(&app.gpu, 48, 48).expect("offscreen target");
    app.update(0.0);
    let before = render_to_pixels(&mut app, &target).expect("renders").0;

    // A library that parses but lacks an entry point the pipelines use is rejected too,
    // and the frame is drawn exactly as before.
    key(&mut app, KeyCode::KeyR);
    app.update(0.0);
    let error = app
        .settings
        .shader_error
        .clone()
        .expect("the broken shader is reported");
    assert!(
        error.contains("fragment.wgsl") && error.contains("fs_shade"),
        "{error}"
    );
    let after = render_to_pixels(&mut app, &target)
        .expect("still renders")
        .0;
    assert_eq!(before, after, "the previous pipelines stay in use");

    std::fs::write(&path, good).expect("write");
    key(&mut app, KeyCode::KeyR);
    app.update(0.0);
    assert_eq!(app.settings.shader_error, None, "a fixed shader reloads");
    assert_eq!(
        render_to_pixels(&mut app, &target).expect("renders").0,
        before
    );
}

#[test]
fn a_shader_edit_that_breaks_a_pipeline_layout_is_rejected_and_the_old_one_kept() {
    let Some(mut app) = demo_app() else { return };
    // Valid WGSL, but flat shading now samples the normal map, which its layout does not bind.
    let edited = bundled("flat.wgsl").replace(
        "return Hit(s.uv, 0.0, 0u);",
        "return Hit(s.uv + 0.0 * textureSampleGrad(normal_map, material_sampler, s.uv, s.ddx, s.ddy).xy, 0.0, 0u);",
    );
    assert!(
        edited.contains("0.0 * textureSampleGrad(normal_map"),
        "the edit applies to the bundled shader"
    );
    use_shader_dir(&mut app, "shader-layout", "flat.wgsl", &edited);
    app.set_method(ShadingMethod::Flat);
    let target = OffscreenTarget::new(&app.gpu, 48, 48).expect("offscreen target");
    app.update(0.0);
    let before = render_to_pixels(&mut app, &target).expect("renders").0;
    key(&mut app, KeyCode::KeyR);
    app.update(0.0);
    let error = app
        .settings
        .shader_error
        .clone()
        .expect("the layout mismatch is reported");
    assert!(
        error.contains("shader-layout"),
        "the message names the library: {error}"
    );
    assert_eq!(
        render_to_pixels(&mut app, &target)
            .expect("still renders")
            .0,
        before
    );
}

/// A right click selects the object under the cursor; a method key then changes only it; a right
/// click on nothing clears the selection and keys apply to everything again.
#[test]
fn a_right_click_selects_the_object_under_the_cursor_for_the_method_keys() {
    use relief::app::{Shading, Transform};
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    let textures = || {
        super::support::textures(
            &super::support::solid([180, 180, 180]),
            None,
            Some(&relief::material::HeightField::from_fn(8, 8, |x, _| {
                x as f32 / 8.0
            })),
        )
    };
    let plane = relief::mesh::shapes::plane(1.0);
    for x in [-0.8_f32, 0.8] {
        app.spawn_surface(
            &plane,
            textures(),
            Transform {
                translation: glam::Vec3::new(x, 0.0, 0.0),
                ..Transform::default()
            },
        );
    }
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 3.0,
        yaw: 0.0,
        pitch: 1.2,
        fov_y: 0.8,
    });
    app.set_method(ShadingMethod::Flat);
    let size = 96;
    let target = OffscreenTarget::new(&app.gpu, size, size).expect("offscreen target");
    let methods = |app: &App| {
        let mut by_x: Vec<(f32, ShadingMethod)> = app
            .world
            .query::<(&Transform, &Shading)>()
            .iter()
            .map(|(t, s)| (t.translation.x, s.0))
            .collect();
        by_x.sort_by(|a, b| a.0.total_cmp(&b.0));
        by_x.into_iter().map(|(_, m)| m).collect::<Vec<_>>()
    };
    let right_click = |app: &mut App, x: f64, y: f64| {
        app.handle_input(&InputEvent::CursorMoved { x, y });
        for pressed in [true, false] {
            app.handle_input(&InputEvent::MouseButton {
                button: MouseButton::Right,
                pressed,
            });
        }
        app.update(0.0);
        // The pick happens with the frame, which knows the size and the camera.
        render_to_pixels(app, &target).expect("frame renders");
    };
    app.update(0.0);
    render_to_pixels(&mut app, &target).expect("frame renders");
    // The left plane sits left of the centre, the right one right of it.
    right_click(&mut app, f64::from(size) * 0.25, f64::from(size) * 0.5);
    key(&mut app, KeyCode::Digit4);
    app.update(0.0);
    assert_eq!(methods(&app), [ShadingMethod::Steep, ShadingMethod::Flat]);
    right_click(&mut app, f64::from(size) * 0.75, f64::from(size) * 0.5);
    key(&mut app, KeyCode::Digit5);
    app.update(0.0);
    assert_eq!(
        methods(&app),
        [ShadingMethod::Steep, ShadingMethod::Occlusion]
    );
    // The top corner shows only the background: nothing selected, keys apply to both.
    right_click(&mut app, 1.0, 1.0);
    key(&mut app, KeyCode::Digit2);
    app.update(0.0);
    assert_eq!(
        methods(&app),
        [ShadingMethod::NormalMapped, ShadingMethod::NormalMapped]
    );
}
