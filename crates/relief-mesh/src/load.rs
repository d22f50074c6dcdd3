//! The OBJ loading pipeline behind [`crate::load_obj`]: the pre-pass, tobj's parse with its MTL
//! libraries, building the parts, finishing the meshes with tangents, and the report of what was
//! dropped or repaired on the way, each stage reporting its progress.

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::Path;

use crate::text::PreObj;
use crate::{
    LoadOptions, LoadProgress, LoadStage, MaterialDesc, Mesh, MeshError, MeshReport, MeshSummary,
    ObjScene, PROGRESS_BYTES, build, mtl, text,
};

/// A reader over the OBJ text that reports how much of it the parser has consumed, every
/// [`PROGRESS_BYTES`]. It works like the `&[u8]` reader it replaces (the unread rest as a slice)
/// plus one comparison per consumed line, so the parse is as fast as without it.
struct CountingReader<'a, 'p> {
    rest: &'a [u8],
    len: usize,
    /// The report is due once `rest` is this short or shorter.
    report_at: usize,
    progress: &'p mut dyn FnMut(LoadProgress),
}

impl<'a, 'p> CountingReader<'a, 'p> {
    fn new(text: &'a [u8], progress: &'p mut dyn FnMut(LoadProgress)) -> Self {
        Self {
            rest: text,
            len: text.len(),
            // The first report is the start's, made by the caller.
            report_at: text.len().saturating_sub(PROGRESS_BYTES),
            progress,
        }
    }
}

impl std::io::Read for CountingReader<'_, '_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // A copy of the slice: `consume` below advances `rest` (and reports) once.
        let mut rest = self.rest;
        let n = std::io::Read::read(&mut rest, buf)?;
        std::io::BufRead::consume(self, n);
        Ok(n)
    }
}

impl std::io::BufRead for CountingReader<'_, '_> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        Ok(self.rest)
    }

    fn consume(&mut self, amount: usize) {
        self.rest = &self.rest[amount.min(self.rest.len())..];
        if self.rest.len() <= self.report_at && !self.rest.is_empty() {
            self.report_at = self.rest.len().saturating_sub(PROGRESS_BYTES);
            (self.progress)(LoadProgress {
                stage: LoadStage::Parsing,
                fraction: (self.len - self.rest.len()) as f32 / self.len as f32,
            });
        }
    }
}

/// What tobj made of the pre-pass's text.
struct Parsed {
    models: Vec<tobj::Model>,
    materials: Vec<MaterialDesc>,
    log: mtl::MtlLog,
}

pub(crate) fn load_bytes(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<ObjScene, MeshError> {
    let base_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(MeshError::NoGeometry {
            path: path.to_path_buf(),
            reason: "the file is empty".into(),
        });
    }
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 0.0,
    });
    let pre = text::preprocess_obj(bytes, path, &base_dir)?;
    let parsed = parse(&pre, path, &base_dir, progress)?;
    let mut bst = build::BuildStats::default();
    let merged = build_parts(&parsed.models, &pre, &mut bst, progress);
    let mut report = MeshReport {
        file: path.to_path_buf(),
        materials: parsed.materials.clone(),
        mtl_files: parsed.log.requested.clone(),
        tangent_method: options.tangents,
        ..MeshReport::default()
    };
    let meshes = finish_meshes(merged, path, options, &mut report, progress)?;
    report.count(&meshes);
    report.triangulation_fallbacks = bst.fan_fallbacks;
    report.capped_polygons = bst.capped_polygons;
    report.degenerate_polygons = bst.degenerate_polygons;
    report.zero_area_triangles = bst.zero_area_triangles;
    report.normal_fixups = bst.normal_fixups;
    count_repairs(&mut report, &pre.stats, &bst);
    let mut warnings = std::mem::take(&mut report.warnings);
    warnings.extend(repair_warnings(&pre.stats, &bst));
    warnings.extend(bst.warnings);
    warnings.extend(library_warnings(&parsed.log, &parsed.materials));
    report.warnings = warnings;

    if report.triangle_count == 0 {
        return Err(MeshError::NoGeometry {
            path: path.to_path_buf(),
            reason: why_empty(&report, &pre),
        });
    }
    for w in &report.warnings {
        log::warn!("{}: {w}", path.display());
    }
    Ok(ObjScene {
        meshes,
        materials: parsed.materials,
        report,
    })
}

/// tobj's parse of the pre-pass's text, reading the MTL libraries it names on the way.
fn parse(
    pre: &PreObj<'_>,
    path: &Path,
    base_dir: &Path,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<Parsed, MeshError> {
    let log = RefCell::new(mtl::MtlLog::default());
    let topts = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: false,
        ignore_lines: false,
    };
    let mut reader = CountingReader::new(pre.text.as_bytes(), &mut *progress);
    let parsed = tobj::load_obj_buf(&mut reader, &topts, |p| mtl::load_mtl(base_dir, p, &log));
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 1.0,
    });
    let (models, mats) = parsed.map_err(|e| MeshError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let log = log.into_inner();
    let materials = mtl::convert(&mats.unwrap_or_default(), &log, base_dir);
    Ok(Parsed {
        models,
        materials,
        log,
    })
}

fn face_count(m: &tobj::Model) -> usize {
    if m.mesh.face_arities.is_empty() {
        m.mesh.indices.len() / 3
    } else {
        m.mesh.face_arities.len()
    }
}

/// Each tobj model built into a part (its faces matched 1:1, in file order, with the pre-pass's
/// records), and consecutive parts of one object merged into submeshes.
fn build_parts(
    models: &[tobj::Model],
    pre: &PreObj<'_>,
    bst: &mut build::BuildStats,
    progress: &mut dyn FnMut(LoadProgress),
) -> Vec<(build::Part, Vec<crate::Submesh>)> {
    let total: usize = models.iter().map(face_count).sum();
    let infos_ok = total == pre.faces.len();
    if !infos_ok {
        bst.warnings.push(format!(
            "internal: parser saw {total} faces, pre-pass {}; per-face UV/normal/smoothing data ignored",
            pre.faces.len()
        ));
    }
    let mut parts = Vec::with_capacity(models.len());
    let mut offset = 0;
    for (built, m) in models.iter().enumerate() {
        progress(LoadProgress {
            stage: LoadStage::Building,
            fraction: built as f32 / models.len() as f32,
        });
        let n = face_count(m);
        let infos = if infos_ok {
            pre.faces.get(offset..offset + n)
        } else {
            None
        };
        offset += n;
        parts.push(build::build_part(m, infos, bst));
    }
    let merged = build::merge_parts(parts);
    progress(LoadProgress {
        stage: LoadStage::Building,
        fraction: 1.0,
    });
    merged
}

/// The merged parts finished into meshes with tangent frames, each summarised in the report.
fn finish_meshes(
    merged: Vec<(build::Part, Vec<crate::Submesh>)>,
    path: &Path,
    options: &LoadOptions,
    report: &mut MeshReport,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<Vec<Mesh>, MeshError> {
    let mesh_count = merged.len();
    let mut meshes = Vec::with_capacity(merged.len());
    for (finished, (part, subs)) in merged.into_iter().enumerate() {
        progress(LoadProgress {
            stage: LoadStage::Tangents,
            fraction: finished as f32 / mesh_count.max(1) as f32,
        });
        if part.verts.len() > u32::MAX as usize / 2 {
            return Err(MeshError::TooLarge {
                path: path.to_path_buf(),
                count: part.verts.len(),
            });
        }
        let normals = part.normals;
        let (mesh, ts) = build::finish(
            part.name,
            part.verts,
            part.indices,
            subs,
            part.colors,
            part.has_uvs,
            options.tangents,
        );
        if let Some(ts) = &ts {
            report.degenerate_uv_faces += ts.degenerate_uv_triangles;
            report.mirrored_vertices += ts.mirrored_vertices;
            report.tangent_fallbacks += ts.fixed();
            report.tangent_split_vertices += ts.split_vertices;
            if ts.unsolved_corners > 0 {
                report.warnings.push(format!(
                    "mesh '{}': MikkTSpace left {} corner(s) without a tangent; fixed up",
                    mesh.name, ts.unsolved_corners
                ));
            }
        }
        if !mesh.has_uvs {
            report.warnings.push(format!(
                "mesh '{}' has no texture coordinates: usable for flat shading only, no tangents",
                mesh.name
            ));
        }
        report.meshes.push(MeshSummary {
            name: mesh.name.clone(),
            vertices: mesh.vertices.len(),
            triangles: mesh.triangle_count(),
            submesh_materials: mesh.submeshes.iter().map(|s| s.material).collect(),
            has_uvs: mesh.has_uvs,
            has_tangents: mesh.has_tangents,
            has_colors: mesh.colors.is_some(),
            normals,
            tangents_from_file: false,
        });
        meshes.push(mesh);
    }
    progress(LoadProgress {
        stage: LoadStage::Tangents,
        fraction: 1.0,
    });
    Ok(meshes)
}

/// The report's counts of faces dropped, primitives stripped and text repaired (only those
/// that happened).
fn count_repairs(report: &mut MeshReport, st: &text::PreStats, bst: &build::BuildStats) {
    let put = |m: &mut BTreeMap<String, usize>, k: &str, v: usize| {
        if v > 0 {
            m.insert(k.to_owned(), v);
        }
    };
    let dropped = [
        (
            "fewer than 3 vertices",
            bst.dropped_too_few + st.empty_faces,
        ),
        ("non-finite position", bst.dropped_non_finite),
    ];
    for (k, v) in dropped {
        put(&mut report.faces_dropped, k, v);
    }
    let stripped = [
        ("'l' polylines", st.lines_stripped),
        ("'p' points", st.points_stripped),
        ("'v' w components", st.w_components_stripped),
        ("empty 'usemtl'", st.empty_usemtl),
    ];
    for (k, v) in stripped {
        put(&mut report.stripped, k, v);
    }
    let fixed = [
        ("byte order mark", usize::from(st.text.bom)),
        ("invalid UTF-8 replaced", usize::from(st.text.invalid_utf8)),
        ("CR line ends", st.text.cr_line_ends),
        ("line continuations", st.text.continuations),
        ("one-value 'vt' padded", st.short_vt_padded),
        ("texture coordinates non-finite", bst.texcoord_fixups),
        ("vertex colours non-finite", bst.color_fixups),
    ];
    for (k, v) in fixed {
        put(&mut report.text_fixes, k, v);
    }
}

/// The pre-pass's and the builder's repairs in words, in the order the report lists them.
fn repair_warnings(st: &text::PreStats, bst: &build::BuildStats) -> Vec<String> {
    let mut warnings: Vec<String> = st.warnings.clone();
    if st.w_components_stripped > 0 {
        warnings.push(format!(
            "{} 'v' line(s) had a 4th (w) component; it was ignored, not divided through",
            st.w_components_stripped
        ));
    }
    if st.lines_stripped + st.points_stripped > 0 {
        warnings.push(format!(
            "{} 'l' and {} 'p' primitive(s) ignored (not surfaces)",
            st.lines_stripped, st.points_stripped
        ));
    }
    if st.mixed_vt_faces > 0 {
        warnings.push(format!(
            "{} face(s) have texture coordinates on some corners only; treated as having none",
            st.mixed_vt_faces
        ));
    }
    if st.mixed_vn_faces > 0 {
        warnings.push(format!(
            "{} face(s) have normals on some corners only; normals regenerated",
            st.mixed_vn_faces
        ));
    }
    if bst.dropped_non_finite > 0 {
        warnings.push(format!(
            "{} face(s) dropped: they use a non-finite (nan/inf/overflowing) position",
            bst.dropped_non_finite
        ));
    }
    warnings
}

/// What the MTL libraries said: repeated libraries, their own warnings, and maps that do not
/// exist.
fn library_warnings(log: &mtl::MtlLog, materials: &[MaterialDesc]) -> Vec<String> {
    let mut warnings = Vec::new();
    if log.repeats > 0 {
        warnings.push(format!(
            "{} repeated mtllib line(s): each material library is read once",
            log.repeats
        ));
    }
    warnings.extend(log.warnings.iter().cloned());
    for m in materials {
        for (slot, t) in [
            ("map_Kd", &m.albedo_map),
            ("normal map", &m.normal_map),
            ("height map", &m.height_map),
        ] {
            if let Some(t) = t
                && !t.exists
            {
                warnings.push(format!(
                    "material '{}': {slot} {} does not exist",
                    m.name,
                    t.path.display()
                ));
            }
        }
    }
    warnings
}

/// Why a file gave no triangles, from what the report says was dropped or stripped.
fn why_empty(report: &MeshReport, pre: &PreObj<'_>) -> String {
    let mut why = Vec::new();
    if pre.faces.is_empty() && pre.stats.empty_faces == 0 {
        why.push("the file has no faces".to_owned());
    }
    for (k, v) in &report.faces_dropped {
        why.push(format!("{v} face(s) dropped ({k})"));
    }
    for (k, v) in &report.stripped {
        if k.starts_with("'l'") || k.starts_with("'p'") {
            why.push(format!("{v} {k} ignored"));
        }
    }
    why.join("; ")
}
