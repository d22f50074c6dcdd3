//! Running the harness over maps, methods and records, checking every result.

use crate::stability::harness::{Harness, HarnessParams, HarnessRecord};
use relief_material::ShadingMethod;
use relief_render::{GpuContext, RenderError};

use super::cases::{Case, Map};
use super::check::{Stats, check};
use super::reference::expected;

/// The statistics of one named case over every map and method, for the report.
#[derive(Clone, Debug)]
pub struct CaseRow {
    /// The case's group.
    pub group: &'static str,
    /// The case's name.
    pub name: String,
    /// Whether it was compared with the reference.
    pub conditioned: bool,
    /// Its results.
    pub stats: Stats,
}

/// What a run found.
#[derive(Clone, Debug, Default)]
pub struct Findings {
    /// Every failed check, naming the map, method and input.
    pub failures: Vec<String>,
    /// One row per named case.
    pub cases: Vec<CaseRow>,
    /// The random records' results.
    pub random: Stats,
    /// Everything together.
    pub total: Stats,
}

/// Runs `records` with `params` through every method on `map` and checks each result.
pub fn run_records(
    harness: &mut Harness<'_>,
    map: &Map,
    params: &HarnessParams,
    records: &[HarnessRecord],
    conditioned: bool,
    stats: &mut Stats,
) -> Result<Vec<String>, RenderError> {
    let texels = f64::from(
        map.reference
            .heights
            .width
            .max(map.reference.heights.height),
    );
    let mut failures = Vec::new();
    for &method in ShadingMethod::ALL {
        let params = HarnessParams { method, ..*params };
        let outputs = harness.run(&params, records)?;
        for (record, gpu) in records.iter().zip(&outputs) {
            let expected = expected(record, &params, &map.reference);
            for failure in check(&params, record, texels, conditioned, gpu, &expected, stats) {
                failures.push(format!(
                    "{} · {failure} · record {record:?} · params {params:?}",
                    map.name
                ));
            }
        }
    }
    Ok(failures)
}

/// Runs the named cases and `random` seeded random records on every map.
pub fn run_all(
    gpu: &GpuContext,
    maps: &[Map],
    cases: &[Case],
    random: &[HarnessRecord],
) -> Result<Findings, RenderError> {
    let mut findings = Findings {
        cases: cases
            .iter()
            .map(|case| CaseRow {
                group: case.group,
                name: case.name.clone(),
                conditioned: case.conditioned,
                stats: Stats::default(),
            })
            .collect(),
        ..Findings::default()
    };
    for map in maps {
        let mut harness = Harness::new(gpu, map.textures.clone());
        for (case, row) in cases.iter().zip(&mut findings.cases) {
            let failures = run_records(
                &mut harness,
                map,
                &case.params,
                std::slice::from_ref(&case.record),
                case.conditioned,
                &mut row.stats,
            )?;
            findings.failures.extend(
                failures
                    .into_iter()
                    .map(|f| format!("[{}: {}] {f}", case.group, case.name)),
            );
        }
        let failures = run_records(
            &mut harness,
            map,
            &super::cases::base_params(),
            random,
            true,
            &mut findings.random,
        )?;
        findings
            .failures
            .extend(failures.into_iter().map(|f| format!("[random] {f}")));
    }
    for row in &findings.cases {
        findings.total.merge(&row.stats);
    }
    findings.total.merge(&findings.random.clone());
    Ok(findings)
}
