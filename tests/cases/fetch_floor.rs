//! The texel-fetch calibration pass measures a rate on this adapter, and the compute shade pass
//! is held against the floor it gives: fetches counted from the `Steps` render of the
//! same view through the method table's fetches per step.

use relief::app::headless::render_methods;
use relief::floor::{self, COMPUTE_GBUFFER_FETCHES, TILES_FETCHES};
use relief::lab::calibrate::{CalibrationClock, CalibrationSettings, calibrate, floor_ms};
use relief::material::ShadingMethod;
use relief::render::compute_path::SHADE_PASS;
use relief::render::method::{ShadingPath, spec};

use super::support::{empty_app, gpu};

/// Small enough for CI: a 256² texture, one 64² grid, no search for a longer run.
const QUICK: CalibrationSettings = CalibrationSettings {
    texture_size: 256,
    fetches_per_invocation: 16,
    start_side: 64,
    min_run_ms: 0.0,
    max_side: 64,
    runs: 3,
};

#[test]
fn the_calibration_pass_measures_a_finite_positive_texel_rate() {
    let Some(gpu) = gpu() else { return };
    let result = calibrate(&gpu, QUICK).expect("the calibration runs");
    assert_eq!(result.grid_side, 64);
    assert_eq!(result.fetches, 64 * 64 * 16);
    assert_eq!(result.runs_ms.len(), 3);
    assert!(
        result.gpu_ms.is_finite() && result.gpu_ms > 0.0,
        "{:?}",
        result.runs_ms
    );
    assert!(
        result.texel_rate.is_finite() && result.texel_rate > 0.0,
        "{result:?}"
    );
    let expected = result.fetches as f64 / (result.gpu_ms / 1e3);
    assert!((result.texel_rate - expected).abs() <= 1e-9 * expected);
    assert!(result.wall_ms.is_finite() && result.wall_ms > 0.0);
    match result.clock {
        CalibrationClock::Timestamps => assert!(gpu.timestamps && result.timestamp_ms.is_some()),
        CalibrationClock::WallClock => assert!(!gpu.timestamps),
        CalibrationClock::WallClockTimestampsDisagreed => {
            let stamped = result.timestamp_ms.expect("timestamps were taken");
            assert!(stamped < 0.5 * result.wall_ms, "{result:?}");
            assert_eq!(result.gpu_ms, result.wall_ms);
        }
    }
}

#[test]
fn the_compute_shade_pass_is_held_to_the_floor_of_its_counted_fetches() {
    let Some(mut app) = empty_app() else { return };
    app.renderer.set_shading_path(ShadingPath::Compute);
    let load = |app: &mut relief::app::App| -> anyhow::Result<()> {
        app.load_demo_cube(&super::support::repo_assets())?;
        Ok(())
    };
    load(&mut app).expect("bundled assets load");
    let methods = [ShadingMethod::Occlusion];
    let size = (128, 128);
    let out = std::env::temp_dir().join(format!("relief-floor-{}", std::process::id()));
    let shots = render_methods(&mut app, &methods, size, 1, &out, "cube").expect("renders");
    let steps = floor::step_counts(&app, &load, &methods, size).expect("steps render");
    let counts: Vec<u32> = steps[0].iter().flatten().copied().collect();
    assert!(counts.len() > 1000, "the cube covers the frame's middle");
    let params = app.settings.parallax;
    let bound = params.max_layers.max(params.min_layers) + 1;
    assert!(
        counts.iter().all(|&n| (1..=bound).contains(&n)),
        "occlusion takes 1..={bound} layers"
    );
    let calibration = calibrate(&app.gpu, QUICK).expect("the calibration runs");
    // A synthetic time: the floor's arithmetic does not depend on how long the pass took.
    let shade_ms = shots[0].median_ms(SHADE_PASS).unwrap_or(1.0);
    let floors = floor::method_floors(
        &app,
        &calibration,
        size,
        &[(methods[0], Some(shade_ms))],
        &steps,
    );
    let [f] = floors.as_slice() else {
        panic!("one method, one floor: {floors:?}")
    };
    let mean = counts.iter().map(|&n| f64::from(n)).sum::<f64>() / counts.len() as f64;
    assert_eq!(f.covered_pixels, counts.len());
    assert!((f.mean_steps - mean).abs() < 1e-9);
    // cs_tiles' depth and draw field, cs_shade's G-buffer, the albedo and normal map, one height
    // per layer.
    let per_covered = f64::from(TILES_FETCHES + COMPUTE_GBUFFER_FETCHES) + 2.0 + mean;
    assert!(
        (f.fetches_per_covered_pixel - per_covered).abs() < 1e-9,
        "{f:?}"
    );
    let pixels = 128 * 128;
    let total = counts.len() as f64 * per_covered + (pixels - counts.len()) as f64;
    assert!(
        (f.fetches_per_pixel - total / pixels as f64).abs() < 1e-9,
        "{f:?}"
    );
    let expected = floor_ms(pixels as u64, f.fetches_per_pixel, calibration.texel_rate);
    assert!((f.floor_ms - expected).abs() <= 1e-9 * expected, "{f:?}");
    assert!(
        (f.ratio - shade_ms / expected).abs() <= 1e-9 * f.ratio,
        "{f:?}"
    );
    // Where loops run to their bound (lavapipe), that floor counts every layer.
    if !app.renderer.early_exit() {
        let bounded = f.at_loop_bound.expect("lavapipe reports the bound floor");
        let per_pixel = f64::from(TILES_FETCHES + COMPUTE_GBUFFER_FETCHES)
            + spec(ShadingMethod::Occlusion).fetches_at_loop_bound(&params, app.settings.effects);
        let total = counts.len() as f64 * per_pixel + (pixels - counts.len()) as f64;
        assert!((bounded.fetches_per_pixel - total / pixels as f64).abs() < 1e-9);
        assert!(bounded.floor_ms > f.floor_ms);
    }
    let _ = std::fs::remove_dir_all(&out);
}

/// The raster floor times a frame-covering triangle for each kind of output the raster passes
/// write; each pass covers every pixel, so each median is a positive, finite time, named in
/// `FloorPass::ALL`'s order. A pass whose pipeline or attachments were wrong would fail here
/// (wgpu validation) rather than time nothing.
#[test]
fn the_raster_floor_times_each_kind_of_output_over_the_frame() {
    use relief::lab::raster_floor::{FloorPass, raster_floor};
    let Some(gpu) = gpu() else { return };
    let floor = raster_floor(&gpu, (96, 64), 3).expect("the raster floor runs");
    let Some(floor) = floor else {
        assert!(!gpu.timestamps, "an adapter with timestamps measures it");
        return;
    };
    assert_eq!(floor.size, (96, 64));
    assert_eq!(floor.runs, 3);
    let ids: Vec<&str> = floor.median_ms.iter().map(|(id, _)| id.as_str()).collect();
    assert_eq!(ids, ["depth_only", "id32", "id64", "color8"]);
    for pass in FloorPass::ALL {
        let ms = floor.ms(pass).expect("each kind is measured");
        assert!(ms.is_finite() && ms > 0.0, "{}: {ms} ms", pass.id());
    }
}
