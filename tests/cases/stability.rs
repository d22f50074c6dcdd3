//! The stability harness: the shading functions themselves, run on the GPU from a compute entry
//! point over the same WGSL the fragment shaders are built from, on inputs chosen to break them,
//! against an independent f64 reference (`relief::lab::stability`). Every named hard case and at
//! least 10,000 property-generated records, on every height map, with every method of the
//! method table and every effect its row supports.

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, TestRunner};
use relief::lab::stability::cases::{
    FrameDraw, Map, base_params, framed_record, maps, named_cases, random_records,
};
use relief::lab::stability::check::{NotCompared, Stats};
use relief::lab::stability::filter::{FilterModel, measure};
use relief::lab::stability::harness::HarnessRecord;
use relief::lab::stability::reference::ReferenceMaterial;
use relief::lab::stability::run::{MethodRow, run_all, run_records, run_records_per_method};

use super::support::gpu;

#[test]
fn every_hard_case_stays_finite_bounded_and_agrees_with_the_reference() {
    let Some(gpu) = gpu() else { return };
    let maps = maps();
    let cases = named_cases();
    let random = random_records(7, 64);
    let filter = measure(&gpu).expect("the filter probe runs");
    let findings = run_all(&gpu, &maps, &cases, &random, filter).expect("the harness runs");
    for row in &findings.cases {
        println!(
            "{:<11} {:<40} records {:>4}  non-finite {}  max steps {:>3}  compared {:>4}  max error {:.4} texels  offset/bound {:.3}",
            row.group,
            row.name,
            row.stats.records,
            row.stats.non_finite,
            row.stats.max_steps,
            row.stats.compared,
            row.stats.max_error_texels,
            row.stats.max_offset_ratio,
        );
    }
    println!(
        "{} named cases × {} maps × {} methods + {} random records each: {:?}",
        cases.len(),
        maps.len(),
        relief::material::ShadingMethod::ALL.len(),
        random.len(),
        findings.total
    );
    assert!(
        findings.failures.is_empty(),
        "{} failures, e.g.:\n{}",
        findings.failures.len(),
        findings
            .failures
            .iter()
            .take(12)
            .cloned()
            .collect::<Vec<_>>()
            .join("\n")
    );
    // The cases are meant to bite: grazing views and degenerate parameters reach the bounds.
    assert!(findings.total.max_steps > relief::render::uniforms::MAX_LAYERS);
    assert_compared(&findings.methods);
}

/// Every method compares most of its random records with the reference: a method whose records
/// all fell out of the comparison (a margin gone wrong, a reason that swallows everything)
/// fails here, not silently in a table.
fn assert_compared(methods: &[MethodRow]) {
    for row in methods {
        let share = row.random.compared_share();
        println!(
            "{}: {} of {} random records compared ({:.1} %), not compared {:?}",
            row.method,
            row.random.compared,
            row.random.records,
            share * 100.0,
            NotCompared::ALL
                .iter()
                .map(|&r| (r.id(), row.random.not_compared(r)))
                .filter(|(_, n)| *n > 0)
                .collect::<Vec<_>>()
        );
        assert!(row.random.records > 0, "{}: no random records", row.method);
        assert!(
            share >= MIN_COMPARED_SHARE,
            "{}: only {:.1} % of its random records were compared",
            row.method,
            share * 100.0
        );
    }
}

/// The least share of each method's random records compared with the reference (docs/stability.md
/// measures 97.9 % for the cone methods on lavapipe and the H100, 99.9 % for the others).
const MIN_COMPARED_SHARE: f64 = 0.9;

/// Any well-conditioned frame: any normal direction and turn, a lean up to 45°, lengths from
/// 10⁻³ to 10³, either handedness.
fn any_frame() -> impl Strategy<Value = FrameDraw> {
    (
        (0.0f64..std::f64::consts::PI, 0.0f64..std::f64::consts::TAU),
        (0.0f64..std::f64::consts::TAU, -45.0f64..45.0),
        (-3.0f64..3.0, -3.0f64..3.0, any::<bool>()),
    )
        .prop_map(
            |(
                (normal_polar, normal_azimuth),
                (turn, lean),
                (tangent_scale, normal_scale, right_handed),
            )| {
                FrameDraw {
                    normal_polar,
                    normal_azimuth,
                    turn,
                    lean: lean.to_radians(),
                    tangent_scale,
                    normal_scale,
                    right_handed,
                }
            },
        )
}

/// Any well-conditioned record: views 5°–90° at any azimuth, UVs in [−4, 4]², on any frame.
fn any_record() -> impl Strategy<Value = HarnessRecord> {
    (
        5.0f64..90.0,
        0.0f64..360.0,
        -4.0f32..4.0,
        -4.0f32..4.0,
        any_frame(),
    )
        .prop_map(|(e, a, u, v, frame)| {
            let (e, a) = (e.to_radians(), a.to_radians());
            framed_record(
                [u, v],
                [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()],
                frame,
            )
        })
}

fn run_batch(
    harness: &mut relief::lab::stability::harness::Harness<'_>,
    map: &Map,
    filter: FilterModel,
    records: &[HarnessRecord],
    methods: &mut [MethodRow],
) -> Result<(), TestCaseError> {
    let reference = ReferenceMaterial {
        filter,
        ..map.reference.clone()
    };
    let mut batch: Vec<MethodRow> = methods
        .iter()
        .map(|row| MethodRow {
            method: row.method,
            random: Stats::default(),
            all: Stats::default(),
        })
        .collect();
    let failures = run_records_per_method(
        harness,
        &reference,
        map.name,
        &base_params(),
        records,
        true,
        &mut batch,
    )
    .map_err(|e| TestCaseError::fail(e.to_string()))?;
    for (total, row) in methods.iter_mut().zip(&batch) {
        total.random.merge(&row.all);
        total.all.merge(&row.all);
    }
    prop_assert!(failures.is_empty(), "{}", failures.join("\n"));
    Ok(())
}

/// 80 batches, or `RELIEF_STABILITY_BATCHES` for a soak run (docs/stability.md): a condition
/// that fails once in hundreds of runs shows in one.
fn soak_batches() -> u32 {
    std::env::var("RELIEF_STABILITY_BATCHES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(80)
}

/// 10,240 generated records (batches of 128, 80 batches), each batch on one of the maps in turn
/// with every method; a failing batch is shrunk to the records that fail, printed as
/// `HarnessRecord { .. }` values that can be pasted into `named_cases`.
#[test]
fn generated_records_stay_finite_bounded_and_agree_with_the_reference() {
    let Some(gpu) = gpu() else { return };
    let maps = maps();
    // The runner takes an `Fn`: the harnesses, the batch counter and the statistics live in cells.
    let harnesses: std::cell::RefCell<Vec<_>> = std::cell::RefCell::new(
        maps.iter()
            .map(|map| relief::lab::stability::harness::Harness::new(&gpu, map.textures.clone()))
            .collect(),
    );
    let mut runner = TestRunner::new(Config {
        cases: soak_batches(),
        // A failing batch's seed is kept in the repository and re-run first ever after.
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "tests/stability.proptest-regressions",
        ))),
        ..Config::default()
    });
    let filter = measure(&gpu).expect("the filter probe runs");
    let methods = std::cell::RefCell::new(
        relief::material::ShadingMethod::ALL
            .iter()
            .map(|&method| MethodRow {
                method,
                random: Stats::default(),
                all: Stats::default(),
            })
            .collect::<Vec<_>>(),
    );
    let batch = std::cell::Cell::new(0usize);
    let result = runner.run(&(proptest::collection::vec(any_record(), 128)), |records| {
        let index = batch.get() % maps.len();
        batch.set(batch.get() + 1);
        run_batch(
            &mut harnesses.borrow_mut()[index],
            &maps[index],
            filter,
            &records,
            &mut methods.borrow_mut(),
        )
    });
    let methods = methods.into_inner();
    if let Err(error) = result {
        panic!("{error}");
    }
    for row in &methods {
        assert!(
            row.random.records >= 10_000,
            "{}: {:?}",
            row.method,
            row.random
        );
    }
    assert_compared(&methods);
}

/// The harness has teeth: the same cases on a library whose march lost its grazing guard fail.
#[test]
fn a_march_without_its_grazing_guard_is_caught() {
    let Some(gpu) = gpu() else { return };
    let mut library = relief::render::shader::ShaderLibrary::bundled();
    let march = library.file_mut("march.wgsl").expect("march.wgsl");
    let guarded = "let view_cos = select(floor_cos, min(raw, 1.0), raw > floor_cos);";
    assert!(
        march.text.contains(guarded),
        "the guard moved; update this test"
    );
    march.text = march.text.replace(guarded, "let view_cos = raw;");
    let maps = maps();
    let map = &maps[2];
    let mut harness =
        relief::lab::stability::harness::Harness::with_library(&gpu, map.textures.clone(), library);
    let tangent = named_cases()
        .into_iter()
        .find(|case| case.name.starts_with("exactly tangent"))
        .expect("the tangent-view case");
    let mut stats = Stats::default();
    let failures = run_records(
        &mut harness,
        map,
        &tangent.params,
        &[tangent.record],
        false,
        &mut stats,
    )
    .expect("runs");
    println!(
        "{} failures without the guard, e.g. {:?}",
        failures.len(),
        failures.first()
    );
    assert!(stats.non_finite > 0 || !failures.is_empty(), "{stats:?}");
}
