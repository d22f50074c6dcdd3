//! `method = "auto"`: per object and per frame, the cheapest shading method whose expected error
//! at the object's view angle and on-screen size stays under a budget in pixels, read from the
//! accuracy/time table `relief bench` writes (`results.json`; `assets/method_table.json` is the
//! bundled one, measured on lavapipe).
//!
//! The choice itself ([`MethodTable::choose`]) is pure: a table, a view elevation, the pixels one
//! height-map texel covers, the relief depth and a budget in; a method, its step count, the
//! predicted error in pixels and its cost out. [`view_of`] measures the view of one object from
//! the camera; the system that applies the choices each frame is
//! [`crate::systems::auto_method_system`].
//!
//! Why here and not in `relief-render`: the renderer draws whatever method a draw names; which
//! method an object *should* use is a per-object decision over the world's state (camera,
//! transforms, the user's budget), like the method keys, so it lives with the other systems.

use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use relief_material::{MaterialTextures, ShadingMethod, TextureSlot};
use relief_render::method::{Param, spec};
use serde::Deserialize;

/// The bundled table: `relief bench --out DIR` on lavapipe (see `docs/scenes.md` to regenerate).
pub const BUNDLED_TABLE: &str = include_str!("../../../assets/method_table.json");

/// Elevations closer than this (degrees) to a tabulated one read that row alone.
const SAME_ELEVATION: f32 = 0.01;

/// A facing covering less than this share of the object's projected area does not set its
/// elevation: a face seen edge-on covers almost no pixels, and its grazing angle would otherwise
/// decide for the whole object.
pub const MIN_PROJECTED_SHARE: f32 = 0.1;

/// A method table that could not be read.
#[derive(Debug, thiserror::Error)]
#[error("{}: {message}", file.display())]
pub struct TableError {
    /// The table file (`<bundled>` for the compiled-in one).
    pub file: PathBuf,
    /// What is wrong.
    pub message: String,
}

/// One case of `results.json` as `relief bench` writes it (other fields are ignored).
#[derive(Debug, Deserialize)]
struct CaseRow {
    method: String,
    steps: Option<u32>,
    elevation: f32,
    height_map: String,
    gpu_ms_median: f64,
    uv_err_p95: f64,
}

#[derive(Debug, Deserialize)]
struct Machine {
    scale: Option<f32>,
}

#[derive(Debug, Deserialize)]
struct ResultsFile {
    machine: Option<Machine>,
    cases: Vec<CaseRow>,
}

/// One (method, steps, elevation) entry: the worst over the table's height maps.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TableEntry {
    /// The method.
    pub method: ShadingMethod,
    /// Its step setting (`None` for methods without one).
    pub steps: Option<u32>,
    /// Elevation of the view above the face, degrees.
    pub elevation: f32,
    /// Median GPU milliseconds of the bench frame.
    pub gpu_ms: f64,
    /// The 95th percentile of the UV error against the reference, in height-map texels: a
    /// budget on it holds for 95 % of the pixels, where one on the median would let half exceed
    /// it.
    pub error_texels: f64,
}

/// The accuracy/time table, per method, step setting and elevation.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodTable {
    /// Where it came from.
    pub source: PathBuf,
    /// The relief depth `s` the table was measured at (UV units).
    pub scale: f32,
    /// Entries, worst over height maps, sorted by method, steps and elevation.
    pub entries: Vec<TableEntry>,
    /// Each (method, steps) setting with the range of its rows in `entries`, so a choice reads
    /// each row once (it runs per auto entity per frame).
    groups: Vec<(ShadingMethod, Option<u32>, std::ops::Range<usize>)>,
}

/// What the choice needs to know about one object in one frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoQuery {
    /// Elevation of the view above the surface, degrees (90 = head-on, 0 = edge-on).
    pub elevation: f32,
    /// Screen pixels one height-map texel covers.
    pub pixels_per_texel: f32,
    /// The material's relief depth `s` (UV units); errors scale with it from the table's.
    pub relief_scale: f32,
    /// The largest expected error allowed, pixels.
    pub budget_px: f32,
}

/// Which methods a material can run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Runnable {
    /// It has a normal map.
    pub normal: bool,
    /// It has a height map (and so a cone map).
    pub height: bool,
}

impl Runnable {
    /// What `textures` can run: every slot of the method's row (albedo is always there).
    pub fn of(textures: &MaterialTextures) -> Self {
        Self {
            normal: textures.has(TextureSlot::Normal),
            height: textures.has(TextureSlot::Height),
        }
    }

    /// Whether `method` samples only slots the material has.
    pub fn can_run(self, method: ShadingMethod) -> bool {
        spec(method).textures.iter().all(|slot| match slot {
            TextureSlot::Albedo => true,
            TextureSlot::Normal => self.normal,
            TextureSlot::Height | TextureSlot::Cone | TextureSlot::Pyramid => self.height,
        })
    }
}

/// The parameter the table's `steps` column sets for `method`: the one its row's loop bound
/// reads ([`relief_render::method::MethodSpec::loop_bound`]: cone steps where the row has them,
/// else the layer count); `None` where the row has no loop parameter.
pub fn step_param(method: ShadingMethod) -> Option<Param> {
    let row = spec(method);
    [Param::ConeSteps, Param::MaxLayers]
        .into_iter()
        .find(|param| row.params.contains(param))
}

/// The method chosen for an object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoChoice {
    /// The method.
    pub method: ShadingMethod,
    /// Its step setting from the table (`None` for methods without one).
    pub steps: Option<u32>,
    /// Predicted error (95th percentile), pixels.
    pub error_px: f64,
    /// Predicted GPU milliseconds of the bench frame (a relative cost, not this frame's time).
    pub gpu_ms: f64,
    /// Whether the error is within the budget; `false` means nothing was, and this is the most
    /// accurate method the material can run.
    pub within_budget: bool,
    /// Whether the view is more grazing than any tabulated elevation (the prediction then uses
    /// the most grazing row and may be optimistic).
    pub extrapolated: bool,
    /// The elevation the choice was made for, degrees.
    pub elevation: f32,
    /// The pixels per texel it was made for.
    pub pixels_per_texel: f32,
}

impl MethodTable {
    /// The bundled table.
    pub fn bundled() -> Result<Self, TableError> {
        Self::from_json(
            BUNDLED_TABLE,
            Path::new("<bundled assets/method_table.json>"),
        )
    }

    /// Reads `relief bench`'s `results.json` at `path`.
    pub fn load(path: &Path) -> Result<Self, TableError> {
        let text = relief_fs::read_text(path, relief_fs::Limit::Scene).map_err(|e| TableError {
            file: path.to_owned(),
            message: e.reason(),
        })?;
        Self::from_json(&text, path)
    }

    /// Parses `results.json` text; `source` names it in errors.
    pub fn from_json(text: &str, source: &Path) -> Result<Self, TableError> {
        let fail = |message: String| TableError {
            file: source.to_owned(),
            message,
        };
        let file: ResultsFile = serde_json::from_str(text).map_err(|e| {
            fail(format!(
                "not a `relief bench` results.json: {e} (line {})",
                e.line()
            ))
        })?;
        let scale = file
            .machine
            .and_then(|m| m.scale)
            .unwrap_or(relief_material::ParallaxParams::DEFAULT_SCALE);
        if !(scale.is_finite() && scale != 0.0) {
            return Err(fail(format!("machine.scale {scale} is not a relief depth")));
        }
        let mut entries: Vec<TableEntry> = Vec::new();
        for (index, case) in file.cases.iter().enumerate() {
            let Some(method) = ShadingMethod::from_id(&case.method) else {
                return Err(fail(format!(
                    "cases[{index}]: unknown method \"{}\"",
                    case.method
                )));
            };
            let numbers = [case.gpu_ms_median, case.uv_err_p95];
            if !(case.elevation.is_finite()
                && (0.0..=90.0).contains(&case.elevation)
                && numbers.iter().all(|x| x.is_finite() && *x >= 0.0))
            {
                return Err(fail(format!(
                    "cases[{index}] ({} at {}° on {}): elevation must be 0–90° and times and errors finite, not negative",
                    case.method, case.elevation, case.height_map
                )));
            }
            // Several height maps: keep the worst of each, so the choice holds for all of them.
            match entries.iter_mut().find(|e| {
                e.method == method
                    && e.steps == case.steps
                    && (e.elevation - case.elevation).abs() < SAME_ELEVATION
            }) {
                Some(entry) => {
                    entry.gpu_ms = entry.gpu_ms.max(case.gpu_ms_median);
                    entry.error_texels = entry.error_texels.max(case.uv_err_p95);
                }
                None => entries.push(TableEntry {
                    method,
                    steps: case.steps,
                    elevation: case.elevation,
                    gpu_ms: case.gpu_ms_median,
                    error_texels: case.uv_err_p95,
                }),
            }
        }
        if !entries.iter().any(|e| e.method != ShadingMethod::Reference) {
            return Err(fail("no cases of a real-time method".into()));
        }
        entries.sort_by(|a, b| {
            (a.method, a.steps)
                .cmp(&(b.method, b.steps))
                .then(a.elevation.total_cmp(&b.elevation))
        });
        Ok(Self {
            source: source.to_owned(),
            scale,
            groups: groups(&entries),
            entries,
        })
    }

    /// The (method, steps) settings of the table, each once.
    pub fn settings(&self) -> Vec<(ShadingMethod, Option<u32>)> {
        self.groups.iter().map(|(m, s, _)| (*m, *s)).collect()
    }

    /// The predicted (error in texels, GPU ms, extrapolated) of one setting at `elevation`:
    /// the row itself when tabulated, else the worse of its two neighbours (errors grow towards
    /// grazing views, so between two rows the worse one bounds the truth). Above the highest
    /// tabulated elevation that row is used (more frontal is easier); below the lowest, the
    /// lowest, flagged as extrapolated. `None` when the setting has no rows.
    pub fn predict(
        &self,
        method: ShadingMethod,
        steps: Option<u32>,
        elevation: f32,
    ) -> Option<(f64, f64, bool)> {
        let (_, _, range) = self
            .groups
            .iter()
            .find(|(m, s, _)| *m == method && *s == steps)?;
        predict_rows(&self.entries[range.clone()], elevation)
    }

    /// The cheapest setting whose predicted error is within the budget, among the methods the
    /// material can run; when none is, the most accurate of them (`within_budget = false`).
    ///
    /// Never the reference (the ground truth, not a real-time method). Never `flat` while the
    /// material can run normal mapping: the table's UV error is the same for both (neither moves
    /// the UV), but flat drops the normal map's lighting, which a UV error cannot see. The
    /// error in pixels is the table's error in texels × `relief_scale / table scale` (the
    /// parallax shift is proportional to the relief depth) × pixels per texel. `None` when the
    /// table has no row of any method the material can run.
    pub fn choose(&self, query: &AutoQuery, runnable: Runnable) -> Option<AutoChoice> {
        let elevation = if query.elevation.is_finite() {
            query.elevation.clamp(0.0, 90.0)
        } else {
            0.0
        };
        let depth = if query.relief_scale.is_finite() {
            f64::from((query.relief_scale / self.scale).abs())
        } else {
            1.0
        };
        let pixels_per_texel = if query.pixels_per_texel.is_finite() {
            f64::from(query.pixels_per_texel.max(0.0))
        } else {
            f64::MAX
        };
        let normal_runs = runnable.can_run(ShadingMethod::NormalMapped);
        let (mut cheapest, mut most_accurate): (Option<AutoChoice>, Option<AutoChoice>) =
            (None, None);
        for (method, steps, range) in &self.groups {
            let method = *method;
            if method == ShadingMethod::Reference
                || !runnable.can_run(method)
                || (method == ShadingMethod::Flat && normal_runs)
            {
                continue;
            }
            let Some((texels, gpu_ms, extrapolated)) =
                predict_rows(&self.entries[range.clone()], elevation)
            else {
                continue;
            };
            let error_px = texels * depth * pixels_per_texel;
            let choice = AutoChoice {
                method,
                steps: *steps,
                error_px,
                gpu_ms,
                within_budget: error_px <= f64::from(query.budget_px),
                extrapolated,
                elevation,
                pixels_per_texel: query.pixels_per_texel,
            };
            // Cheapest within budget, ties to the more accurate; most accurate, ties to cheaper.
            let by_cost = |c: &AutoChoice| (c.gpu_ms, c.error_px);
            let by_error = |c: &AutoChoice| (c.error_px, c.gpu_ms);
            let less = |a: (f64, f64), b: (f64, f64)| {
                a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)).is_lt()
            };
            if choice.within_budget
                && cheapest.is_none_or(|best| less(by_cost(&choice), by_cost(&best)))
            {
                cheapest = Some(choice);
            }
            if most_accurate.is_none_or(|best| less(by_error(&choice), by_error(&best))) {
                most_accurate = Some(choice);
            }
        }
        cheapest.or(most_accurate)
    }
}

/// The rows of one setting, sorted by elevation, as runs of `entries`.
fn groups(entries: &[TableEntry]) -> Vec<(ShadingMethod, Option<u32>, std::ops::Range<usize>)> {
    let mut groups: Vec<(ShadingMethod, Option<u32>, std::ops::Range<usize>)> = Vec::new();
    for (index, entry) in entries.iter().enumerate() {
        match groups.last_mut() {
            Some((method, steps, range)) if *method == entry.method && *steps == entry.steps => {
                range.end = index + 1;
            }
            _ => groups.push((entry.method, entry.steps, index..index + 1)),
        }
    }
    groups
}

/// [`MethodTable::predict`] over one setting's rows (sorted by elevation).
fn predict_rows(rows: &[TableEntry], elevation: f32) -> Option<(f64, f64, bool)> {
    if let Some(exact) = rows
        .iter()
        .find(|e| (e.elevation - elevation).abs() < SAME_ELEVATION)
    {
        return Some((exact.error_texels, exact.gpu_ms, false));
    }
    let below = rows.iter().rev().find(|e| e.elevation < elevation);
    let above = rows.iter().find(|e| e.elevation > elevation);
    match (below, above) {
        (Some(lo), Some(hi)) => Some((
            lo.error_texels.max(hi.error_texels),
            lo.gpu_ms.max(hi.gpu_ms),
            false,
        )),
        (Some(lo), None) => Some((lo.error_texels, lo.gpu_ms, false)),
        (None, Some(hi)) => Some((hi.error_texels, hi.gpu_ms, true)),
        (None, None) => None,
    }
}

/// The directions an object's surface faces, each with its share of the surface area: the
/// area-weighted triangle normals gathered into six bins by their dominant axis (±X, ±Y, ±Z),
/// each bin's mean normal. A plane has one facing, a cube six, a sphere six of a sixth each.
#[derive(Clone, Debug, PartialEq)]
pub struct Facings {
    /// (unit object-space normal, share of the area) per non-empty bin.
    pub facings: Vec<(Vec3, f32)>,
    /// Object-space length of one UV unit (`relief_mesh::displace::uv_extent`).
    pub uv_length: f32,
    /// Object-space bounds of the triangles' vertices (min, max).
    pub bounds: (Vec3, Vec3),
}

impl Facings {
    /// The facings of `mesh`'s triangles (those of `submesh` only, when given).
    pub fn of(mesh: &relief_mesh::Mesh, submesh: Option<usize>) -> Self {
        let range = submesh
            .and_then(|index| mesh.submeshes.get(index))
            .map_or(0..mesh.indices.len(), |s| {
                s.indices.start as usize..s.indices.end as usize
            });
        let mut bins = [Vec3::ZERO; 6];
        let mut areas = [0f32; 6];
        let position = |i: u32| {
            mesh.vertices
                .get(i as usize)
                .map_or(Vec3::ZERO, |v| Vec3::from(v.position))
        };
        for triangle in mesh.indices.get(range).unwrap_or(&[]).chunks_exact(3) {
            let (a, b, c) = (
                position(triangle[0]),
                position(triangle[1]),
                position(triangle[2]),
            );
            let weighted = (b - a).cross(c - a) * 0.5;
            let area = weighted.length();
            if !(area.is_finite() && area > 0.0) {
                continue;
            }
            let n = weighted / area;
            let axis = n.abs().max_position();
            let bin = axis * 2 + usize::from(n[axis] < 0.0);
            bins[bin] += weighted;
            areas[bin] += area;
        }
        let total: f32 = areas.iter().sum();
        let facings = bins
            .iter()
            .zip(areas)
            .filter(|(_, area)| *area > 0.0 && total > 0.0)
            .filter_map(|(sum, area)| Some((sum.try_normalize()?, area / total)))
            .collect();
        let aabb = mesh.bounds();
        let (min, max) = (Vec3::from(aabb.min), Vec3::from(aabb.max));
        let bounds = if min.is_finite() && max.is_finite() && min.cmple(max).all() {
            (min, max)
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        Self {
            facings,
            uv_length: relief_mesh::displace::uv_extent(mesh).uv_length,
            bounds,
        }
    }
}

/// How one object is seen this frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectView {
    /// Elevation of the view above the surface, degrees: the most grazing facing that faces
    /// the eye and covers at least [`MIN_PROJECTED_SHARE`] of the object's projected area (90
    /// when none does, e.g. the eye inside the object).
    pub elevation: f32,
    /// Screen pixels one UV unit of the surface spans at the object's distance.
    pub pixels_per_uv: f32,
}

/// Measures the view of an object with `facings` placed by `model` from a camera at `eye` with
/// vertical field of view `fov_y` (radians) over a target `height_px` pixels tall.
///
/// Each facing's elevation is taken from the direction to the centre of the object's bounds (one
/// angle per facing, not per pixel). Pixels per UV unit use the distance to the nearest point of
/// the object's bounding box (the closest, most magnified part: a floor's is the eye's height
/// above it) and the largest axis of the model's scale. Both lean towards the costlier method:
/// the grazing angle of the centre, the magnification of the nearest point.
pub fn view_of(
    facings: &Facings,
    model: Mat4,
    eye: Vec3,
    fov_y: f32,
    height_px: u32,
) -> ObjectView {
    let (min, max) = facings.bounds;
    let centre = model.transform_point3((min + max) * 0.5);
    let (scale, _, _) = model.to_scale_rotation_translation();
    let largest_scale = scale.abs().max_element();
    let normal_matrix = model.inverse().transpose();
    let to_eye = (eye - centre).normalize_or_zero();
    let mut seen: Vec<(f32, f32)> = Vec::new();
    for &(normal, share) in &facings.facings {
        let n = normal_matrix.transform_vector3(normal).normalize_or_zero();
        let cos = n.dot(to_eye);
        if cos > 0.0 {
            seen.push((cos, share * cos));
        }
    }
    let projected: f32 = seen.iter().map(|(_, p)| p).sum();
    let elevation = seen
        .iter()
        .filter(|(_, p)| projected > 0.0 && *p >= MIN_PROJECTED_SHARE * projected)
        .map(|(cos, _)| cos.clamp(-1.0, 1.0).asin().to_degrees())
        .fold(90f32, f32::min);
    // The nearest point of the box: the eye in object space, clamped to the box, back in world.
    let local_eye = model.inverse().transform_point3(eye);
    let nearest = model.transform_point3(local_eye.clamp(min, max));
    let distance = if nearest.is_finite() {
        (eye - nearest).length()
    } else {
        (eye - centre).length()
    }
    // On or inside the box the magnification is unbounded: a millimetre floor keeps it finite.
    .max(1e-3);
    let half_height = (fov_y.clamp(1e-3, 3.1) * 0.5).tan() * distance;
    let pixels_per_world = height_px as f32 / (2.0 * half_height);
    ObjectView {
        elevation,
        pixels_per_uv: pixels_per_world * facings.uv_length * largest_scale,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_steps_set_the_parameter_the_row_loop_bound_reads() {
        let defaults = relief_material::ParallaxParams::default();
        for &method in ShadingMethod::ALL {
            let row = spec(method);
            let mut params = defaults;
            match step_param(method) {
                Some(Param::ConeSteps) => params.cone_steps = 5,
                Some(_) => params = params.with_steps(5),
                None => {}
            }
            let moved = row.loop_bound(&params) != row.loop_bound(&defaults);
            assert_eq!(
                moved,
                step_param(method).is_some(),
                "{}: the table's steps must move its loop bound exactly when it has a step parameter",
                method.id()
            );
        }
    }

    fn table() -> MethodTable {
        MethodTable::bundled().expect("the bundled table parses")
    }

    const ALL_MAPS: Runnable = Runnable {
        normal: true,
        height: true,
    };

    fn query(elevation: f32, pixels_per_texel: f32, budget_px: f32) -> AutoQuery {
        AutoQuery {
            elevation,
            pixels_per_texel,
            relief_scale: 0.04,
            budget_px,
        }
    }

    fn marching(method: ShadingMethod) -> bool {
        spec(method).marches()
    }

    #[test]
    fn the_bundled_table_covers_every_real_time_method_at_six_elevations() {
        let table = table();
        for &method in ShadingMethod::ALL {
            for elevation in [90.0, 60.0, 45.0, 30.0, 15.0, 5.0] {
                assert!(
                    table
                        .entries
                        .iter()
                        .any(|e| e.method == method && e.elevation == elevation),
                    "{method} at {elevation}°"
                );
            }
        }
        assert_eq!(table.scale, 0.04);
    }

    #[test]
    fn far_small_views_get_normal_mapping_and_close_grazing_ones_a_marching_method() {
        let table = table();
        let far = table
            .choose(&query(45.0, 0.02, 0.5), ALL_MAPS)
            .expect("a choice");
        assert_eq!(far.method, ShadingMethod::NormalMapped, "{far:?}");
        assert!(far.within_budget && far.error_px <= 0.5, "{far:?}");
        let close = table
            .choose(&query(15.0, 1.0, 0.5), ALL_MAPS)
            .expect("a choice");
        assert!(marching(close.method), "{close:?}");
    }

    #[test]
    fn the_choice_is_the_cheapest_within_budget_per_the_table() {
        let table = table();
        // 0.05 px per texel: a p95 of 10 texels fits the budget (the pillars' walls keep every
        // method's p95 above 5 texels at 30°).
        let q = query(30.0, 0.05, 0.5);
        let choice = table.choose(&q, ALL_MAPS).expect("a choice");
        assert!(choice.within_budget, "{choice:?}");
        // Check against every setting of the table directly.
        for (method, steps) in table.settings() {
            if method == ShadingMethod::Reference || method == ShadingMethod::Flat {
                continue;
            }
            let (texels, ms, _) = table.predict(method, steps, 30.0).expect("tabulated");
            if texels * 0.05 <= 0.5 {
                assert!(
                    ms >= choice.gpu_ms,
                    "{method} {steps:?} is cheaper: {ms} < {choice:?}"
                );
            }
        }
    }

    #[test]
    fn a_tighter_budget_never_picks_a_less_accurate_method() {
        let table = table();
        for elevation in [90.0, 75.0, 50.0, 30.0, 20.0, 10.0, 5.0, 2.0] {
            for ppt in [0.01, 0.05, 0.2, 0.5, 1.0, 2.0, 8.0] {
                let mut last_error = f64::INFINITY;
                for budget in [8.0, 4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.01] {
                    let choice = table
                        .choose(&query(elevation, ppt, budget), ALL_MAPS)
                        .expect("a choice");
                    assert!(
                        choice.error_px <= last_error,
                        "{elevation}° {ppt} px/texel: budget {budget} chose {choice:?}, worse than {last_error}"
                    );
                    assert_ne!(choice.method, ShadingMethod::Reference);
                    last_error = choice.error_px;
                }
            }
        }
    }

    #[test]
    fn between_tabulated_elevations_the_worse_neighbour_counts() {
        let table = table();
        for (method, steps) in table.settings() {
            let at = |e: f32| table.predict(method, steps, e).expect("tabulated");
            let (lo, hi, mid) = (at(30.0), at(45.0), at(37.0));
            assert_eq!(mid.0, lo.0.max(hi.0), "{method} {steps:?}");
            assert_eq!(mid.1, lo.1.max(hi.1), "{method} {steps:?}");
            assert!(!mid.2);
            // More grazing than any row: the most grazing row, flagged.
            let (texels, _, extrapolated) = at(2.0);
            assert_eq!(texels, at(5.0).0);
            assert!(extrapolated);
        }
        let choice = table
            .choose(&query(2.0, 1.0, 0.5), ALL_MAPS)
            .expect("a choice");
        assert!(choice.extrapolated);
    }

    #[test]
    fn a_material_without_a_height_map_gets_what_it_can_run() {
        let table = table();
        let normal_only = Runnable {
            normal: true,
            height: false,
        };
        // Close and grazing: every marching method would be wanted, none can run.
        let choice = table
            .choose(&query(15.0, 1.0, 0.5), normal_only)
            .expect("a choice");
        assert_eq!(choice.method, ShadingMethod::NormalMapped);
        assert!(
            !choice.within_budget,
            "nothing it can run is within budget: {choice:?}"
        );
        let nothing = Runnable {
            normal: false,
            height: false,
        };
        let choice = table
            .choose(&query(15.0, 0.01, 0.5), nothing)
            .expect("a choice");
        assert_eq!(choice.method, ShadingMethod::Flat);
    }

    #[test]
    fn over_budget_everywhere_takes_the_most_accurate_real_time_setting() {
        let table = table();
        let choice = table
            .choose(&query(5.0, 4.0, 0.1), ALL_MAPS)
            .expect("a choice");
        assert!(!choice.within_budget);
        let best = table
            .settings()
            .into_iter()
            .filter(|(m, _)| *m != ShadingMethod::Reference)
            .map(|(m, s)| table.predict(m, s, 5.0).expect("tabulated").0)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(choice.error_px, best * 4.0);
    }

    #[test]
    fn a_deeper_relief_has_proportionally_larger_errors() {
        let table = table();
        let mut q = query(45.0, 0.2, 100.0);
        let shallow = table.choose(&q, ALL_MAPS).expect("a choice");
        q.relief_scale = 0.08;
        let deep = table.choose(&q, ALL_MAPS).expect("a choice");
        assert_eq!(shallow.method, deep.method);
        assert!((deep.error_px - 2.0 * shallow.error_px).abs() < 1e-9);
    }

    #[test]
    fn bad_tables_name_the_file_and_the_case() {
        let path = Path::new("mine.json");
        let e = MethodTable::from_json("{", path).expect_err("not JSON");
        assert!(
            e.to_string()
                .starts_with("mine.json: not a `relief bench` results.json"),
            "{e}"
        );
        let row = |method: &str, err: &str| {
            format!(
                "{{\"cases\": [{{\"method\": \"{method}\", \"steps\": null, \"elevation\": 45.0, \"height_map\": \"h.png\", \"gpu_ms_median\": 1.0, \"uv_err_p95\": {err}}}]}}"
            )
        };
        let e = MethodTable::from_json(&row("pom", "0.1"), path).expect_err("unknown method");
        assert!(
            e.to_string().contains("cases[0]: unknown method \"pom\""),
            "{e}"
        );
        let e = MethodTable::from_json(&row("relief", "-1.0"), path).expect_err("negative");
        assert!(e.to_string().contains("cases[0]"), "{e}");
        let e = MethodTable::from_json(&row("reference", "0.0"), path).expect_err("no real-time");
        assert!(
            e.to_string().contains("no cases of a real-time method"),
            "{e}"
        );
        let ok = MethodTable::from_json(&row("relief", "0.5"), path).expect("one row");
        assert_eq!(ok.entries.len(), 1);
    }

    #[test]
    fn facings_and_views_follow_the_geometry() {
        let plane = Facings::of(&relief_mesh::shapes::plane(1.0), None);
        assert_eq!(plane.facings.len(), 1);
        assert!(plane.facings[0].0.distance(Vec3::Y) < 1e-5);
        assert!((plane.uv_length - 1.0).abs() < 1e-4, "{}", plane.uv_length);
        let cube = Facings::of(&relief_mesh::shapes::cube(1.0), None);
        assert_eq!(cube.facings.len(), 6);
        assert!(
            cube.facings
                .iter()
                .all(|(_, share)| (share - 1.0 / 6.0).abs() < 1e-4)
        );
        // 30° above a unit plane, 10 units from its centre, 90° field of view over 200 pixels:
        // 100 / d pixels per unit at the distance d of the plane's nearest point (its near edge
        // at z = 0.5).
        let fov = std::f32::consts::FRAC_PI_2;
        let eye = Vec3::new(0.0, 30f32.to_radians().sin(), 30f32.to_radians().cos()) * 10.0;
        let view = view_of(&plane, Mat4::IDENTITY, eye, fov, 200);
        assert!((view.elevation - 30.0).abs() < 0.01, "{view:?}");
        let nearest = (eye - Vec3::new(0.0, 0.0, 0.5)).length();
        assert!(
            (view.pixels_per_uv - 100.0 / nearest).abs() < 1e-3,
            "{view:?}"
        );
        // Scaled up 3×: one UV unit is 3 world units, and the near edge is at z = 1.5.
        let big = view_of(&plane, Mat4::from_scale(Vec3::splat(3.0)), eye, fov, 200);
        let nearest = (eye - Vec3::new(0.0, 0.0, 1.5)).length();
        assert!(
            (big.pixels_per_uv - 300.0 / nearest).abs() < 1e-2,
            "{big:?}"
        );
        // Straight above a big floor, its nearest point is the eye's height below.
        let floor = Mat4::from_scale(Vec3::new(10.0, 1.0, 10.0));
        let low = view_of(&plane, floor, Vec3::new(1.0, 0.5, 1.0), fov, 200);
        assert!(
            (low.pixels_per_uv - 10.0 * 100.0 / 0.5).abs() < 1e-1,
            "{low:?}"
        );
        // A cube seen along a diagonal: three faces at asin(1/√3) ≈ 35.3°.
        let view = view_of(&cube, Mat4::IDENTITY, Vec3::splat(5.0), 0.8, 200);
        assert!((view.elevation - 35.26).abs() < 0.05, "{view:?}");
        // Nearly edge-on faces cover too little of the image to count.
        let view = view_of(&cube, Mat4::IDENTITY, Vec3::new(0.05, 5.0, 5.0), 0.8, 200);
        assert!((view.elevation - 45.0).abs() < 0.1, "{view:?}");
    }
}
