//! `method = "auto"` end to end: a scene file's auto objects get, before their first frame, the
//! method the bundled table predicts for their view — a far, small cube normal mapping, a floor
//! seen close and grazing a marching method — and the frame draws exactly those methods.

use relief::app::auto_method::MethodTable;
use relief::app::components::{AutoMethod, Shading};
use relief::app::systems::auto_choices;
use relief::material::ShadingMethod;
use relief::render::OffscreenTarget;

use super::support::{empty_app, scratch};

fn marching(method: ShadingMethod) -> bool {
    relief::render::method::spec(method).marches()
}

/// A floor 4 units wide seen from 0.3 units above it, looking along it (about 12° above its
/// centre, two pixels per height texel at its nearest point), and a half-unit cube 40 units
/// away (a fiftieth of a pixel per texel), both auto with the default budget of 0.5 pixels.
const SCENE: &str = "\
ambient = 0.1
[camera]
position = [0.0, 0.3, 0.4]
target = [0.0, 0.0, -1.0]
fov = 45.0

[[lights]]
kind = \"directional\"
direction = [0.3, -1.0, -0.5]

[[objects]]
shape = \"plane\"
translation = [0.0, 0.0, -1.0]
scale = [4.0, 1.0, 4.0]
material = { method = \"auto\" }

[[objects]]
shape = \"cube\"
translation = [0.0, -4.0, -40.0]
scale = 0.5
material = { method = \"auto\" }
";

#[test]
fn a_far_small_object_is_normal_mapped_and_a_close_grazing_one_marches() {
    let dir = scratch("auto-method");
    let path = dir.join("auto.toml");
    std::fs::write(&path, SCENE).expect("write the scene");
    let Some(mut app) = empty_app() else {
        return;
    };
    app.load_scene(&path).expect("the scene loads");
    let auto = app.world.query::<&AutoMethod>().iter().count();
    assert_eq!(auto, 2, "both objects are auto");
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("target");
    relief::app::headless::render_to_pixels(&mut app, &target).expect("renders");

    let choices = auto_choices(&app.world);
    assert_eq!(choices.len(), 2, "{choices:?}");
    let (floor, cube) = (choices[0].1, choices[1].1);
    // The floor: grazing (the centre 12–14° up) and magnified (about 2 px per texel), so no
    // method is within half a pixel; the most accurate one the table has is a marching method.
    assert!(
        floor.elevation < 15.0 && floor.pixels_per_texel > 1.0,
        "{floor:?}"
    );
    assert!(marching(floor.method), "{floor:?}");
    // The cube: a fiftieth of a pixel per texel, so normal mapping's error (10–18 texels here)
    // is under the budget and it is the cheapest candidate. Flat is never chosen for a material
    // with a normal map (its UV error equals normal mapping's, but it drops the normal map's
    // lighting), so normal mapping is exactly what we expect.
    assert!(cube.pixels_per_texel < 0.05, "{cube:?}");
    assert_eq!(cube.method, ShadingMethod::NormalMapped, "{cube:?}");
    assert!(cube.within_budget && cube.error_px <= 0.5, "{cube:?}");

    // The table agrees: normal mapping's predicted error on the floor is far over budget, and
    // the floor's method is the most accurate of the real-time settings.
    let table = MethodTable::bundled().expect("bundled table");
    let (normal_texels, _, _) = table
        .predict(ShadingMethod::NormalMapped, None, floor.elevation)
        .expect("tabulated");
    assert!(normal_texels * f64::from(floor.pixels_per_texel) > floor.error_px * 2.0);

    // What was drawn is what was chosen: the entities' methods and the frame's variants.
    for (entity, choice) in &choices {
        let shading = app.world.get::<&Shading>(*entity).expect("shading").0;
        assert_eq!(shading, choice.method);
    }
    let drawn: Vec<ShadingMethod> = app
        .last_report()
        .variants
        .iter()
        .map(|key| key.method)
        .collect();
    assert!(drawn.contains(&ShadingMethod::NormalMapped), "{drawn:?}");
    assert!(drawn.contains(&floor.method), "{drawn:?}");
    assert!(!drawn.contains(&ShadingMethod::Reference), "{drawn:?}");
    // The floor's material got the step count of its choice (cone methods: cone steps; the
    // exact tracer, the most accurate, has none to set).
    let material = app
        .world
        .get::<&relief::app::Renderable>(choices[0].0)
        .expect("renderable")
        .material;
    let params = app.renderer.parallax(material).expect("params");
    match floor.steps {
        Some(steps) => assert!(
            params.max_layers == steps || params.cone_steps == steps,
            "{params:?} for {floor:?}"
        ),
        None => assert_eq!(floor.method, ShadingMethod::Exact, "{floor:?}"),
    }
}

#[test]
fn a_scene_may_name_its_own_table_and_a_broken_one_is_named() {
    let dir = scratch("auto-method-table");
    // A table with one method only: whatever the view, auto can only choose it.
    let table = "{\"cases\": [\
        {\"method\": \"occlusion\", \"steps\": 8, \"elevation\": 90.0, \"height_map\": \"h.png\", \"gpu_ms_median\": 1.0, \"uv_err_p95\": 0.1},\
        {\"method\": \"occlusion\", \"steps\": 8, \"elevation\": 5.0, \"height_map\": \"h.png\", \"gpu_ms_median\": 1.0, \"uv_err_p95\": 3.0}]}";
    std::fs::write(dir.join("mine.json"), table).expect("write");
    std::fs::write(dir.join("broken.json"), "{\"cases\": [").expect("write");
    let scene = |table: &str| {
        format!(
            "method_table = \"{table}\"\n[[objects]]\nshape = \"cube\"\nmaterial = {{ method = \"auto\" }}\n"
        )
    };
    std::fs::write(dir.join("mine.toml"), scene("mine.json")).expect("write");
    std::fs::write(dir.join("broken.toml"), scene("broken.json")).expect("write");
    let Some(mut app) = empty_app() else {
        return;
    };
    app.load_scene(&dir.join("mine.toml")).expect("loads");
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 64, 64).expect("target");
    relief::app::headless::render_to_pixels(&mut app, &target).expect("renders");
    let choices = auto_choices(&app.world);
    assert_eq!(choices.len(), 1);
    assert_eq!(choices[0].1.method, ShadingMethod::Occlusion);
    assert_eq!(choices[0].1.steps, Some(8));

    let Some(mut app) = empty_app() else {
        return;
    };
    let error = app
        .load_scene(&dir.join("broken.toml"))
        .expect_err("a broken table is an error")
        .to_string();
    assert!(
        error.contains("broken.json") && error.contains("results.json"),
        "{error}"
    );
}

/// The table's promise checked on a height map it was not measured on (Bevy's parallax depth
/// map, 348²; the table holds procedural rock, pillars and sine maps): wherever the bundled
/// table says a choice keeps the budget, the method it chose, drawn at that view on the new map,
/// keeps its 95th-percentile error against the true-displacement reference under the budget.
#[test]
fn a_choice_within_budget_keeps_its_p95_on_a_map_the_table_has_not_seen() {
    use relief::app::auto_method::{AutoQuery, Runnable, step_param};
    use relief::lab::probe::{ProbeMaterial, ProbeView, Prober, uv_error};
    use relief::material::HeightConvention;
    use relief::render::method::Param;

    let Some(depth) =
        super::obj_scenes::testdata("bevy/assets/textures/parallax_example/cube_depth.png")
    else {
        return;
    };
    let Some(gpu) = super::support::gpu() else {
        return;
    };
    let table = MethodTable::bundled().expect("the bundled table");
    let material =
        ProbeMaterial::load(&depth, None, 0.04, HeightConvention::Depth).expect("Bevy's map");
    let texels = material.heights.width.max(material.heights.height);
    let mut prober = Prober::new(gpu, material).expect("prober");
    let side = 128u32;
    // The face fills the image height seen straight down: pixels per texel along it.
    let pixels_per_texel = side as f32 / texels as f32;
    let runnable = Runnable {
        normal: true,
        height: true,
    };
    let mut checked = 0;
    for elevation in [60.0f32, 30.0] {
        let mut reference_view = ProbeView::new(ShadingMethod::Reference, 0.04, elevation);
        reference_view.size = (side, side);
        reference_view.azimuth = 20.0;
        let reference = prober.probe(&reference_view).expect("reference");
        for budget_px in [0.5f32, 1.0, 2.0, 4.0] {
            let query = AutoQuery {
                elevation,
                pixels_per_texel,
                relief_scale: 0.04,
                budget_px,
            };
            let choice = table.choose(&query, runnable).expect("a choice");
            if !choice.within_budget {
                continue;
            }
            let mut view = reference_view;
            view.method = choice.method;
            if let (Some(n), Some(param)) = (choice.steps, step_param(choice.method)) {
                match param {
                    Param::ConeSteps => view.params.cone_steps = n,
                    _ => view.params = view.params.with_steps(n),
                }
            }
            let probe = prober.probe(&view).expect("probe");
            let error = uv_error(&probe, &reference, texels, 2).expect("overlap");
            let p95_px = error.p95 * f64::from(pixels_per_texel);
            println!(
                "{elevation}°, budget {budget_px} px: {} {:?} predicted {:.2} px, measured p95 {p95_px:.2} px on Bevy's map",
                choice.method, choice.steps, choice.error_px
            );
            assert!(
                p95_px <= f64::from(budget_px),
                "{} {:?} at {elevation}°: p95 {p95_px:.2} px over the budget {budget_px} on a map the table has not seen",
                choice.method,
                choice.steps
            );
            checked += 1;
        }
    }
    assert!(checked >= 3, "only {checked} choices were within budget");
}
