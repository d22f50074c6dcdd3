//! Load and tangent benchmarks on a generated ~1 M triangle OBJ (gently displaced grid with
//! positions, UVs and normals). Also prints the largest angle between Fast and MikkTSpace
//! tangents and the peak memory of one load (VmHWM, reset through /proc/self/clear_refs).
#![allow(missing_docs, clippy::unwrap_used)]

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;
use std::time::{Duration, Instant};

use criterion::{BatchSize, Criterion};
use glam::Vec3;
use relief_mesh::{LoadOptions, TangentMethod, generate_tangents, load_obj};

/// Quads per side: 2 * 708^2 = 1,002,528 triangles.
const N: usize = 708;

fn height(x: f32, z: f32) -> f32 {
    0.05 * (x * 3.0).sin() * (z * 2.0).cos()
}

fn write_obj(path: &Path) {
    let mut s = String::with_capacity(100 << 20);
    let row = N + 1;
    for j in 0..row {
        for i in 0..row {
            let (x, z) = (
                i as f32 / N as f32 * 2.0 - 1.0,
                j as f32 / N as f32 * 2.0 - 1.0,
            );
            writeln!(s, "v {x:.6} {:.6} {z:.6}", height(x, z)).unwrap();
        }
    }
    for j in 0..row {
        for i in 0..row {
            writeln!(
                s,
                "vt {:.6} {:.6}",
                i as f32 / N as f32,
                1.0 - j as f32 / N as f32
            )
            .unwrap();
        }
    }
    for j in 0..row {
        for i in 0..row {
            let (x, z) = (
                i as f32 / N as f32 * 2.0 - 1.0,
                j as f32 / N as f32 * 2.0 - 1.0,
            );
            let dx = 0.15 * (x * 3.0).cos() * (z * 2.0).cos();
            let dz = -0.1 * (x * 3.0).sin() * (z * 2.0).sin();
            let n = Vec3::new(-dx, 1.0, -dz).normalize();
            writeln!(s, "vn {:.6} {:.6} {:.6}", n.x, n.y, n.z).unwrap();
        }
    }
    for j in 0..N {
        for i in 0..N {
            let a = j * row + i + 1;
            let (b, c, d) = (a + row, a + row + 1, a + 1);
            writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}").unwrap();
            writeln!(s, "f {a}/{a}/{a} {c}/{c}/{c} {d}/{d}/{d}").unwrap();
        }
    }
    std::fs::File::create(path)
        .unwrap()
        .write_all(s.as_bytes())
        .unwrap();
}

fn vm_kib(key: &str) -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = s.lines().find(|l| l.starts_with(key))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn extras(path: &Path) -> String {
    let mut out = String::new();
    // Peak memory of one load (no tangents, then MikkTSpace).
    for (label, t) in [
        ("no tangents", None),
        ("MikkTSpace", Some(TangentMethod::MikkTSpace)),
    ] {
        let _ = std::fs::write("/proc/self/clear_refs", "5");
        let before = vm_kib("VmRSS:").unwrap_or(0);
        let t0 = Instant::now();
        let scene = load_obj(path, &LoadOptions { tangents: t }).unwrap();
        let dt = t0.elapsed();
        let peak = vm_kib("VmHWM:").unwrap_or(0);
        let m = &scene.meshes[0];
        let kept = (m.vertices.len() * 48 + m.indices.len() * 4) as u64 / 1024;
        writeln!(
            out,
            "load ({label}): {:.2} s, {} vertices, {} triangles; peak RSS during load {} MiB above the {} MiB before (result itself {} MiB)",
            dt.as_secs_f64(),
            m.vertices.len(),
            m.triangle_count(),
            peak.saturating_sub(before) / 1024,
            before / 1024,
            kept / 1024
        )
        .unwrap();
    }
    let file_mib = std::fs::metadata(path).map(|m| m.len() >> 20).unwrap_or(0);
    writeln!(out, "OBJ file size: {file_mib} MiB").unwrap();
    // Largest angle between the two methods' tangents.
    let base = load_obj(path, &LoadOptions { tangents: None })
        .unwrap()
        .meshes
        .remove(0);
    let mut mikk = base.clone();
    let mut fast = base.clone();
    let t0 = Instant::now();
    let sm = generate_tangents(&mut mikk, TangentMethod::MikkTSpace);
    let tm = t0.elapsed();
    let t0 = Instant::now();
    let sf = generate_tangents(&mut fast, TangentMethod::Fast);
    let tf = t0.elapsed();
    let (mut max_deg, mut sum_deg, mut count) = (0.0f64, 0.0f64, 0usize);
    if mikk.vertices.len() == fast.vertices.len() {
        for (a, b) in mikk.vertices.iter().zip(&fast.vertices) {
            let ta = Vec3::from_slice(&a.tangent[..3]);
            let tb = Vec3::from_slice(&b.tangent[..3]);
            let deg = f64::from(ta.dot(tb).clamp(-1.0, 1.0).acos().to_degrees());
            max_deg = max_deg.max(deg);
            sum_deg += deg;
            count += 1;
        }
    }
    writeln!(
        out,
        "tangents (single run): MikkTSpace {:.3} s, Fast {:.3} s ({:.1}x); Fast vs MikkTSpace angle: max {:.4} deg, mean {:.5} deg over {} vertices; fix-ups mikk {} fast {}, split {}",
        tm.as_secs_f64(),
        tf.as_secs_f64(),
        tm.as_secs_f64() / tf.as_secs_f64(),
        max_deg,
        sum_deg / count.max(1) as f64,
        count,
        sm.fixed(),
        sf.fixed(),
        sm.split_vertices
    )
    .unwrap();
    out
}

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("grid_1m.obj");
    write_obj(&path);
    let summary = extras(&path);
    println!("{summary}");

    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(8))
        .configure_from_args();
    {
        let mut g = c.benchmark_group("load_1m");
        g.sampling_mode(criterion::SamplingMode::Flat);
        g.bench_function("tobj_parse_alone", |b| {
            let o = tobj::LoadOptions {
                triangulate: false,
                single_index: false,
                ..Default::default()
            };
            b.iter(|| tobj::load_obj(&path, &o).unwrap())
        });
        g.bench_function("relief_load_no_tangents", |b| {
            b.iter(|| load_obj(&path, &LoadOptions { tangents: None }).unwrap())
        });
        g.finish();
    }
    {
        let base = load_obj(&path, &LoadOptions { tangents: None })
            .unwrap()
            .meshes
            .remove(0);
        let mut g = c.benchmark_group("tangents_1m");
        g.sampling_mode(criterion::SamplingMode::Flat);
        for (name, m) in [
            ("fast", TangentMethod::Fast),
            ("mikktspace", TangentMethod::MikkTSpace),
        ] {
            g.bench_function(name, |b| {
                b.iter_batched(
                    || base.clone(),
                    |mut mesh| {
                        generate_tangents(&mut mesh, m);
                        mesh
                    },
                    BatchSize::LargeInput,
                )
            });
        }
        g.finish();
    }
    c.final_summary();
    if let Ok(p) = std::env::var("RELIEF_BENCH_SUMMARY") {
        let _ = std::fs::write(p, summary);
    }
}
