//! The window under Xvfb keeps rendering through what window managers and users do to it: a
//! storm of resizes (down to 1×1 and back), minimise and restore, and a quit afterwards that is
//! still clean.

use std::path::Path;
use std::time::{Duration, Instant};

use super::window::{launch_cube, screenshot, x};

/// Whether the frame reaches the window's right and bottom edges: the clear colour of the
/// top-left corner is there too (a stale, smaller swapchain leaves undefined pixels instead).
fn fills(shot: &relief::render::Pixels) -> bool {
    let at = |x: u32, y: u32| {
        let i = ((y * shot.width + x) * 4) as usize;
        [shot.rgba[i], shot.rgba[i + 1], shot.rgba[i + 2]]
    };
    let background = at(1, 1);
    let close = |p: [u8; 3]| p.iter().zip(background).all(|(a, b)| a.abs_diff(b) <= 2);
    close(at(shot.width - 2, shot.height / 2)) && close(at(shot.width / 2, shot.height - 2))
}

#[test]
fn resize_storms_and_minimise_restore_keep_the_window_rendering() {
    let Some((_xvfb, mut app, display, window)) = launch_cube("320x240") else {
        return;
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("window-storms");
    std::fs::create_dir_all(&dir).expect("output dir");
    std::thread::sleep(Duration::from_secs(2));
    // Without the overlay the frame's centre is the cube itself.
    x(&display, "xdotool", &["key", "F1"]);

    // Forty resizes without waiting for frames, through degenerate sizes, as a drag does.
    let sizes = [
        (320, 240),
        (1, 1),
        (640, 10),
        (10, 480),
        (2, 300),
        (500, 400),
        (33, 17),
        (256, 256),
    ];
    for round in 0..5 {
        for (w, h) in sizes {
            let (w, h) = (w + round, h + round);
            x(
                &display,
                "xdotool",
                &["windowsize", &window, &w.to_string(), &h.to_string()],
            );
        }
    }
    // Minimised (unmapped: a zero-sized surface to the app), then restored.
    x(&display, "xdotool", &["windowminimize", "--sync", &window]);
    std::thread::sleep(Duration::from_secs(1));
    x(&display, "xdotool", &["windowmap", "--sync", &window]);
    x(
        &display,
        "xdotool",
        &["windowsize", "--sync", &window, "300", "200"],
    );
    // The picture comes back at the last size: the centre shows the cube, not the clear colour.
    let deadline = Instant::now() + Duration::from_secs(30);
    let shot = loop {
        let shot = screenshot(&display, &window, &dir.join("after.png"));
        let centre = ((shot.height / 2 * shot.width + shot.width / 2) * 4) as usize;
        let drawn = (shot.width, shot.height) == (300, 200)
            && shot.rgba[centre..centre + 3] != shot.rgba[4..7]
            && fills(&shot);
        if drawn || Instant::now() > deadline {
            break shot;
        }
        std::thread::sleep(Duration::from_millis(500));
    };
    assert_eq!((shot.width, shot.height), (300, 200));
    let centre = ((shot.height / 2 * shot.width + shot.width / 2) * 4) as usize;
    assert_ne!(
        &shot.rgba[centre..centre + 3],
        &shot.rgba[4..7],
        "nothing drawn after the storm (see {})",
        dir.join("after.png").display()
    );
    assert!(
        fills(&shot),
        "the frame does not fill the restored window: its right edge is not the background (see {})",
        dir.join("after.png").display()
    );
    assert!(
        app.0.try_wait().expect("the example's state").is_none(),
        "the example exited during the storm"
    );
    x(&display, "xdotool", &["key", "Escape"]);
    let deadline = Instant::now() + Duration::from_secs(20);
    let status = loop {
        if let Some(status) = app.0.try_wait().expect("wait for the example") {
            break status;
        }
        assert!(Instant::now() < deadline, "no quit within 20 s of Escape");
        std::thread::sleep(Duration::from_millis(100));
    };
    let mut stderr = String::new();
    if let Some(mut pipe) = app.0.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut pipe, &mut stderr);
    }
    assert!(status.success(), "exit {status}: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert!(
        !stderr.to_lowercase().contains("validation error"),
        "wgpu validation errors during the storm: {stderr}"
    );
}
