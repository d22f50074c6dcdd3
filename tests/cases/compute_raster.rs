//! The compute raster (`relief_render::compute_path::Raster::Compute`) writes the visibility
//! buffer the hardware pass writes: the same pictures from outside, grazing, from inside a closed
//! cube (triangles crossing the eye's plane), for mirrored and instanced draws; `auto` takes it
//! for small frames only, and never where a draw is drawn forward against the raster's depth.

use relief::app::headless::render_to_pixels;
use relief::material::ShadingMethod;
use relief::render::OffscreenTarget;
use relief::render::compute_path::{Raster, RasterChoice};
use relief::render::method::ShadingPath;

use super::support::flip_error;

/// The frame of `app` through `choice`, with the raster that ran.
fn frame_through(
    app: &mut relief::app::App,
    target: &OffscreenTarget,
    choice: RasterChoice,
) -> (relief::render::Pixels, Option<Raster>) {
    app.renderer.set_compute_raster(choice);
    let (pixels, _) = render_to_pixels(app, target).expect("compute frame");
    (pixels, app.last_report().raster)
}

/// The share of pixels whose colour differs by more than `tolerance` (of 255) in some channel.
fn differing(a: &relief::render::Pixels, b: &relief::render::Pixels, tolerance: u8) -> f64 {
    let pairs = a.rgba.chunks(4).zip(b.rgba.chunks(4));
    let count = pairs
        .filter(|(p, q)| {
            p.iter()
                .zip(q.iter())
                .any(|(x, y)| x.abs_diff(*y) > tolerance)
        })
        .count();
    count as f64 / (a.rgba.len() / 4) as f64
}

/// Both rasters' frames of `app` agree: FLIP mean ≤ 0.005 and at most 1 % of the pixels off by
/// more than 8/255 (the hardware snaps vertices to a sub-pixel grid, the compute raster does
/// not: a pixel centre within a snap of an edge may go to the other triangle).
fn assert_rasters_agree(app: &mut relief::app::App, target: &OffscreenTarget, case: &str) {
    let (hardware, ran) = frame_through(app, target, RasterChoice::Hardware);
    assert_eq!(ran, Some(Raster::Hardware), "{case}: the hardware pass ran");
    let (compute, ran) = frame_through(app, target, RasterChoice::Compute);
    assert_eq!(ran, Some(Raster::Compute), "{case}: the compute raster ran");
    let (mean, p99) = flip_error(&hardware, &compute);
    let off = differing(&hardware, &compute, 8);
    println!(
        "{case}: hardware vs compute raster FLIP mean {mean:.5}, p99 {p99:.4}, {:.3} % off",
        off * 100.0
    );
    assert!(
        mean <= 0.005 && off <= 0.01,
        "{case}: the rasters differ (FLIP mean {mean:.5}, p99 {p99:.4}, {:.3} % of pixels off)",
        off * 100.0
    );
}

fn set_orbit(app: &mut relief::app::App, yaw: f32, pitch: f32, distance: f32) {
    if let Some(camera) = app
        .world
        .query_mut::<&mut relief::app::OrbitCamera>()
        .into_iter()
        .next()
    {
        camera.yaw = yaw;
        camera.pitch = pitch;
        camera.distance = distance;
    }
    app.update(0.0);
}

#[test]
fn the_compute_raster_draws_the_hardware_passs_cube() {
    let Some(mut app) = super::support::demo_app() else {
        return;
    };
    if app.renderer.visibility_unavailable().is_some() {
        super::support::missing_tool(
            "the visibility buffer on this adapter",
            "apt-get install -y mesa-vulkan-drivers (lavapipe has geometryShader)",
        );
        return;
    }
    let target = OffscreenTarget::new(&app.gpu, 160, 128).expect("offscreen target");
    app.renderer.set_shading_path(ShadingPath::Compute);
    for method in [
        ShadingMethod::NormalMapped,
        ShadingMethod::Occlusion,
        ShadingMethod::Exact,
    ] {
        app.set_method(method);
        // Outside; its top face at a grazing angle; from inside it (every wall crosses the eye's plane, and the
        // back faces are not culled there).
        for (yaw, pitch, distance) in [
            (0.6_f32, 0.4_f32, 3.0_f32),
            (1.1, 0.05, 2.2),
            (0.3, 0.2, 0.2),
        ] {
            set_orbit(&mut app, yaw, pitch, distance);
            let case = format!("{method} at yaw {yaw}, pitch {pitch}, distance {distance}");
            assert_rasters_agree(&mut app, &target, &case);
        }
    }
    app.renderer.set_compute_raster(RasterChoice::default());
    app.renderer.set_shading_path(ShadingPath::Forward);
}

/// Scene text: two interleaved `side`×`side` grids of rock cubes, one of them mirrored in x
/// (the mirror flips each triangle's screen winding, so back-face culling must flip with it),
/// seen from above at an angle.
fn grids_of_cubes(side: u32) -> String {
    let spacing = 6.0 / side as f32;
    let size = spacing * 0.35;
    let mut text = String::from(
        "ambient = 0.1\n[camera]\nposition = [0.0, 4.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\n\
         [[lights]]\nposition = [3.0, 5.0, 4.0]\n\n",
    );
    for (offset, mirror) in [(-0.25_f32, 1.0_f32), (0.25, -1.0)] {
        // A grid is centred on its object's translation.
        let start = spacing * offset;
        text.push_str(&format!(
            "[[objects]]\nshape = \"cube\"\ntranslation = [{start}, 0.0, {start}]\n\
             scale = [{}, {size}, {size}]\nrotation = [0.0, 30.0, 0.0]\n\
             material = {{ method = \"occlusion\", steps = 8 }}\n\
             instances = {{ grid = [{side}, 1, {side}], spacing = [{spacing}, 0.0, {spacing}] }}\n\n",
            mirror * size,
        ));
    }
    text
}

#[test]
fn mirrored_and_many_cubes_raster_alike_and_auto_keeps_big_frames_on_the_hardware_pass() {
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    if app.renderer.visibility_unavailable().is_some() {
        return;
    }
    let dir = super::support::scratch("compute-raster");
    let target = OffscreenTarget::new(&app.gpu, 160, 96).expect("offscreen target");
    app.renderer.set_shading_path(ShadingPath::Compute);
    let bound = relief::render::compute_path::COMPUTE_RASTER_MAX_TRIANGLES;
    // 8 cubes (96 triangles), and enough past the bound (12 triangles a cube).
    let many = ((bound / 24) as f64).sqrt().ceil() as u32 + 1;
    for side in [2, many] {
        let count = 2 * side * side;
        let path = dir.join(format!("grids_{side}.toml"));
        std::fs::write(&path, grids_of_cubes(side)).expect("scene file");
        app.open(&path).expect("the grids of cubes load");
        app.update(0.0);
        assert_rasters_agree(&mut app, &target, &format!("{count} cubes"));
        let (_, ran) = frame_through(&mut app, &target, RasterChoice::Auto);
        let expected = match u64::from(count) * 12 <= bound {
            true => Raster::Compute,
            false => Raster::Hardware,
        };
        assert_eq!(ran, Some(expected), "auto with {count} cubes");
    }
    app.renderer.set_shading_path(ShadingPath::Forward);
}

/// A frame with a draw the compute pass does not shade (the reference, drawn forward after it
/// against the raster pass's depth) keeps the hardware pass, even when the compute raster is
/// asked for: the compute raster writes no depth.
#[test]
fn a_forward_draw_in_a_compute_frame_keeps_the_hardware_pass() {
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    if app.renderer.visibility_unavailable().is_some() {
        return;
    }
    let scene = "ambient = 0.1\n[camera]\nposition = [0.0, 2.0, 5.0]\ntarget = [0.0, 0.0, 0.0]\n\n\
                 [[lights]]\nposition = [3.0, 5.0, 4.0]\n\n\
                 [[objects]]\nshape = \"cube\"\ntranslation = [-1.0, 0.0, 0.0]\n\
                 material = { method = \"occlusion\" }\n\n\
                 [[objects]]\nshape = \"cube\"\ntranslation = [1.0, 0.0, 0.0]\n\
                 material = { method = \"reference\" }\n";
    let path = super::support::scratch("compute-raster-forward").join("mixed.toml");
    std::fs::write(&path, scene).expect("scene file");
    app.load_scene(&path).expect("the mixed scene loads");
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 96, 64).expect("offscreen target");
    app.renderer.set_shading_path(ShadingPath::Compute);
    let (_, ran) = frame_through(&mut app, &target, RasterChoice::Compute);
    assert_eq!(ran, Some(Raster::Hardware));
    let passes = &app.last_report().passes;
    assert!(passes.iter().any(|p| p == "shade"), "{passes:?}");
    app.renderer.set_compute_raster(RasterChoice::default());
    app.renderer.set_shading_path(ShadingPath::Forward);
}
