//! The renderer builds only what the scene calls for: pipelines, textures and passes.

use relief::app::headless::render_to_pixels;
use relief::app::{App, OrbitCamera, Transform};
use relief::material::{MaterialTextures, ShadingMethod, TextureSlot};
use relief::mesh::shapes;
use relief::render::VariantKey;
use relief::render::{FrameTarget, OffscreenTarget};

use super::support::{demo_app, empty_app};

#[test]
fn a_flat_scene_uploads_only_the_albedo_and_draws_with_one_pipeline() {
    let Some(mut app) = demo_app() else { return };
    app.set_method(ShadingMethod::Flat);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    render_to_pixels(&mut app, &target).expect("renders");
    let material = relief_material_of(&app);
    assert_eq!(
        app.renderer.uploaded_textures(material),
        vec![TextureSlot::Albedo]
    );
    assert_eq!(
        app.last_report().variants,
        vec![VariantKey::new(ShadingMethod::Flat, true)]
    );
    // The plan's pipelines: the one drawn and those a method key can switch to, compiled at load.
    let switchable: Vec<VariantKey> = ShadingMethod::ALL
        .iter()
        .map(|&method| VariantKey::new(method, true))
        .collect();
    let mut compiled = app.renderer.compiled_variants();
    compiled.sort();
    let mut expected = switchable.clone();
    expected.sort();
    assert_eq!(compiled, expected);
    assert_eq!(
        app.last_report().passes,
        vec!["surface".to_owned()],
        "no overlay pass without an overlay"
    );

    app.set_method(ShadingMethod::ParallaxOffset);
    app.update(0.0);
    render_to_pixels(&mut app, &target).expect("renders");
    assert_eq!(
        app.renderer.uploaded_textures(material),
        vec![
            TextureSlot::Albedo,
            TextureSlot::Normal,
            TextureSlot::Height
        ]
    );
    assert_eq!(
        app.renderer.compiled_variants().len(),
        switchable.len(),
        "switching compiled nothing new"
    );
    assert_eq!(
        app.renderer.transient_allocations(),
        1,
        "the depth buffer is allocated once and reused"
    );
}

fn relief_material_of(app: &App) -> relief::render::MaterialId {
    app.world
        .query::<&relief::app::Renderable>()
        .iter()
        .next()
        .expect("the cube")
        .material
}

#[test]
fn a_mesh_without_tangents_is_drawn_flat_and_says_so() {
    let Some(mut app) = empty_app() else { return };
    let mut mesh = shapes::plane(2.0);
    mesh.has_tangents = false;
    app.spawn_surface(
        &mesh,
        MaterialTextures::from_images("bare", [None, None, None]),
        Transform::default(),
    );
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 3.0,
        yaw: 0.0,
        pitch: 0.8,
        fov_y: 0.8,
    });
    app.set_method(ShadingMethod::ParallaxOffset);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 32, 32).expect("offscreen target");
    render_to_pixels(&mut app, &target).expect("renders");
    let report = app.last_report();
    assert_eq!(
        report.degraded,
        vec![relief::render::method::Fallback {
            requested: ShadingMethod::ParallaxOffset,
            used: ShadingMethod::Flat,
            why: relief::render::method::FallbackReason::NoTangents,
        }]
    );
    assert_eq!(
        report.variants,
        vec![VariantKey::new(ShadingMethod::Flat, false)]
    );
}

#[test]
fn a_zero_sized_target_renders_nothing_and_does_not_fail() {
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, 8, 8).expect("offscreen target");
    app.update(0.0);
    let report = app
        .render(
            FrameTarget {
                view: &target.view,
                size: (0, 0),
            },
            None,
        )
        .expect("a minimised window is fine");
    assert!(report.passes.is_empty() && report.variants.is_empty());
}

#[test]
fn a_target_larger_than_the_device_allows_is_a_clear_error() {
    let Some(app) = demo_app() else { return };
    let max = app.gpu.device.limits().max_texture_dimension_2d;
    let error = match OffscreenTarget::new(&app.gpu, max + 1, 16) {
        Ok(_) => panic!("a {}-wide target must be refused", max + 1),
        Err(error) => error.to_string(),
    };
    assert!(
        error.contains(&format!("{}×16", max + 1)) && error.contains(&max.to_string()),
        "{error}"
    );
}

#[test]
fn every_pass_is_timed_on_the_gpu_blocking_or_from_a_finished_frame() {
    let Some(mut app) = demo_app() else { return };
    assert!(
        app.gpu.timestamps,
        "lavapipe supports timestamp queries; {}",
        app.gpu.adapter_description()
    );
    let target = OffscreenTarget::new(&app.gpu, 32, 32).expect("offscreen target");
    app.update(0.0);
    let frame = FrameTarget {
        view: &target.view,
        size: target.size,
    };
    let report = app.render(frame, None).expect("renders").clone();
    assert_eq!(report.timings.len(), 1, "{:?}", report.timings);
    assert_eq!(report.timings[0].pass, "surface");
    assert!(report.timings[0].milliseconds > 0.0 && report.timings[0].milliseconds < 10_000.0);

    app.renderer
        .set_timing_readback(relief::render::TimingReadback::Latest);
    let mut timed = 0;
    for _ in 0..6 {
        let frame = FrameTarget {
            view: &target.view,
            size: target.size,
        };
        let report = app.render(frame, None).expect("renders");
        timed += usize::from(
            report
                .timings
                .iter()
                .any(|t| t.pass == "surface" && t.milliseconds > 0.0),
        );
    }
    assert!(
        timed >= 4,
        "the non-blocking timer reported only {timed} of 6 frames"
    );
}

#[test]
fn two_objects_with_different_methods_render_in_one_frame() {
    let Some(mut app) = empty_app() else { return };
    let assets = super::support::repo_assets();
    let rock =
        || MaterialTextures::load(&assets.rock_material(), "rock").expect("the bundled rock loads");
    let place = |x: f32| Transform {
        translation: glam::Vec3::new(x, 0.0, 0.0),
        ..Transform::default()
    };
    let left = app.spawn_surface(&shapes::plane(1.0), rock(), place(-0.55));
    let right = app.spawn_surface(&shapes::plane(1.0), rock(), place(0.55));
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 1.5,
        yaw: 0.0,
        pitch: 0.9,
        fov_y: 0.8,
    });
    let target = OffscreenTarget::new(&app.gpu, 96, 48).expect("offscreen target");
    let frame = |app: &mut App, methods: [ShadingMethod; 2]| {
        for (entity, method) in [left, right].into_iter().zip(methods) {
            app.world
                .get::<&mut relief::app::Shading>(entity)
                .expect("a shaded entity")
                .0 = method;
        }
        app.update(0.0);
        render_to_pixels(app, &target).expect("renders").0
    };
    let both_flat = frame(&mut app, [ShadingMethod::Flat, ShadingMethod::Flat]);
    let mixed = frame(&mut app, [ShadingMethod::Flat, ShadingMethod::Relief]);
    assert_eq!(
        app.last_report().variants,
        vec![
            VariantKey::new(ShadingMethod::Flat, true),
            VariantKey::new(ShadingMethod::Relief, true)
        ],
        "one frame, two pipelines"
    );
    // The left half is the same flat plane; the right half is relief-mapped.
    let half = |pixels: &relief::render::Pixels, right: bool| -> Vec<u8> {
        pixels
            .rgba
            .chunks_exact(4)
            .enumerate()
            .filter(|(i, _)| ((i % 96) >= 48) == right)
            .flat_map(|(_, p)| p.to_vec())
            .collect()
    };
    assert_eq!(half(&both_flat, false), half(&mixed, false));
    let changed = half(&both_flat, true)
        .iter()
        .zip(half(&mixed, true))
        .filter(|(a, b)| a.abs_diff(*b) > 8)
        .count();
    assert!(
        changed > 500,
        "relief mapping changed only {changed} channels"
    );
}

/// A material lacking the map a method needs runs the best method it can, says so with the
/// reason in the frame report and the plan, and uploads nothing for the method it could not run.
#[test]
fn a_method_whose_map_is_missing_falls_back_and_the_plan_says_why() {
    use relief::render::method::{Fallback, FallbackReason};
    let Some(mut app) = empty_app() else { return };
    let normal = image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(8, 8, |x, _| {
        image::Rgb([128 + 8 * x as u8, 128, 230])
    }));
    let textures =
        super::support::textures(&super::support::solid([200, 120, 60]), Some(&normal), None);
    app.spawn_surface(&shapes::plane(2.0), textures, Transform::default());
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 3.0,
        yaw: 0.0,
        pitch: 0.8,
        fov_y: 0.8,
    });
    let target = OffscreenTarget::new(&app.gpu, 32, 32).expect("offscreen target");
    app.set_method(ShadingMethod::NormalMapped);
    app.update(0.0);
    let (normal_mapped, _) = render_to_pixels(&mut app, &target).expect("renders");
    for method in [
        ShadingMethod::Occlusion,
        ShadingMethod::Cone,
        ShadingMethod::Reference,
    ] {
        app.set_method(method);
        app.update(0.0);
        let (pixels, _) = render_to_pixels(&mut app, &target).expect("renders");
        let report = app.last_report().clone();
        assert_eq!(
            report.degraded,
            vec![Fallback {
                requested: method,
                used: ShadingMethod::NormalMapped,
                why: FallbackReason::NoHeightMap,
            }]
        );
        assert_eq!(
            report.variants,
            vec![VariantKey::new(ShadingMethod::NormalMapped, true)]
        );
        assert_eq!(
            pixels.rgba, normal_mapped.rgba,
            "{method}: drawn as normal mapping"
        );
        let material = relief_material_of(&app);
        assert!(
            !app.renderer
                .uploaded_textures(material)
                .iter()
                .any(|slot| matches!(slot, TextureSlot::Height | TextureSlot::Cone)),
            "nothing uploaded for the method that could not run"
        );
        let plan = relief::app::plan::build(
            &app,
            &report,
            (relief::render::method::ShadingPath::Forward, "test"),
            (32, 32),
            0,
        );
        assert_eq!(plan.fallbacks.len(), 1);
        assert_eq!(plan.fallbacks[0].requested, method.id());
        assert_eq!(plan.fallbacks[0].why, "the material has no height map");
    }
}
