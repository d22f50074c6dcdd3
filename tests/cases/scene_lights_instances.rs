//! Directional lights and instance lists of scene files: a directional light lights a plane as
//! Lambert's cosine law says, the same everywhere on it; a scene file's directional light reaches
//! the frame; a list of transforms draws one copy per entry where the entry puts it.

use glam::Vec3;
use relief::app::components::DirectionalLight;
use relief::app::{Light, OrbitCamera, Renderable, Shading, Transform};
use relief::material::{ParallaxParams, ShadingMethod};
use relief::render::{LightKind, OffscreenTarget, Pixels, Specular};

use super::support::{empty_app, scratch, solid, textures};

fn linear(c: u8) -> f64 {
    relief::material::texture::srgb_to_linear(f32::from(c) / 255.0).into()
}

/// Mean linear red over the pixels of `mask`, and over its left and right halves.
fn mean_red(pixels: &Pixels, mask: &[bool]) -> (f64, f64, f64) {
    let (mut all, mut left, mut right) = ((0.0, 0), (0.0, 0), (0.0, 0));
    for (i, p) in pixels.rgba.chunks_exact(4).enumerate() {
        if !mask[i] {
            continue;
        }
        let v = linear(p[0]);
        all = (all.0 + v, all.1 + 1);
        if (i as u32 % pixels.width) < pixels.width / 2 {
            left = (left.0 + v, left.1 + 1);
        } else {
            right = (right.0 + v, right.1 + 1);
        }
    }
    let mean = |(sum, n): (f64, u32)| sum / f64::from(n.max(1));
    (mean(all), mean(left), mean(right))
}

#[test]
fn a_directional_light_follows_lambert_and_is_the_same_across_the_plane() {
    let Some(mut app) = empty_app() else {
        return;
    };
    // A grey (linear 0.5), flat-shaded, highlight-free plane seen from 60° above, lit only by a
    // directional light (no ambient): each pixel is 0.5 · cos(angle between light and normal).
    let mesh = app
        .renderer
        .add_mesh(&app.gpu, &relief::mesh::shapes::plane(1.0));
    let material = app.renderer.add_material_textures(
        &app.gpu,
        textures(&solid([188, 188, 188]), None, None),
        ParallaxParams::default(),
        Specular {
            exponent: 32.0,
            strength: 0.0,
        },
    );
    app.world.spawn((
        Transform::default(),
        Renderable {
            mesh,
            material,
            submesh: None,
        },
        Shading(ShadingMethod::Flat),
    ));
    app.world.spawn((
        Light {
            color: Vec3::ONE,
            ambient: 0.0,
            reach: 1.0,
        },
        DirectionalLight,
    ));
    app.set_camera(OrbitCamera {
        target: Vec3::ZERO,
        distance: 1.6,
        yaw: 0.0,
        pitch: 60f32.to_radians(),
        fov_y: 0.8,
    });
    let target = OffscreenTarget::new(&app.gpu, 96, 96).expect("target");
    let frame = |app: &mut relief::app::App, from_vertical: f32| {
        // The light comes from `from_vertical` off the normal, across the view (along X) so the
        // plane's two halves see the same light.
        let (sin, cos) = from_vertical.to_radians().sin_cos();
        app.settings.light_angle = std::f32::consts::FRAC_PI_2;
        app.settings.light_radius = sin;
        app.settings.light_height = cos;
        app.update(0.0);
        let scene = relief::app::systems::extract_system(&app.world, &app.settings);
        let LightKind::Directional { direction } = scene.light.kind else {
            panic!("the light entity is directional: {:?}", scene.light);
        };
        assert!(
            direction
                .normalize()
                .distance(-Vec3::new(sin, cos, 0.0))
                .abs()
                < 1e-5,
            "{direction}"
        );
        relief::app::headless::render_to_pixels(app, &target)
            .expect("renders")
            .0
    };
    let above = frame(&mut app, 0.0);
    let oblique = frame(&mut app, 60.0);
    let grazing = frame(&mut app, 80.0);
    // The plane's pixels: clearly brighter than the clear colour under the light from above.
    let mask: Vec<bool> = above.rgba.chunks_exact(4).map(|p| p[0] > 60).collect();
    let covered = mask.iter().filter(|&&m| m).count();
    assert!(covered > 96 * 96 / 4, "the plane covers {covered} pixels");
    let (a, a_left, a_right) = mean_red(&above, &mask);
    let (o, o_left, o_right) = mean_red(&oblique, &mask);
    let (g, _, _) = mean_red(&grazing, &mask);
    assert!((a - 0.5).abs() < 0.02, "from above: {a}");
    for (ratio, expected, what) in [
        (o / a, 0.5, "60°"),
        (g / a, 80f64.to_radians().cos(), "80°"),
    ] {
        assert!(
            (ratio - expected).abs() < 0.03,
            "{what}: brightness ratio {ratio}, cos says {expected}"
        );
    }
    // Parallel rays: the near and far halves of the plane get the same light (a point light
    // this close would light them differently).
    for (left, right) in [(a_left, a_right), (o_left, o_right)] {
        assert!((left - right).abs() < 0.01, "{left} vs {right}");
    }
}

#[test]
fn a_scene_files_directional_light_and_instance_list_reach_the_frame() {
    let dir = scratch("scene-lights-instances");
    let path = dir.join("list.toml");
    std::fs::write(
        &path,
        "ambient = 0.05\n\
         [camera]\nposition = [0.0, 4.0, 3.0]\n\n\
         [[lights]]\nkind = \"directional\"\ndirection = [1.0, -2.0, 0.0]\ncolor = [1.0, 0.5, 0.25]\n\n\
         [[objects]]\nshape = \"cube\"\nscale = 0.5\nmaterial = { method = \"normal_mapped\" }\n\
         instances = { list = [\n\
           { translation = [-1.5, 0.0, 0.0] },\n\
           { translation = [0.0, 0.0, 0.0], rotation = [0.0, 45.0, 0.0] },\n\
           { translation = [1.5, 0.0, 0.0], scale = 0.5 },\n\
         ] }\n",
    )
    .expect("write");
    let parsed = relief::app::scene_file::load(&path).expect("parses");
    let copies: Vec<Transform> = parsed.objects[0].copy_transforms().collect();
    assert_eq!(copies.len(), 3);
    assert_eq!(copies[2].scale, Vec3::splat(0.25));
    let Some(mut app) = empty_app() else {
        return;
    };
    app.load_scene(&path).expect("loads");
    app.update(0.0);
    let scene = relief::app::systems::extract_system(&app.world, &app.settings);
    assert_eq!(scene.draws.len(), 3, "one draw per list entry");
    let LightKind::Directional { direction } = scene.light.kind else {
        panic!("the scene's light is directional: {:?}", scene.light);
    };
    assert!(
        direction
            .normalize()
            .distance(Vec3::new(1.0, -2.0, 0.0).normalize())
            < 1e-5,
        "{direction}"
    );
    assert_eq!(scene.light.color, Vec3::new(1.0, 0.5, 0.25));
    // Each copy's centre is drawn (not the clear colour) where the camera projects it.
    let size = 128;
    let target = OffscreenTarget::new(&app.gpu, size, size).expect("target");
    let pixels = relief::app::headless::render_to_pixels(&mut app, &target)
        .expect("renders")
        .0;
    let view_projection = scene.camera.view_projection(1.0);
    for copy in &copies {
        let ndc = view_projection.project_point3(copy.translation);
        assert!(ndc.x.abs() < 0.9 && ndc.y.abs() < 0.9, "{ndc}");
        let x = ((ndc.x * 0.5 + 0.5) * size as f32) as u32;
        let y = ((0.5 - ndc.y * 0.5) * size as f32) as u32;
        let i = ((y * size + x) * 4) as usize;
        let rgb = &pixels.rgba[i..i + 3];
        assert!(
            rgb.iter().any(|&c| c > 20),
            "copy at {} is not drawn at ({x}, {y}): {rgb:?}",
            copy.translation
        );
    }
}

#[test]
fn the_references_shadow_map_under_a_directional_light_matches_a_far_point_light() {
    // The reference with self-shadowing draws a shadow map from the light: orthographic along
    // a directional light's direction, perspective from a point light. A point light 1000 units
    // away along the same direction is all but parallel, so the two pictures must agree, and
    // both must differ from the picture without self-shadowing (the shadows are really there).
    let dir = scratch("directional-shadow-map");
    let scene = |light: &str, effects: &str| {
        format!(
            "ambient = 0.1\n[camera]\nposition = [0.0, 1.2, 0.9]\n\n[[lights]]\n{light}\n\n\
             [[objects]]\nshape = \"plane\"\nmaterial = {{ method = \"reference\", scale = 0.08, effects = [{effects}] }}\n"
        )
    };
    let direction = Vec3::new(-1.0, -0.5, 0.2).normalize();
    let far = -direction * 1000.0;
    let files = [
        (
            "directional.toml",
            scene(
                &format!(
                    "kind = \"directional\"\ndirection = [{}, {}, {}]",
                    direction.x, direction.y, direction.z
                ),
                "\"self_shadow\"",
            ),
        ),
        (
            "point.toml",
            scene(
                &format!("position = [{}, {}, {}]", far.x, far.y, far.z),
                "\"self_shadow\"",
            ),
        ),
        (
            "unshadowed.toml",
            scene(
                &format!(
                    "kind = \"directional\"\ndirection = [{}, {}, {}]",
                    direction.x, direction.y, direction.z
                ),
                "",
            ),
        ),
    ];
    let mut images = Vec::new();
    for (name, text) in &files {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("write");
        let Some(mut app) = empty_app() else {
            return;
        };
        app.load_scene(&path).expect("loads");
        app.update(0.0);
        let target = OffscreenTarget::new(&app.gpu, 96, 96).expect("target");
        let (pixels, _) =
            relief::app::headless::render_to_pixels(&mut app, &target).expect("renders");
        let shadowed = app.last_report().passes.iter().any(|p| p == "shadow");
        assert_eq!(
            shadowed,
            !name.starts_with("unshadowed"),
            "{name}: {:?}",
            app.last_report().passes
        );
        images.push(pixels);
    }
    let same = super::support::mean_abs_diff(&images[0], &images[1]);
    let shadows = super::support::mean_abs_diff(&images[0], &images[2]);
    assert!(
        same < 1.0,
        "directional vs far point light: mean difference {same}"
    );
    assert!(
        shadows > 3.0 * same.max(0.3),
        "self-shadowing changes {shadows}, the light kind {same}"
    );
}
