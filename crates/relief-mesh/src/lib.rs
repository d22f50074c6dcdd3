//! relief-mesh turns Wavefront OBJ/MTL files (and a few procedural shapes) into indexed
//! triangle meshes with complete tangent frames, on the CPU: it owns text normalisation,
//! parsing through `tobj`, triangulation, normal and tangent generation (MikkTSpace or a fast
//! approximation, always followed by one fix-up pass), material descriptions with resolved
//! texture paths, and a report of everything it dropped or repaired. It must never know
//! about wgpu, GPUs, texture pixels or shaders: its output is plain vertex/index data in one
//! fixed convention (right-handed, Y up, UVs in texture space with the origin top-left,
//! tangent along +u, `w` = bitangent sign with the bitangent pointing along OBJ +v).

mod build;
pub mod displace;
mod error;
mod mtl;
mod report;
pub mod shapes;
mod tangents;
mod text;
mod triangulate;
mod writer;

use std::cell::RefCell;
use std::collections::BTreeMap;
use std::ops::Range;
use std::path::Path;

use serde::Serialize;

pub use error::MeshError;
pub use mtl::{MaterialDesc, TextureRef};
pub use report::{MeshReport, MeshSummary, NormalSource};
pub use tangents::{TangentMethod, TangentStats, generate_tangents};

/// One vertex as the renderer uploads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct Vertex {
    /// Object-space position.
    pub position: [f32; 3],
    /// Unit normal.
    pub normal: [f32; 3],
    /// Texture-space UV: origin top-left, `v` down.
    pub uv: [f32; 2],
    /// Unit tangent (direction of increasing `u`) and `w` = ±1, the bitangent sign:
    /// bitangent = `w * cross(normal, tangent.xyz)` = direction of increasing OBJ `v`.
    pub tangent: [f32; 4],
}

/// A range of [`Mesh::indices`] drawn with one material.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Submesh {
    /// Index into [`ObjScene::materials`], `None` when the face had no (known) material.
    pub material: Option<usize>,
    /// Range into [`Mesh::indices`] (a multiple of 3 long).
    pub indices: Range<u32>,
}

/// An axis-aligned bounding box. An empty set of points gives all zeros.
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize)]
pub struct Aabb {
    /// Minimum corner.
    pub min: [f32; 3],
    /// Maximum corner.
    pub max: [f32; 3],
}

impl Aabb {
    /// The box around `points` (all zeros when there are none).
    pub fn from_points<'a>(points: impl IntoIterator<Item = &'a [f32; 3]>) -> Aabb {
        let mut min = [f32::INFINITY; 3];
        let mut max = [f32::NEG_INFINITY; 3];
        let mut any = false;
        for p in points {
            any = true;
            for k in 0..3 {
                min[k] = min[k].min(p[k]);
                max[k] = max[k].max(p[k]);
            }
        }
        if any {
            Aabb { min, max }
        } else {
            Aabb::default()
        }
    }

    /// The box around both.
    pub fn union(&self, other: &Aabb) -> Aabb {
        Aabb::from_points([&self.min, &self.max, &other.min, &other.max])
    }
}

/// An indexed triangle mesh.
#[derive(Clone, Debug, PartialEq)]
pub struct Mesh {
    /// Object/group name.
    pub name: String,
    /// Welded vertices.
    pub vertices: Vec<Vertex>,
    /// Triangle list, counter-clockwise seen from the front.
    pub indices: Vec<u32>,
    /// Per-material ranges of `indices`, covering it.
    pub submeshes: Vec<Submesh>,
    /// Per-vertex colours (`v x y z r g b`), if the file had them.
    pub colors: Option<Vec<[f32; 3]>>,
    /// Whether `uv` is real. Without UVs the mesh is for flat shading only.
    pub has_uvs: bool,
    /// Whether `tangent` was computed from UVs (otherwise it is an arbitrary valid frame).
    pub has_tangents: bool,
}

impl Mesh {
    /// Bounding box of the vertices.
    pub fn bounds(&self) -> Aabb {
        Aabb::from_points(self.vertices.iter().map(|v| &v.position))
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.indices.len() / 3
    }
}

/// How [`load_obj`] processes the file.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Tangent method; `None` = don't compute (frames are then arbitrary but valid).
    pub tangents: Option<TangentMethod>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            tangents: Some(TangentMethod::MikkTSpace),
        }
    }
}

/// Everything loaded from one OBJ file.
#[derive(Clone, Debug)]
pub struct ObjScene {
    /// One mesh per OBJ object/group (consecutive `usemtl` parts merged into submeshes).
    pub meshes: Vec<Mesh>,
    /// Materials of all `mtllib` files, in load order.
    pub materials: Vec<MaterialDesc>,
    /// What was loaded, dropped and repaired.
    pub report: MeshReport,
}

/// Loads an OBJ file and its MTL libraries.
pub fn load_obj(path: &Path, options: &LoadOptions) -> Result<ObjScene, MeshError> {
    load_obj_with_progress(path, options, &mut |_| {})
}

/// A stage of [`load_obj_with_progress`], in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum LoadStage {
    /// Reading the file's bytes.
    Reading,
    /// Normalising the text and parsing it (MTL libraries are read on the way).
    Parsing,
    /// Triangulating and welding faces, and computing normals.
    Building,
    /// Generating tangent frames and finishing the meshes.
    Tangents,
}

impl LoadStage {
    /// The stage's name as a progress line shows it ("parsing").
    pub fn label(self) -> &'static str {
        match self {
            LoadStage::Reading => "reading",
            LoadStage::Parsing => "parsing",
            LoadStage::Building => "building",
            LoadStage::Tangents => "tangents",
        }
    }
}

/// How far [`load_obj_with_progress`] is: a stage and the fraction of it done (0 to 1).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoadProgress {
    /// The stage running.
    pub stage: LoadStage,
    /// The fraction of the stage done, 0 to 1; each stage reports 0 when it starts and 1 when it
    /// ends.
    pub fraction: f32,
}

/// Bytes of OBJ text parsed between two parsing reports: coarse enough that reporting costs
/// nothing measurable (one comparison per line), fine enough for a smooth bar.
pub const PROGRESS_BYTES: usize = 64 * 1024;

/// [`load_obj`] that tells `progress` how far it is: each stage of [`LoadStage`] at its start
/// and end, parsing also every [`PROGRESS_BYTES`] of text, tangents after each mesh.
pub fn load_obj_with_progress(
    path: &Path,
    options: &LoadOptions,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<ObjScene, MeshError> {
    progress(LoadProgress {
        stage: LoadStage::Reading,
        fraction: 0.0,
    });
    // Bounded: a FIFO, a device or a huge file is refused before anything is read.
    let bytes = relief_fs::read(path, relief_fs::Limit::Mesh)?;
    progress(LoadProgress {
        stage: LoadStage::Reading,
        fraction: 1.0,
    });
    load_bytes(&bytes, path, options, progress)
}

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

/// Loads OBJ text. `path` is where the text notionally lives: it names the file in errors and
/// its folder is where `mtllib` files are looked up.
pub fn load_obj_from_str(
    text: &str,
    path: &Path,
    options: &LoadOptions,
) -> Result<ObjScene, MeshError> {
    load_obj_from_bytes(text.as_bytes(), path, options)
}

/// Like [`load_obj_from_str`], for bytes that may not be valid UTF-8.
pub fn load_obj_from_bytes(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
) -> Result<ObjScene, MeshError> {
    load_bytes(bytes, path, options, &mut |_| {})
}

fn load_bytes(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<ObjScene, MeshError> {
    let base_dir = path.parent().unwrap_or(Path::new("")).to_path_buf();
    let no_geometry = |reason: String| MeshError::NoGeometry {
        path: path.to_path_buf(),
        reason,
    };
    if bytes.iter().all(|b| b.is_ascii_whitespace()) {
        return Err(no_geometry("the file is empty".into()));
    }
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 0.0,
    });
    let pre = text::preprocess_obj(bytes, path, &base_dir)?;
    let log = RefCell::new(mtl::MtlLog::default());
    let topts = tobj::LoadOptions {
        triangulate: false,
        single_index: false,
        ignore_points: false,
        ignore_lines: false,
    };
    let mut reader = CountingReader::new(pre.text.as_bytes(), &mut *progress);
    let parsed = tobj::load_obj_buf(&mut reader, &topts, |p| mtl::load_mtl(&base_dir, p, &log));
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 1.0,
    });
    let (models, mats) = parsed.map_err(|e| MeshError::Parse {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    let log = log.into_inner();
    let tobj_mats = mats.unwrap_or_default();
    let materials = mtl::convert(&tobj_mats, &log, &base_dir);

    // Match tobj's faces with the pre-pass records (1:1 in file order).
    let face_count = |m: &tobj::Model| {
        if m.mesh.face_arities.is_empty() {
            m.mesh.indices.len() / 3
        } else {
            m.mesh.face_arities.len()
        }
    };
    let total: usize = models.iter().map(face_count).sum();
    let infos_ok = total == pre.faces.len();
    let mut bst = build::BuildStats::default();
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
        parts.push(build::build_part(m, infos, &mut bst));
    }
    let merged = build::merge_parts(parts);
    progress(LoadProgress {
        stage: LoadStage::Building,
        fraction: 1.0,
    });
    let mesh_count = merged.len();

    let mut report = MeshReport {
        file: path.to_path_buf(),
        materials: materials.clone(),
        mtl_files: log.requested.clone(),
        tangent_method: options.tangents,
        ..MeshReport::default()
    };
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
        });
        meshes.push(mesh);
    }
    progress(LoadProgress {
        stage: LoadStage::Tangents,
        fraction: 1.0,
    });
    report.vertex_count = meshes.iter().map(|m| m.vertices.len()).sum();
    report.triangle_count = meshes.iter().map(Mesh::triangle_count).sum();
    report.bounds = meshes
        .iter()
        .map(Mesh::bounds)
        .reduce(|a, b| a.union(&b))
        .unwrap_or_default();
    report.triangulation_fallbacks = bst.fan_fallbacks;
    report.capped_polygons = bst.capped_polygons;
    report.degenerate_polygons = bst.degenerate_polygons;
    report.zero_area_triangles = bst.zero_area_triangles;
    report.normal_fixups = bst.normal_fixups;

    let st = &pre.stats;
    let put = |m: &mut BTreeMap<String, usize>, k: &str, v: usize| {
        if v > 0 {
            m.insert(k.to_owned(), v);
        }
    };
    put(
        &mut report.faces_dropped,
        "fewer than 3 vertices",
        bst.dropped_too_few + st.empty_faces,
    );
    put(
        &mut report.faces_dropped,
        "non-finite position",
        bst.dropped_non_finite,
    );
    put(&mut report.stripped, "'l' polylines", st.lines_stripped);
    put(&mut report.stripped, "'p' points", st.points_stripped);
    put(
        &mut report.stripped,
        "'v' w components",
        st.w_components_stripped,
    );
    put(&mut report.stripped, "empty 'usemtl'", st.empty_usemtl);
    put(
        &mut report.text_fixes,
        "byte order mark",
        usize::from(st.text.bom),
    );
    put(
        &mut report.text_fixes,
        "invalid UTF-8 replaced",
        usize::from(st.text.invalid_utf8),
    );
    put(&mut report.text_fixes, "CR line ends", st.text.cr_line_ends);
    put(
        &mut report.text_fixes,
        "line continuations",
        st.text.continuations,
    );
    put(
        &mut report.text_fixes,
        "one-value 'vt' padded",
        st.short_vt_padded,
    );
    put(
        &mut report.text_fixes,
        "texture coordinates non-finite",
        bst.texcoord_fixups,
    );
    put(
        &mut report.text_fixes,
        "vertex colours non-finite",
        bst.color_fixups,
    );
    let mut warnings = std::mem::take(&mut report.warnings);
    warnings.extend(st.warnings.iter().cloned());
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
    warnings.extend(bst.warnings);
    if log.repeats > 0 {
        warnings.push(format!(
            "{} repeated mtllib line(s): each material library is read once",
            log.repeats
        ));
    }
    warnings.extend(log.warnings);
    for m in &materials {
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
    report.warnings = warnings;

    if report.triangle_count == 0 {
        let mut why = Vec::new();
        if pre.faces.is_empty() && st.empty_faces == 0 {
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
        return Err(no_geometry(why.join("; ")));
    }
    for w in &report.warnings {
        log::warn!("{}: {w}", path.display());
    }
    Ok(ObjScene {
        meshes,
        materials,
        report,
    })
}

#[cfg(test)]
mod tests;
