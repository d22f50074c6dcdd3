//! Running the harness over maps, methods and records, checking every result.

use crate::stability::harness::{Harness, HarnessParams, HarnessRecord};
use relief_material::ShadingMethod;
use relief_render::{GpuContext, RenderError};

use super::cases::{Case, Map};
use super::check::{Stats, check};
use super::filter::FilterModel;
use super::reference::{ReferenceMaterial, expected};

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

/// One method's results over every map, named case and random record.
#[derive(Clone, Debug)]
pub struct MethodRow {
    /// The method.
    pub method: ShadingMethod,
    /// Its random records' results.
    pub random: Stats,
    /// Its named cases' and random records' results together.
    pub all: Stats,
}

/// Per-method statistics, in [`ShadingMethod::ALL`] order.
fn method_rows() -> Vec<MethodRow> {
    ShadingMethod::ALL
        .iter()
        .map(|&method| MethodRow {
            method,
            random: Stats::default(),
            all: Stats::default(),
        })
        .collect()
}

/// What a run found.
#[derive(Clone, Debug, Default)]
pub struct Findings {
    /// The filter model the reference used (measured on the adapter, or given).
    pub filter: FilterModel,
    /// One row per method.
    pub methods: Vec<MethodRow>,
    /// Per height map, one row per method of the random records alone (in `all`).
    pub random_per_map: Vec<(&'static str, Vec<MethodRow>)>,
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
    let mut methods = method_rows();
    let failures = run_records_per_method(
        harness,
        &map.reference,
        map.name,
        params,
        records,
        conditioned,
        &mut methods,
    )?;
    for row in &methods {
        stats.merge(&row.all);
    }
    Ok(failures)
}

/// [`run_records`] against `reference`, each method's results added to its row's `all`.
pub fn run_records_per_method(
    harness: &mut Harness<'_>,
    reference: &ReferenceMaterial,
    name: &str,
    params: &HarnessParams,
    records: &[HarnessRecord],
    conditioned: bool,
    methods: &mut [MethodRow],
) -> Result<Vec<String>, RenderError> {
    let texels = f64::from(reference.heights.width.max(reference.heights.height));
    let mut failures = Vec::new();
    for row in methods.iter_mut() {
        let method = row.method;
        let params = HarnessParams { method, ..*params };
        let outputs = harness.run(&params, records)?;
        let stats = &mut row.all;
        for (record, gpu) in records.iter().zip(&outputs) {
            let expected = expected(record, &params, reference);
            for failure in check(&params, record, texels, conditioned, gpu, &expected, stats) {
                failures.push(format!(
                    "{name} · {failure} · record {record:?} · params {params:?}"
                ));
            }
        }
    }
    Ok(failures)
}

/// Runs the named cases and `random` seeded random records on every map, the reference
/// modelling the adapter's filter as `filter` ([`super::filter::measure`] measures it).
pub fn run_all(
    gpu: &GpuContext,
    maps: &[Map],
    cases: &[Case],
    random: &[HarnessRecord],
    filter: FilterModel,
) -> Result<Findings, RenderError> {
    let mut findings = Findings {
        filter,
        methods: method_rows(),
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
        let reference = ReferenceMaterial {
            filter,
            ..map.reference.clone()
        };
        let mut harness = Harness::new(gpu, map.textures.clone());
        for (case, row) in cases.iter().zip(&mut findings.cases) {
            let mut methods = method_rows();
            let failures = run_records_per_method(
                &mut harness,
                &reference,
                map.name,
                &case.params,
                std::slice::from_ref(&case.record),
                case.conditioned,
                &mut methods,
            )?;
            for (total, row_stats) in findings.methods.iter_mut().zip(&methods) {
                total.all.merge(&row_stats.all);
                row.stats.merge(&row_stats.all);
            }
            findings.failures.extend(
                failures
                    .into_iter()
                    .map(|f| format!("[{}: {}] {f}", case.group, case.name)),
            );
        }
        let mut methods = method_rows();
        let failures = run_records_per_method(
            &mut harness,
            &reference,
            map.name,
            &super::cases::base_params(),
            random,
            true,
            &mut methods,
        )?;
        for (total, row_stats) in findings.methods.iter_mut().zip(&methods) {
            total.all.merge(&row_stats.all);
            total.random.merge(&row_stats.all);
            findings.random.merge(&row_stats.all);
        }
        findings.random_per_map.push((map.name, methods));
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

impl Findings {
    /// The per-method figures as JSON: `{"adapter", "filter", "failures", "methods": [{"method",
    /// "records", "compared", "not_compared": {reason: n}, "random": {…}}]}`, random records and
    /// named cases both counted in each method's top-level figures.
    pub fn to_json(&self, adapter: &str) -> serde_json::Value {
        let counts = |stats: &Stats| {
            let not_compared: serde_json::Map<String, serde_json::Value> =
                super::check::NotCompared::ALL
                    .iter()
                    .filter(|&&reason| stats.not_compared(reason) > 0)
                    .map(|&reason| (reason.id().to_owned(), stats.not_compared(reason).into()))
                    .collect();
            serde_json::json!({
                "records": stats.records,
                "compared": stats.compared,
                "not_compared": not_compared,
                "max_error_texels": stats.max_error_texels,
            })
        };
        let methods: Vec<serde_json::Value> = self
            .methods
            .iter()
            .map(|row| {
                let mut value = counts(&row.all);
                value["method"] = row.method.id().into();
                value["random"] = counts(&row.random);
                value
            })
            .collect();
        serde_json::json!({
            "adapter": adapter,
            "filter": {
                "weight_error": self.filter.weight_error,
                "result_error": self.filter.result_error,
            },
            "failures": self.failures.len(),
            "methods": methods,
            "random_per_map": self.random_per_map.iter().map(|(map, rows)| {
                let methods: serde_json::Map<String, serde_json::Value> = rows
                    .iter()
                    .map(|row| (row.method.id().to_owned(), counts(&row.all)))
                    .collect();
                serde_json::json!({ "map": map, "methods": methods })
            }).collect::<Vec<_>>(),
        })
    }
}
