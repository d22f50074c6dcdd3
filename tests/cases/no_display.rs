//! Without any display the example says so plainly and renders each mode headless instead.

use std::process::Command;

use super::support::gpu;
use super::window::example_binary;

#[test]
fn without_a_display_the_example_renders_every_mode_to_png() {
    if gpu().is_none() {
        return;
    }
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("no-display");
    let _ = std::fs::remove_dir_all(&out);
    let output = Command::new(example_binary())
        .args(["--size", "48x48", "--frames", "1", "--out"])
        .arg(&out)
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("the cube example starts");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "exit {}: {stderr}", output.status);
    assert!(
        stderr.contains("No display is available"),
        "it must say why it went headless: {stderr}"
    );
    // Every method of the table, not a hand-kept list.
    for method in relief::material::ShadingMethod::ALL.iter().map(|m| m.id()) {
        let path = out.join(format!("cube_{method}.png"));
        let image =
            image::open(&path).unwrap_or_else(|error| panic!("{}: {error}", path.display()));
        assert_eq!((image.width(), image.height()), (48, 48));
    }
    let timings = std::fs::read_to_string(out.join("timings.json")).expect("timings.json");
    assert!(
        timings.contains("parallax_offset") && timings.contains("reference"),
        "{timings}"
    );
}

/// `DISPLAY` naming a server that is not there used to exit 1 with a winit source path; it is
/// "no display" like a missing `DISPLAY`, and no path of the build machine reaches the user.
#[test]
fn an_unusable_display_falls_back_to_headless_without_build_paths() {
    if gpu().is_none() {
        return;
    }
    let out = super::support::scratch("dead-display");
    let output = Command::new(example_binary())
        .args([
            "--size",
            "32x32",
            "--frames",
            "1",
            "--methods",
            "flat",
            "--out",
        ])
        .arg(&out)
        .env("DISPLAY", ":7391")
        .env_remove("WAYLAND_DISPLAY")
        .env_remove("WAYLAND_SOCKET")
        .output()
        .expect("the cube example starts");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "exit {}: {stderr}", output.status);
    assert!(stderr.contains("No display is available"), "{stderr}");
    assert!(
        !stderr.contains(".cargo/registry") && !stderr.contains(".rs:"),
        "{stderr}"
    );
    assert!(out.join("cube_flat.png").exists());
}

/// `--frames 4294967296` used to abort on a 100 GB allocation.
#[test]
fn an_absurd_frame_count_is_refused_before_allocating() {
    let output = Command::new(example_binary())
        .args(["--headless", "--frames", "4294967296"])
        .output()
        .expect("the cube example starts");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(!output.status.success());
    assert!(
        stderr.contains("--frames") && stderr.contains("100000"),
        "{stderr}"
    );
}

/// An installed binary used to look for its assets at this checkout's absolute path. It looks
/// next to itself first (then one or two folders up, then the working directory), so a copy with
/// an `assets/` folder beside it draws those assets; `--out` naming a file says so.
#[test]
fn an_installed_copy_finds_its_assets_beside_it() {
    if gpu().is_none() {
        return;
    }
    let root = super::support::scratch("installed");
    let assets = root.join("bin/assets");
    std::fs::create_dir_all(&assets).expect("folders");
    let exe = root.join("bin/cube");
    std::fs::copy(example_binary(), &exe).expect("copy the example");
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    for file in ["rock_normal.png", "rock_height.png", "cube.obj"] {
        std::fs::copy(repo.join(file), assets.join(file)).expect("copy an asset");
    }
    image::RgbImage::from_pixel(8, 8, image::Rgb([20, 220, 20]))
        .save(assets.join("rock_albedo.png"))
        .expect("a green albedo");
    let out = root.join("out");
    let output = Command::new(&exe)
        .args([
            "--headless",
            "--size",
            "32x32",
            "--frames",
            "1",
            "--methods",
            "flat",
            "--out",
        ])
        .arg(&out)
        .current_dir(&root)
        .output()
        .expect("the copy runs");
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let image = image::open(out.join("cube_flat.png"))
        .expect("a PNG")
        .to_rgb8();
    let centre = image.get_pixel(16, 16).0;
    assert!(
        centre[1] > centre[0] + 30 && centre[1] > centre[2] + 30,
        "the assets beside the binary were used: {centre:?}"
    );

    let file = root.join("not-a-folder");
    std::fs::write(&file, b"x").expect("a file");
    let output = Command::new(&exe)
        .args([
            "--headless",
            "--size",
            "16x16",
            "--frames",
            "1",
            "--methods",
            "flat",
            "--out",
        ])
        .arg(&file)
        .current_dir(&root)
        .output()
        .expect("the copy runs");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        !output.status.success() && stderr.contains("it is a file; --out takes a folder"),
        "{stderr}"
    );
}
