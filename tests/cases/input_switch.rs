//! Input drives the pipeline variant: synthetic events in, the next frame's pipeline out.

use relief::app::headless::render_to_pixels;
use relief::app::{App, OrbitCamera};
use relief::input::{InputEvent, MouseButton};
use relief::material::{ShadingMethod, VariantKey};
use relief::render::OffscreenTarget;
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
        3,
        "each variant compiled once, on first use"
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

/// Writes `text` as the app's reloadable shader file (in its own folder) and returns the path.
fn use_shader_file(app: &mut App, folder: &str, text: &str) -> std::path::PathBuf {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join(folder);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("surface.wgsl");
    std::fs::write(&path, text).expect("write the shader");
    app.set_shader_path(path.clone());
    path
}

#[test]
fn r_reloads_the_shader_and_a_broken_edit_keeps_the_old_one() {
    let Some(mut app) = demo_app() else { return };
    let good = relief::render::shader::bundled_surface_shader().text;
    let path = use_shader_file(
        &mut app,
        "shader-reload",
        &good.replace("fn fs_flat(", "fn fs_flat_renamed("),
    );
    app.set_method(ShadingMethod::NormalMapped);
    let target = OffscreenTarget::new(&app.gpu, 48, 48).expect("offscreen target");
    app.update(0.0);
    let before = render_to_pixels(&mut app, &target).expect("renders").0;

    // A shader that parses but lacks an entry point the variant table names is rejected too,
    // and the frame is drawn exactly as before.
    key(&mut app, KeyCode::KeyR);
    app.update(0.0);
    let error = app
        .settings
        .shader_error
        .clone()
        .expect("the broken shader is reported");
    assert!(
        error.contains("surface.wgsl") && error.contains("fs_flat"),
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
    let edited = relief::render::shader::bundled_surface_shader().text.replace(
        "return shade(albedo_at(input.uv, ddx, ddy), normal, input.world_position);\n}\n\n@fragment\nfn fs_normal_mapped",
        "return shade(albedo_at(input.uv, ddx, ddy) + textureSample(normal_map, material_sampler, input.uv).rgb, normal, input.world_position);\n}\n\n@fragment\nfn fs_normal_mapped",
    );
    assert!(
        edited.contains("+ textureSample(normal_map"),
        "the edit applies to the bundled shader"
    );
    use_shader_file(&mut app, "shader-layout", &edited);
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
    assert!(error.contains("surface.wgsl"), "{error}");
    assert_eq!(
        render_to_pixels(&mut app, &target)
            .expect("still renders")
            .0,
        before
    );
}
