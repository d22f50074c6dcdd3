//! The real window under Xvfb: keys sent with xdotool switch the mode, Escape quits cleanly.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use relief::render::Pixels;

use super::support::{mean_abs_diff, missing_tool};

pub const TOOLS: [&str; 4] = ["Xvfb", "xdotool", "xwd", "convert"];
pub const INSTALL: &str =
    "apt-get install -y xvfb xdotool x11-apps imagemagick mesa-vulkan-drivers";

pub fn have(tool: &str) -> bool {
    Command::new("sh")
        .args(["-c", &format!("command -v {tool}")])
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Kills a child process when the test ends, even by panic.
pub struct Reaper(pub Child);

impl Drop for Reaper {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

pub fn start_xvfb() -> (Reaper, String) {
    // -displayfd makes Xvfb pick a free display and print its number once it accepts clients.
    let mut child = Command::new("Xvfb")
        .args([
            "-displayfd",
            "1",
            "-screen",
            "0",
            "1024x768x24",
            "-nolisten",
            "tcp",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("Xvfb starts");
    let stdout = child.stdout.take().expect("Xvfb stdout");
    let mut line = String::new();
    BufReader::new(stdout)
        .read_line(&mut line)
        .expect("Xvfb reports its display");
    (Reaper(child), format!(":{}", line.trim()))
}

pub fn example_binary() -> PathBuf {
    // Integration tests live in target/<profile>/deps; cargo builds examples into
    // target/<profile>/examples before running tests.
    let exe = std::env::current_exe().expect("test binary path");
    exe.parent()
        .and_then(Path::parent)
        .expect("target folder")
        .join("examples")
        .join("cube")
}

pub fn x(display: &str, program: &str, args: &[&str]) -> String {
    let output = Command::new("timeout")
        .arg("60")
        .arg(program)
        .args(args)
        .env("DISPLAY", display)
        .output()
        .unwrap_or_else(|error| panic!("{program} failed to start: {error}"));
    assert!(
        output.status.success(),
        "{program} {args:?} failed: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

pub fn screenshot(display: &str, window: &str, path: &Path) -> Pixels {
    let command = format!(
        "xwd -id {window} -silent | convert xwd:- {}",
        path.display()
    );
    let status = Command::new("sh")
        .args(["-c", &command])
        .env("DISPLAY", display)
        .status()
        .expect("xwd runs");
    assert!(status.success(), "screenshot failed");
    let image = image::open(path).expect("screenshot decodes").to_rgba8();
    Pixels {
        width: image.width(),
        height: image.height(),
        rgba: image.into_raw(),
    }
}

#[test]
fn the_window_switches_modes_on_keys_and_quits_cleanly_on_escape() {
    if let Some(tool) = TOOLS.iter().find(|tool| !have(tool)) {
        missing_tool(tool, INSTALL);
        return;
    }
    let binary = example_binary();
    assert!(
        binary.exists(),
        "{} is missing: cargo test builds examples first",
        binary.display()
    );
    let (_xvfb, display) = start_xvfb();
    let runtime_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-runtime");
    std::fs::create_dir_all(&runtime_dir).expect("runtime dir");
    let app = Command::new(&binary)
        .args(["--size", "480x360"])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", &runtime_dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the cube example starts");
    let mut app = Reaper(app);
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
    // Let a few frames through; egui windows are invisible on their first frame.
    std::thread::sleep(Duration::from_secs(3));
    x(&display, "xdotool", &["windowfocus", "--sync", &window]);
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("window-test");
    std::fs::create_dir_all(&dir).expect("output dir");
    // The overlay sits in the top-left corner, away from the cube.
    let corner = |pixels: &Pixels| -> Vec<u8> {
        (20..60)
            .flat_map(|y| (20..60).map(move |x| (y * pixels.width + x) as usize))
            .flat_map(|i| pixels.rgba[i * 4..i * 4 + 3].to_vec())
            .collect()
    };
    // On a loaded machine the first frames (pipelines compiling) take longer than the wait
    // above: look until the overlay is there (the corner no longer one flat colour), at most
    // 30 s.
    let flat = |pixels: &Pixels| corner(pixels).chunks(3).all(|p| p == &corner(pixels)[..3]);
    let mut with_overlay = screenshot(&display, &window, &dir.join("overlay.png"));
    for _ in 0..60 {
        if !flat(&with_overlay) {
            break;
        }
        std::thread::sleep(Duration::from_millis(500));
        with_overlay = screenshot(&display, &window, &dir.join("overlay.png"));
    }
    // Hide the overlay and stop the rotation so the screenshots differ only by mode.
    x(&display, "xdotool", &["key", "F1", "space"]);
    std::thread::sleep(Duration::from_secs(1));
    let without_overlay = screenshot(&display, &window, &dir.join("no-overlay.png"));
    assert_ne!(
        corner(&with_overlay),
        corner(&without_overlay),
        "F1 must hide the overlay drawn at the top left"
    );
    let shots: Vec<Pixels> = ["1", "2", "3"]
        .iter()
        .map(|key| {
            x(&display, "xdotool", &["key", key]);
            std::thread::sleep(Duration::from_millis(1500));
            screenshot(&display, &window, &dir.join(format!("mode-{key}.png")))
        })
        .collect();
    let background = &shots[0].rgba[..4];
    let centre = ((shots[0].height / 2 * shots[0].width + shots[0].width / 2) * 4) as usize;
    assert_ne!(
        &shots[0].rgba[centre..centre + 4],
        background,
        "the cube is not in the middle of the window"
    );
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        let difference = mean_abs_diff(&shots[i], &shots[j]);
        assert!(
            difference > 0.3,
            "modes {} and {} look the same (mean |Δ| {difference:.3})",
            i + 1,
            j + 1
        );
    }
    // A resize reconfigures the surface: the next frames fill the new size.
    x(
        &display,
        "xdotool",
        &["windowsize", "--sync", &window, "320", "240"],
    );
    std::thread::sleep(Duration::from_millis(1500));
    let resized = screenshot(&display, &window, &dir.join("resized.png"));
    assert_eq!(
        (resized.width, resized.height),
        (320, 240),
        "the window did not take the new size"
    );
    let centre = ((resized.height / 2 * resized.width + resized.width / 2) * 4) as usize;
    assert_ne!(
        &resized.rgba[centre..centre + 4],
        &resized.rgba[..4],
        "nothing drawn after the resize"
    );
    x(&display, "xdotool", &["key", "Escape"]);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = app.0.try_wait().expect("wait for the example") {
            break status;
        }
        assert!(
            Instant::now() < deadline,
            "the example did not quit within 20 s of Escape"
        );
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    if let Some(mut pipe) = app.0.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
    }
    assert!(
        status.success(),
        "the example exited with {status}: {stderr}"
    );
    assert!(
        !stderr.contains("panicked"),
        "the example panicked: {stderr}"
    );
}

/// The cube example in a `size` window on a fresh Xvfb display, focused: the display's server,
/// the example (both killed when dropped), the display and the window id. `None` (after
/// [`missing_tool`]) when a tool is missing.
pub fn launch_cube(size: &str) -> Option<(Reaper, Reaper, String, String)> {
    if let Some(tool) = TOOLS.iter().find(|tool| !have(tool)) {
        missing_tool(tool, INSTALL);
        return None;
    }
    let (xvfb, display) = start_xvfb();
    let runtime_dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("xdg-runtime");
    std::fs::create_dir_all(&runtime_dir).expect("runtime dir");
    let app = Command::new(example_binary())
        .args(["--size", size])
        .env("DISPLAY", &display)
        .env_remove("WAYLAND_DISPLAY")
        .env("XDG_RUNTIME_DIR", &runtime_dir)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the cube example starts");
    let app = Reaper(app);
    let window = x(
        &display,
        "xdotool",
        &["search", "--sync", "--name", "relief"],
    );
    let window = window.lines().next().expect("a window id").to_owned();
    x(&display, "xdotool", &["windowfocus", "--sync", &window]);
    Some((xvfb, app, display, window))
}
