//! Loading in two halves (issue 8, "Scale"): the CPU half runs on a worker thread and commits to
//! the same world and pixels as `App::open`; progress arrives in order and ends at 100 %; a large
//! OBJ loads while the caller's frame loop keeps drawing (its poll never waits for the worker); a
//! failing file reports its error through the same path; a superseded load stops.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use relief::app::load::{LoadPoll, LoadProgress, Loading, PreparedScene, ProgressSink, Stage};
use relief::app::{App, AppError, FileKind, Opened};
use relief::render::{OffscreenTarget, Pixels};

use super::support::{demo_app, empty_app, scratch};

/// A folder with a textured quad OBJ (its MTL and albedo) and a scene drawing it beside a shape
/// cube with a material of its own.
fn write_scene(dir: &Path) -> PathBuf {
    let mut albedo = image::RgbImage::new(16, 16);
    for (x, y, pixel) in albedo.enumerate_pixels_mut() {
        *pixel = if (x / 4 + y / 4) % 2 == 0 {
            image::Rgb([220, 60, 40])
        } else {
            image::Rgb([30, 120, 200])
        };
    }
    albedo.save(dir.join("checker.png")).expect("albedo");
    std::fs::write(dir.join("quad.mtl"), "newmtl m\nmap_Kd checker.png\n").expect("mtl");
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib quad.mtl\nv -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl m\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .expect("obj");
    let scene = dir.join("scene.toml");
    std::fs::write(
        &scene,
        "background = [0.0, 0.0, 0.0]\nambient = 0.3\ncamera = \"auto\"\n\n[[lights]]\nposition = [1.0, 2.0, 3.0]\n\n[[objects]]\nobj = \"quad.obj\"\ntranslation = [-0.7, 0.0, 0.0]\n\n[[objects]]\nshape = \"cube\"\ntranslation = [0.7, 0.0, 0.0]\nscale = [0.6, 0.6, 0.6]\nrotation = [20.0, 30.0, 0.0]\nmaterial = { method = \"occlusion\", scale = 0.05 }\n",
    )
    .expect("scene");
    scene
}

/// A `quads`² grid OBJ with UVs: 2·quads² triangles, about 64 bytes of text per triangle.
fn write_grid(path: &Path, quads: usize) {
    let row = quads + 1;
    let mut text = String::with_capacity(quads * quads * 80);
    for j in 0..row {
        for i in 0..row {
            let (x, z) = (i as f32 / quads as f32, j as f32 / quads as f32);
            let y = 0.05 * (x * 9.0).sin() * (z * 7.0).cos();
            writeln!(text, "v {:.5} {y:.5} {:.5}", x - 0.5, z - 0.5).expect("write");
        }
    }
    for j in 0..row {
        for i in 0..row {
            writeln!(
                text,
                "vt {:.5} {:.5}",
                i as f32 / quads as f32,
                j as f32 / quads as f32
            )
            .expect("write");
        }
    }
    for j in 0..quads {
        for i in 0..quads {
            let a = j * row + i + 1;
            let (b, c, d) = (a + row, a + row + 1, a + 1);
            writeln!(text, "f {a}/{a} {b}/{b} {c}/{c}\nf {a}/{a} {c}/{c} {d}/{d}").expect("write");
        }
    }
    std::fs::write(path, text).expect("grid obj");
}

fn draw(app: &mut App) -> Pixels {
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("target");
    relief::app::headless::render_to_pixels(app, &target)
        .expect("renders")
        .0
}

/// Polls `loading` as a frame loop would (with `tick` between polls) until it is ready.
fn finish(loading: &mut Loading, mut tick: impl FnMut()) -> Result<PreparedScene, AppError> {
    loop {
        match loading.poll() {
            LoadPoll::Ready(result) => return result,
            LoadPoll::Pending => tick(),
        }
    }
}

fn pause() {
    std::thread::sleep(std::time::Duration::from_millis(5));
}

#[test]
fn the_worker_half_commits_to_the_same_world_and_pixels_as_open() {
    let dir = scratch("async-load-same");
    let scene = write_scene(&dir);
    let Some(mut direct) = empty_app() else {
        return;
    };
    let Opened::Scene(direct_report) = direct.open(&scene).expect("opens") else {
        panic!("a scene file opens as a scene");
    };
    let Some(mut background) = empty_app() else {
        return;
    };
    let mut loading = background.start_loading(&scene, FileKind::Scene);
    let prepared = finish(&mut loading, pause).expect("the worker prepares the scene");
    assert_eq!(prepared.path(), scene.as_path());
    let Opened::Scene(report) = background.commit(prepared).expect("commits") else {
        panic!("a scene file commits as a scene");
    };
    assert_eq!(report, direct_report);
    assert_eq!(report.draws, 2);
    assert_eq!(background.source(), Some(scene.as_path()));
    assert_eq!(background.source_files(), direct.source_files());
    let (a, b) = (draw(&mut direct), draw(&mut background));
    assert_eq!(a.rgba, b.rgba, "the same frame");
    // Something was drawn: the checker's red and the cube, not only the black background.
    let lit = a.rgba.chunks_exact(4).filter(|p| p[0] > 40).count();
    assert!(lit > 500, "{lit} lit pixels");
}

#[test]
fn progress_reports_arrive_in_order_and_end_at_100_percent() {
    let dir = scratch("async-load-progress");
    let scene = write_scene(&dir);
    let Some(mut app) = empty_app() else {
        return;
    };
    let mut reports: Vec<LoadProgress> = Vec::new();
    app.open_with_progress(&scene, FileKind::Scene, &mut |p| reports.push(p.clone()))
        .expect("opens");
    let overall: Vec<f32> = reports.iter().map(|p| p.overall).collect();
    assert!(
        overall.windows(2).all(|w| w[0] <= w[1]),
        "overall never goes back: {overall:?}"
    );
    let last = reports.last().expect("reports");
    assert_eq!((last.stage, last.overall), (Stage::Done, 1.0));
    assert_eq!(last.file, "scene.toml");
    assert_eq!(last.to_string(), "loaded scene.toml");
    assert!(
        reports[..reports.len() - 1].iter().all(|p| p.overall < 1.0),
        "only the end says 100 %"
    );
    assert!(reports.iter().all(|p| (0.0..=1.0).contains(&p.fraction)));
    // The stages in the order they run: the scene file, the OBJ's loader stages, the decodes,
    // then the upload on this thread.
    let position = |wanted: Stage, file: &str| {
        reports
            .iter()
            .position(|p| p.stage == wanted && p.file == file)
            .unwrap_or_else(|| panic!("no {wanted:?} of {file} in {reports:#?}"))
    };
    use relief::mesh::LoadStage as M;
    let order = [
        position(Stage::Reading, "scene.toml"),
        position(Stage::Mesh(M::Reading), "quad.obj"),
        position(Stage::Mesh(M::Parsing), "quad.obj"),
        position(Stage::Mesh(M::Building), "quad.obj"),
        position(Stage::Mesh(M::Tangents), "quad.obj"),
        position(Stage::Decoding, "checker.png"),
        position(Stage::Decoding, "rock_albedo.png"),
        position(Stage::Uploading, "scene.toml"),
    ];
    assert!(
        order.windows(2).all(|w| w[0] < w[1]),
        "{order:?}: {reports:#?}"
    );
    let parsing = &reports[order[2]];
    assert_eq!(parsing.to_string(), "parsing quad.obj 0 %");
}

#[test]
fn the_obj_loader_reports_parsing_every_64_kib_up_to_the_end() {
    let dir = scratch("async-load-mesh-progress");
    let path = dir.join("grid.obj");
    write_grid(&path, 60);
    let bytes = std::fs::metadata(&path).expect("written").len() as usize;
    let mut reports = Vec::new();
    let scene = relief::mesh::load_obj_with_progress(
        &path,
        &relief::mesh::LoadOptions::default(),
        &mut |p| reports.push(p),
    )
    .expect("loads");
    assert_eq!(scene.report.triangle_count, 2 * 60 * 60);
    let parsing: Vec<f32> = reports
        .iter()
        .filter(|p| p.stage == relief::mesh::LoadStage::Parsing)
        .map(|p| p.fraction)
        .collect();
    // One report at the start, one per 64 KiB consumed, one at the end.
    let chunks = bytes / relief::mesh::PROGRESS_BYTES;
    assert!(
        (chunks + 1..=chunks + 3).contains(&parsing.len()),
        "{} parsing reports for {bytes} bytes: {parsing:?}",
        parsing.len()
    );
    assert!(parsing.windows(2).all(|w| w[0] <= w[1]), "{parsing:?}");
    assert_eq!(parsing.first(), Some(&0.0));
    assert_eq!(parsing.last(), Some(&1.0));
    let stages: Vec<_> = reports.iter().map(|p| p.stage).collect();
    assert!(stages.windows(2).all(|w| w[0] <= w[1]), "{stages:?}");
    assert_eq!(
        reports.last().map(|p| (p.stage, p.fraction)),
        Some((relief::mesh::LoadStage::Tangents, 1.0))
    );
}

#[test]
fn a_large_obj_loads_on_a_worker_while_the_frame_loop_keeps_drawing() {
    let dir = scratch("async-load-large");
    let path = dir.join("large.obj");
    // 2 · 316² = 199,712 triangles, about 12 MiB of text.
    write_grid(&path, 316);
    let Some(mut app) = demo_app() else {
        return;
    };
    let before = draw(&mut app);
    let mut loading = app.start_loading(&path, FileKind::Obj);
    // The first poll returns while the worker is still busy: it took what had arrived and did
    // not wait for the rest.
    let first = loading.poll();
    assert!(matches!(first, LoadPoll::Pending), "{first:?}");
    assert!(loading.is_running(), "the worker was still loading");
    // The frame loop: the old scene keeps being drawn between polls, and the loop sees the
    // worker's progress as it goes.
    let mut frames = 0;
    let mut seen: Vec<f32> = Vec::new();
    let mut last_frame = before.clone();
    let prepared = loop {
        match loading.poll() {
            LoadPoll::Ready(result) => break result,
            LoadPoll::Pending => {
                seen.extend(loading.progress().map(|p| p.overall));
                last_frame = draw(&mut app);
                frames += 1;
            }
        }
    };
    assert!(frames >= 1, "frames were drawn while loading");
    assert_eq!(
        last_frame.rgba, before.rgba,
        "the old scene kept being drawn"
    );
    assert!(seen.windows(2).all(|w| w[0] <= w[1]), "{seen:?}");
    assert!(
        seen.iter().all(|&f| f < 1.0),
        "the worker's part ends before 100 %"
    );
    let prepared = prepared.expect("the grid prepares");
    let Opened::Obj(report) = app.commit(prepared).expect("commits") else {
        panic!("an OBJ commits as an OBJ");
    };
    assert_eq!(report.triangle_count, 199_712);
    let after = draw(&mut app);
    assert_ne!(after.rgba, before.rgba, "the grid replaced the cube");
    assert_eq!(app.source(), Some(path.as_path()));
}

#[test]
fn a_failing_file_reports_its_error_through_the_worker_and_keeps_the_scene() {
    let dir = scratch("async-load-failing");
    let broken = dir.join("broken.toml");
    std::fs::write(&broken, "[[objects]]\nobj = \"missing.obj\"\n").expect("scene");
    let Some(mut app) = demo_app() else {
        return;
    };
    let before = draw(&mut app);
    let direct = app
        .open(&broken)
        .expect_err("a missing OBJ fails")
        .to_string();
    let mut loading = app.start_loading(&broken, FileKind::Scene);
    let error = finish(&mut loading, pause).expect_err("the worker reports the failure");
    assert_eq!(error.to_string(), direct);
    assert!(direct.contains("missing.obj"), "{direct}");
    // The window's path: the error is shown in the overlay and the cube keeps being drawn.
    let shown = relief::app::watch::follow(&mut app, None, &broken, Err(error))
        .expect_err("reported as a failure");
    assert_eq!(shown, direct);
    assert_eq!(app.settings.shader_error.as_deref(), Some(direct.as_str()));
    assert_eq!(draw(&mut app).rgba, before.rgba);
    // A file the loader cannot parse fails the same way, naming the file.
    let bad_obj = dir.join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\n").expect("obj");
    let mut loading = app.start_loading(&bad_obj, FileKind::Obj);
    let message = finish(&mut loading, pause)
        .expect_err("no faces")
        .to_string();
    assert!(message.contains("bad.obj"), "{message}");
}

#[test]
fn a_called_off_load_stops_with_cancelled_and_a_dropped_one_is_ignored() {
    let dir = scratch("async-load-cancel");
    let scene = write_scene(&dir);
    let flag = AtomicBool::new(true);
    let mut sink = ProgressSink::silent().with_cancel(&flag);
    let error = PreparedScene::load(
        &scene,
        FileKind::Scene,
        relief::material::ParallaxParams::default(),
        &mut sink,
    )
    .expect_err("called off before it started");
    assert!(matches!(error, AppError::Cancelled), "{error}");
    // Superseding: the older load is dropped (which calls it off) and the newer one commits.
    let Some(mut app) = empty_app() else {
        return;
    };
    let large = dir.join("large.obj");
    write_grid(&large, 200);
    let older = app.start_loading(&large, FileKind::Obj);
    let mut newer = app.start_loading(&scene, FileKind::Scene);
    drop(older);
    let prepared = finish(&mut newer, pause).expect("the newer load prepares");
    app.commit(prepared).expect("commits");
    assert_eq!(app.source(), Some(scene.as_path()));
}
