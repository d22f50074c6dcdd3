//! The compute shading path draws the same pictures as the forward path: every method's rock cube
//! through the G-buffer and compute pass matches the forward path's golden image, and the two
//! paths agree to a FLIP mean of 0.01.

use relief::app::headless::render_to_pixels;
use relief::material::ShadingMethod;
use relief::render::OffscreenTarget;
use relief::render::method::ShadingPath;

use super::support::{assert_matches_reference, demo_app, flip_error};

#[test]
fn every_method_draws_the_same_cube_on_both_paths() {
    let Some(mut app) = demo_app() else { return };
    let target = OffscreenTarget::new(&app.gpu, 192, 192).expect("offscreen target");
    for &method in ShadingMethod::ALL {
        app.set_method(method);
        app.update(0.0);
        app.renderer.set_shading_path(ShadingPath::Forward);
        let (forward, _) = render_to_pixels(&mut app, &target).expect("forward frame");
        app.renderer.set_shading_path(ShadingPath::Compute);
        let (compute, report) = render_to_pixels(&mut app, &target).expect("compute frame");
        let (mean, p99) = flip_error(&forward, &compute);
        println!("{method}: forward vs compute FLIP mean {mean:.5}, p99 {p99:.4}");
        assert!(
            mean <= 0.01,
            "{method}: the paths differ (FLIP mean {mean:.4})"
        );
        // The golden image of the forward path holds for the compute path too.
        assert_matches_reference(&format!("cube_{}", method.id()), &compute, 0.02, 0.3);
        let _ = report;
    }
    app.renderer.set_shading_path(ShadingPath::Forward);
}

fn relief(args: &[&str]) -> (bool, String, String) {
    let output = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(args)
        .output()
        .expect("relief runs");
    (
        output.status.success(),
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// `relief plan` says which path runs and why, and lists only what that path builds.
#[test]
fn the_plan_shows_the_path_its_passes_and_their_memory() {
    if super::support::gpu().is_none() {
        return;
    }
    let (ok, compute, stderr) = relief(&[
        "plan",
        "--method",
        "occlusion",
        "--path",
        "compute",
        "--size",
        "64x64",
    ]);
    assert!(ok, "{stderr}");
    assert!(
        compute.contains("path: compute: asked for with --path"),
        "{compute}"
    );
    assert!(
        compute.contains("passes: gbuffer → shade → blit"),
        "{compute}"
    );
    assert!(compute.contains("gbuffer a: 0.06 MB"), "{compute}");
    assert!(!compute.contains("shadow map"), "{compute}");
    let (ok, forward, stderr) = relief(&[
        "plan", "--method", "flat", "--path", "forward", "--size", "64x64",
    ]);
    assert!(ok, "{stderr}");
    assert!(forward.contains("passes: surface\n"), "{forward}");
    // Flat shading samples only the albedo: nothing else is uploaded.
    assert!(
        forward.contains("Albedo") && !forward.contains("Height"),
        "{forward}"
    );
    let (ok, auto, stderr) = relief(&["plan", "--path", "auto", "--size", "64x64"]);
    assert!(ok, "{stderr}");
    assert!(
        auto.contains("the occlusion probe took") || auto.contains("no timestamp queries"),
        "auto must say what it measured: {auto}"
    );
    let (ok, _, stderr) = relief(&["plan", "--path", "sideways"]);
    assert!(!ok && stderr.contains("sideways"), "{stderr}");
}
