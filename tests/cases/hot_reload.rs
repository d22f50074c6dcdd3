//! Hot reload and drag-and-drop through the functions the window calls: a saved edit reloads the
//! scene, a broken edit is reported with its file and line while the last good scene keeps
//! rendering the same pixels, an MTL's texture and a shader file are watched too, and a dropped
//! file of another kind is refused by name.

use std::path::{Path, PathBuf};
use std::time::Duration;

use relief::app::watch::{Changes, SceneWatcher, apply_changes, normalise, open_and_follow};
use relief::app::{App, FileKind, OrbitCamera, Transform};
use relief::render::{OffscreenTarget, Pixels};

use super::support::{empty_app, mean_abs_diff, scratch};

/// Long enough for inotify and the debouncer on a loaded two-core machine; a pass takes well
/// under a second.
const WAIT: Duration = Duration::from_secs(15);

/// Saves `text` as editors do: a new file renamed over the old one (a new inode, which a watch
/// on the file itself would miss).
fn save(path: &Path, text: &[u8]) {
    let temp = path.with_extension("saving");
    std::fs::write(&temp, text).expect("write the new version");
    std::fs::rename(&temp, path).expect("rename it over the old one");
}

/// A unit quad facing +Z with a solid albedo from `albedo.png`, and its MTL.
fn write_quad(dir: &Path, rgb: [u8; 3]) {
    image::RgbImage::from_pixel(8, 8, image::Rgb(rgb))
        .save(dir.join("albedo.png"))
        .expect("albedo");
    std::fs::write(dir.join("quad.mtl"), "newmtl m\nmap_Kd albedo.png\n").expect("mtl");
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib quad.mtl\nv -0.5 -0.5 0\nv 0.5 -0.5 0\nv 0.5 0.5 0\nv -0.5 0.5 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\nusemtl m\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    )
    .expect("obj");
}

fn scene_text(x: f32) -> String {
    format!(
        "background = [0.0, 0.0, 0.0]\nambient = 1.0\n\n[camera]\nposition = [0.0, 0.0, 3.0]\n\n[[objects]]\nobj = \"quad.obj\"\ntranslation = [{x:?}, 0.0, 0.0]\nmaterial = {{ method = \"flat\" }}\n"
    )
}

fn draw(app: &mut App) -> Pixels {
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, 128, 128).expect("target");
    relief::app::headless::render_to_pixels(app, &target)
        .expect("renders")
        .0
}

fn translations(app: &App) -> Vec<glam::Vec3> {
    app.world
        .query::<&Transform>()
        .iter()
        .map(|t| t.translation)
        .collect()
}

fn camera(app: &App) -> OrbitCamera {
    *app.world
        .query::<&OrbitCamera>()
        .iter()
        .next()
        .expect("a camera")
}

/// Waits for the watcher to report `file` (normalised) among the scene changes.
fn wait_for(watcher: &mut SceneWatcher, file: &Path) -> Changes {
    let wanted = normalise(file);
    let mut seen = Changes::default();
    let deadline = std::time::Instant::now() + WAIT;
    while std::time::Instant::now() < deadline {
        let changes = watcher.wait(deadline.saturating_duration_since(std::time::Instant::now()));
        seen.scene.extend(changes.scene);
        seen.shaders.extend(changes.shaders);
        if seen.scene.contains(&wanted) || seen.shaders.contains(&wanted) {
            return seen;
        }
    }
    panic!(
        "no change of {} reported within {WAIT:?} (saw {seen:?})",
        wanted.display()
    );
}

#[test]
fn an_edit_reloads_and_a_broken_edit_keeps_the_last_good_scene() {
    let Some(mut app) = empty_app() else {
        return;
    };
    let dir = scratch("hot-reload-scene");
    write_quad(&dir, [230, 40, 40]);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(0.0)).expect("scene");
    let mut watcher = SceneWatcher::new().expect("the watcher starts");
    open_and_follow(&mut app, Some(&mut watcher), &scene).expect("the scene opens");
    let followed: Vec<PathBuf> = watcher.files().map(Path::to_path_buf).collect();
    for name in ["scene.toml", "quad.obj", "quad.mtl", "albedo.png"] {
        assert!(
            followed.contains(&normalise(&dir.join(name))),
            "{name} is watched: {followed:?}"
        );
    }
    let first = draw(&mut app);
    let materials = app.renderer.material_ids().len();

    // The user orbits; an edit that leaves the file's camera alone keeps that orbit.
    let mut orbit = camera(&app);
    orbit.yaw += 0.3;
    app.set_camera(orbit);
    let orbited = draw(&mut app);

    save(&scene, scene_text(0.6).as_bytes());
    let changes = wait_for(&mut watcher, &scene);
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    assert!(
        matches!(&reloaded.scene, Some(Ok(_))),
        "the edit reloads: {reloaded:?}"
    );
    assert_eq!(translations(&app), vec![glam::Vec3::new(0.6, 0.0, 0.0)]);
    assert_eq!(camera(&app), orbit, "the user's orbit survives the reload");
    assert_eq!(
        app.renderer.material_ids().len(),
        materials,
        "the replaced scene's materials are freed, not leaked"
    );
    assert_eq!(app.settings.shader_error, None);
    let moved = draw(&mut app);
    let diff = mean_abs_diff(&orbited, &moved);
    assert!(diff > 1.0, "the quad moved on screen (mean diff {diff})");
    assert!(
        mean_abs_diff(&first, &orbited) > 0.5,
        "the orbit turned the view"
    );

    // A malformed edit: a missing comma on line 9.
    let broken = scene_text(0.6).replace("[0.6, 0.0, 0.0]", "[0.6 0.0, 0.0]");
    save(&scene, broken.as_bytes());
    let changes = wait_for(&mut watcher, &scene);
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    let Some(Err(message)) = &reloaded.scene else {
        panic!("a broken edit is an error: {reloaded:?}");
    };
    assert!(
        message.contains("scene.toml:9"),
        "the error names the file and line: {message}"
    );
    let shown = app.settings.shader_error.clone().unwrap_or_default();
    assert!(
        shown.contains("scene.toml:9"),
        "the overlay shows it: {shown}"
    );
    assert_eq!(translations(&app), vec![glam::Vec3::new(0.6, 0.0, 0.0)]);
    assert_eq!(camera(&app), orbit);
    let kept = draw(&mut app);
    assert!(
        mean_abs_diff(&moved, &kept) < 0.01,
        "the last good scene renders as before"
    );

    // An unknown key and a missing OBJ are refused the same way, naming line and key.
    let typo = scene_text(0.6).replace("translation", "transl");
    let missing = scene_text(0.6).replace("quad.obj", "gone.obj");
    for (text, line, key) in [(typo, ":9", "transl"), (missing, ":8", "objects[0].obj")] {
        save(&scene, text.as_bytes());
        let changes = wait_for(&mut watcher, &scene);
        let reloaded = apply_changes(&mut app, &mut watcher, &changes);
        let Some(Err(message)) = &reloaded.scene else {
            panic!("{key}: an error: {reloaded:?}");
        };
        assert!(
            message.contains(&format!("scene.toml{line}")) && message.contains(key),
            "{message}"
        );
        assert!(mean_abs_diff(&moved, &draw(&mut app)) < 0.01, "{key}");
    }

    // A second object whose OBJ has nothing to draw fails after the first one was uploaded:
    // the half-built scene is thrown away, GPU resources included.
    std::fs::write(dir.join("empty.obj"), "v 0 0 0\n").expect("an OBJ without faces");
    let half = format!("{}\n[[objects]]\nobj = \"empty.obj\"\n", scene_text(0.0));
    save(&scene, half.as_bytes());
    let changes = wait_for(&mut watcher, &scene);
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    let Some(Err(message)) = &reloaded.scene else {
        panic!("an OBJ with nothing to draw is an error: {reloaded:?}");
    };
    assert!(message.contains("empty.obj"), "{message}");
    assert_eq!(translations(&app), vec![glam::Vec3::new(0.6, 0.0, 0.0)]);
    assert_eq!(app.renderer.material_ids().len(), materials);
    assert!(mean_abs_diff(&moved, &draw(&mut app)) < 0.01);

    // Fixed again: it reloads and the error clears.
    save(&scene, scene_text(-0.6).as_bytes());
    let changes = wait_for(&mut watcher, &scene);
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    assert!(matches!(&reloaded.scene, Some(Ok(_))), "{reloaded:?}");
    assert_eq!(translations(&app), vec![glam::Vec3::new(-0.6, 0.0, 0.0)]);
    assert_eq!(
        app.settings.shader_error, None,
        "a good load clears the error"
    );
    assert_eq!(app.renderer.material_ids().len(), materials);
}

#[test]
fn a_texture_an_mtl_names_is_watched_and_reloaded() {
    let Some(mut app) = empty_app() else {
        return;
    };
    let dir = scratch("hot-reload-texture");
    write_quad(&dir, [230, 40, 40]);
    let obj = dir.join("quad.obj");
    let mut watcher = SceneWatcher::new().expect("the watcher starts");
    open_and_follow(&mut app, Some(&mut watcher), &obj).expect("the OBJ opens");
    app.set_method(relief::material::ShadingMethod::Flat);
    let red = draw(&mut app);
    let centre = |p: &Pixels| -> Vec<u16> {
        p.rgba[(64 * 128 + 64) * 4..][..3]
            .iter()
            .map(|&c| u16::from(c))
            .collect()
    };
    assert!(red.rgba.len() == 128 * 128 * 4 && centre(&red)[0] > centre(&red)[2] + 40);

    let png = dir.join("albedo.png");
    let mut bytes = std::io::Cursor::new(Vec::new());
    image::RgbImage::from_pixel(8, 8, image::Rgb([40, 40, 230]))
        .write_to(&mut bytes, image::ImageFormat::Png)
        .expect("encode");
    save(&png, bytes.get_ref());
    let changes = wait_for(&mut watcher, &png);
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    assert!(matches!(&reloaded.scene, Some(Ok(_))), "{reloaded:?}");
    app.set_method(relief::material::ShadingMethod::Flat);
    let blue = draw(&mut app);
    assert!(
        centre(&blue)[2] > centre(&blue)[0] + 40,
        "the new albedo is drawn: {:?}",
        centre(&blue)
    );
}

#[test]
fn a_saved_shader_file_reloads_the_shaders() {
    let Some(mut app) = empty_app() else {
        return;
    };
    let dir = scratch("hot-reload-shaders");
    let bundled = Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    for entry in std::fs::read_dir(&bundled).expect("shaders/") {
        let path = entry.expect("entry").path();
        std::fs::copy(&path, dir.join(path.file_name().expect("name"))).expect("copy");
    }
    app.set_shader_path(dir.clone());
    let mut watcher = SceneWatcher::new().expect("the watcher starts");
    watcher.watch_shaders(&dir).expect("the folder is watched");
    let prelude = dir.join("prelude.wgsl");
    let text = std::fs::read_to_string(&prelude).expect("prelude");
    save(&prelude, format!("{text}\nfn broken( {{\n").as_bytes());
    let changes = wait_for(&mut watcher, &prelude);
    assert!(changes.scene.is_empty(), "{changes:?}");
    let reloaded = apply_changes(&mut app, &mut watcher, &changes);
    assert!(reloaded.shaders);
    let shown = app.settings.shader_error.clone().unwrap_or_default();
    assert!(shown.contains("prelude.wgsl"), "{shown}");

    save(&prelude, text.as_bytes());
    let changes = wait_for(&mut watcher, &prelude);
    apply_changes(&mut app, &mut watcher, &changes);
    assert_eq!(app.settings.shader_error, None, "the fixed shader reloads");
}

#[test]
fn a_dropped_file_opens_by_its_extension_and_others_are_refused_by_name() {
    assert_eq!(
        FileKind::of(Path::new("a/Scene.TOML")).ok(),
        Some(FileKind::Scene)
    );
    assert_eq!(
        FileKind::of(Path::new("model.obj")).ok(),
        Some(FileKind::Obj)
    );
    let Some(mut app) = empty_app() else {
        return;
    };
    let dir = scratch("hot-reload-drop");
    write_quad(&dir, [40, 230, 40]);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(0.0)).expect("scene");
    open_and_follow(&mut app, None, &scene).expect("a dropped scene opens");
    let shown = draw(&mut app);

    let picture = dir.join("holiday.png");
    let message = open_and_follow(&mut app, None, &picture).expect_err("a PNG is refused");
    assert!(
        message.contains("holiday.png") && message.contains(".toml") && message.contains(".obj"),
        "{message}"
    );
    assert_eq!(app.source(), Some(scene.as_path()), "what was shown stays");
    assert!(mean_abs_diff(&shown, &draw(&mut app)) < 0.01);

    // A dropped OBJ replaces the scene; a broken one keeps it.
    let obj = dir.join("quad.obj");
    open_and_follow(&mut app, None, &obj).expect("a dropped OBJ opens");
    assert_eq!(app.source(), Some(obj.as_path()));
    let broken = dir.join("broken.obj");
    std::fs::write(&broken, "v 0 0 0\n").expect("broken");
    let message = open_and_follow(&mut app, None, &broken).expect_err("no faces");
    assert!(message.contains("broken.obj"), "{message}");
    assert_eq!(app.source(), Some(obj.as_path()));
    assert_eq!(translations(&app).len(), 1);
}

/// The real window under Xvfb: a saved edit of the scene file shown moves the quad on screen, and
/// a broken save leaves the picture as it was.
#[test]
fn the_window_follows_saves_of_its_scene_file() {
    use super::window::{INSTALL, Reaper, TOOLS, example_binary, have, screenshot, start_xvfb, x};
    if let Some(tool) = TOOLS.iter().find(|tool| !have(tool)) {
        super::support::missing_tool(tool, INSTALL);
        return;
    }
    let binary = example_binary();
    assert!(binary.exists(), "{} is missing", binary.display());
    let dir = scratch("hot-reload-window");
    write_quad(&dir, [230, 40, 40]);
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, scene_text(-0.6)).expect("scene");
    let (_xvfb, display) = start_xvfb();
    let runtime_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-runtime");
    std::fs::create_dir_all(&runtime_dir).expect("runtime dir");
    let child = std::process::Command::new(&binary)
        .args(["--size", "320x240", "--obj"])
        .arg(&scene)
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", &runtime_dir)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("the cube example starts");
    let mut child = Reaper(child);
    let window = x(
        &display,
        "xdotool",
        &["search", "--sync", "--name", "relief"],
    );
    let window = window
        .lines()
        .next()
        .expect("a window id")
        .trim()
        .to_owned();
    std::thread::sleep(Duration::from_secs(3));
    x(&display, "xdotool", &["windowfocus", "--sync", &window]);
    // Without the overlay the screenshots differ only by the scene.
    x(&display, "xdotool", &["key", "F1"]);
    std::thread::sleep(Duration::from_secs(1));
    let left = screenshot(&display, &window, &dir.join("left.png"));
    save(&scene, scene_text(0.6).as_bytes());
    std::thread::sleep(Duration::from_secs(3));
    let right = screenshot(&display, &window, &dir.join("right.png"));
    let moved = mean_abs_diff(&left, &right);
    assert!(moved > 1.0, "the save moved the quad (mean |Δ| {moved:.3})");
    save(&scene, b"[[objects]\n");
    std::thread::sleep(Duration::from_secs(3));
    let kept = screenshot(&display, &window, &dir.join("kept.png"));
    let changed = mean_abs_diff(&right, &kept);
    assert!(
        changed < 0.05,
        "a broken save changed the picture (mean |Δ| {changed:.3})"
    );
    assert!(
        child.0.try_wait().expect("poll the example").is_none(),
        "the window kept running"
    );
    x(&display, "xdotool", &["key", "Escape"]);
    let deadline = std::time::Instant::now() + Duration::from_secs(20);
    while child.0.try_wait().expect("wait").is_none() {
        assert!(std::time::Instant::now() < deadline, "no exit after Escape");
        std::thread::sleep(Duration::from_millis(100));
    }
}
