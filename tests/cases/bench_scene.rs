//! `relief bench-scene` at a small size: the scene-scale path (a generated scene file of many
//! cubes with mixed methods, batched draws, CPU stage timing) runs end to end and reports what it
//! drew. Times are reported, not asserted (speed lives in docs/benchmarks.md).

use std::process::Command;

use super::support::{finish_within, gpu, scratch};

#[test]
fn bench_scene_reports_the_objects_batched_draw_calls_and_finite_times() {
    if gpu().is_none() {
        return;
    }
    let out = scratch("bench-scene");
    let json = out.join("scene.json");
    let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
    command.args([
        "bench-scene",
        "--objects",
        "100,36",
        "--frames",
        "3",
        "--warmup",
        "1",
        "--size",
        "128x128",
        "--moving",
        "--json",
    ]);
    command.arg(&json);
    let (status, stderr) = finish_within(command, 120, "relief bench-scene");
    assert!(status.success(), "{stderr}");
    let text = std::fs::read_to_string(&json).expect("the JSON was written");
    let report: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    let results = report["results"].as_array().expect("a results array");
    assert_eq!(results.len(), 2, "{text}");
    // 100 cubes: 10 rows × 10 columns over six methods, one grid object per method, each grid
    // one instanced draw; 36 cubes: 6 × 6, again six.
    for (result, objects) in results.iter().zip([100, 36]) {
        assert_eq!(result["objects"], objects, "{result}");
        assert_eq!(result["draws"], objects, "{result}");
        assert_eq!(result["variants"], 6, "{result}");
        assert_eq!(result["draw_calls"], 6, "{result}");
        assert_eq!(result["dispatches"], 0, "the forward path: {result}");
        assert_eq!(result["frames"], 3, "{result}");
        for stage in [
            "extract_ms",
            "prepare_ms",
            "record_ms",
            "submit_ms",
            "total_ms",
        ] {
            for stat in ["median", "p90", "mean"] {
                let value = result[stage][stat].as_f64();
                assert!(
                    value.is_some_and(|v| v.is_finite() && v >= 0.0),
                    "{stage}.{stat} is {:?} in {result}",
                    result[stage][stat]
                );
            }
        }
    }
}

/// On the compute path each method's grid is one raster call and one shading dispatch, whatever
/// the number of cubes.
#[test]
fn bench_scene_on_the_compute_path_counts_one_dispatch_per_batch() {
    if gpu().is_none() {
        return;
    }
    let out = scratch("bench-scene-compute");
    let json = out.join("scene.json");
    let mut command = Command::new(env!("CARGO_BIN_EXE_relief"));
    command.args([
        "bench-scene",
        "--objects",
        "100",
        "--frames",
        "2",
        "--warmup",
        "1",
        "--size",
        "128x128",
        "--path",
        "compute",
        "--json",
    ]);
    command.arg(&json);
    let (status, stderr) = finish_within(command, 120, "relief bench-scene --path compute");
    assert!(status.success(), "{stderr}");
    let text = std::fs::read_to_string(&json).expect("the JSON was written");
    let report: serde_json::Value = serde_json::from_str(&text).expect("valid JSON");
    // The default raster pass (lavapipe has primitive_index).
    assert_eq!(report["path"], "compute path (visibility)", "{text}");
    let result = &report["results"][0];
    assert_eq!(result["draws"], 100, "{result}");
    assert_eq!(result["draw_calls"], 6, "{result}");
    assert_eq!(result["dispatches"], 6, "{result}");
}

#[test]
fn bench_scene_refuses_a_scene_over_the_instance_limit() {
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .args(["bench-scene", "--objects", "20000"])
        .output()
        .expect("relief runs");
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains("--objects 20000") && stderr.contains("10000"),
        "{stderr}"
    );
}
