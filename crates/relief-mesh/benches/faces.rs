//! Loading one big face: a concave comb of 10, 10³, 10⁵ and 10⁶ corners. Ear clipping is
//! quadratic or worse on such input; relief ear-clips faces up to 1024 distinct corners and fans
//! larger ones, so the load time should grow about linearly with the face (docs/benchmarks.md).
#![allow(missing_docs, clippy::unwrap_used)]

use std::fmt::Write as _;
use std::path::Path;
use std::time::Duration;

use criterion::Criterion;
use relief_mesh::{LoadOptions, load_obj_from_str};

/// A comb: corners alternate between y = 0 and y = 1 along x, closed below: concave everywhere.
fn comb(corners: usize) -> String {
    let teeth = corners.saturating_sub(2).max(1);
    let mut s = String::with_capacity(corners * 24);
    for i in 0..teeth {
        let x = i as f64 / teeth as f64;
        let y = if i % 2 == 0 { 0.0 } else { 1.0 };
        writeln!(s, "v {x} {y} 0").unwrap();
    }
    s.push_str("v 1 -1 0\nv 0 -1 0\nf");
    for i in 1..=teeth + 2 {
        write!(s, " {i}").unwrap();
    }
    s.push('\n');
    s
}

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    let options = LoadOptions::default();
    let mut group = c.benchmark_group("one face");
    for corners in [10usize, 1_000, 100_000, 1_000_000] {
        let text = comb(corners);
        let scene = load_obj_from_str(&text, Path::new("comb.obj"), &options).unwrap();
        println!(
            "{corners} corners: {} triangles, {} capped, {} fallbacks",
            scene.report.triangle_count,
            scene.report.capped_polygons,
            scene.report.triangulation_fallbacks
        );
        group.bench_function(format!("{corners} corners"), |b| {
            b.iter(|| load_obj_from_str(&text, Path::new("comb.obj"), &options).unwrap());
        });
    }
    group.finish();
    c.final_summary();
}
