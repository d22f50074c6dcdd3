//! `relief probe` and what it shows about the methods: no parallax straight down, exact hits on
//! a constant height, steep ⊂ occlusion ⊂ relief in accuracy against the reference, the
//! reference's own convergence, agreement with an independent CPU ray cast, and finite,
//! bounded results at grazing and back-facing views.

use std::path::{Path, PathBuf};

use relief::lab::probe::{
    ProbeImage, ProbeMaterial, ProbeView, Prober, raycast_error, raycast_errors, uv_error,
};
use relief::material::{HeightConvention, HeightField, ShadingMethod};
use relief::render::method::{VertexStage, spec};
use relief::render::uniforms::MIN_VIEW_COS;

use super::support::gpu;

const SCALE: f32 = 0.04;

fn rock() -> Option<Prober> {
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let material = ProbeMaterial::load(
        &assets.join("rock_height.png"),
        Some(&assets.join("rock_normal.png")),
        SCALE,
        HeightConvention::Height,
    )
    .expect("the bundled rock loads");
    Some(Prober::new(gpu()?, material).expect("prober"))
}

fn constant(height: f32) -> Option<Prober> {
    let field = HeightField::from_fn(64, 64, |_, _| height);
    Some(
        Prober::new(
            gpu()?,
            ProbeMaterial::from_field(field, SCALE).expect("material"),
        )
        .expect("prober"),
    )
}

fn view(method: ShadingMethod, elevation: f32) -> ProbeView {
    let mut view = ProbeView::new(method, SCALE, elevation);
    view.azimuth = 20.0;
    view
}

/// Every method that marches the height field, in order of refinement (steep, occlusion and
/// relief first: a test compares them in that order).
fn marching() -> impl Iterator<Item = ShadingMethod> {
    [
        ShadingMethod::Steep,
        ShadingMethod::Occlusion,
        ShadingMethod::Relief,
        ShadingMethod::Cone,
        ShadingMethod::ConeRelief,
        ShadingMethod::Exact,
    ]
    .into_iter()
}

/// Pixels both probes cover, with both texels.
fn pairs<'a>(
    a: &'a ProbeImage,
    b: &'a ProbeImage,
) -> impl Iterator<Item = ([f32; 4], [f32; 4])> + 'a {
    a.texels
        .iter()
        .zip(&b.texels)
        .filter(|(x, y)| x[3] > 0.0 && y[3] > 0.0)
        .map(|(x, y)| (*x, *y))
}

#[test]
fn straight_down_no_method_moves_the_uv() {
    let Some(mut prober) = rock() else { return };
    // A long lens makes every pixel's view ray frontal (within 0.05°).
    let frontal = |method| {
        let mut v = ProbeView::new(method, SCALE, 90.0);
        v.fov = 0.1;
        v
    };
    let entry = prober.probe(&frontal(ShadingMethod::Flat)).expect("probe");
    for &method in ShadingMethod::ALL {
        let probe = prober.probe(&frontal(method)).expect("probe");
        let worst = pairs(&probe, &entry)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0f32, f32::max);
        let covered = pairs(&probe, &entry).count();
        assert!(
            covered > 100 * 100,
            "{method}: only {covered} pixels covered"
        );
        assert!(
            worst < 1e-4,
            "{method}: the UV moved by {worst} straight down"
        );
    }
}

#[test]
fn on_a_constant_height_every_marching_method_hits_the_plane_exactly() {
    for height in [0.0, 0.6, 1.0] {
        let Some(mut prober) = constant(height) else {
            return;
        };
        let entry = prober
            .probe(&view(ShadingMethod::Flat, 35.0))
            .expect("probe");
        let eye = glam::Vec3::from(entry.setup.camera_position);
        let z = SCALE * height - SCALE;
        for method in marching().chain([ShadingMethod::Reference]) {
            let probe = prober.probe(&view(method, 35.0)).expect("probe");
            let mut worst = 0.0f32;
            let mut worst_layers = 0.0f32;
            for (hit, start) in pairs(&probe, &entry) {
                // Analytic: from the face point, along the view ray, to the plane z = s·h + b.
                let point = glam::Vec3::new(start[0] - 0.5, 0.0, start[1] - 0.5);
                let to_eye = (eye - point).normalize();
                let lateral = glam::Vec2::new(to_eye.x, to_eye.z) / to_eye.y;
                let expected = glam::Vec2::new(start[0], start[1]) + z * lateral;
                let texels = (glam::Vec2::new(hit[0], hit[1]) - expected).length() * 64.0;
                // Steep stops on a layer: its error is at most one layer's depth (the layer
                // count follows mix(max, min, v.z) as in the shader), in z and along the ray.
                let layers = (32.0 + (8.0 - 32.0) * to_eye.y).round();
                let layer = SCALE / layers;
                match method {
                    ShadingMethod::Steep => {
                        assert!(
                            (hit[2] - z).abs() <= layer + 1e-5,
                            "steep: z {} vs {z}",
                            hit[2]
                        );
                        worst_layers =
                            worst_layers.max(texels / (layer * lateral.length() * 64.0 + 1e-6));
                    }
                    ShadingMethod::Reference => {}
                    _ => {
                        assert!(
                            (hit[2] - z).abs() < 1e-4,
                            "{method}: z {} instead of {z}",
                            hit[2]
                        );
                        worst = worst.max(texels);
                    }
                }
            }
            match method {
                ShadingMethod::Steep => {
                    println!("constant h = {height}: steep worst error {worst_layers:.3} layers");
                    assert!(worst_layers <= 1.01, "steep is off by more than a layer");
                }
                // The reference's pixels sit on the displaced plane, so its entry UV differs;
                // its agreement with the ray cast is checked below.
                ShadingMethod::Reference => {}
                _ => {
                    println!("constant h = {height}: {method} worst UV error {worst:.4} texels");
                    assert!(
                        worst < 0.05,
                        "{method} on h = {height}: {worst} texels off the plane"
                    );
                }
            }
        }
    }
}

fn error_vs_reference(
    prober: &mut Prober,
    method: ShadingMethod,
    elevation: f32,
    reference: &ProbeImage,
) -> f64 {
    let probe = prober.probe(&view(method, elevation)).expect("probe");
    uv_error(&probe, reference, 1024, 2)
        .expect("overlap")
        .median
}

#[test]
fn steep_then_occlusion_then_relief_get_closer_to_the_reference() {
    let Some(mut prober) = rock() else { return };
    let reference = prober
        .probe(&view(ShadingMethod::Reference, 45.0))
        .expect("reference");
    let errors: Vec<(ShadingMethod, f64)> = marching()
        .map(|method| {
            (
                method,
                error_vs_reference(&mut prober, method, 45.0, &reference),
            )
        })
        .collect();
    for (method, error) in &errors {
        println!("rock map, 45°, 32 layers: {method} median UV error {error:.3} texels");
    }
    assert!(
        errors[0].1 > errors[1].1 && errors[1].1 > errors[2].1,
        "accuracy must improve steep → occlusion → relief: {errors:?}"
    );
    let offset = error_vs_reference(&mut prober, ShadingMethod::ParallaxOffset, 45.0, &reference);
    println!("rock map, 45°: parallax_offset median UV error {offset:.3} texels");
    assert!(
        offset > errors[2].1,
        "offset limiting beats relief mapping?"
    );
}

#[test]
fn the_reference_converges_and_agrees_with_an_independent_ray_cast() {
    let Some(mut prober) = rock() else { return };
    let mut coarse_view = view(ShadingMethod::Reference, 45.0);
    let coarse = prober.probe(&coarse_view).expect("N");
    coarse_view.params.grid_density = 2.0;
    let fine = prober.probe(&coarse_view).expect("2N");
    assert_eq!(fine.setup.grid_steps, 2 * coarse.setup.grid_steps);
    let convergence = uv_error(&coarse, &fine, 1024, 2).expect("overlap");
    println!(
        "reference convergence, {} vs {} steps: median {:.4}, p95 {:.4} texels",
        coarse.setup.grid_steps, fine.setup.grid_steps, convergence.median, convergence.p95
    );
    assert!(convergence.median < 0.1, "{convergence:?}");

    // The ray cast intersects the bilinear surface, the reference draws it as triangles
    // between grid vertices: on the rock at 45° they agree to a hundredth of a texel at the
    // median (docs/methods.md, "The reference against the ray cast").
    let agreement = raycast_error(&coarse, &prober.heights, 2).expect("hits");
    println!(
        "reference vs CPU ray cast: median {:.4}, p95 {:.4}, max {:.3} texels",
        agreement.median, agreement.p95, agreement.max
    );
    assert!(
        agreement.median < REFERENCE_MEDIAN && agreement.p95 < REFERENCE_P95,
        "the reference disagrees with the ray cast: {agreement:?}"
    );
    let doubled = raycast_error(&fine, &prober.heights, 2).expect("hits");
    println!(
        "at twice the density: median {:.4}, p95 {:.4} texels",
        doubled.median, doubled.p95
    );
    assert!(
        doubled.median <= agreement.median && doubled.p95 < agreement.p95,
        "a denser grid must come closer to the surface: {doubled:?} against {agreement:?}"
    );
}

/// The reference's agreement with the ray cast on the bundled rock at 45°, one grid vertex per
/// texel, 128²: measured 0.0078 median and 0.044 p95 on lavapipe; the bounds leave room for
/// another driver's rasteriser, not for another surface.
const REFERENCE_MEDIAN: f64 = 0.02;
const REFERENCE_P95: f64 = 0.08;

#[test]
fn grazing_and_back_facing_views_stay_finite_and_bounded() {
    let Some(mut prober) = rock() else { return };
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("probe-grazing");
    std::fs::create_dir_all(&out).expect("folder");
    for elevation in [1.0, 0.1, -30.0, -89.0] {
        let entry = prober
            .probe(&view(ShadingMethod::Flat, elevation))
            .expect("probe");
        for &method in ShadingMethod::ALL {
            let probe = prober.probe(&view(method, elevation)).expect("probe");
            let path = out.join(format!("{}_{elevation}.exr", method.id()));
            relief::cli::probe::write_exr(&probe, &path).expect("exr");
            let read = image::open(&path).expect("reads back").to_rgba32f();
            assert!(
                read.pixels().all(|p| p.0.iter().all(|v| v.is_finite())),
                "{method} at {elevation}°: NaN or Inf in {}",
                path.display()
            );
            if spec(method).vertex == VertexStage::DisplacedGrid {
                continue;
            }
            let bound = SCALE / MIN_VIEW_COS + 1e-4;
            for (hit, start) in pairs(&probe, &entry) {
                let moved = glam::Vec2::new(hit[0] - start[0], hit[1] - start[1]).length();
                assert!(
                    moved <= bound,
                    "{method} at {elevation}°: moved {moved} > {bound}"
                );
            }
        }
    }
}

#[test]
fn the_probe_command_writes_exr_and_json_and_refuses_bad_numbers() {
    if gpu().is_none() {
        return;
    }
    let out = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("probe-cli");
    let _ = std::fs::remove_dir_all(&out);
    let height = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/rock_height.png");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
            .arg("probe")
            .arg("--height")
            .arg(&height)
            .args([
                "--method",
                "occlusion",
                "--scale",
                "0.04",
                "--size",
                "64x48",
            ])
            .args(extra)
            .output()
            .expect("relief runs")
    };
    let exr = out.join("occ.exr");
    let output = run(&[
        "--elevation",
        "45",
        "--out",
        exr.to_str().expect("utf-8"),
        "--shaded",
        out.join("occ.png").to_str().expect("utf-8"),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let image = image::open(&exr).expect("an EXR").to_rgba32f();
    assert_eq!(image.dimensions(), (64, 48));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("occ.json")).expect("json"))
            .expect("valid json");
    assert_eq!(json["method"], "occlusion");
    assert_eq!(
        json["bias"].as_f64().map(|b| (b * 1e4).round()),
        Some(-400.0)
    );
    assert_eq!(json["view_proj"].as_array().map(Vec::len), Some(16));
    assert_eq!(json["height_map"]["bit_depth"], 16);
    assert!(image::open(out.join("occ.png")).is_ok(), "the lit image");

    let bad = run(&["--elevation", "NaN", "--out", exr.to_str().expect("utf-8")]);
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("--elevation"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    let bad = run(&[
        "--elevation",
        "45",
        "--steps",
        "100000",
        "--out",
        exr.to_str().expect("utf-8"),
    ]);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--steps must be from 1 to 256"));
    let unknown = std::process::Command::new(env!("CARGO_BIN_EXE_relief"))
        .args([
            "probe",
            "--height",
            "x.png",
            "--method",
            "bumpy",
            "--scale",
            "0.1",
            "--elevation",
            "4",
            "--out",
            "x.exr",
        ])
        .output()
        .expect("relief runs");
    let stderr = String::from_utf8_lossy(&unknown.stderr);
    assert!(
        stderr.contains("'bumpy'") && stderr.contains("steep") && stderr.contains("reference"),
        "the error lists the table's methods: {stderr}"
    );
}

/// The reference's displaced faces must not crack apart at the cube's split edges: the seam
/// strips close them. Every pixel well inside the flat cube's silhouette is covered by the
/// reference too (coverage from the probe output, so shading cannot hide a hole).
#[test]
fn the_reference_cube_is_watertight_at_its_edges() {
    use relief::material::Effects;
    // b = 0 lifts every face outwards (z ∈ [0, s]): at a convex edge the two faces part, where
    // an inward displacement would make them overlap instead.
    let mut params = relief::material::ParallaxParams::with_scale_bias(0.06, 0.0);
    params.grid_density = 0.25;
    let Some(mut cube) = super::support::CubeProbe::new(params, 160) else {
        return;
    };
    let size = cube.size;
    let mut coverage =
        |method| super::support::CubeProbe::coverage(&cube.render(method, Effects::NONE));
    let flat = coverage(ShadingMethod::Flat);
    let reference = coverage(ShadingMethod::Reference);
    // Pixels whose whole 9×9 neighbourhood is on the flat cube: deeper than the relief reaches.
    let inside = |x: i32, y: i32| {
        (-4..=4).all(|dy| {
            (-4..=4).all(|dx| {
                let (px, py) = (x + dx, y + dy);
                px >= 0
                    && py >= 0
                    && px < size as i32
                    && py < size as i32
                    && flat[(py * size as i32 + px) as usize]
            })
        })
    };
    let mut holes = Vec::new();
    let mut checked = 0;
    for y in 0..size as i32 {
        for x in 0..size as i32 {
            if inside(x, y) {
                checked += 1;
                if !reference[(y * size as i32 + x) as usize] {
                    holes.push((x, y));
                }
            }
        }
    }
    assert!(
        checked > 4000,
        "the cube covers too little of the frame ({checked})"
    );
    assert!(
        holes.is_empty(),
        "{} holes in the reference cube, e.g. {:?}",
        holes.len(),
        &holes[..holes.len().min(8)]
    );
}

/// `relief probe` and `relief bench` take the compute path through either raster pass
/// (`--attributes`): the probe records agree with the forward path's, and each record names the
/// raster pass that ran (what the GPU timings in `docs/gpu-timings.md` are labelled by).
#[test]
fn the_probe_runs_the_compute_path_through_either_raster_pass() {
    use relief::render::compute_path::Attributes;
    use relief::render::method::ShadingPath;
    let Some(mut prober) = rock() else { return };
    let mut at = |method, path, attributes| {
        let mut v = view(method, 35.0);
        v.path = path;
        v.attributes = attributes;
        prober.probe(&v).expect("probe")
    };
    for method in [ShadingMethod::NormalMapped, ShadingMethod::Relief] {
        let forward = at(method, ShadingPath::Forward, Attributes::Visibility);
        assert_eq!(
            forward.setup.attributes, None,
            "the forward path has no raster attributes"
        );
        for attributes in Attributes::ALL {
            let compute = at(method, ShadingPath::Compute, attributes);
            assert_eq!(compute.setup.path, "compute");
            assert_eq!(
                compute.setup.attributes.as_deref(),
                Some(attributes.id()),
                "{method} {attributes}: lavapipe has primitive_index, so the pass asked for runs"
            );
            if !compute.setup.gpu_passes.is_empty() {
                let passes: Vec<&str> = compute
                    .setup
                    .gpu_passes
                    .iter()
                    .map(|(p, _)| p.as_str())
                    .collect();
                assert_eq!(passes[0], attributes.raster_pass(), "{passes:?}");
            }
            let error = uv_error(&compute, &forward, 256, 1).expect("same size");
            println!(
                "{method} {attributes}: UV error against forward median {:.4}, max {:.4} texels over {} pixels",
                error.median, error.max, error.count
            );
            assert!(
                error.count > 5_000,
                "{method} {attributes}: {} pixels compared",
                error.count
            );
            assert!(
                error.median < 0.01 && error.p95 < 0.05,
                "{method} {attributes}: the paths' UVs differ (median {}, p95 {} texels)",
                error.median,
                error.p95
            );
        }
    }
}

/// Each marching method's fingerprint on the procedural rock of [`small_rock`] (128², 32 layers,
/// 6 halvings, azimuth 20°) at 45° and 25°: the first quartile and the median of its UV error
/// against the f64 ray cast of the bilinear surface (texels), and its mean loop iterations, as
/// measured on lavapipe. A method's band is ±[`BAND`] of each error (at least [`BAND_FLOOR`])
/// and ±[`STEP_BAND`] of its steps: every method falls outside its neighbours' bands, so a
/// method swapped for another, or relief mapping with half its halvings, fails. At 25° the map is
/// slightly minified: the marches fetch its finer whole level (`height_lod`), the ray cast's.
const PINNED: [(ShadingMethod, [Fingerprint; 2]); 5] = [
    (
        ShadingMethod::Steep,
        [
            (45.0, 0.04119, 0.07944, 6.927),
            (25.0, 0.05937, 0.1191, 8.853),
        ],
    ),
    (
        ShadingMethod::Occlusion,
        [
            (45.0, 0.00002314, 0.0001108, 6.927),
            (25.0, 0.0001104, 0.0004707, 8.853),
        ],
    ),
    (
        ShadingMethod::Relief,
        [
            (45.0, 0.0003258, 0.0006567, 12.93),
            (25.0, 0.0004647, 0.0009224, 14.85),
        ],
    ),
    (
        ShadingMethod::Cone,
        [
            (45.0, 0.00002429, 0.0001127, 5.526),
            (25.0, 0.0001112, 0.0005155, 7.442),
        ],
    ),
    (
        ShadingMethod::ConeRelief,
        [
            (45.0, 0.0003266, 0.0006438, 11.53),
            (25.0, 0.0004503, 0.0009100, 13.44),
        ],
    ),
];
/// (elevation, first quartile, median, mean steps).
type Fingerprint = (f32, f64, f64, f64);
/// How far a measured error may lie from its pinned value, relative…
const BAND: f64 = 0.2;
/// …and at least this much, in texels (ten times the f32 spacing of a UV in texels of a 64²
/// map is 4e-5).
const BAND_FLOOR: f64 = 1e-4;
/// How far the mean loop iterations may lie from the pinned value, relative.
const STEP_BAND: f64 = 0.03;

fn matches(got: Fingerprint, pinned: Fingerprint) -> bool {
    let near = |a: f64, b: f64| (a - b).abs() <= (b * BAND).max(BAND_FLOOR);
    near(got.1, pinned.1)
        && near(got.2, pinned.2)
        && (got.3 - pinned.3).abs() <= pinned.3 * STEP_BAND
}

/// `method`'s fingerprint at `elevation`.
fn fingerprint(
    prober: &mut Prober,
    method: ShadingMethod,
    elevation: f32,
    refine_steps: u32,
) -> Fingerprint {
    let mut v = view(method, elevation);
    v.params.refine_steps = refine_steps;
    let probe = prober.probe(&v).expect("probe");
    let mut errors = raycast_errors(&probe, &prober.heights, 2);
    assert!(errors.len() > 4000, "{method}: {} pixels", errors.len());
    errors.sort_by(f64::total_cmp);
    let at = |q: f64| errors[((errors.len() - 1) as f64 * q).round() as usize];
    let steps =
        relief::lab::probe::StepStats::of(&prober.steps(&v).expect("steps")).expect("covered");
    (elevation, at(0.25), at(0.5), steps.mean)
}

#[test]
fn each_marching_method_keeps_its_pinned_accuracy_and_no_neighbours() {
    let Some(mut prober) = small_rock() else {
        return;
    };
    let mut measured = Vec::new();
    for (method, views) in PINNED {
        for pinned in views {
            let got = fingerprint(&mut prober, method, pinned.0, 6);
            println!("{method}: measured {got:?}, pinned {pinned:?}");
            measured.push((method, got));
        }
    }
    let halved = fingerprint(&mut prober, ShadingMethod::Relief, 45.0, 3);
    println!("relief with 3 halvings: {halved:?}");
    for (i, (method, got)) in measured.iter().enumerate() {
        let pinned = PINNED[i / 2].1[i % 2];
        assert!(
            matches(*got, pinned),
            "{method}: {got:?} against pinned {pinned:?}"
        );
        // Every other method's fingerprint at this view falls outside this method's band.
        for (other, theirs) in &measured {
            if other != method && theirs.0 == got.0 {
                assert!(
                    !matches(*theirs, pinned),
                    "{other} passes for {method}: {theirs:?} against {pinned:?}"
                );
            }
        }
    }
    assert!(
        !matches(halved, PINNED[2].1[0]),
        "relief with half its halvings passes for relief: {halved:?}"
    );
}

/// A procedural rock of 64² texels: on the 128² probe a texel covers about two pixels, so every
/// fetch reads mip 0 and the methods' own refinement, not minification, sets their error.
fn small_rock() -> Option<Prober> {
    let field = relief::material::procedural::rock_height(64, 1);
    Some(
        Prober::new(
            gpu()?,
            ProbeMaterial::from_field(field, SCALE).expect("material"),
        )
        .expect("prober"),
    )
}

/// The exact tracer against the f64 ray cast of the same bilinear surface on two synthetic maps
/// (thin pillars: walls a texel wide that a layer can step over; a smooth sine field), from
/// straight down to 5° above the face: it must agree to well under a texel where the others
/// are a layer off, and cross the rock in O(log n) steps.
#[test]
fn the_exact_tracer_meets_the_ray_cast_from_straight_down_to_five_degrees() {
    let Some(context) = gpu() else { return };
    let maps = [
        ("pillars", relief::material::procedural::pillars(64, 8, 3)),
        ("sine", relief::material::procedural::sine_field(64, 3)),
    ];
    let mut context = Some(context);
    for (name, field) in maps {
        let material = ProbeMaterial::from_field(field, SCALE).expect("material");
        let gpu = match context.take() {
            Some(gpu) => gpu,
            None => gpu().expect("a second adapter"),
        };
        let mut prober = Prober::new(gpu, material).expect("prober");
        for elevation in [90.0, 45.0, 25.0, 10.0, 5.0] {
            let probe = prober
                .probe(&view(ShadingMethod::Exact, elevation))
                .expect("probe");
            let error = raycast_error(&probe, &prober.heights, 2).expect("pixels hit");
            println!("exact on {name} at {elevation}°: {error:?}");
            let (median, p95) = if elevation >= 10.0 {
                (0.01, 0.05)
            } else {
                (0.05, f64::INFINITY)
            };
            assert!(
                error.median <= median && error.p95 <= p95,
                "exact on {name} at {elevation}°: median {} (≤ {median}), p95 {} (≤ {p95})",
                error.median,
                error.p95
            );
        }
    }
    let Some(mut rock) = small_rock() else { return };
    let steps = relief::lab::probe::StepStats::of(
        &rock
            .steps(&view(ShadingMethod::Exact, 45.0))
            .expect("steps"),
    )
    .expect("covered");
    // 2·log₂(64) + 4: a descent and a climb per level, and a few leaves.
    assert!(
        steps.mean <= 16.0,
        "mean steps {} on the 64² rock at 45°",
        steps.mean
    );
}
