//! MTL textures as users have them: a greyscale `map_Bump` / `bump` is a height map (its normal
//! map baked on load, `-bm` scaling the bake), a normal-map-looking one stays a normal map,
//! `norm` is a normal map, `disp` a height map, and a broken bump file costs only itself.
//!
//! Real files used (from `../shared/testdata`, copied into a scratch folder because their
//! texture files are not shipped; the bump/albedo images are supplied from Bevy's parallax
//! example in the same folder):
//! - `tinyobjloader/models/map-bump.obj` + `map-bump.mtl` (Blender export, `map_Bump bump.jpg`,
//!   UVs): `bump.jpg` ← `bevy/assets/textures/parallax_example/cube_depth.png` (8-bit greyscale);
//! - `tinyobjloader/models/texture-options-issue-85.obj` + `.mtl` (`map_Kd -o 0.1 diffuse.jpg`,
//!   `map_bump -bm 3 bumpmap.jpg`): `diffuse.jpg` ← `cube_color.png`, `bumpmap.jpg` ←
//!   `cube_depth.png`. (The decoder guesses the format from the content, not the extension.)

use std::path::Path;

use relief::app::headless::render_to_pixels;
use relief::app::scenes::obj_material_textures;
use relief::material::{
    MaterialTextures, ParallaxParams, ShadingMethod, TexelFormat, TextureCache, TextureImage,
    TextureSlot,
};
use relief::mesh::{LoadOptions, MaterialDesc};
use relief::render::OffscreenTarget;

use super::obj_scenes::testdata;
use super::support::{empty_app, mean_abs_diff, scratch};

/// Mean |n.xy| of a normal texture's level 0: 0 for a flat map, larger for steeper normals.
fn mean_xy(image: &TextureImage) -> f64 {
    assert_eq!(image.format, TexelFormat::Rgba8Unorm);
    let decode = |c: u8| f64::from(c) / 255.0 * 2.0 - 1.0;
    let texels = &image.mips[0];
    let sum: f64 = texels
        .chunks_exact(4)
        .map(|t| decode(t[0]).hypot(decode(t[1])))
        .sum();
    sum / (texels.len() / 4) as f64
}

fn material<'a>(materials: &'a [MaterialDesc], name: &str) -> &'a MaterialDesc {
    materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("material '{name}' is loaded"))
}

fn textures_of(desc: &MaterialDesc, cache: &mut TextureCache) -> (MaterialTextures, Vec<String>) {
    obj_material_textures(desc, ParallaxParams::default(), cache)
}

fn albedo_size(textures: &MaterialTextures) -> (u32, u32) {
    let albedo = textures.image(TextureSlot::Albedo).expect("an albedo");
    (albedo.width, albedo.height)
}

fn copy(from: &Path, to: &Path) {
    std::fs::copy(from, to)
        .unwrap_or_else(|e| panic!("copy {} → {}: {e}", from.display(), to.display()));
}

#[test]
fn real_bump_mapped_objs_get_heights_baked_normals_and_keep_albedo() {
    let (Some(models), Some(bevy)) = (
        testdata("tinyobjloader/models"),
        testdata("bevy/assets/textures/parallax_example"),
    ) else {
        return;
    };
    let dir = scratch("mtl_maps_real");
    for name in [
        "map-bump.obj",
        "map-bump.mtl",
        "texture-options-issue-85.obj",
        "texture-options-issue-85.mtl",
    ] {
        copy(&models.join(name), &dir.join(name));
    }
    copy(&bevy.join("cube_depth.png"), &dir.join("bump.jpg"));
    copy(&bevy.join("cube_depth.png"), &dir.join("bumpmap.jpg"));
    copy(&bevy.join("cube_color.png"), &dir.join("diffuse.jpg"));
    let mut cache = TextureCache::new();

    // texture-options-issue-85: `map_Kd` and a greyscale `map_bump -bm 3` on one material.
    let scene = relief::mesh::load_obj(
        &dir.join("texture-options-issue-85.obj"),
        &LoadOptions::default(),
    )
    .expect("texture-options-issue-85.obj loads");
    let (textures, failed) = textures_of(material(&scene.materials, "default"), &mut cache);
    assert!(failed.is_empty(), "{failed:?}");
    assert_eq!(albedo_size(&textures), (640, 640), "map_Kd is kept");
    let height = textures.image(TextureSlot::Height).expect("bump → height");
    assert_eq!((height.width, height.height), (348, 348));
    let normal = textures.image(TextureSlot::Normal).expect("baked normal");
    assert!(mean_xy(normal) > 0.05, "baked normals are not flat");

    // map-bump: the Blender export, rendered.
    let path = dir.join("map-bump.obj");
    let scene = relief::mesh::load_obj(&path, &LoadOptions::default()).expect("map-bump loads");
    let (textures, failed) = textures_of(material(&scene.materials, "Material.001"), &mut cache);
    assert!(failed.is_empty(), "{failed:?}");
    assert!(textures.has(TextureSlot::Height), "bump.jpg → height");
    let normal = textures.image(TextureSlot::Normal).expect("baked normal");
    assert!(mean_xy(normal) > 0.05, "baked normals are not flat");

    // The same model without its bump file is the control: with no maps, flat and parallax
    // occlusion shading must agree, so any difference below comes from the baked bump.
    let control = scratch("mtl_maps_real_control");
    copy(&dir.join("map-bump.obj"), &control.join("map-bump.obj"));
    copy(&dir.join("map-bump.mtl"), &control.join("map-bump.mtl"));
    let Some(with_bump) = flat_vs_occlusion(&path) else {
        return;
    };
    let Some(without) = flat_vs_occlusion(&control.join("map-bump.obj")) else {
        return;
    };
    eprintln!("map-bump: flat vs occlusion mean diff {with_bump:.3} (no bump file: {without:.3})");
    assert!(
        with_bump > 0.1 && with_bump > 5.0 * without,
        "parallax occlusion must differ from flat shading because of the bump map: mean diff \
         {with_bump:.3}, without the bump file {without:.3}"
    );
}

/// Mean per-channel difference between a flat and a parallax-occlusion frame of `obj` loaded
/// through `--obj`'s path; `None` without a GPU.
fn flat_vs_occlusion(obj: &Path) -> Option<f64> {
    let mut app = empty_app()?;
    app.load_obj(obj)
        .expect("the OBJ loads through --obj's path");
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("offscreen target");
    let mut frame = |method| {
        app.set_method(method);
        app.update(0.0);
        render_to_pixels(&mut app, &target).expect("renders").0
    };
    let flat = frame(ShadingMethod::Flat);
    let occlusion = frame(ShadingMethod::Occlusion);
    Some(mean_abs_diff(&flat, &occlusion))
}

#[test]
fn synthetic_mtl_maps_land_in_the_right_slots() {
    let dir = scratch("mtl_maps_synthetic");
    // Heights: a sinusoid across x (greyscale, 32×32).
    image::GrayImage::from_fn(32, 32, |x, _| {
        let phase = x as f32 / 8.0 * std::f32::consts::TAU;
        image::Luma([(127.5 + 127.5 * phase.sin()).round() as u8])
    })
    .save(dir.join("h.png"))
    .expect("h.png");
    // A normal map leaning left and right in turn, mostly +z.
    image::RgbImage::from_fn(16, 16, |x, _| {
        if x % 2 == 0 {
            image::Rgb([98, 128, 240])
        } else {
            image::Rgb([158, 128, 240])
        }
    })
    .save(dir.join("n.png"))
    .expect("n.png");
    image::RgbImage::from_pixel(8, 8, image::Rgb([220, 30, 30]))
        .save(dir.join("a.png"))
        .expect("a.png");
    std::fs::write(dir.join("bad.png"), b"\x89PNG\r\n\x1a\nnot really").expect("bad.png");
    std::fs::write(
        dir.join("m.mtl"),
        "newmtl bump2\nmap_Kd a.png\nmap_Bump -bm 2.0 h.png\n\
         newmtl bump1\nmap_Kd a.png\nmap_Bump h.png\n\
         newmtl rgb_bump\nmap_Bump n.png\n\
         newmtl norm\nnorm n.png\n\
         newmtl disp\ndisp h.png\n\
         newmtl missing\nmap_Kd a.png\nmap_Bump nothere.png\n\
         newmtl corrupt\nmap_Kd a.png\nbump bad.png\n\
         newmtl plain\nKd 0.2 0.4 0.6\n",
    )
    .expect("m.mtl");
    let mut obj = String::from(
        "mtllib m.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n",
    );
    for name in [
        "bump2", "bump1", "rgb_bump", "norm", "disp", "missing", "corrupt", "plain",
    ] {
        obj.push_str(&format!("usemtl {name}\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"));
    }
    std::fs::write(dir.join("m.obj"), obj).expect("m.obj");

    let scene = relief::mesh::load_obj(&dir.join("m.obj"), &LoadOptions::default())
        .expect("the scene loads");
    let mut cache = TextureCache::new();
    let mut get = |name: &str| textures_of(material(&scene.materials, name), &mut cache);

    // Greyscale map_Bump: height + baked normal, albedo kept; -bm 2 is steeper than -bm 1.
    let (bump2, failed) = get("bump2");
    assert!(failed.is_empty(), "{failed:?}");
    let (bump1, _) = get("bump1");
    for t in [&bump2, &bump1] {
        assert!(t.has(TextureSlot::Height), "greyscale bump → height");
        assert_eq!(albedo_size(t), (8, 8), "map_Kd kept");
    }
    let steep = mean_xy(bump2.image(TextureSlot::Normal).expect("baked normal"));
    let gentle = mean_xy(bump1.image(TextureSlot::Normal).expect("baked normal"));
    assert!(gentle > 0.05, "-bm 1 normals are not flat ({gentle:.3})");
    assert!(
        steep > gentle * 1.3,
        "-bm 2 must bake steeper normals than -bm 1: {steep:.3} vs {gentle:.3}"
    );
    assert_eq!(
        bump2.image(TextureSlot::Height),
        bump1.image(TextureSlot::Height),
        "-bm scales the normals, not the heights"
    );

    // An RGB normal-looking map_Bump, and `norm`: the same normal map, no height.
    let direct = relief::material::load_normal_map(dir.join("n.png")).expect("n.png");
    for name in ["rgb_bump", "norm"] {
        let (t, failed) = get(name);
        assert!(failed.is_empty(), "{name}: {failed:?}");
        assert!(!t.has(TextureSlot::Height), "{name}: no height");
        assert_eq!(
            t.image(TextureSlot::Normal),
            Some(&direct),
            "{name}: normal map"
        );
    }

    // `disp`: height only.
    let (disp, _) = get("disp");
    assert!(disp.has(TextureSlot::Height) && !disp.has(TextureSlot::Normal));

    // A missing bump file: albedo kept, nothing else, and the mesh report says so.
    let (missing, _) = get("missing");
    assert_eq!(albedo_size(&missing), (8, 8));
    assert!(!missing.has(TextureSlot::Normal) && !missing.has(TextureSlot::Height));
    assert!(
        scene
            .report
            .warnings
            .iter()
            .any(|w| w.contains("missing") && w.contains("nothere.png")),
        "{:?}",
        scene.report.warnings
    );

    // An undecodable bump file: albedo kept, and a warning naming it.
    let (corrupt, failed) = get("corrupt");
    assert_eq!(albedo_size(&corrupt), (8, 8));
    assert!(!corrupt.has(TextureSlot::Normal) && !corrupt.has(TextureSlot::Height));
    assert!(
        failed
            .iter()
            .any(|w| w.contains("corrupt") && w.contains("bad.png")),
        "{failed:?}"
    );

    // No maps: flat, in its Kd colour.
    let (plain, failed) = get("plain");
    assert!(failed.is_empty());
    assert_eq!(albedo_size(&plain), (1, 1));
    assert!(!plain.has(TextureSlot::Normal) && !plain.has(TextureSlot::Height));
}
