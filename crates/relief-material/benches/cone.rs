//! Baking relaxed cone maps: the pyramid baker on the 256² procedural rock, and the O(texels²)
//! brute force on 64² for scale (docs/benchmarks.md, "Cone-map baking").
#![allow(missing_docs)]

use std::hint::black_box;
use std::time::Duration;

use criterion::Criterion;
use relief_material::cone::{bake, bake_brute_force};
use relief_material::procedural::rock_height;

fn main() {
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(5))
        .configure_from_args();
    let mut group = c.benchmark_group("cone");
    let rock256 = rock_height(256, 7);
    group.bench_function("bake rock 256", |b| {
        b.iter(|| bake(black_box(&rock256), true))
    });
    let rock64 = rock_height(64, 7);
    group.bench_function("bake rock 64", |b| {
        b.iter(|| bake(black_box(&rock64), true))
    });
    group.finish();
    // About a second per bake: a longer window keeps 10 samples.
    let mut group = c.benchmark_group("cone");
    group.measurement_time(Duration::from_secs(15));
    group.bench_function("brute force rock 64", |b| {
        b.iter(|| bake_brute_force(black_box(&rock64), true))
    });
    group.finish();
    c.final_summary();
}
