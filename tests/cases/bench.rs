//! `relief bench --quick`: the sweep runs end to end on the CI's software GPU, and what it writes
//! is consistent: finite numbers, zero error of the truth against itself, near-zero error of the
//! parallax methods seen straight down, errors that do not grow with steps, a report sentence for
//! every threshold, a CSV row per case and non-empty plots with titles.

use std::process::Command;

use super::support::{finish_within, gpu, scratch};

const MARCHING: [&str; 3] = ["occlusion", "relief", "cone"];

fn number(case: &serde_json::Value, key: &str) -> f64 {
    let value = case[key].as_f64();
    assert!(
        value.is_some_and(f64::is_finite),
        "{} {} at {}°: {key} is {:?}, not a finite number",
        case["method"],
        case["steps"],
        case["elevation"],
        case[key]
    );
    value.unwrap_or(f64::NAN)
}

fn median_at(cases: &[serde_json::Value], method: &str, steps: u64, elevation: f64) -> f64 {
    let case = cases
        .iter()
        .find(|c| {
            c["method"] == method
                && c["steps"].as_u64() == Some(steps)
                && c["elevation"].as_f64() == Some(elevation)
        })
        .unwrap_or_else(|| panic!("no case for {method} at {steps} steps, {elevation}°"));
    number(case, "uv_err_median")
}

#[test]
fn a_quick_bench_writes_consistent_results_a_report_and_plots() {
    if gpu().is_none() {
        return;
    }
    let out = scratch("bench-quick");
    let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
    command.args([
        "bench",
        "--quick",
        "--methods",
        "flat,normal_mapped,occlusion,relief,cone",
        "--out",
    ]);
    command.arg(&out);
    let started = std::time::Instant::now();
    let (status, stderr) = finish_within(command, 120, "relief bench --quick");
    eprintln!(
        "relief bench --quick took {:.1} s",
        started.elapsed().as_secs_f64()
    );
    assert!(status.success(), "{stderr}");

    let text = std::fs::read_to_string(out.join("results.json")).expect("results.json");
    let results: serde_json::Value = serde_json::from_str(&text).expect("results.json parses");
    let cases = results["cases"].as_array().expect("cases").clone();
    // 2 elevations × (reference + flat + normal_mapped + 3 marching methods × 2 step settings).
    assert_eq!(cases.len(), 2 * (3 + 3 * 2), "{text}");
    assert_eq!(
        stderr
            .lines()
            .filter(|l| l.starts_with('[') && l.contains(&format!("/{}] ", cases.len())))
            .count(),
        cases.len(),
        "one progress line per case: {stderr}"
    );
    for key in ["adapter", "backend", "date", "path"] {
        assert!(
            results["machine"][key]
                .as_str()
                .is_some_and(|s| !s.is_empty()),
            "machine.{key}"
        );
    }
    assert_eq!(results["machine"]["width"], 128);
    let date = results["machine"]["date"].as_str().unwrap_or_default();
    assert!(
        date.len() == 10 && date.as_bytes()[4] == b'-' && date.starts_with("20"),
        "{date}"
    );
    assert_eq!(
        results["reference_convergence"].as_array().map(Vec::len),
        Some(2)
    );

    for case in &cases {
        for key in [
            "gpu_ms_median",
            "gpu_ms_p5",
            "gpu_ms_p95",
            "uv_err_median",
            "uv_err_p95",
            "uv_err_max",
            "flip_mean",
            "flip_p95",
            "psnr",
        ] {
            number(case, key);
        }
        assert!(number(case, "gpu_ms_p5") <= number(case, "gpu_ms_p95"));
        // Forward, a frame is one timed pass.
        let passes = case["gpu_pass_ms_median"].as_array().expect("passes");
        assert_eq!(passes.len(), 1, "{passes:?}");
        assert_eq!(passes[0][0], "surface");
        if case["method"] == "reference" {
            for key in ["uv_err_median", "uv_err_max", "flip_mean", "flip_p95"] {
                assert_eq!(
                    number(case, key),
                    0.0,
                    "the reference against itself: {key}"
                );
            }
        }
    }

    // Straight down the marching methods find the reference's surface. Flat and normal mapping
    // are exempt: under the perspective camera off-centre rays still slant, so without parallax
    // they read a UV texels away from where the displaced surface is hit; they must be worse.
    for method in MARCHING {
        for steps in [8, 32] {
            let error = median_at(&cases, method, steps, 90.0);
            assert!(
                error < 0.05,
                "{method} at {steps} steps, 90°: {error} texels"
            );
        }
    }
    for case in cases
        .iter()
        .filter(|c| c["elevation"].as_f64() == Some(90.0))
    {
        if case["method"] == "flat" || case["method"] == "normal_mapped" {
            assert!(
                number(case, "uv_err_median") > median_at(&cases, "occlusion", 32, 90.0),
                "{} beats parallax occlusion straight down",
                case["method"]
            );
        }
    }
    for method in MARCHING {
        for elevation in [90.0, 45.0] {
            let (coarse, fine) = (
                median_at(&cases, method, 8, elevation),
                median_at(&cases, method, 32, elevation),
            );
            assert!(
                fine <= coarse + 0.02,
                "{method} at {elevation}°: median error grows from {coarse} (8 steps) to {fine} (32 steps)"
            );
        }
    }

    let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
    for threshold in ["1", "0.5", "0.25"] {
        let lines: Vec<&str> = report
            .lines()
            .filter(|l| l.starts_with(&format!("- Under {threshold} texel: ")))
            .collect();
        assert_eq!(
            lines.len(),
            2,
            "one line per view for {threshold}: {report}"
        );
        for line in lines {
            assert!(
                line.contains("none reaches it")
                    || (line.contains("the cheapest setting is `")
                        && line.contains("normal mapping")),
                "{line}"
            );
        }
    }
    // Seen straight down every marching method is under 0.25 texel: the report must name one.
    let straight_down = report
        .split("### ")
        .find(|s| s.contains("at 90°"))
        .expect("a 90° section");
    assert!(
        !straight_down.contains("none reaches it"),
        "{straight_down}"
    );

    let csv = std::fs::read_to_string(out.join("results.csv")).expect("results.csv");
    let mut lines = csv.lines();
    let header = lines.next().expect("a header");
    assert!(
        header.starts_with("method,steps,elevation,azimuth,height_map,gpu_ms_median"),
        "{header}"
    );
    let columns = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), cases.len());
    for row in rows {
        assert_eq!(row.split(',').count(), columns, "{row}");
    }

    let mut titles = Vec::new();
    for elevation in [90, 45] {
        let path = out.join(format!("pareto-rock_height-{elevation}.png"));
        let plot = image::open(&path).expect("the plot decodes").to_rgb8();
        let first = *plot.get_pixel(0, 0);
        assert!(
            plot.pixels().filter(|p| **p != first).count() > 1000,
            "{} is blank",
            path.display()
        );
        // The title band above the chart holds only text: without a font it is background.
        // Glyphs ink thousands of its pixels in many anti-aliased grey levels.
        let band: Vec<[u8; 3]> = plot
            .rows()
            .take(60)
            .flat_map(|row| row.map(|p| p.0))
            .collect();
        let inked = band.iter().filter(|p| **p != first.0).count();
        let mut levels = band.clone();
        levels.sort_unstable();
        levels.dedup();
        assert!(
            inked > 2000 && levels.len() > 20,
            "{}: no title text ({inked} pixels inked in {} colours)",
            path.display(),
            levels.len()
        );
        titles.push(band);
    }
    assert_ne!(
        titles[0], titles[1],
        "the titles of the 90° and 45° plots do not differ: they do not name the elevation"
    );
    // FLIP error maps at 45°: normal mapping's differs from the reference's image far more than
    // occlusion mapping's (brighter is a more visible difference).
    let brightness = |method: &str| {
        let path = out.join(format!("flip-rock_height-{method}-45.png"));
        let map = image::open(&path).expect("the FLIP map decodes").to_rgb8();
        map.pixels()
            .map(|p| u64::from(p[0]) + u64::from(p[1]) + u64::from(p[2]))
            .sum::<u64>()
    };
    let (normal, occlusion) = (brightness("normal_mapped"), brightness("occlusion"));
    assert!(
        normal > 2 * occlusion,
        "FLIP maps: normal mapping {normal} against occlusion {occlusion}"
    );
}

#[test]
fn bench_rejects_bad_input_with_a_clear_error() {
    let out = scratch("bench-bad-input");
    let out = out.to_str().expect("utf-8 path");
    for (args, expected) in [
        (vec!["--methods", "occlusion,bogus"], "bogus"),
        (vec!["--steps", "8,x"], "--steps"),
        (
            vec!["--heights", "no/such/height.png"],
            "no/such/height.png",
        ),
        (vec!["--frames", "0"], "--frames"),
        (vec!["--scale", "NaN"], "--scale"),
        (vec!["--elevations", "45,120"], "--elevations"),
    ] {
        let output = Command::new(env!("CARGO_BIN_EXE_relief"))
            .arg("bench")
            .args(&args)
            .args(["--out", out])
            .output()
            .expect("relief runs");
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{args:?} was accepted");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
}

/// `relief bench --path compute --attributes visibility` times the compute path through the
/// visibility buffer and labels its results so: the machine record and the report name the raster
/// pass that ran, and the errors match the G-buffer's sweep (the same picture, another pass).
#[test]
fn a_compute_bench_names_the_raster_pass_it_timed() {
    if gpu().is_none() {
        return;
    }
    let sweep = |attributes: &str| {
        let out = scratch(&format!("bench-compute-{attributes}"));
        let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
        command.args([
            "bench",
            "--methods",
            "occlusion",
            "--steps",
            "16",
            "--elevations",
            "40",
            "--size",
            "96x96",
            "--frames",
            "2",
            "--warmup",
            "0",
            "--path",
            "compute",
            "--attributes",
            attributes,
            "--out",
        ]);
        command.arg(&out);
        let (status, stderr) = finish_within(command, 60, "relief bench --path compute");
        assert!(status.success(), "{stderr}");
        let text = std::fs::read_to_string(out.join("results.json")).expect("results.json");
        let results: serde_json::Value = serde_json::from_str(&text).expect("results.json parses");
        let report = std::fs::read_to_string(out.join("report.md")).expect("report.md");
        (results, report)
    };
    let (gbuffer, _) = sweep("gbuffer");
    let (visibility, report) = sweep("visibility");
    assert_eq!(visibility["machine"]["path"], "compute");
    assert_eq!(gbuffer["machine"]["attributes"], "gbuffer");
    assert_eq!(visibility["machine"]["attributes"], "visibility");
    assert!(
        report.contains("compute (visibility) shading path"),
        "{report}"
    );
    let occlusion = |results: &serde_json::Value| {
        let cases = results["cases"].as_array().expect("cases").clone();
        cases
            .into_iter()
            .find(|c| c["method"] == "occlusion")
            .expect("an occlusion case")
    };
    let (g, v) = (occlusion(&gbuffer), occlusion(&visibility));
    // Each pass timed on its own, in the frame's order, the raster pass named as it ran; the
    // shading pass writes the probe's float records itself, so nothing is copied.
    for (case, raster) in [(&g, "gbuffer"), (&v, "visibility")] {
        let passes = case["gpu_pass_ms_median"].as_array().expect("passes");
        let names: Vec<&str> = passes.iter().filter_map(|p| p[0].as_str()).collect();
        assert_eq!(names, [raster, "shade"], "{passes:?}");
        assert!(
            passes
                .iter()
                .all(|p| p[1].as_f64().is_some_and(|ms| ms.is_finite() && ms >= 0.0)),
            "{passes:?}"
        );
    }
    for key in ["uv_err_median", "flip_mean"] {
        let (a, b) = (number(&g, key), number(&v, key));
        assert!(
            (a - b).abs() <= 0.05 * a.max(b) + 0.01,
            "{key}: G-buffer {a} against visibility buffer {b}"
        );
    }
}
