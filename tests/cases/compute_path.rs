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
