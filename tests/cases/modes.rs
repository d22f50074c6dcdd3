//! The shading methods on the rock cube: each matches its reference image, and the tutorial's
//! three modes differ as the tutorial says they should.

use relief::app::headless::render_to_pixels;
use relief::app::{App, Light, OrbitCamera, Transform};
use relief::material::{HeightField, ParallaxParams, ShadingMethod};
use relief::mesh::shapes;
use relief::render::{OffscreenTarget, Pixels};

use super::support::{
    app_on, assert_matches_reference, demo_app, empty_app, flip_error, mean_abs_diff, textures,
    tilted_plane_centre,
};

const SIZE: u32 = 192;

fn render(app: &mut App, method: ShadingMethod, target: &OffscreenTarget) -> Pixels {
    app.set_method(method);
    app.update(0.0);
    render_to_pixels(app, target).expect("frame renders").0
}

// Thresholds: references were rendered on lavapipe (Mesa 22.3.6, Vulkan), where repeated runs
// are bit-identical (FLIP 0). The limits leave room for llvmpipe's GL backend and other Mesa
// versions, whose rasterisation and filtering differ by a few levels at edges, while a changed
// normal convention or a lost texture gives a FLIP mean above 0.05.
const MAX_FLIP_MEAN: f32 = 0.02;
const MAX_FLIP_P99: f32 = 0.3;

#[test]
fn each_mode_matches_its_reference_and_the_modes_differ() {
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, SIZE, SIZE).expect("offscreen target");
    let flat = render(&mut app, ShadingMethod::Flat, &target);
    let normal = render(&mut app, ShadingMethod::NormalMapped, &target);
    let parallax = render(&mut app, ShadingMethod::ParallaxOffset, &target);
    assert_matches_reference("cube_flat", &flat, MAX_FLIP_MEAN, MAX_FLIP_P99);
    assert_matches_reference("cube_normal_mapped", &normal, MAX_FLIP_MEAN, MAX_FLIP_P99);
    assert_matches_reference(
        "cube_parallax_offset",
        &parallax,
        MAX_FLIP_MEAN,
        MAX_FLIP_P99,
    );

    // Every other method of the table has its golden image too; a missing one fails.
    for &method in ShadingMethod::ALL {
        if matches!(
            method,
            ShadingMethod::Flat | ShadingMethod::NormalMapped | ShadingMethod::ParallaxOffset
        ) {
            continue;
        }
        let pixels = render(&mut app, method, &target);
        assert_matches_reference(
            &format!("cube_{}", method.id()),
            &pixels,
            MAX_FLIP_MEAN,
            MAX_FLIP_P99,
        );
        let (versus_parallax, _) = flip_error(&parallax, &pixels);
        assert!(
            versus_parallax > 0.005,
            "{method} looks like offset limiting (FLIP mean {versus_parallax:.4})"
        );
    }

    // (a) → (b): the normal map changes the lighting across the whole cube.
    // The cube covers about a third of the frame; the rest is identical background.
    let (flat_vs_normal, _) = flip_error(&flat, &normal);
    assert!(
        flat_vs_normal > 0.03,
        "flat and normal-mapped look alike (FLIP mean {flat_vs_normal:.4})"
    );
    // (b) → (c): parallax moves texels, a smaller but clear change.
    let normal_vs_parallax = mean_abs_diff(&normal, &parallax);
    assert!(
        normal_vs_parallax > 1.0,
        "parallax changed almost nothing (mean |Δ| {normal_vs_parallax:.3})"
    );
}

#[test]
fn parallax_with_zero_scale_and_bias_equals_normal_mapping() {
    let Some(mut app) = demo_app() else { return };
    app.settings.parallax = ParallaxParams::with_scale_bias(0.0, 0.0);
    let target = OffscreenTarget::new(&app.gpu, SIZE, SIZE).expect("offscreen target");
    let normal = render(&mut app, ShadingMethod::NormalMapped, &target);
    let parallax = render(&mut app, ShadingMethod::ParallaxOffset, &target);
    assert_eq!(
        mean_abs_diff(&normal, &parallax),
        0.0,
        "s = b = 0 must leave every texel in place"
    );
}

/// A plane whose albedo is one bright square on a dark ground and whose height is 1 everywhere,
/// so offset limiting shifts the whole texture by exactly `s·v.xy`.
fn probe_app(elevation_degrees: f32) -> Option<App> {
    let mut app = empty_app()?;
    let texels = 64;
    let albedo =
        image::DynamicImage::ImageRgb8(image::RgbImage::from_fn(texels, texels, |x, y| {
            let inside = (28..36).contains(&x) && (28..36).contains(&y);
            if inside {
                image::Rgb([255, 255, 255])
            } else {
                image::Rgb([20, 20, 20])
            }
        }));
    let height = HeightField::from_fn(texels, texels, |_, _| 1.0);
    let textures = textures(&albedo, None, Some(&height));
    app.spawn_surface(&shapes::plane(2.0), textures, Transform::default());
    // Unlit (ambient only): highlights would otherwise count as "bright square" pixels.
    app.world.spawn((Light {
        color: glam::Vec3::ZERO,
        ambient: 1.0,
        reach: 1.0,
    },));
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 2.5,
        yaw: 0.0,
        pitch: elevation_degrees.to_radians(),
        fov_y: 0.7,
    });
    Some(app)
}

/// Side of the probe's bright square in UV units (8 of 64 texels).
const SQUARE_UV: f64 = 8.0 / 64.0;
const PROBE_SIZE: u32 = 256;

/// The bright square on screen: centroid of pixels brighter than mid grey, and its height.
fn bright_square(pixels: &Pixels) -> ((f64, f64), f64) {
    let (mut sx, mut sy, mut n) = (0.0, 0.0, 0.0);
    let (mut top, mut bottom) = (u32::MAX, 0);
    for (index, pixel) in pixels.rgba.chunks_exact(4).enumerate() {
        if pixel[0] > 128 {
            let (x, y) = (index as u32 % pixels.width, index as u32 / pixels.width);
            sx += f64::from(x);
            sy += f64::from(y);
            n += 1.0;
            top = top.min(y);
            bottom = bottom.max(y);
        }
    }
    assert!(n > 4.0, "the bright square is not visible");
    ((sx / n, sy / n), f64::from(bottom - top + 1))
}

/// How far (in UV units) parallax moves the bright square relative to plain normal mapping.
///
/// The camera looks along the texture's v axis, so the shift is vertical on screen; the square's
/// own on-screen height converts pixels to UV units despite foreshortening.
fn parallax_shift_uv(elevation_degrees: f32, scale: f32) -> Option<f64> {
    let mut app = probe_app(elevation_degrees)?;
    app.settings.parallax = ParallaxParams::with_scale_bias(scale, 0.0);
    let target = OffscreenTarget::new(&app.gpu, PROBE_SIZE, PROBE_SIZE).expect("offscreen target");
    let (reference, height_px) =
        bright_square(&render(&mut app, ShadingMethod::NormalMapped, &target));
    let (shifted, _) = bright_square(&render(&mut app, ShadingMethod::ParallaxOffset, &target));
    let shift_px = ((shifted.0 - reference.0).powi(2) + (shifted.1 - reference.1).powi(2)).sqrt();
    Some(shift_px * SQUARE_UV / height_px)
}

#[test]
fn parallax_shift_follows_s_times_view_vector_and_vanishes_at_zero() {
    let Some(zero) = parallax_shift_uv(45.0, 0.0) else {
        return;
    };
    assert!(zero < 1e-9, "s = 0 moved the texture by {zero} UV");
    for (elevation, scale) in [(75.0_f32, 0.1_f32), (45.0, 0.05), (45.0, 0.1), (30.0, 0.1)] {
        // With h = 1 and b = 0 the offset is s·|v.xy| = s·cos(elevation) at the plane's centre.
        let expected = f64::from(scale * elevation.to_radians().cos());
        let measured = parallax_shift_uv(elevation, scale).expect("gpu");
        let error = (measured - expected).abs() / expected;
        assert!(
            error < 0.15,
            "elevation {elevation}°, s = {scale}: shift {measured:.4} UV, expected {expected:.4} (off by {:.0}%)",
            error * 100.0
        );
    }
}

#[test]
fn normal_map_red_tilts_along_u_and_green_toward_image_up() {
    use std::f32::consts::{FRAC_PI_2, PI};
    // The plane maps u to +X and image up (OBJ v, the bitangent) to −Z (relief_mesh::shapes::plane).
    let Some(red_toward_x) = tilted_plane_centre([218, 128, 218], FRAC_PI_2, Transform::default())
    else {
        return;
    };
    let red_away =
        tilted_plane_centre([218, 128, 218], -FRAC_PI_2, Transform::default()).expect("gpu");
    assert!(
        red_toward_x > red_away + 20,
        "+red must face +u (+X): lit {red_toward_x} vs {red_away}"
    );
    let green_toward_up =
        tilted_plane_centre([128, 218, 218], PI, Transform::default()).expect("gpu");
    let green_away = tilted_plane_centre([128, 218, 218], 0.0, Transform::default()).expect("gpu");
    assert!(
        green_toward_up > green_away + 20,
        "+green must face image up (OpenGL convention, −Z here): lit {green_toward_up} vs {green_away}"
    );
}

#[test]
fn the_gl_backend_matches_the_same_references() {
    // llvmpipe's GL is what a machine without Vulkan drivers falls back to.
    let gpu = match relief::render::GpuContext::headless_on(wgpu::Backends::GL) {
        Ok(gpu) => gpu,
        Err(error) => {
            super::support::missing_tool(
                &format!("an OpenGL adapter ({error})"),
                "apt-get install -y libegl1 libgl1-mesa-dri",
            );
            return;
        }
    };
    let mut app = app_on(gpu);
    app.load_demo_cube(&super::support::repo_assets())
        .expect("assets");
    let target = OffscreenTarget::new(&app.gpu, SIZE, SIZE).expect("offscreen target");
    for method in ShadingMethod::ALL {
        let pixels = render(&mut app, *method, &target);
        assert_matches_reference(
            &format!("cube_{}", method.id()),
            &pixels,
            MAX_FLIP_MEAN,
            MAX_FLIP_P99,
        );
    }
}

#[test]
fn non_finite_parallax_parameters_are_neutralised_not_passed_to_the_shader() {
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    app.settings.parallax = ParallaxParams::with_scale_bias(0.0, 0.0);
    let normal = render(&mut app, ShadingMethod::NormalMapped, &target);
    app.settings.parallax = ParallaxParams::with_scale_bias(f32::NAN, f32::INFINITY);
    let parallax = render(&mut app, ShadingMethod::ParallaxOffset, &target);
    assert_eq!(
        mean_abs_diff(&normal, &parallax),
        0.0,
        "NaN/∞ parameters must act as s = b = 0"
    );
}

/// Back faces of a closed mesh are skipped only where they cannot be seen: from inside the cube
/// every wall is a back face, and every wall is still drawn.
#[test]
fn from_inside_a_closed_cube_its_walls_are_drawn() {
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, 96, 96).expect("offscreen target");
    let outside = render(&mut app, ShadingMethod::Occlusion, &target);
    let background = &outside.rgba[..3];
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 0.05,
        yaw: 0.4,
        pitch: 0.3,
        fov_y: 1.2,
    });
    let inside = render(&mut app, ShadingMethod::Occlusion, &target);
    let empty = inside
        .rgba
        .chunks_exact(4)
        .filter(|p| {
            p[..3]
                .iter()
                .zip(background)
                .all(|(a, b)| a.abs_diff(*b) <= 2)
        })
        .count();
    assert!(
        empty * 20 < inside.rgba.len() / 4,
        "{empty} of {} pixels show the background from inside the cube",
        inside.rgba.len() / 4
    );
}
