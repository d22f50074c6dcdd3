//! Hard cases through the whole pipeline: mirrored UV islands and grazing views.

use relief::app::headless::render_to_pixels;
use relief::app::{App, OrbitCamera, Transform};
use relief::material::{ParallaxParams, ShadingMethod};
use relief::mesh::{Mesh, Submesh, TangentMethod, Vertex, generate_tangents, shapes};
use relief::render::{OffscreenTarget, Pixels};

use super::support::{empty_app, solid, textures, tilted_plane_centre};

/// Two quads side by side in the XZ plane facing +Y; the right one's texture is mirrored in u,
/// as when an artist mirrors half a model's UVs to save texture space.
fn mirrored_pair() -> Mesh {
    let vertex = |x: f32, z: f32, u: f32| Vertex {
        position: [x, 0.0, z],
        normal: [0.0, 1.0, 0.0],
        uv: [u, z + 0.5],
        tangent: [0.0; 4],
    };
    let vertices = vec![
        vertex(-1.0, -0.5, 0.0),
        vertex(-1.0, 0.5, 0.0),
        vertex(0.0, 0.5, 1.0),
        vertex(0.0, -0.5, 1.0),
        vertex(0.0, -0.5, 1.0),
        vertex(0.0, 0.5, 1.0),
        vertex(1.0, 0.5, 0.0),
        vertex(1.0, -0.5, 0.0),
    ];
    let indices = vec![0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7];
    let mut mesh = Mesh {
        name: "mirrored pair".into(),
        vertices,
        submeshes: vec![Submesh {
            material: None,
            indices: 0..indices.len() as u32,
        }],
        indices,
        colors: None,
        has_uvs: true,
        has_tangents: false,
    };
    generate_tangents(&mut mesh, TangentMethod::MikkTSpace);
    mesh
}

fn app_with(mesh: &Mesh, normal_rgb: [u8; 3], albedo_grey: u8, camera: OrbitCamera) -> Option<App> {
    let mut app = empty_app()?;
    let textures = textures(&solid([albedo_grey; 3]), Some(&solid(normal_rgb)), None);
    app.spawn_surface(mesh, textures, Transform::default());
    app.set_camera(camera);
    Some(app)
}

fn half_brightness(pixels: &Pixels) -> (f64, f64) {
    let (mut left, mut right, mut count) = (0.0, 0.0, 0.0);
    for y in pixels.height / 3..pixels.height * 2 / 3 {
        for x in 0..pixels.width / 2 - 2 {
            let index = ((y * pixels.width + x) * 4) as usize;
            let mirror = ((y * pixels.width + pixels.width - 1 - x) * 4) as usize;
            left += f64::from(pixels.rgba[index]);
            right += f64::from(pixels.rgba[mirror]);
            count += 1.0;
        }
    }
    (left / count, right / count)
}

fn render_halves(normal_rgb: [u8; 3], light_angle: f32) -> Option<(f64, f64)> {
    let overhead = OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 3.0,
        yaw: 0.0,
        pitch: 1.5,
        fov_y: 0.8,
    };
    let mut app = app_with(&mirrored_pair(), normal_rgb, 200, overhead)?;
    app.settings.light_angle = light_angle;
    app.settings.light_height = 1.0;
    app.settings.light_radius = 4.0;
    app.set_method(ShadingMethod::NormalMapped);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 96, 48).expect("offscreen target");
    Some(half_brightness(
        &render_to_pixels(&mut app, &target).expect("renders").0,
    ))
}

#[test]
fn a_mirrored_uv_island_tilts_along_its_own_u_and_keeps_image_up() {
    use std::f32::consts::{FRAC_PI_2, PI};
    let mesh = mirrored_pair();
    assert!(mesh.has_tangents);
    let handedness: Vec<f32> = mesh.vertices.iter().map(|v| v.tangent[3]).collect();
    assert!(
        handedness.contains(&1.0) && handedness.contains(&-1.0),
        "one island is mirrored: {handedness:?}"
    );

    // Red = tilt along +u: +X on the left quad, −X on the mirrored right quad.
    let Some((left, right)) = render_halves([218, 128, 218], FRAC_PI_2) else {
        return;
    };
    assert!(
        left > right + 20.0,
        "light at +X: left {left:.0} must outshine mirrored right {right:.0}"
    );
    let (left, right) = render_halves([218, 128, 218], -FRAC_PI_2).expect("gpu");
    assert!(
        right > left + 20.0,
        "light at −X: mirrored right {right:.0} must outshine left {left:.0}"
    );

    // Green = tilt towards image up (−Z on both quads): mirroring u must not flip it.
    let (left_up, right_up) = render_halves([128, 218, 218], PI).expect("gpu");
    let (left_down, right_down) = render_halves([128, 218, 218], 0.0).expect("gpu");
    assert!(
        (left_up - right_up).abs() < 6.0,
        "image up differs across the mirror: {left_up:.0} vs {right_up:.0}"
    );
    assert!(
        left_up > left_down + 20.0 && right_up > right_down + 20.0,
        "green must face image up on both islands"
    );
}

#[test]
fn parallax_at_a_grazing_view_never_shades_black() {
    // Rock normal and height maps on a flat grey plane seen 1.5° above its surface: the offset
    // is at its largest; no pixel may come out black (what non-finite shading produces).
    let height = relief::material::procedural::rock_height(64, 3);
    let normal = relief::material::bake::normal_from_height(&height, 0.04, true);
    let Some(mut app) = empty_app() else { return };
    let normal = image::DynamicImage::ImageRgb8(normal);
    let textures = textures(&solid([180; 3]), Some(&normal), Some(&height));
    app.spawn_surface(&shapes::grid(4.0, 8), textures, Transform::default());
    app.set_camera(OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 2.0,
        yaw: 0.3,
        pitch: 1.5_f32.to_radians(),
        fov_y: 0.9,
    });
    app.settings.parallax = ParallaxParams::with_scale_bias(0.1, -0.05);
    app.set_method(ShadingMethod::ParallaxOffset);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    let pixels = render_to_pixels(&mut app, &target).expect("renders").0;
    let background = pixels.rgba[..4].to_vec();
    let surface: Vec<&[u8]> = pixels
        .rgba
        .chunks_exact(4)
        .filter(|p| *p != background.as_slice())
        .collect();
    assert!(
        surface.len() > 200,
        "the plane should fill the lower part of the view ({} px)",
        surface.len()
    );
    // Ambient light alone keeps a grey surface above 20/255; NaN shading comes out black.
    let black = surface
        .iter()
        .filter(|p| p[0] < 20 && p[1] < 20 && p[2] < 20)
        .count();
    assert_eq!(
        black,
        0,
        "{black} of {} surface pixels are black: non-finite shading",
        surface.len()
    );
}

/// A transform that mirrors in X: the texture's +u then runs along world −X.
fn mirror_x() -> Transform {
    Transform {
        scale: glam::Vec3::new(-1.0, 1.0, 1.0),
        ..Transform::default()
    }
}

#[test]
fn a_mirroring_transform_keeps_normals_facing_out_and_the_frame_handed_right() {
    use std::f32::consts::{FRAC_PI_2, PI};
    // Mirrored in X, the texture's +u runs along world −X; image up stays −Z.
    let Some(red_towards_u) = tilted_plane_centre([218, 128, 218], -FRAC_PI_2, mirror_x()) else {
        return;
    };
    let red_away = tilted_plane_centre([218, 128, 218], FRAC_PI_2, mirror_x()).expect("gpu");
    assert!(
        red_towards_u > red_away + 20,
        "+red must face +u (world −X here): {red_towards_u} vs {red_away}"
    );
    let green_up = tilted_plane_centre([128, 218, 218], PI, mirror_x()).expect("gpu");
    let green_down = tilted_plane_centre([128, 218, 218], 0.0, mirror_x()).expect("gpu");
    assert!(
        green_up > green_down + 20,
        "+green must still face image up (−Z): {green_up} vs {green_down}"
    );
    // A flat normal lit from straight above must be bright: the mirror must not turn it inwards.
    let flat_from_above = tilted_plane_centre([128, 128, 255], 0.0, mirror_x()).expect("gpu");
    assert!(
        flat_from_above > 100,
        "the mirrored plane's normal points away from the light ({flat_from_above})"
    );
}
