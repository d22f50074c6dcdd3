//! The load report: what was loaded, what was dropped or repaired, and why.

use std::collections::BTreeMap;
use std::fmt;
use std::path::PathBuf;

use serde::Serialize;

use crate::{Aabb, MaterialDesc};

/// Where a mesh's normals came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum NormalSource {
    /// `vn` data in the file.
    File,
    /// Generated: angle-weighted smooth within a smoothing group (`s N`), flat for `s off`
    /// (the OBJ default).
    Generated,
}

/// One mesh of the scene.
#[derive(Clone, Debug, Serialize)]
pub struct MeshSummary {
    /// Object/group name.
    pub name: String,
    /// Vertices after welding.
    pub vertices: usize,
    /// Triangles.
    pub triangles: usize,
    /// Material of each submesh (index into the scene's materials).
    pub submesh_materials: Vec<Option<usize>>,
    /// Whether the mesh has texture coordinates.
    pub has_uvs: bool,
    /// Whether tangents were computed from UVs.
    pub has_tangents: bool,
    /// Whether vertex colours were present.
    pub has_colors: bool,
    /// Where the normals came from.
    pub normals: NormalSource,
    /// Whether the tangents are the file's own (glTF `TANGENT`) rather than generated.
    pub tangents_from_file: bool,
}

/// Everything `load_obj` noticed. `Display` gives a human-readable text, `Serialize` JSON.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MeshReport {
    /// The OBJ file.
    pub file: PathBuf,
    /// Vertices over all meshes.
    pub vertex_count: usize,
    /// Triangles over all meshes.
    pub triangle_count: usize,
    /// Per mesh.
    pub meshes: Vec<MeshSummary>,
    /// Materials, with each texture's resolved path and whether it exists.
    pub materials: Vec<MaterialDesc>,
    /// The MTL files the OBJ's `mtllib` lines named (resolved; read or not), in order.
    pub mtl_files: Vec<PathBuf>,
    /// Faces dropped, by reason.
    pub faces_dropped: BTreeMap<String, usize>,
    /// Lines removed before parsing, by kind (`l`, `p`, `v` w component, empty `usemtl`, ...).
    pub stripped: BTreeMap<String, usize>,
    /// Text repairs (BOM, CR line ends, continuations, invalid UTF-8).
    pub text_fixes: BTreeMap<String, usize>,
    /// Polygons whose ear clipping failed the area check (fan used instead).
    pub triangulation_fallbacks: usize,
    /// Polygons with zero area.
    pub degenerate_polygons: usize,
    /// Polygons with more corners than ear clipping takes (fan used, so loading stays linear).
    pub capped_polygons: usize,
    /// Triangles with zero area (kept; they render as nothing).
    pub zero_area_triangles: usize,
    /// Triangles whose UVs span zero area.
    pub degenerate_uv_faces: usize,
    /// Vertices with a mirrored UV frame (`w = -1`).
    pub mirrored_vertices: usize,
    /// Vertices whose tangent was degenerate and fixed up (neighbour or fallback).
    pub tangent_fallbacks: usize,
    /// Vertices MikkTSpace split because their corners got different frames.
    pub tangent_split_vertices: usize,
    /// Normals that had to be replaced (zero/non-finite in the file, or only on slivers).
    pub normal_fixups: usize,
    /// Tangent method used, if any.
    pub tangent_method: Option<crate::TangentMethod>,
    /// Bounding box of all meshes.
    pub bounds: Aabb,
    /// Human-readable warnings.
    pub warnings: Vec<String>,
}

impl MeshReport {
    /// Sets the vertex and triangle totals and the bounds from the finished meshes.
    pub(crate) fn count(&mut self, meshes: &[crate::Mesh]) {
        self.vertex_count = meshes.iter().map(|m| m.vertices.len()).sum();
        self.triangle_count = meshes.iter().map(crate::Mesh::triangle_count).sum();
        self.bounds = meshes
            .iter()
            .map(crate::Mesh::bounds)
            .reduce(|a, b| a.union(&b))
            .unwrap_or_default();
    }

    /// Total faces dropped.
    pub fn faces_dropped_total(&self) -> usize {
        self.faces_dropped.values().sum()
    }
}

fn map_line(f: &mut fmt::Formatter<'_>, title: &str, m: &BTreeMap<String, usize>) -> fmt::Result {
    if m.is_empty() {
        return writeln!(f, "{title}: none");
    }
    let parts: Vec<String> = m.iter().map(|(k, v)| format!("{v} {k}")).collect();
    writeln!(f, "{title}: {}", parts.join(", "))
}

impl fmt::Display for MeshReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(f, "file: {}", self.file.display())?;
        writeln!(
            f,
            "{} mesh(es), {} vertices, {} triangles, {} material(s)",
            self.meshes.len(),
            self.vertex_count,
            self.triangle_count,
            self.materials.len()
        )?;
        writeln!(
            f,
            "bounds: min [{:.4}, {:.4}, {:.4}] max [{:.4}, {:.4}, {:.4}]",
            self.bounds.min[0],
            self.bounds.min[1],
            self.bounds.min[2],
            self.bounds.max[0],
            self.bounds.max[1],
            self.bounds.max[2]
        )?;
        for m in &self.meshes {
            writeln!(
                f,
                "  mesh '{}': {} vertices, {} triangles, {} submesh(es), uvs: {}, tangents: {}, colours: {}, normals: {:?}",
                m.name,
                m.vertices,
                m.triangles,
                m.submesh_materials.len(),
                if m.has_uvs {
                    "yes"
                } else {
                    "no (flat shading only)"
                },
                match (m.has_tangents, m.tangents_from_file) {
                    (true, true) => "from the file",
                    (true, false) => "yes",
                    (false, _) => "no",
                },
                if m.has_colors { "yes" } else { "no" },
                m.normals
            )?;
        }
        for mat in &self.materials {
            writeln!(
                f,
                "  material '{}': Kd {:?}, Ns {}",
                mat.name, mat.diffuse, mat.shininess
            )?;
            for (slot, t) in [
                ("albedo", &mat.albedo_map),
                ("normal", &mat.normal_map),
                ("height", &mat.height_map),
            ] {
                if let Some(t) = t {
                    writeln!(
                        f,
                        "    {slot}: {} ({}{})",
                        t.path.display(),
                        if t.exists { "exists" } else { "MISSING" },
                        if t.bump_multiplier != 1.0 {
                            format!(", -bm {}", t.bump_multiplier)
                        } else if t.normal_scale != 1.0 {
                            format!(", scale {}", t.normal_scale)
                        } else {
                            String::new()
                        }
                    )?;
                }
            }
            let r = &mat.relief;
            if r.scale.is_some() || r.bias.is_some() || r.method.is_some() {
                let show =
                    |v: Option<f32>| v.map_or_else(|| "settings".to_owned(), |v| v.to_string());
                writeln!(
                    f,
                    "    relief: scale {}, bias {}, method {}",
                    show(r.scale),
                    show(r.bias),
                    r.method.as_deref().unwrap_or("settings")
                )?;
            }
        }
        map_line(f, "faces dropped", &self.faces_dropped)?;
        map_line(f, "stripped before parsing", &self.stripped)?;
        map_line(f, "text repairs", &self.text_fixes)?;
        writeln!(
            f,
            "polygons: {} triangulation fallback(s), {} degenerate, {} over {} corners (fanned); {} zero-area triangle(s)",
            self.triangulation_fallbacks,
            self.degenerate_polygons,
            self.capped_polygons,
            crate::triangulate::MAX_EAR_CLIP_CORNERS,
            self.zero_area_triangles
        )?;
        match self.tangent_method {
            Some(m) => writeln!(
                f,
                "tangents ({m:?}): {} degenerate-UV face(s), {} mirrored vertices, {} fixed up, {} split",
                self.degenerate_uv_faces,
                self.mirrored_vertices,
                self.tangent_fallbacks,
                self.tangent_split_vertices
            )?,
            None => writeln!(f, "tangents: not computed")?,
        }
        writeln!(f, "normal fix-ups: {}", self.normal_fixups)?;
        if self.warnings.is_empty() {
            writeln!(f, "warnings: none")?;
        } else {
            writeln!(f, "warnings:")?;
            for w in &self.warnings {
                writeln!(f, "  - {w}")?;
            }
        }
        Ok(())
    }
}
