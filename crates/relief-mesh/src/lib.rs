//! relief-mesh turns Wavefront OBJ/MTL files, glTF 2.0 files (`.gltf`, `.glb`) and a few
//! procedural shapes into indexed triangle meshes with complete tangent frames, on the CPU: it
//! owns text normalisation, parsing through `tobj` and `gltf`, bounded reads of glTF buffers
//! and accessors, triangulation, normal and tangent generation (MikkTSpace or a fast
//! approximation, always followed by one fix-up pass), material descriptions with resolved
//! texture paths (or a glTF file's embedded, still encoded images), and a report of everything
//! it dropped or repaired. It must never know
//! about wgpu, GPUs, texture pixels or shaders: its output is plain vertex/index data in one
//! fixed convention (right-handed, Y up, UVs in texture space with the origin top-left,
//! tangent along +u, `w` = bitangent sign with the bitangent pointing along OBJ +v).

mod build;
pub mod displace;
mod error;
mod gltf;
mod load;
mod mtl;
mod report;
pub mod shapes;
mod tangents;
mod text;
mod triangulate;
mod writer;

use std::ops::Range;
use std::path::Path;

use serde::Serialize;

pub use error::MeshError;
pub use gltf::{GltfWriteOptions, MAX_TRIANGLES, MAX_VERTICES, glb_from_gltf};
pub use mtl::{MaterialDesc, ReliefParams, TextureRef};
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

    /// Whether the surface is closed: every edge, by its end positions (vertices split for
    /// normals or UVs count as one point), is shared by exactly two triangles that run along it
    /// in opposite directions. From outside a closed surface its back faces are always hidden
    /// by its front faces. Degenerate edges (both ends at one point) are skipped.
    pub fn is_closed(&self) -> bool {
        let key = |i: u32| {
            self.vertices
                .get(i as usize)
                .map(|v| v.position.map(f32::to_bits))
        };
        let mut edges: std::collections::HashMap<([u32; 3], [u32; 3]), (u32, u32)> =
            std::collections::HashMap::new();
        for triangle in self.indices.chunks_exact(3) {
            for (a, b) in [(0, 1), (1, 2), (2, 0)] {
                let (Some(p), Some(q)) = (key(triangle[a]), key(triangle[b])) else {
                    return false;
                };
                if p == q {
                    continue;
                }
                // Counted per direction: (p → q uses with p < q, the reverse uses).
                let entry = edges.entry((p.min(q), p.max(q))).or_default();
                if p < q {
                    entry.0 += 1;
                } else {
                    entry.1 += 1;
                }
            }
        }
        !edges.is_empty() && edges.values().all(|&uses| uses == (1, 1))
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
    let bytes = read_mesh_file(path, progress)?;
    load::load_bytes(&bytes, path, options, progress)
}

/// A mesh file's bytes, read as the [`LoadStage::Reading`] stage. Bounded: a FIFO, a device or
/// a huge file is refused before anything is read.
fn read_mesh_file(
    path: &Path,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<Vec<u8>, MeshError> {
    progress(LoadProgress {
        stage: LoadStage::Reading,
        fraction: 0.0,
    });
    let bytes = relief_fs::read(path, relief_fs::Limit::Mesh)?;
    progress(LoadProgress {
        stage: LoadStage::Reading,
        fraction: 1.0,
    });
    Ok(bytes)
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
    load::load_bytes(bytes, path, options, &mut |_| {})
}

/// Whether `path` names a glTF file (`.gltf` or `.glb`, any case) rather than an OBJ.
pub fn is_gltf(path: &Path) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("gltf") || e.eq_ignore_ascii_case("glb"))
}

/// Loads a glTF 2.0 file (`.gltf` with external or `data:` buffers and images, or `.glb`):
/// the meshes of its scene's nodes with their transforms baked into the vertices, its
/// materials, and a report, as [`load_obj`] gives for an OBJ.
pub fn load_gltf(path: &Path, options: &LoadOptions) -> Result<ObjScene, MeshError> {
    let bytes = read_mesh_file(path, &mut |_| {})?;
    gltf::load_bytes(&bytes, path, options, &mut |_| {})
}

/// [`load_gltf`] on bytes already read; `path` names the file in errors and its folder is
/// where external buffers and images are looked up.
pub fn load_gltf_from_bytes(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
) -> Result<ObjScene, MeshError> {
    gltf::load_bytes(bytes, path, options, &mut |_| {})
}

/// Loads a mesh file by its extension: glTF for `.gltf` / `.glb` ([`is_gltf`]), OBJ otherwise,
/// reporting progress as [`load_obj_with_progress`] does.
pub fn load_mesh_file_with_progress(
    path: &Path,
    options: &LoadOptions,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<ObjScene, MeshError> {
    let bytes = read_mesh_file(path, progress)?;
    if is_gltf(path) {
        gltf::load_bytes(&bytes, path, options, progress)
    } else {
        load::load_bytes(&bytes, path, options, progress)
    }
}

#[cfg(test)]
mod tests;
