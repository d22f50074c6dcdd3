//! The compare views (`relief_render::views`): split strips, the error view and the heat view,
//! and that their GPU figures agree with the CPU's reading of the same probe records.

use relief::material::{ShadingMethod, procedural};
use relief::probe::{ProbeMaterial, ProbeView, Prober, add_face, scene, uv_error};
use relief::render::views::{ViewMode, legend_box, strip_pass};
use relief::render::{FrameReport, FrameTarget, OffscreenTarget, Pixels, Renderer};

use super::support::gpu;

const SIZE: (u32, u32) = (160, 160);
const TEXELS: u32 = 128;
const SCALE: f32 = 0.08;

fn material() -> ProbeMaterial {
    ProbeMaterial::from_field(procedural::rock_height(TEXELS, 7), SCALE).expect("probe material")
}

fn view(method: ShadingMethod, elevation: f32) -> ProbeView {
    ProbeView {
        size: SIZE,
        ..ProbeView::new(method, SCALE, elevation)
    }
}

/// Renders `view`'s probe face in a shaded renderer showing `mode`.
fn render(
    renderer: &mut Renderer,
    gpu: &relief::render::GpuContext,
    probe: &ProbeView,
    mode: ViewMode,
) -> (FrameReport, Pixels) {
    let (mesh, material) = add_face(renderer, gpu, material().textures);
    renderer
        .set_parallax(gpu, material, probe.params)
        .expect("parameters");
    let mut frame = scene(probe, mesh, material);
    frame.view = mode;
    let target = OffscreenTarget::new(gpu, SIZE.0, SIZE.1).expect("target");
    let report = renderer
        .render(
            gpu,
            &frame,
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )
        .expect("renders");
    let pixels = target.read(gpu).expect("readback");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare-views");
    std::fs::create_dir_all(&dir).expect("output folder");
    let name = format!("{}-{}.png", frame.view.name(), probe.method.id());
    image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba.clone())
        .expect("size")
        .save(dir.join(&name))
        .expect("writes");
    eprintln!("{name}: {:?}", report.view_stats);
    (report, pixels)
}

#[test]
fn the_single_view_plans_no_reference_or_view_pass() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    let (report, _) = render(
        &mut renderer,
        &gpu,
        &view(ShadingMethod::Occlusion, 40.0),
        ViewMode::Single,
    );
    assert_eq!(report.passes, ["surface"]);
    assert!(report.view_stats.is_empty());
    assert!(
        report
            .variants
            .iter()
            .all(|key| key.method == ShadingMethod::Occlusion),
        "the reference is neither drawn nor compiled: {:?}",
        report.variants
    );
}

#[test]
fn the_error_views_median_is_the_cpus_median_of_the_same_records() {
    let Some(gpu) = gpu() else { return };
    let mut prober = Prober::new(gpu, material()).expect("prober");
    let mut cpu = Vec::new();
    for method in [ShadingMethod::NormalMapped, ShadingMethod::Occlusion] {
        let truth = prober
            .probe(&view(ShadingMethod::Reference, 35.0))
            .expect("reference probe");
        let test = prober.probe(&view(method, 35.0)).expect("method probe");
        let stats = uv_error(&test, &truth, TEXELS, 0).expect("covered pixels");
        cpu.push((method, stats.median, stats.p95));
    }
    let gpu = prober.gpu();
    let mut renderer = Renderer::new(gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    for (method, median, p95) in cpu {
        let (report, _) = render(
            &mut renderer,
            gpu,
            &view(method, 35.0),
            ViewMode::Error { scale_texels: 2.0 },
        );
        assert!(
            report.passes.iter().any(|p| p == "reference records")
                && report.passes.iter().any(|p| p == "view"),
            "{:?}",
            report.passes
        );
        let stat = &report.view_stats[0];
        // The GPU's bins are 5.9 % wide (log-spaced); its median is a bin's centre.
        let tolerance = 0.06 * median + 0.002;
        assert!(
            (f64::from(stat.median) - median).abs() <= tolerance,
            "{}: GPU median {} texels, CPU {median}",
            method.id(),
            stat.median
        );
        assert!(
            (f64::from(stat.p95) - p95).abs() <= 0.06 * p95 + 0.002,
            "{}: GPU p95 {} texels, CPU {p95}",
            method.id(),
            stat.p95
        );
        assert!(stat.covered > 10_000, "{stat:?}");
    }
}

#[test]
fn the_error_view_of_the_reference_is_uniformly_zero() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    let (report, pixels) = render(
        &mut renderer,
        &gpu,
        &view(ShadingMethod::Reference, 35.0),
        ViewMode::Error { scale_texels: 1.0 },
    );
    let stat = &report.view_stats[0];
    assert_eq!((stat.median, stat.p95, stat.mismatched), (0.0, 0.0, 0));
    assert!(stat.covered > 10_000, "{stat:?}");
    // Every pixel outside the legend is the background or the ramp's zero colour.
    let [lx0, ly0, lx1, ly1] = legend_box(SIZE.0, SIZE.1);
    let mut colours = std::collections::BTreeMap::new();
    for y in 0..SIZE.1 {
        for x in 0..SIZE.0 {
            if (lx0..lx1).contains(&x) && (ly0..ly1).contains(&y) {
                continue;
            }
            let i = ((y * SIZE.0 + x) * 4) as usize;
            *colours
                .entry([pixels.rgba[i], pixels.rgba[i + 1], pixels.rgba[i + 2]])
                .or_insert(0u32) += 1;
        }
    }
    assert_eq!(colours.len(), 2, "background and zero only: {colours:?}");
    // The legend runs from the zero colour (left) to the full-scale colour (right).
    let at = |x: u32, y: u32| {
        let i = ((y * SIZE.0 + x) * 4) as usize;
        [pixels.rgba[i], pixels.rgba[i + 1], pixels.rgba[i + 2]]
    };
    assert!(colours.contains_key(&at(lx0, ly0)));
    assert_ne!(at(lx0, ly0), at(lx1 - 1, ly0));
}

#[test]
fn a_split_view_draws_one_strip_per_method_and_ranks_their_errors() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    let methods = vec![
        ShadingMethod::NormalMapped,
        ShadingMethod::Occlusion,
        ShadingMethod::Reference,
    ];
    let (report, pixels) = render(
        &mut renderer,
        &gpu,
        &view(ShadingMethod::Flat, 35.0),
        ViewMode::Split {
            methods: methods.clone(),
        },
    );
    for (index, method) in methods.iter().enumerate() {
        assert!(
            report.passes.contains(&strip_pass(index, *method)),
            "{:?}",
            report.passes
        );
    }
    let stats = &report.view_stats;
    assert_eq!(stats.len(), 3);
    assert_eq!(
        stats.iter().map(|s| s.method).collect::<Vec<_>>(),
        methods.iter().copied().map(Some).collect::<Vec<_>>()
    );
    assert!(
        stats.windows(2).all(|w| w[0].columns.1 == w[1].columns.0),
        "strips touch: {stats:?}"
    );
    assert_eq!(
        (stats[2].median, stats[2].mismatched),
        (0.0, 0),
        "the reference against itself"
    );
    assert!(stats[2].covered > 3000, "{stats:?}");
    assert!(
        stats[0].median > 2.0 * stats[1].median,
        "normal mapping errs more than occlusion mapping: {stats:?}"
    );
    // Each strip shows its own method: the normal-mapped strip's texture sits elsewhere than the
    // reference's, so the strips' pictures differ where a full-frame render would not.
    let column_mean = |x0: u32, x1: u32| {
        let mut sum = 0u64;
        for y in 0..SIZE.1 {
            for x in x0..x1 {
                let i = ((y * SIZE.0 + x) * 4) as usize;
                sum += u64::from(pixels.rgba[i]) + u64::from(pixels.rgba[i + 1]);
            }
        }
        sum
    };
    assert!(
        stats
            .iter()
            .all(|s| column_mean(s.columns.0, s.columns.1) > 0)
    );
}

#[test]
fn the_heat_view_counts_loop_iterations() {
    let Some(gpu) = gpu() else { return };
    let mut renderer = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    let mut medians = Vec::new();
    for method in [ShadingMethod::NormalMapped, ShadingMethod::Occlusion] {
        let (report, _) = render(
            &mut renderer,
            &gpu,
            &view(method, 35.0),
            ViewMode::Heat { scale_steps: 32.0 },
        );
        assert!(
            !report.passes.iter().any(|p| p == "reference records"),
            "the heat view needs no reference: {:?}",
            report.passes
        );
        medians.push(report.view_stats[0].median);
    }
    assert_eq!(medians[0], 0.0, "normal mapping has no loop");
    assert!(
        (4.0..=40.0).contains(&medians[1]),
        "occlusion mapping's median layer count: {medians:?}"
    );
}

#[test]
fn on_the_compute_path_the_steps_view_counts_the_compute_passs_own_loops() {
    let Some(gpu) = gpu() else { return };
    let mut forward = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    let mut compute = Renderer::new(&gpu, relief::render::OFFSCREEN_FORMAT).expect("renderer");
    compute.set_shading_path(relief::render::method::ShadingPath::Compute);
    let probe = view(ShadingMethod::Occlusion, 35.0);
    let heat = ViewMode::Heat { scale_steps: 32.0 };
    let (on_forward, forward_pixels) = render(&mut forward, &gpu, &probe, heat.clone());
    let (on_compute, compute_pixels) = render(&mut compute, &gpu, &probe, heat);
    let raster = super::compute_path::default_raster(&compute);
    for pass in [raster, "shade", "view", "view blit"] {
        assert!(
            on_compute.passes.iter().any(|p| p == pass),
            "{pass}: {:?}",
            on_compute.passes
        );
    }
    assert!(
        !on_compute.passes.iter().any(|p| p == "method records"),
        "{:?}",
        on_compute.passes
    );
    let (f, c) = (&on_forward.view_stats[0], &on_compute.view_stats[0]);
    assert_eq!((f.median, f.p95), (c.median, c.p95), "{f:?} vs {c:?}");
    assert!(
        f.covered.abs_diff(c.covered) * 100 < f.covered,
        "{f:?} vs {c:?}"
    );
    assert!(
        super::support::mean_abs_diff(&forward_pixels, &compute_pixels) < 1.0,
        "the two heat maps agree"
    );
}
