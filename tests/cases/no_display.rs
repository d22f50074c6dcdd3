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
