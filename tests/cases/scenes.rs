//! Scene files: the bundled scenes parse and render, bad files are refused with the file, line
//! and key, per-object overrides reach the renderer, and `camera = "auto"` frames everything.

use std::path::{Path, PathBuf};
use std::process::Command;

use relief::app::scene_file::{self, SceneError};
use relief::render::OffscreenTarget;

use super::support::{empty_app, scratch};

fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

fn bundled_scenes() -> Vec<PathBuf> {
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(scenes_dir())
        .expect("assets/scenes exists")
        .filter_map(|entry| entry.ok().map(|e| e.path()))
        .filter(|path| path.extension().is_some_and(|e| e == "toml"))
        .collect();
    scenes.sort();
    scenes
}

/// Loads `path` into a fresh app and draws one `size`² frame; `None` without a GPU.
fn render(path: &Path, size: u32) -> Option<(relief::app::App, relief::render::FrameReport)> {
    let mut app = empty_app()?;
    app.load_scene(path).expect("the scene loads");
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, size, size).expect("target");
    relief::app::headless::render_to_pixels(&mut app, &target).expect("renders");
    let report = app.last_report().clone();
    Some((app, report))
}

#[test]
fn every_bundled_scene_renders_with_its_draws_and_variants() {
    // (file, draws, distinct methods) as the files are written.
    // auto_sun's variants are what `method = "auto"` chooses at this test's 64² frame from the
    // bundled table's p95 errors: cone, occlusion and normal mapping.
    let expected = [
        ("auto_sun", 4, 3),
        ("cube", 1, 1),
        ("cube_grid", 400, 1),
        ("field", 16, 2),
        ("wall_and_floor", 2, 2),
    ];
    let scenes = bundled_scenes();
    assert_eq!(scenes.len(), expected.len(), "{scenes:?}");
    for (path, (name, draws, variants)) in scenes.iter().zip(expected) {
        assert_eq!(path.file_stem().and_then(|s| s.to_str()), Some(name));
        let scene = scene_file::load(path).expect("parses");
        let copies: usize = scene.objects.iter().map(|o| o.offsets.len()).sum();
        assert_eq!(copies, draws, "{name}");
        let Some((app, report)) = render(path, 64) else {
            return;
        };
        let extracted = relief::app::systems::extract_system(&app.world, &app.settings);
        assert_eq!(extracted.draws.len(), draws, "{name}");
        assert_eq!(
            report.variants.len(),
            variants,
            "{name}: {:?}",
            report.variants
        );
        assert!(report.passes.iter().any(|p| p == "surface"), "{name}");
    }
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write scene");
    path
}

fn parse_error(dir: &Path, name: &str, text: &str) -> SceneError {
    let path = write(dir, name, text);
    scene_file::load(&path).expect_err("the scene is invalid")
}

#[test]
fn malformed_scenes_name_the_file_the_line_and_the_key() {
    let dir = scratch("scenes-malformed");
    let e = parse_error(
        &dir,
        "unknown_key.toml",
        "ambient = 0.1\n\n[[objects]]\nshape = \"cube\"\ncolour = 3\n",
    );
    let text = e.to_string();
    assert_eq!(e.line, Some(5), "{text}");
    assert!(
        text.contains("unknown_key.toml:5") && text.contains("`colour`"),
        "{text}"
    );

    let e = parse_error(
        &dir,
        "bad_type.toml",
        "background = [0.0, 0.0, 0.0]\nambient = \"dim\"\n",
    );
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.to_string().contains("bad_type.toml:2"), "{e}");

    let e = parse_error(
        &dir,
        "bad_method.toml",
        "[[objects]]\nshape = \"cube\"\nmaterial = { method = \"pom\" }\n",
    );
    let text = e.to_string();
    assert_eq!(
        (e.line, e.key.as_deref()),
        (Some(3), Some("objects[0].material.method"))
    );
    assert!(
        text.contains("\"pom\"") && text.contains("occlusion") && text.contains("relief"),
        "{text}"
    );

    let e = parse_error(
        &dir,
        "missing_obj.toml",
        "[[objects]]\nobj = \"models/gone.obj\"\n",
    );
    let text = e.to_string();
    assert_eq!(e.line, Some(2), "{text}");
    assert!(
        text.contains("models/gone.obj"),
        "the path as written: {text}"
    );
    assert!(
        text.contains(&dir.join("models/gone.obj").display().to_string()),
        "resolved: {text}"
    );

    let e = parse_error(&dir, "empty.toml", "ambient = 0.1\n");
    assert!(e.to_string().contains("no objects"), "{e}");
    let e = parse_error(
        &dir,
        "huge.toml",
        "[[objects]]\nshape = \"cube\"\ninstances = { grid = [1000, 1000, 1] }\n",
    );
    assert!(e.to_string().contains("10000"), "{e}");
    let e = parse_error(
        &dir,
        "flat.toml",
        "[[objects]]\nshape = \"cube\"\nscale = [1.0, 0.0, 1.0]\n",
    );
    assert_eq!(e.key.as_deref(), Some("objects[0].scale"), "{e}");
}

#[test]
fn relief_render_fails_with_the_message_and_writes_on_success() {
    let dir = scratch("scenes-cli");
    let bad = write(
        &dir,
        "bad.toml",
        "[[objects]]\nshape = \"cube\"\nmaterial = { method = \"pom\" }\n",
    );
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["render", bad.to_str().expect("utf-8"), "--out"])
        .arg(dir.join("out-bad"))
        .output()
        .expect("relief runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("bad.toml:3") && stderr.contains("unknown method \"pom\""),
        "{stderr}"
    );
    if super::support::gpu().is_none() {
        return;
    }
    let out = dir.join("out");
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .arg("render")
        .arg(scenes_dir().join("wall_and_floor.toml"))
        .args(["--size", "48x48", "--frames", "2", "--out"])
        .arg(&out)
        .output()
        .expect("relief runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("frame.json")).expect("json"))
            .expect("frame.json is JSON");
    assert_eq!(json["draws"], 2);
    let methods: Vec<&str> = json["variants"]
        .as_array()
        .expect("variants")
        .iter()
        .filter_map(|v| v["method"].as_str())
        .collect();
    assert_eq!(methods, ["relief", "steep"]);
    let image = image::open(out.join("frame.png")).expect("a PNG");
    assert_eq!((image.width(), image.height()), (48, 48));
}

#[test]
fn per_object_overrides_reach_the_renderer_and_survive_the_global_settings() {
    let dir = scratch("scenes-overrides");
    let cube_obj = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/cube.obj");
    let scene = write(
        &dir,
        "two.toml",
        &format!(
            "[[objects]]\nshape = \"cube\"\ntranslation = [-1.0, 0.0, 0.0]\n\
             material = {{ method = \"relief\", scale = 0.07, steps = 12, effects = [\"self_shadow\"] }}\n\
             [[objects]]\nobj = {:?}\ntranslation = [1.0, 0.0, 0.0]\n\
             material = {{ method = \"normal_mapped\" }}\n",
            cube_obj.display().to_string()
        ),
    );
    let Some((mut app, report)) = render(&scene, 48) else {
        return;
    };
    let methods: Vec<&str> = report.variants.iter().map(|k| k.method.id()).collect();
    assert_eq!(methods.len(), 2, "{methods:?}");
    // The OBJ's material has no normal map: its override reached the renderer, which drew the
    // best method the material can run and said why.
    assert!(
        methods.contains(&"relief") && methods.contains(&"flat"),
        "{methods:?}"
    );
    assert_eq!(
        report.degraded,
        [relief::render::method::Fallback {
            requested: relief::material::ShadingMethod::NormalMapped,
            used: relief::material::ShadingMethod::Flat,
            why: relief::render::method::FallbackReason::NoNormalMap,
        }]
    );
    let relief_key = report
        .variants
        .iter()
        .find(|k| k.method.id() == "relief")
        .expect("relief variant");
    assert_eq!(
        relief_key.effects.ids(),
        ["self_shadow"],
        "the override's effect is in the key"
    );
    // The global settings are applied every frame; the scene's own material keeps its values.
    app.settings.parallax.scale = 0.01;
    app.update(0.0);
    let overridden: Vec<f32> = app
        .renderer
        .material_ids()
        .into_iter()
        .filter_map(|m| app.renderer.parallax(m))
        .filter(|p| p.max_layers == 12)
        .map(|p| p.scale)
        .collect();
    assert_eq!(overridden, [0.07]);
    let follows_settings = app
        .renderer
        .material_ids()
        .into_iter()
        .filter_map(|m| app.renderer.parallax(m))
        .any(|p| p.scale == 0.01);
    assert!(
        follows_settings,
        "a material the scene does not own follows the settings"
    );
}

#[test]
fn an_auto_camera_frames_every_object() {
    let dir = scratch("scenes-auto");
    let scene = write(
        &dir,
        "spread.toml",
        "camera = \"auto\"\n\
         [[objects]]\nshape = \"cube\"\ntranslation = [-6.0, 0.0, 0.0]\n\
         [[objects]]\nshape = \"cube\"\ntranslation = [5.0, 3.0, 2.0]\nscale = 2.0\n\
         [[objects]]\nshape = \"plane\"\ntranslation = [0.0, -2.0, -7.0]\n\
         instances = { grid = [2, 1, 2], spacing = [4.0, 0.0, 4.0] }\n",
    );
    let parsed = scene_file::load(&scene).expect("parses");
    let Some(mut app) = empty_app() else {
        return;
    };
    app.load_scene(&scene).expect("loads");
    let frame = relief::app::systems::extract_system(&app.world, &app.settings);
    let view_projection = frame.camera.view_projection(1.0);
    let mut centres = 0;
    for object in &parsed.objects {
        for offset in &object.offsets {
            let centre = object.transform.translation + *offset;
            let clip = view_projection * centre.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            assert!(clip.w > 0.0, "{centre} is in front of the camera");
            assert!(
                ndc.x.abs() < 1.0 && ndc.y.abs() < 1.0,
                "{centre} projects to {ndc}"
            );
            assert!(
                (0.0..1.0).contains(&ndc.z),
                "{centre} is within the clip range: {}",
                ndc.z
            );
            centres += 1;
        }
    }
    assert_eq!(centres, 6);
}

/// A corpus of broken scene files through `relief render`: each exits 1 (never a panic or a
/// signal) with an error naming the file and what is wrong, and writes nothing.
#[test]
fn a_corpus_of_broken_scene_files_fails_cleanly_through_the_cli() {
    let dir = scratch("scenes-corpus");
    std::fs::write(dir.join("cube.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").expect("obj");
    std::fs::write(
        dir.join("textured.obj"),
        "mtllib textured.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nusemtl m\nf 1/1 2/2 3/3\n",
    )
    .expect("obj");
    std::fs::write(dir.join("textured.mtl"), "newmtl m\nmap_Kd corrupt.png\n").expect("mtl");
    std::fs::write(dir.join("corrupt.png"), b"\x89PNG\r\n\x1a\nnot really").expect("png");
    // (file, text, what the message must contain besides the file name)
    let corpus: &[(&str, &str, &str)] = &[
        (
            "syntax.toml",
            "[[objects]\nshape = \"cube\"\n",
            "syntax.toml:1",
        ),
        (
            "unterminated.toml",
            "background = [0.1, 0.2\n",
            "unterminated.toml",
        ),
        (
            "unknown_key.toml",
            "[[objects]]\nshape = \"cube\"\nsize = 2\n",
            "`size`",
        ),
        (
            "no_source.toml",
            "[[objects]]\ntranslation = [0.0, 0.0, 0.0]\n",
            "objects[0]",
        ),
        (
            "both_sources.toml",
            "[[objects]]\nshape = \"cube\"\nobj = \"cube.obj\"\n",
            "objects[0]",
        ),
        (
            "bad_shape.toml",
            "[[objects]]\nshape = \"teapot\"\n",
            "teapot",
        ),
        (
            "missing_obj.toml",
            "[[objects]]\nobj = \"nowhere/gone.obj\"\n",
            "gone.obj",
        ),
        (
            "nan_translation.toml",
            "[[objects]]\nshape = \"cube\"\ntranslation = [nan, 0.0, 0.0]\n",
            "toml:3: objects[0].translation",
        ),
        (
            "inf_rotation.toml",
            "[[objects]]\nshape = \"cube\"\nrotation = [0.0, inf, 0.0]\n",
            "toml:3: objects[0].rotation",
        ),
        (
            "zero_scale.toml",
            "[[objects]]\nshape = \"cube\"\nscale = 0.0\n",
            "objects[0].scale",
        ),
        (
            "nan_ambient.toml",
            "ambient = nan\n[[objects]]\nshape = \"cube\"\n",
            "ambient",
        ),
        ("no_objects.toml", "ambient = 0.2\n", "no objects"),
        (
            "absurd_grid.toml",
            "[[objects]]\nshape = \"cube\"\ninstances = { grid = [100000, 100000, 100000] }\n",
            "10000",
        ),
        (
            "bad_method.toml",
            "[[objects]]\nshape = \"cube\"\nmaterial = { method = \"magic\" }\n",
            "magic",
        ),
        (
            "bad_effect.toml",
            "[[objects]]\nshape = \"cube\"\nmaterial = { effects = [\"bloom\"] }\n",
            "bloom",
        ),
        (
            "negative_steps.toml",
            "[[objects]]\nshape = \"cube\"\nmaterial = { steps = -4 }\n",
            "steps",
        ),
        (
            "min_above_steps.toml",
            "[[objects]]\nshape = \"cube\"\nmaterial = { steps = 16, min_steps = 40 }\n",
            "material.min_steps",
        ),
        (
            "refine_too_many.toml",
            "[[objects]]\nshape = \"cube\"\nmaterial = { refine_steps = 99 }\n",
            "material.refine_steps",
        ),
        (
            "bad_camera.toml",
            "camera = \"orbit\"\n[[objects]]\nshape = \"cube\"\n",
            "camera",
        ),
        (
            "zero_direction.toml",
            "[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, 0.0]\n[[objects]]\nshape = \"cube\"\n",
            "direction",
        ),
        ("binary.toml", "\u{0}\u{1}\u{2}garbage", "binary.toml"),
    ];
    let mut failures = Vec::new();
    for (name, text, needle) in corpus {
        let path = write(&dir, name, text);
        let out = dir.join(format!("out-{name}"));
        let output = Command::new("timeout")
            .arg("60")
            .arg(env!("CARGO_BIN_EXE_relief"))
            .arg("render")
            .arg(&path)
            .args(["--size", "32x32", "--out"])
            .arg(&out)
            .output()
            .expect("relief runs");
        let stderr = String::from_utf8_lossy(&output.stderr);
        let problem = if output.status.code() != Some(1) {
            Some(format!("exit {:?}", output.status.code()))
        } else if stderr.contains("panicked") {
            Some("panicked".to_owned())
        } else if !stderr.contains(name) || !stderr.contains(needle) {
            Some(format!("message lacks {name} or {needle:?}"))
        } else if out.join("frame.png").exists() {
            Some("wrote a frame".to_owned())
        } else {
            None
        };
        if let Some(problem) = problem {
            failures.push(format!("{name}: {problem}: {stderr}"));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
