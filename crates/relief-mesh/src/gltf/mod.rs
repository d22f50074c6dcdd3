//! glTF 2.0 (`.gltf` with external or `data:` buffers and images, and `.glb`) → the same
//! [`ObjScene`] the OBJ loader gives: meshes in relief's vertex convention, materials as
//! [`crate::MaterialDesc`]s and a [`MeshReport`].
//!
//! The `gltf` crate parses and validates the JSON; everything it would read itself is read here
//! instead, bounded: buffers through relief-fs (within the folder of the file, see
//! [`uri`]), every accessor checked against its buffer before it is read, and every vertex and
//! triangle counted against [`MAX_VERTICES`] and [`MAX_TRIANGLES`] before it is allocated.

mod accessor;
mod material;
mod nodes;
mod primitive;
mod uri;
mod writer;

#[cfg(test)]
mod tests;

use std::path::Path;

use crate::{
    LoadOptions, LoadProgress, LoadStage, Mesh, MeshError, MeshReport, MeshSummary, NormalSource,
    ObjScene,
};
use accessor::Buffers;
pub use writer::{GltfWriteOptions, glb_from_gltf};

/// The most vertices one glTF file may bake into its meshes, instances by several nodes
/// counted each time (about 1.5 GiB of vertex data).
pub const MAX_VERTICES: usize = 1 << 25;
/// The most triangles one glTF file may bake into its meshes.
pub const MAX_TRIANGLES: usize = 1 << 25;

/// The size of a GLB header: magic, version, length.
const GLB_HEADER: usize = 12;

fn syntax(path: &Path, message: impl Into<String>) -> MeshError {
    MeshError::GltfSyntax {
        path: path.to_owned(),
        message: message.into(),
    }
}

/// Whether a file is binary glTF by its name (`.glb`) or content (the `glTF` magic).
fn is_glb(path: &Path, bytes: &[u8]) -> bool {
    bytes.starts_with(b"glTF")
        || path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("glb"))
}

/// The GLB header checked before the `gltf` crate reads the chunks: it trusts the length field.
fn check_glb_header(path: &Path, bytes: &[u8]) -> Result<(), MeshError> {
    if bytes.len() < GLB_HEADER || !bytes.starts_with(b"glTF") {
        return Err(syntax(
            path,
            format!(
                "a .glb starts with a 12-byte header beginning \"glTF\"; this file has {} bytes{}",
                bytes.len(),
                if bytes.starts_with(b"glTF") {
                    ""
                } else {
                    " and no such magic"
                }
            ),
        ));
    }
    let word =
        |at: usize| u32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]);
    let (version, length) = (word(4), word(8) as usize);
    if version != 2 {
        return Err(syntax(
            path,
            format!("GLB version {version}; relief reads version 2"),
        ));
    }
    if length < GLB_HEADER || length > bytes.len() {
        return Err(syntax(
            path,
            format!(
                "truncated: the GLB header says {length} bytes, the file has {}",
                bytes.len()
            ),
        ));
    }
    Ok(())
}

/// Every buffer's bytes: the GLB's BIN chunk, a `data:` URI, or a file beside the glTF file,
/// at least as long as the file declares, all together within the buffer file limit.
fn load_buffers<'p>(
    path: &'p Path,
    document: &gltf::Document,
    mut blob: Option<Vec<u8>>,
) -> Result<Buffers<'p>, MeshError> {
    let limit = relief_fs::Limit::Buffer.bytes();
    let mut total: u64 = 0;
    let mut data = Vec::new();
    for buffer in document.buffers() {
        let what = format!("buffer {}", buffer.index());
        let bytes = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| MeshError::GltfData {
                path: path.to_owned(),
                what: what.clone(),
                problem: "is the GLB's BIN chunk, which the file lacks (or another buffer took)"
                    .into(),
            })?,
            gltf::buffer::Source::Uri(uri) => match uri::resolve(path, &what, uri)? {
                uri::Resolved::Bytes(bytes) => bytes,
                uri::Resolved::File(file) => relief_fs::read(&file, relief_fs::Limit::Buffer)
                    .map_err(|error| MeshError::GltfUri {
                        path: path.to_owned(),
                        what: what.clone(),
                        uri: uri::shown(uri),
                        problem: error.to_string(),
                    })?,
            },
        };
        if bytes.len() < buffer.length() {
            return Err(MeshError::GltfData {
                path: path.to_owned(),
                what,
                problem: format!(
                    "has {} bytes; the file declares byteLength {}",
                    bytes.len(),
                    buffer.length()
                ),
            });
        }
        total = total.saturating_add(bytes.len() as u64);
        if total > limit {
            return Err(MeshError::GltfData {
                path: path.to_owned(),
                what,
                problem: format!(
                    "brings the buffers to {total} bytes, over the {limit}-byte limit for buffers (set RELIEF_MAX_FILE_BYTES to change it)"
                ),
            });
        }
        data.push(bytes);
    }
    Ok(Buffers { path, data })
}

/// Loads glTF or GLB bytes; `path` names the file in errors and its folder holds the buffers
/// and images it names.
pub(crate) fn load_bytes(
    bytes: &[u8],
    path: &Path,
    options: &LoadOptions,
    progress: &mut dyn FnMut(LoadProgress),
) -> Result<ObjScene, MeshError> {
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 0.0,
    });
    if is_glb(path, bytes) {
        check_glb_header(path, bytes)?;
    }
    let gltf = gltf::Gltf::from_slice(bytes).map_err(|e| syntax(path, e.to_string()))?;
    let gltf::Gltf { document, blob } = gltf;
    let buffers = load_buffers(path, &document, blob)?;
    let materials = material::convert(&buffers, &document)?;
    progress(LoadProgress {
        stage: LoadStage::Parsing,
        fraction: 1.0,
    });
    progress(LoadProgress {
        stage: LoadStage::Building,
        fraction: 0.0,
    });
    let mut budget = primitive::Budget {
        vertices: MAX_VERTICES,
        triangles: MAX_TRIANGLES,
    };
    let walk_options = nodes::WalkOptions {
        uv_transforms: &materials.uv_transforms,
        tangents: options.tangents,
    };
    let walked = nodes::walk(&buffers, &document, &walk_options, &mut budget)?;
    progress(LoadProgress {
        stage: LoadStage::Tangents,
        fraction: 1.0,
    });
    let mut report = MeshReport {
        file: path.to_owned(),
        materials: materials.descs.clone(),
        tangent_method: options.tangents,
        warnings: materials.warnings,
        ..MeshReport::default()
    };
    let meshes = summarise(walked, &mut report, path)?;
    for w in &report.warnings {
        log::warn!("{}: {w}", path.display());
    }
    Ok(ObjScene {
        meshes,
        materials: materials.descs,
        report,
    })
}

/// The report's counts and per-mesh lines from what the walk built; an error when nothing is
/// left to draw.
fn summarise(
    walked: nodes::Walked,
    report: &mut MeshReport,
    path: &Path,
) -> Result<Vec<Mesh>, MeshError> {
    for p in &walked.primitives {
        if let Some(ts) = &p.stats {
            report.degenerate_uv_faces += ts.degenerate_uv_triangles;
            report.tangent_fallbacks += ts.fixed();
            report.tangent_split_vertices += ts.split_vertices;
        }
        report.tangent_fallbacks += p.tangent_fixups;
        if p.dropped_non_finite > 0 {
            *report
                .faces_dropped
                .entry("non-finite position".into())
                .or_default() += p.dropped_non_finite;
        }
    }
    if walked.skipped_primitives > 0 {
        report.warnings.push(format!(
            "{} primitive(s) without triangles (points, lines, or no POSITION) ignored",
            walked.skipped_primitives
        ));
    }
    let mut meshes = Vec::with_capacity(walked.meshes.len());
    for (mesh, file_tangents, file_normals) in walked.meshes {
        if !mesh.has_uvs {
            report.warnings.push(format!(
                "mesh '{}' has no texture coordinates: usable for flat shading only, no tangents",
                mesh.name
            ));
        }
        report.mirrored_vertices += mesh.vertices.iter().filter(|v| v.tangent[3] < 0.0).count();
        report.meshes.push(MeshSummary {
            name: mesh.name.clone(),
            vertices: mesh.vertices.len(),
            triangles: mesh.triangle_count(),
            submesh_materials: mesh.submeshes.iter().map(|s| s.material).collect(),
            has_uvs: mesh.has_uvs,
            has_tangents: mesh.has_tangents,
            has_colors: false,
            normals: if file_normals {
                NormalSource::File
            } else {
                NormalSource::Generated
            },
            tangents_from_file: file_tangents,
        });
        meshes.push(mesh);
    }
    report.count(&meshes);
    if report.triangle_count == 0 {
        return Err(MeshError::NoGeometry {
            path: path.to_owned(),
            reason: "the scene's nodes draw no triangles".into(),
        });
    }
    Ok(meshes)
}
