//! Custom scenes from OBJ files: a real model renders from the default camera, and a bad file
//! is reported by name while the scene keeps what it had.

use std::path::PathBuf;

use relief::app::headless::render_to_pixels;
use relief::render::OffscreenTarget;

use super::support::{demo_app, in_ci};

pub fn testdata(relative: &str) -> Option<PathBuf> {
    let path =
        PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../shared/testdata")).join(relative);
    if path.exists() {
        return Some(path);
    }
    assert!(
        !in_ci(),
        "{} is missing: CI must provide ../shared/testdata beside the checkout",
        path.display()
    );
    eprintln!(
        "SKIPPED: {} is missing (../shared/testdata beside the checkout)",
        path.display()
    );
    None
}

fn covered_fraction(pixels: &relief::render::Pixels) -> f64 {
    let background = &pixels.rgba[..4];
    let covered = pixels
        .rgba
        .chunks_exact(4)
        .filter(|pixel| *pixel != background)
        .count();
    covered as f64 / (pixels.width * pixels.height) as f64
}

#[test]
fn a_cornell_box_of_hundreds_of_units_fills_the_default_view() {
    let Some(path) = testdata("tinyobjloader/models/cornell_box.obj") else {
        return;
    };
    let Some(mut app) = demo_app() else { return };
    app.world.clear();
    let report = app.load_obj(&path).expect("the Cornell box loads");
    assert_eq!(report.triangle_count, 36);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    let pixels = render_to_pixels(&mut app, &target).expect("renders").0;
    let covered = covered_fraction(&pixels);
    assert!(
        covered > 0.3,
        "the box covers only {:.0}% of the view",
        covered * 100.0
    );
}

#[test]
fn a_broken_obj_is_reported_by_name_and_the_scene_keeps_what_it_had() {
    let Some(path) = testdata("tobj/obj/invalid_index.obj") else {
        return;
    };
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, 48, 48).expect("offscreen target");
    app.update(0.0);
    let before = render_to_pixels(&mut app, &target).expect("renders").0;
    let error = app
        .load_obj(&path)
        .expect_err("an out-of-range index is an error")
        .to_string();
    assert!(
        error.contains("invalid_index.obj") && error.contains("out of range"),
        "{error}"
    );
    let after = render_to_pixels(&mut app, &target)
        .expect("still renders")
        .0;
    assert_eq!(before, after, "the failed load must not touch the scene");
}

#[test]
fn bevys_npot_depth_map_material_renders_in_every_mode() {
    use relief::app::{Transform, headless::render_to_pixels as draw};
    use relief::material::{
        HeightConvention, Material, MaterialTextures, ShadingMethod, TextureSlot,
    };

    let Some(dir) = testdata("bevy/assets/textures/parallax_example") else {
        return;
    };
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    // 348×348 normal and depth maps (white = deep), a 640×640 albedo: sizes that are not powers
    // of two and differ from each other.
    let material = Material::new(dir.join("cube_color.png"))
        .with_normal(dir.join("cube_normal.png"))
        .with_height(dir.join("cube_depth.png"), HeightConvention::Depth);
    let textures = MaterialTextures::load(&material, "bevy").expect("Bevy's textures load");
    let height = textures.image(TextureSlot::Height).expect("height").width;
    assert_eq!(height, 348);
    app.spawn_surface(
        &relief::mesh::shapes::cube(1.0),
        textures,
        Transform::default(),
    );
    app.set_camera(relief::app::OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 2.6,
        yaw: 0.6,
        pitch: 0.5,
        fov_y: 0.8,
    });
    let target = OffscreenTarget::new(&app.gpu, 96, 96).expect("offscreen target");
    let mut images = Vec::new();
    for &method in ShadingMethod::ALL {
        app.set_method(method);
        app.update(0.0);
        let pixels = draw(&mut app, &target).expect("renders").0;
        let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"))
            .join(format!("bevy_{}.png", method.id()));
        relief::app::headless::save_png(&pixels, &out).expect("write for inspection");
        images.push(pixels);
    }
    assert!(covered_fraction(&images[0]) > 0.2, "the cube is visible");
    assert!(
        super::support::mean_abs_diff(&images[0], &images[1]) > 1.0,
        "normal mapping changes the lighting"
    );
    assert!(
        super::support::mean_abs_diff(&images[1], &images[2]) > 0.5,
        "parallax moves texels"
    );
}

/// An undecodable normal map used to throw away the material's good `map_Kd` too, so the model
/// rendered in its flat `Kd` colour. Now only the broken map is lost (and its methods degrade).
#[test]
fn a_corrupt_normal_map_keeps_the_albedo() {
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("corrupt-normal");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("folder");
    image::RgbImage::from_pixel(8, 8, image::Rgb([230, 20, 20]))
        .save(dir.join("red.png"))
        .expect("albedo");
    std::fs::write(dir.join("bad_normal.png"), b"\x89PNG\r\n\x1a\nnot really").expect("corrupt");
    std::fs::write(
        dir.join("quad.mtl"),
        "newmtl m\nKd 0 0 1\nmap_Kd red.png\nnorm bad_normal.png\n",
    )
    .expect("mtl");
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl m\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .expect("obj");
    app.load_obj(&dir.join("quad.obj"))
        .expect("the scene loads");
    app.set_method(relief::material::ShadingMethod::Flat);
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 32, 32).expect("target");
    let pixels = render_to_pixels(&mut app, &target).expect("renders").0;
    let centre = &pixels.rgba[((16 * 32 + 16) * 4) as usize..][..3];
    assert!(
        u16::from(centre[0]) > u16::from(centre[2]) + 40,
        "the albedo (red) must survive a corrupt normal map, got {centre:?}"
    );
}

/// A quad at ±1e19, a triangle at 1e30 and one 1e-45 across used to render blank images with
/// success; they are refused with their bounds.
#[test]
fn geometry_out_of_float_range_is_refused_with_its_numbers() {
    let Some(mut app) = super::support::empty_app() else {
        return;
    };
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("float-range");
    std::fs::create_dir_all(&dir).expect("folder");
    for (name, text, number) in [
        (
            "huge.obj",
            "v -1e19 -1e19 0\nv 1e19 -1e19 0\nv 1e19 1e19 0\nv -1e19 1e19 0\nf 1 2 3 4\n",
            "1e19",
        ),
        (
            "far.obj",
            "v 1e30 0 0\nv 1e30 1 0\nv 1e30 0 1\nf 1 2 3\n",
            "1e30",
        ),
        (
            "tiny.obj",
            "v 0 0 0\nv 1e-45 0 0\nv 0 1e-45 0\nf 1 2 3\n",
            "1e-45",
        ),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).expect("obj");
        let error = app.load_obj(&path).expect_err("out of range");
        let message = error.to_string();
        assert!(
            message.contains(name) && message.contains("the geometry spans"),
            "{message}"
        );
        assert!(
            message.contains(number),
            "the message gives the numbers: {message}"
        );
    }
    // An ordinary model still loads.
    let ok = dir.join("unit.obj");
    std::fs::write(&ok, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("obj");
    app.load_obj(&ok).expect("a unit triangle loads");
}
