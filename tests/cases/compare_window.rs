//! The compare views in the real window under Xvfb: `V` cuts the frame into one labelled strip
//! per method, and the error view of the reference against itself is uniformly zero.

use std::path::Path;
use std::time::{Duration, Instant};

use relief::material::ShadingMethod;
use relief::render::Pixels;
use relief::render::views::legend_box;

use super::window::{launch_cube, screenshot, x};

const WIDTH: u32 = 640;
const HEIGHT: u32 = 400;
/// A split frame of nine strips takes lavapipe several seconds (the reference's 6 M triangles
/// twice: its strip and its records); the test waits for the picture rather than guessing.
const PATIENCE: Duration = Duration::from_secs(90);

fn rgb(pixels: &Pixels, x: u32, y: u32) -> [u8; 3] {
    let i = ((y * pixels.width + x) * 4) as usize;
    [pixels.rgba[i], pixels.rgba[i + 1], pixels.rgba[i + 2]]
}

/// Runs of columns that are white from top to bottom (the overlay's strip borders).
fn white_borders(pixels: &Pixels) -> usize {
    let white_column = |x: u32| {
        let white = (0..pixels.height)
            .filter(|&y| rgb(pixels, x, y).iter().all(|&c| c >= 200))
            .count();
        white as f64 >= 0.9 * f64::from(pixels.height)
    };
    let mut runs = 0;
    let mut inside = false;
    for x in 0..pixels.width {
        let white = white_column(x);
        if white && !inside {
            runs += 1;
        }
        inside = white;
    }
    runs
}

/// The colours of the frame right of the overlay's panel and above the legend and its labels.
fn scene_colours(pixels: &Pixels) -> std::collections::BTreeMap<[u8; 3], usize> {
    let [_, legend_top, _, _] = legend_box(pixels.width, pixels.height);
    let mut colours = std::collections::BTreeMap::new();
    for y in 0..legend_top.saturating_sub(24) {
        for x in pixels.width * 3 / 5..pixels.width {
            *colours.entry(rgb(pixels, x, y)).or_insert(0) += 1;
        }
    }
    colours
}

/// Takes screenshots until `done` accepts one or [`PATIENCE`] runs out.
fn wait_for(
    display: &str,
    window: &str,
    path: &Path,
    done: impl Fn(&Pixels) -> bool,
) -> (bool, Pixels) {
    let start = Instant::now();
    loop {
        let shot = screenshot(display, window, path);
        eprintln!(
            "{}: {} borders at {:.0?}",
            path.display(),
            white_borders(&shot),
            start.elapsed()
        );
        if done(&shot) || start.elapsed() > PATIENCE {
            return (done(&shot), shot);
        }
        std::thread::sleep(Duration::from_secs(2));
    }
}

#[test]
fn v_cycles_to_labelled_strips_and_an_error_view_that_is_zero_for_the_reference() {
    let Some((_xvfb, _app, display, window)) = launch_cube(&format!("{WIDTH}x{HEIGHT}")) else {
        return;
    };
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare-window");
    std::fs::create_dir_all(&dir).expect("output dir");
    std::thread::sleep(Duration::from_secs(2));

    // The single view has no borders; one press of V shows one strip per method of the table,
    // so as many borders as methods less one.
    x(&display, "xdotool", &["key", "space"]);
    let single = screenshot(&display, &window, &dir.join("single.png"));
    assert_eq!(white_borders(&single), 0, "see {}", dir.display());
    x(&display, "xdotool", &["key", "v"]);
    let strips = ShadingMethod::ALL.len();
    let (found, split) = wait_for(&display, &window, &dir.join("split.png"), |shot| {
        white_borders(shot) == strips - 1
    });
    assert!(
        found,
        "expected {} strip borders, found {} (see {})",
        strips - 1,
        white_borders(&split),
        dir.join("split.png").display()
    );

    // The reference (key 7), then V again: its error against itself is zero everywhere, so the
    // frame right of the panel holds two colours, the background and the ramp's zero.
    x(&display, "xdotool", &["key", "7", "v"]);
    let uniform = |shot: &Pixels| {
        let colours = scene_colours(shot);
        let total: usize = colours.values().sum();
        let mut counts: Vec<usize> = colours.values().copied().collect();
        counts.sort_unstable_by(|a, b| b.cmp(a));
        colours.len() == 2 && counts[1] * 50 > total && white_borders(shot) == 0
    };
    let (found, error) = wait_for(&display, &window, &dir.join("error.png"), uniform);
    let colours = scene_colours(&error);
    assert!(
        found,
        "the reference's error view is not uniform: {} colours, the most common {:?} (see {})",
        colours.len(),
        {
            let mut most: Vec<_> = colours.iter().collect();
            most.sort_by(|a, b| b.1.cmp(a.1));
            most.into_iter().take(5).collect::<Vec<_>>()
        },
        dir.join("error.png").display()
    );
}
