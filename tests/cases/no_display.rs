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
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("dead-display");
    let _ = std::fs::remove_dir_all(&out);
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
