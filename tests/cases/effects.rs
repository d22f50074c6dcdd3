//! Cone stepping and the per-material effects against the true-displacement reference: cone
//! methods as accurate as relief mapping, soft self-shadows where the reference's shadow map
//! puts shadows, silhouettes where the displaced cube's outline is, and effects that cost
//! nothing in scenes that do not ask for them.

use std::path::Path;

use relief::material::{Effects, HeightConvention, ShadingMethod};
use relief::probe::{ProbeMaterial, ProbeView, Prober, shadow_agreement, uv_error};

use super::support::gpu;

const SCALE: f32 = 0.04;

fn rock() -> Option<Prober> {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let material = ProbeMaterial::load(
        &assets.join("rock_height.png"),
        Some(&assets.join("rock_normal.png")),
        SCALE,
        HeightConvention::Height,
    )
    .expect("the bundled rock loads");
    Some(Prober::new(gpu()?, material).expect("prober"))
}

fn view(method: ShadingMethod, elevation: f32, size: u32) -> ProbeView {
    let mut view = ProbeView::new(method, SCALE, elevation);
    view.azimuth = 20.0;
    view.size = (size, size);
    view
}

#[test]
fn cone_methods_are_as_accurate_as_relief_mapping() {
    let Some(mut prober) = rock() else { return };
    let reference = prober
        .probe(&view(ShadingMethod::Reference, 45.0, 192))
        .expect("reference");
    let mut median = |method| {
        let probe = prober.probe(&view(method, 45.0, 192)).expect("probe");
        uv_error(&probe, &reference, 1024, 2).expect("overlap")
    };
    let relief = median(ShadingMethod::Relief);
    let cone = median(ShadingMethod::Cone);
    let cone_relief = median(ShadingMethod::ConeRelief);
    let steep = median(ShadingMethod::Steep);
    println!("rock 45°: relief {relief:?}\ncone {cone:?}\ncone_relief {cone_relief:?}");
    for (name, stats) in [("cone", cone), ("cone_relief", cone_relief)] {
        assert!(
            stats.median < steep.median / 4.0 && stats.median < relief.median * 1.5 + 0.05,
            "{name}: median {} texels against relief {} and steep {}",
            stats.median,
            relief.median,
            steep.median
        );
    }
}

#[test]
fn soft_self_shadows_fall_where_the_references_shadow_map_puts_them() {
    let Some(mut prober) = rock() else { return };
    let shadowed = |method| {
        let mut view = view(method, 60.0, 192);
        view.effects = Effects {
            self_shadow: true,
            ..Effects::NONE
        };
        view.light = Some((45.0, 110.0));
        view
    };
    let reference = prober
        .probe(&shadowed(ShadingMethod::Reference))
        .expect("reference");
    // A method that casts no shadow agrees on every lit pixel: agreement alone says little.
    let unshadowed = prober
        .probe(&view(ShadingMethod::Occlusion, 60.0, 192))
        .expect("probe");
    let none = shadow_agreement(&unshadowed, &reference).expect("overlap");
    println!("no self-shadow: {none:?}");
    assert!(none.iou < 0.05, "{none:?}");
    for method in [
        ShadingMethod::Occlusion,
        ShadingMethod::ConeRelief,
        ShadingMethod::Exact,
    ] {
        let probe = prober.probe(&shadowed(method)).expect("probe");
        let a = shadow_agreement(&probe, &reference).expect("overlap");
        println!(
            "{method}: shadow masks agree on {:.1} % of the pixels (no shadow at all: {:.1} %); IoU {:.3}",
            a.agreement * 100.0,
            a.baseline * 100.0,
            a.iou
        );
        assert!(
            a.shadowed > 0.02,
            "the 45° light must cast shadows on the rock ({:.1} %)",
            a.shadowed * 100.0
        );
        assert!(a.agreement > a.baseline, "{method}: {a:?}");
        assert!(
            a.iou >= SHADOW_IOU,
            "{method}: IoU {:.3} < {SHADOW_IOU}",
            a.iou
        );
    }
}

/// The least intersection over union of a marching method's self-shadow with the reference's
/// shadow map on the rock (docs/methods.md, "Effects").
const SHADOW_IOU: f64 = 0.7;

/// The outline of a coverage mask: per column the first covered row from the top, per row the
/// first covered column from the left and from the right (`None` where nothing is covered).
fn outline(mask: &[bool], size: u32) -> Vec<Option<u32>> {
    let at = |x: u32, y: u32| mask[(y * size + x) as usize];
    let mut profile = Vec::new();
    for x in 0..size {
        profile.push((0..size).find(|&y| at(x, y)));
    }
    for y in 0..size {
        profile.push((0..size).find(|&x| at(x, y)));
        profile.push((0..size).rev().find(|&x| at(x, y)));
    }
    profile
}

/// Per outline sample where both masks have one, the distance in pixels.
fn outline_distances(a: &[bool], b: &[bool], size: u32) -> Vec<u32> {
    outline(a, size)
        .into_iter()
        .zip(outline(b, size))
        .filter_map(|(a, b)| Some(a?.abs_diff(b?)))
        .collect()
}

#[test]
fn silhouettes_follow_the_displaced_cubes_outline() {
    use super::support::CubeProbe;
    let mut params = relief::material::ParallaxParams::with_scale_bias(0.08, -0.08);
    params.grid_density = 0.25;
    let Some(mut cube) = CubeProbe::new(params, 160) else {
        return;
    };
    let size = cube.size;
    let reference = CubeProbe::coverage(&cube.render(ShadingMethod::Reference, Effects::NONE));
    let silhouette = Effects {
        silhouette: true,
        ..Effects::NONE
    };
    for method in [ShadingMethod::Relief, ShadingMethod::ConeRelief] {
        let straight = CubeProbe::coverage(&cube.render(method, Effects::NONE));
        let cut = CubeProbe::coverage(&cube.render(method, silhouette));
        if std::env::var_os("RELIEF_DUMP").is_some() {
            let img = image::RgbImage::from_fn(size, size, |x, y| {
                let i = (y * size + x) as usize;
                image::Rgb([
                    u8::from(reference[i]) * 255,
                    u8::from(cut[i]) * 255,
                    u8::from(straight[i]) * 255,
                ])
            });
            img.save(format!("/tmp/sil_{method}.png")).expect("dump");
        }
        let before = outline_distances(&straight, &reference, size);
        let after = outline_distances(&cut, &reference, size);
        let worst = |d: &[u32]| d.iter().copied().max().unwrap_or(0);
        let within =
            |d: &[u32], px: u32| d.iter().filter(|&&v| v <= px).count() as f64 / d.len() as f64;
        println!(
            "{method}: outline vs reference, straight edges: max {} px, {:.1} % within 2 px; \
             silhouettes: max {} px, {:.1} % within 2 px",
            worst(&before),
            within(&before, 2) * 100.0,
            worst(&after),
            within(&after, 2) * 100.0
        );
        let mean = |d: &[u32]| d.iter().map(|&v| f64::from(v)).sum::<f64>() / d.len() as f64;
        assert!(
            worst(&before) >= 4,
            "the straight-edged cube should miss the relief's notches"
        );
        assert_ne!(straight, cut, "{method}: silhouettes changed nothing");
        assert!(
            mean(&after) < mean(&before) && within(&after, 2) > within(&before, 2),
            "{method}: silhouettes did not bring the outline closer to the reference's"
        );
        // Most of the outline within 2 px; the rest are the corners of notches, where the
        // reference's seam walls (which join two faces' displaced edges) cut the notch at a
        // slant that no single face's height field describes.
        assert!(
            within(&after, 2) >= 0.93,
            "{method}: only {:.1} % of the outline within 2 px of the reference's",
            within(&after, 2) * 100.0
        );
    }
}

/// A thin green slab pushed half the relief's depth into a rock floor, seen from 30° above: per
/// image column, the lowest row where the slab shows (where the floor cuts it).
fn slab_cut(floor_method: ShadingMethod, effects: Effects) -> Option<Vec<Option<u32>>> {
    use relief::render::{
        Camera, DrawItem, FrameScene, FrameTarget, OFFSCREEN_FORMAT, OffscreenTarget, PointLight,
        Renderer, Specular,
    };
    let gpu = gpu()?;
    let mut renderer = Renderer::new(&gpu, OFFSCREEN_FORMAT).expect("renderer");
    let assets = super::support::repo_assets();
    let floor = renderer.add_mesh(&gpu, &relief::mesh::shapes::plane(1.0));
    let slab = renderer.add_mesh(&gpu, &relief::mesh::shapes::cube(1.0));
    let rock =
        relief::material::MaterialTextures::load(&assets.rock_material(), "rock").expect("rock");
    let mut params = relief::material::ParallaxParams::with_scale_bias(0.08, -0.08);
    params.grid_density = 0.5;
    let rock = renderer.add_material_textures(&gpu, rock, params, Specular::default());
    renderer.set_effects(rock, effects).expect("material");
    let green = super::support::textures(&super::support::solid([0, 255, 0]), None, None);
    let green = renderer.add_material_textures(
        &gpu,
        green,
        relief::material::ParallaxParams::default(),
        Specular::default(),
    );
    let size = 160;
    let target = OffscreenTarget::new(&gpu, size, size).expect("target");
    let slab_transform = glam::Mat4::from_translation(glam::Vec3::new(0.0, 0.1 - 0.04, 0.0))
        * glam::Mat4::from_scale(glam::Vec3::new(0.6, 0.2, 0.03));
    let scene = FrameScene {
        camera: Camera {
            eye: glam::Vec3::new(0.0, 0.45, 0.8),
            target: glam::Vec3::new(0.0, 0.0, 0.0),
            fov_y: 0.6,
            near: 0.05,
            far: 20.0,
        },
        light: PointLight {
            position: glam::Vec3::new(0.5, 3.0, 2.0),
            color: glam::Vec3::ONE,
            ambient: 0.3,
            kind: relief::render::LightKind::Point,
        },
        draws: vec![
            DrawItem {
                mesh: floor,
                material: rock,
                submesh: None,
                transform: glam::Mat4::IDENTITY,
                method: floor_method,
            },
            DrawItem {
                mesh: slab,
                material: green,
                submesh: None,
                transform: slab_transform,
                method: ShadingMethod::Flat,
            },
        ],
        clear_color: [0.0; 3],
        view: relief_render::views::ViewMode::Single,
    };
    renderer
        .render(
            &gpu,
            &scene,
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )
        .expect("renders");
    let pixels = target.read(&gpu).expect("reads back");
    let is_slab = |x: u32, y: u32| {
        let i = ((y * size + x) * 4) as usize;
        let [r, g, b] = [pixels.rgba[i], pixels.rgba[i + 1], pixels.rgba[i + 2]].map(u32::from);
        g > 40 && g > 2 * r && g > 2 * b
    };
    Some(
        (0..size)
            .map(|x| (0..size).rev().find(|&y| is_slab(x, y)))
            .collect(),
    )
}

#[test]
fn a_depth_offset_lets_the_floors_relief_cut_what_stands_in_it() {
    let Some(reference) = slab_cut(ShadingMethod::Reference, Effects::NONE) else {
        return;
    };
    let depth = Effects {
        depth_offset: true,
        ..Effects::NONE
    };
    let differences = |cut: &[Option<u32>]| -> Vec<u32> {
        cut.iter()
            .zip(&reference)
            .filter_map(|(a, b)| Some(a.as_ref()?.abs_diff(*b.as_ref()?)))
            .collect()
    };
    let columns = reference.iter().filter(|c| c.is_some()).count();
    assert!(columns > 60, "the slab spans too few columns ({columns})");
    for method in [ShadingMethod::Occlusion, ShadingMethod::ConeRelief] {
        let flat_cut = differences(&slab_cut(method, Effects::NONE).expect("gpu"));
        let offset_cut = differences(&slab_cut(method, depth).expect("gpu"));
        let within = |d: &[u32]| d.iter().filter(|&&v| v <= 2).count() as f64 / d.len() as f64;
        let worst = |d: &[u32]| d.iter().copied().max().unwrap_or(0);
        println!(
            "{method}: slab cut vs reference, at the face plane: max {} px, {:.1} % within 2 px; \
             with depth offset: max {} px, {:.1} % within 2 px",
            worst(&flat_cut),
            within(&flat_cut) * 100.0,
            worst(&offset_cut),
            within(&offset_cut) * 100.0
        );
        assert!(
            worst(&flat_cut) > 2,
            "without a depth offset the cut should be straight and off"
        );
        assert!(
            within(&offset_cut) >= 0.95,
            "{method}: only {:.1} % of the cut within 2 px of the reference's",
            within(&offset_cut) * 100.0
        );
    }
}

#[test]
fn a_scene_without_an_effect_plans_and_compiles_nothing_for_it() {
    use super::support::CubeProbe;
    let mut params = relief::material::ParallaxParams::with_scale_bias(0.04, -0.04);
    params.grid_density = 0.125;
    let Some(mut cube) = CubeProbe::new(params, 64) else {
        return;
    };
    for method in [ShadingMethod::Occlusion, ShadingMethod::Reference] {
        cube.render(method, Effects::NONE);
        assert!(
            !cube.report.passes.iter().any(|pass| pass == "shadow"),
            "{method} without self-shadowing planned {:?}",
            cube.report.passes
        );
    }
    assert!(
        cube.compiled().iter().all(|key| key.effects.is_none()),
        "effect variants compiled for a scene without effects: {:?}",
        cube.compiled()
    );
    let shadow = Effects {
        self_shadow: true,
        ..Effects::NONE
    };
    // Only the reference needs a pass of its own; the marching methods shadow in their shader.
    cube.render(ShadingMethod::Occlusion, shadow);
    assert!(!cube.report.passes.iter().any(|pass| pass == "shadow"));
    cube.render(ShadingMethod::Reference, shadow);
    assert_eq!(cube.report.passes, ["shadow", "surface"]);
    assert!(cube.report.variants.iter().all(|key| key.effects == shadow));
}

#[test]
fn cone_methods_and_effects_stay_finite_and_bounded_on_bad_parameters() {
    let Some(mut prober) = rock() else { return };
    let bound =
        relief::render::uniforms::MAX_CONE_STEPS + relief::render::uniforms::MAX_REFINE_STEPS;
    for scale in [f32::NAN, -0.04, 0.0, 1e-7, 100.0, f32::INFINITY] {
        for elevation in [45.0, 1.0, -30.0] {
            for method in [
                ShadingMethod::Cone,
                ShadingMethod::ConeRelief,
                ShadingMethod::Occlusion,
            ] {
                let mut v = view(method, elevation, 48);
                v.params.scale = scale;
                v.params.bias = Some(-0.04);
                v.params.cone_steps = 1000;
                v.params.shadow_steps = 1000;
                v.effects = Effects {
                    self_shadow: true,
                    silhouette: true,
                    ..Effects::NONE
                };
                v.light = Some((30.0, 45.0));
                let probe = prober.probe(&v).expect("probe");
                assert!(
                    probe.texels.iter().flatten().all(|x| x.is_finite()),
                    "{method}, s = {scale}, {elevation}°: non-finite output"
                );
                let steps = prober.steps(&v).expect("steps");
                let most = steps.iter().flatten().copied().max().unwrap_or(0);
                assert!(
                    most <= bound.max(relief::render::uniforms::MAX_LAYERS + 1),
                    "{method}, s = {scale}: {most} iterations"
                );
                if method != ShadingMethod::Occlusion {
                    assert!(
                        most <= bound,
                        "{method}, s = {scale}: {most} iterations > {bound}"
                    );
                }
            }
        }
    }
}
