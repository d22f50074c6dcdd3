//! Pipelines are compiled when a scene loads (issue 8): after the first frame, switching to any
//! method by its key (or toggling an effect and then switching) compiles nothing.

use relief::app::App;
use relief::app::headless::render_to_pixels;
use relief::input::{InputEvent, Trigger};
use relief::material::{Effects, ShadingMethod};
use relief::render::method::{ShadingPath, all_specs};
use relief::render::{OffscreenTarget, VariantKey};

use super::support::{demo_app, empty_app};

/// Presses and releases the key a method row names (the default key map has it).
fn press(app: &mut App, key: &str) {
    let Some(Trigger::Key(code)) = Trigger::parse(key) else {
        panic!("the method table's key {key} is a keyboard key");
    };
    app.handle_input(&InputEvent::Key {
        key: code,
        pressed: true,
    });
    app.handle_input(&InputEvent::Key {
        key: code,
        pressed: false,
    });
}

fn frame(app: &mut App, target: &OffscreenTarget) -> Vec<VariantKey> {
    app.update(0.0);
    render_to_pixels(app, target).expect("the frame renders");
    app.last_report().variants.clone()
}

/// Every method key after the first frame: each draws with its own method and none compiles.
fn cycle_keys_without_compiling(app: &mut App, target: &OffscreenTarget, what: &str) {
    let compiled = app.renderer.pipeline_compiles();
    for row in all_specs() {
        press(app, row.key);
        let variants = frame(app, target);
        assert_eq!(
            variants.iter().map(|key| key.method).collect::<Vec<_>>(),
            vec![row.method],
            "{what}: key {} draws {}",
            row.key,
            row.method
        );
        assert_eq!(
            app.renderer.pipeline_compiles(),
            compiled,
            "{what}: switching to {} with key {} compiled a pipeline",
            row.method,
            row.key
        );
    }
}

#[test]
fn switching_methods_by_key_after_load_compiles_nothing() {
    let Some(mut app) = demo_app() else { return };
    let after_load = app.renderer.pipeline_compiles();
    assert!(
        after_load >= ShadingMethod::ALL.len(),
        "loading compiled the switchable variants ({after_load} pipelines)"
    );
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("offscreen target");
    frame(&mut app, &target);
    assert_eq!(
        app.renderer.pipeline_compiles(),
        after_load,
        "the first frame found its pipeline compiled"
    );
    cycle_keys_without_compiling(&mut app, &target, "forward");

    // An effect toggled in the overlay (it edits the settings) is a new set of variants for
    // every key: the next update compiles them, once, and the keys compile nothing after it.
    let before_toggle = app.renderer.pipeline_compiles();
    app.settings.effects = Effects {
        self_shadow: true,
        silhouette: true,
        ..Effects::NONE
    };
    frame(&mut app, &target);
    assert!(
        app.renderer.pipeline_compiles() > before_toggle,
        "the effects' variants were compiled at the toggle"
    );
    cycle_keys_without_compiling(&mut app, &target, "with effects");
}

#[test]
fn the_compute_path_precompiles_its_pipelines_too() {
    let Some(mut app) = empty_app() else { return };
    app.renderer.set_shading_path(ShadingPath::Compute);
    app.load_demo_cube(&super::support::repo_assets())
        .expect("bundled assets load");
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("offscreen target");
    frame(&mut app, &target);
    assert!(
        app.last_report().passes.iter().any(|pass| pass == "shade"),
        "the compute path ran: {:?}",
        app.last_report().passes
    );
    cycle_keys_without_compiling(&mut app, &target, "compute");

    // The visibility buffer's pipelines too, when asked for before the scene loads.
    let Some(mut app) = empty_app() else { return };
    app.renderer.set_shading_path(ShadingPath::Compute);
    app.renderer
        .set_compute_attributes(relief::render::compute_path::Attributes::Visibility);
    app.load_demo_cube(&super::support::repo_assets())
        .expect("bundled assets load");
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("offscreen target");
    let at_load = app.renderer.pipeline_compiles();
    frame(&mut app, &target);
    assert_eq!(
        app.renderer.pipeline_compiles(),
        at_load,
        "the first frame through the visibility buffer compiled a pipeline"
    );
    assert!(
        app.last_report()
            .passes
            .iter()
            .any(|pass| pass == "visibility"),
        "the visibility buffer ran: {:?}",
        app.last_report().passes
    );
    cycle_keys_without_compiling(&mut app, &target, "compute, visibility buffer");
}

#[test]
fn precompiling_on_several_threads_compiles_the_same_variants() {
    let (Some(mut threaded), Some(mut serial)) = (demo_app(), empty_app()) else {
        return;
    };
    // The demo app precompiled on every core at load; `serial` compiles on one thread.
    let keys = threaded.renderer.switchable_variants(
        draws(&threaded),
        relief::render::precompile::EffectVariants::Current,
    );
    assert_eq!(keys.len(), ShadingMethod::ALL.len(), "{keys:?}");
    let compiled = serial.renderer.precompile_on(&serial.gpu, keys.clone(), 1);
    assert_eq!(serial.renderer.compiled_variants(), keys);
    assert_eq!(threaded.renderer.compiled_variants(), keys);
    assert_eq!(compiled, serial.renderer.pipeline_compiles());
    assert_eq!(
        threaded.renderer.precompile(&threaded.gpu, keys),
        0,
        "a second precompile finds everything compiled"
    );
}

fn draws(app: &App) -> Vec<(relief::render::MeshId, relief::render::MaterialId)> {
    app.world
        .query::<&relief::app::Renderable>()
        .iter()
        .map(|r| (r.mesh, r.material))
        .collect()
}
