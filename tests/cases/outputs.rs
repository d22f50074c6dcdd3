//! Outputs never replace what they must not: a symlink onto one of the run's inputs, a device,
//! a FIFO, or another output of the same run is refused with a message naming the file, exit 1,
//! and the thing it named is untouched. A symlink onto a regular file the run does not read is
//! written through, and stays a link.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::support::scratch;

fn relief() -> Command {
    Command::new(env!("CARGO_BIN_EXE_relief"))
}

/// Runs `command`, expects exit 1 with a message containing every one of `words`.
fn refused(mut command: Command, words: &[&str]) {
    let output = command.output().expect("relief runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    for word in words {
        assert!(stderr.contains(word), "{word:?} missing from: {stderr}");
    }
}

/// A small height map and the probe arguments that read it.
fn probe_input(dir: &Path) -> PathBuf {
    let height = dir.join("h.png");
    image::GrayImage::from_fn(8, 8, |x, y| image::Luma([((x * 31 + y * 17) % 256) as u8]))
        .save(&height)
        .expect("a height map");
    height
}

fn probe(height: &Path, out: &Path) -> Command {
    let mut command = relief();
    command
        .args([
            "probe",
            "--method",
            "occlusion",
            "--scale",
            "0.04",
            "--elevation",
            "45",
        ])
        .arg("--height")
        .arg(height)
        .arg("--out")
        .arg(out);
    command
}

#[cfg(unix)]
#[test]
fn devices_fifos_and_colliding_outputs_are_refused_and_left_alone() {
    use std::os::unix::fs::FileTypeExt as _;
    let dir = scratch("outputs-devices");
    let height = probe_input(&dir);
    // A character device: refused by name, and still a device afterwards.
    refused(
        probe(&height, Path::new("/dev/null")),
        &["/dev/null", "a character device"],
    );
    let null = std::fs::symlink_metadata("/dev/null").expect("/dev/null");
    assert!(null.file_type().is_char_device());
    // A FIFO (reading it would block forever; writing it must not be tried).
    let fifo = dir.join("pipe.exr");
    super::support::mkfifo(&fifo);
    refused(probe(&height, &fifo), &["pipe.exr", "a FIFO"]);
    assert!(
        std::fs::symlink_metadata(&fifo)
            .expect("the fifo")
            .file_type()
            .is_fifo()
    );
    // A symlink to a device is refused too, and stays a link.
    let link = dir.join("link.exr");
    std::os::unix::fs::symlink("/dev/null", &link).expect("a link");
    refused(probe(&height, &link), &["link.exr", "a character device"]);
    assert!(
        std::fs::symlink_metadata(&link)
            .expect("link")
            .file_type()
            .is_symlink()
    );
    // Two outputs of one run onto one file.
    let out = dir.join("x.exr");
    let mut twice = probe(&height, &out);
    twice.arg("--shaded").arg(&out);
    refused(twice, &["x.exr", "twice"]);
    let mut sidecar = probe(&height, &out);
    sidecar.arg("--shaded").arg(dir.join("x.json"));
    refused(sidecar, &["x.json", "twice"]);
    assert!(!out.exists(), "nothing was written");
}

#[cfg(unix)]
#[test]
fn render_refuses_outputs_linked_to_its_inputs_and_writes_through_other_links() {
    if super::support::gpu().is_none() {
        return;
    }
    let dir = scratch("outputs-render");
    // The scene's rock textures come from a copy of the assets: a link onto them is a link onto
    // an input of the run.
    let assets = dir.join("assets");
    std::fs::create_dir_all(&assets).expect("assets");
    let repo = super::support::repo_assets().dir;
    for file in ["rock_albedo.png", "rock_normal.png", "rock_height.png"] {
        std::fs::copy(repo.join(file), assets.join(file)).expect("copy an asset");
    }
    let scene = dir.join("cube.toml");
    std::fs::write(&scene, "[[objects]]\nshape = \"cube\"\n").expect("scene");
    let render = |out: &Path| {
        let mut command = relief();
        command
            .arg("render")
            .arg(&scene)
            .args(["--size", "32x32", "--frames", "1", "--out"])
            .arg(out)
            .env("RELIEF_ASSETS", &assets);
        command
    };
    let scene_text = std::fs::read(&scene).expect("scene");
    let albedo = std::fs::read(assets.join("rock_albedo.png")).expect("albedo");
    // frame.json linked to the scene file.
    let out = dir.join("json-link");
    std::fs::create_dir_all(&out).expect("out");
    std::os::unix::fs::symlink(&scene, out.join("frame.json")).expect("a link");
    refused(render(&out), &["frame.json", "cube.toml"]);
    // frame.png linked to a texture the scene reads.
    let out = dir.join("png-link");
    std::fs::create_dir_all(&out).expect("out");
    std::os::unix::fs::symlink(assets.join("rock_albedo.png"), out.join("frame.png"))
        .expect("a link");
    refused(render(&out), &["frame.png", "rock_albedo.png"]);
    assert_eq!(
        std::fs::read(&scene).expect("scene"),
        scene_text,
        "the scene is untouched"
    );
    assert_eq!(
        std::fs::read(assets.join("rock_albedo.png")).expect("albedo"),
        albedo,
        "the texture is untouched"
    );
    // A link onto a regular file the run does not read: written through.
    let out = dir.join("other-link");
    std::fs::create_dir_all(&out).expect("out");
    let elsewhere = dir.join("elsewhere.png");
    std::fs::write(&elsewhere, b"old").expect("a file");
    std::os::unix::fs::symlink(&elsewhere, out.join("frame.png")).expect("a link");
    let status = render(&out).status().expect("render runs");
    assert!(status.success());
    let link = std::fs::symlink_metadata(out.join("frame.png")).expect("the link");
    assert!(link.file_type().is_symlink(), "the link stays a link");
    let written = image::open(&elsewhere).expect("a PNG written through the link");
    assert_eq!((written.width(), written.height()), (32, 32));
}

/// A map wider than the device's textures: `probe` refuses it naming the file, and a scene
/// whose OBJ material names it as its albedo still draws, without that map, and says so.
#[test]
fn a_map_past_the_devices_texture_limit_costs_only_itself() {
    let Some(gpu) = super::support::gpu() else {
        return;
    };
    let limit = gpu.device.limits().max_texture_dimension_2d;
    let dir = scratch("outputs-texture-limit");
    let wide = dir.join("wide.png");
    image::GrayImage::from_pixel(limit + 1, 1, image::Luma([128]))
        .save(&wide)
        .expect("a wide PNG");
    refused(
        probe(&wide, &dir.join("p.exr")),
        &["wide.png", "beyond this device's limit"],
    );
    std::fs::write(dir.join("quad.mtl"), "newmtl wide\nmap_Kd wide.png\n").expect("mtl");
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib quad.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl wide\nf 1/1 2/2 3/3 4/4\n",
    )
    .expect("obj");
    let output = relief()
        .arg("render")
        .arg(dir.join("quad.obj"))
        .args(["--size", "32x32", "--out"])
        .arg(dir.join("out"))
        .output()
        .expect("render runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("beyond this device's limit"), "{stderr}");
    assert!(dir.join("out/frame.png").is_file());
}

#[test]
fn bakes_name_their_format_and_a_soak_must_measure_something() {
    let dir = scratch("outputs-formats");
    let height = probe_input(&dir);
    for command in ["bake-normal", "bake-cone"] {
        let mut bake = relief();
        bake.arg(command)
            .arg(&height)
            .arg("--out")
            .arg(dir.join("n.exr"));
        refused(bake, &["n.exr", "name the file .png"]);
    }
    assert!(!dir.join("n.exr").exists());
    let mut soak = relief();
    soak.args(["soak", "--warmup", "1000", "--frames", "10"]);
    refused(soak, &["--warmup 1000", "--frames 10"]);
}

#[test]
fn negative_numbers_after_a_flag_are_values_and_ranges_are_checked() {
    let dir = scratch("outputs-numbers");
    let height = probe_input(&dir);
    let mut bench = relief();
    bench
        .args(["bench", "--quick", "--elevations", "-90,0,90", "--heights"])
        .arg(&height)
        .arg("--out")
        .arg(dir.join("b"));
    // Parsed as numbers (not "unexpected argument '-9'"), then refused by the range.
    refused(bench, &["-90"]);
    let mut far = relief();
    far.args([
        "probe",
        "--method",
        "occlusion",
        "--scale",
        "0.04",
        "--elevation",
        "1000",
    ])
    .arg("--height")
    .arg(&height)
    .arg("--out")
    .arg(dir.join("p.exr"));
    refused(far, &["--elevation", "-90 to 90", "1000"]);
}

/// The measuring commands refuse a bad `--json` and a reference-heavy run before any work: a
/// device is named at once (not after minutes of frames) and stays a device; a field whose
/// reference cubes would draw hours of triangles is refused naming the budget.
#[cfg(unix)]
#[test]
fn measuring_runs_refuse_bad_outputs_and_reference_heavy_fields_before_any_work() {
    use std::os::unix::fs::FileTypeExt as _;
    let started = std::time::Instant::now();
    for command in ["soak", "bench-scene"] {
        let mut run = relief();
        run.args([command, "--json", "/dev/null"]);
        refused(run, &["/dev/null", "a character device"]);
        let mut heavy = relief();
        heavy.args([
            command,
            "--methods",
            "occlusion,reference",
            "--objects",
            "100",
        ]);
        refused(heavy, &["reference", "RELIEF_MAX_REFERENCE_TRIANGLES"]);
    }
    assert!(
        std::fs::symlink_metadata("/dev/null")
            .expect("/dev/null")
            .file_type()
            .is_char_device()
    );
    // Refused before a device was opened (a GPU run takes seconds on lavapipe).
    assert!(started.elapsed().as_secs() < 20, "{:?}", started.elapsed());
}

/// A scene of many reference objects shares the frame's triangle budget: each grid is
/// coarsened, the plan says so, and the plan takes seconds, not minutes.
#[test]
fn many_reference_objects_share_the_frames_triangle_budget() {
    if super::support::gpu().is_none() {
        return;
    }
    let dir = scratch("outputs-reference-budget");
    let scene = dir.join("refs.toml");
    let objects: String = (0..12)
        .map(|i| {
            format!(
                "[[objects]]\nshape = \"cube\"\nmaterial = {{ method = \"reference\" }}\ntranslation = [{}, 0, 0]\n",
                i * 2
            )
        })
        .collect();
    std::fs::write(&scene, objects).expect("a scene");
    let output = relief()
        .arg("plan")
        .arg(&scene)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("relief runs");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(
        stdout.contains("reference grid coarsened from") && stdout.contains("per frame"),
        "{stdout}"
    );
}
