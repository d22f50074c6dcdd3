//! One glTF primitive, placed by its node's world matrix, as a triangle list in relief's vertex
//! convention: positions and normals baked through the matrix, glTF UVs (already texture space,
//! origin top-left) through the material's `KHR_texture_transform`, and tangents taken from the
//! file or generated.
//!
//! The tangent sign needs no conversion. glTF's bitangent `w · cross(normal, tangent)` is the
//! normal map's green direction, "up" in the image (the glTF normal-map convention: +Y up), so
//! in a plainly mapped face (u right, image up) `w = +1`, exactly as relief's bitangent along
//! OBJ +v. A mirroring node matrix flips `w` and the winding, so both are flipped with it.

use glam::{Mat3, Mat4, Vec3};

use super::accessor::{self, Buffers, Components};
use super::material::UvTransform;
use crate::tangents::{self, TangentMethod, TangentStats};
use crate::{MeshError, Vertex};

/// What is left of the file's vertex and triangle budgets.
pub(crate) struct Budget {
    pub vertices: usize,
    pub triangles: usize,
}

/// A primitive ready to be merged into its node's mesh.
pub(crate) struct Primitive {
    pub vertices: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub material: Option<usize>,
    pub has_uvs: bool,
    /// Whether the tangents came from the file's `TANGENT` attribute.
    pub file_tangents: bool,
    /// Whether the normals came from the file (else flat, per triangle).
    pub file_normals: bool,
    /// Tangent generation's counts (`None` for file tangents or without UVs).
    pub stats: Option<TangentStats>,
    /// Triangles dropped for a non-finite position.
    pub dropped_non_finite: usize,
    /// Tangents from the file that were zero or not finite and replaced by a valid frame.
    pub tangent_fixups: usize,
}

/// Where the primitive sits and what it is drawn with.
pub(crate) struct Placement<'a> {
    pub world: Mat4,
    pub uv_transform: Option<UvTransform>,
    pub tangents: Option<TangentMethod>,
    /// How messages name the primitive ("mesh 'box' primitive 0").
    pub what: &'a str,
}

/// The primitive's triangle list (strips and fans unrolled) over `count` vertices.
fn triangle_list(mode: gltf::mesh::Mode, indices: Vec<u32>) -> Option<Vec<u32>> {
    use gltf::mesh::Mode;
    match mode {
        Mode::Triangles => Some(indices.chunks_exact(3).flatten().copied().collect()),
        Mode::TriangleStrip => Some(
            (2..indices.len())
                .flat_map(|k| {
                    if k % 2 == 0 {
                        [indices[k - 2], indices[k - 1], indices[k]]
                    } else {
                        [indices[k - 1], indices[k - 2], indices[k]]
                    }
                })
                .collect(),
        ),
        Mode::TriangleFan => Some(
            (2..indices.len())
                .flat_map(|k| [indices[0], indices[k - 1], indices[k]])
                .collect(),
        ),
        _ => None,
    }
}

/// An optional attribute and how to name it.
struct Wanted<'s> {
    semantic: gltf::Semantic,
    attr: &'s str,
    what: String,
    /// The primitive's vertex count, which every attribute must have.
    count: usize,
}

/// An optional attribute's values, checked to have one per vertex.
fn optional<const N: usize>(
    buffers: &Buffers<'_>,
    primitive: &gltf::Primitive<'_>,
    wanted: Wanted<'_>,
    components: Components,
) -> Result<Option<Vec<[f32; N]>>, MeshError> {
    let Some(accessor) = attribute(primitive, &wanted.semantic) else {
        return Ok(None);
    };
    if accessor.count() != wanted.count {
        return Err(MeshError::GltfData {
            path: buffers.path.to_owned(),
            what: wanted.what,
            problem: format!(
                "{} has {} elements, POSITION has {}",
                wanted.attr,
                accessor.count(),
                wanted.count
            ),
        });
    }
    accessor::read_floats::<N>(buffers, &accessor, &wanted.what, components, wanted.count).map(Some)
}

fn attribute<'a>(
    primitive: &gltf::Primitive<'a>,
    semantic: &gltf::Semantic,
) -> Option<gltf::Accessor<'a>> {
    primitive.get(semantic)
}

fn budget_error(buffers: &Buffers<'_>, what: &str, count: usize, limit: usize) -> MeshError {
    MeshError::OverBudget {
        path: buffers.path.to_owned(),
        what: what.to_owned(),
        count: count as u64,
        limit: limit as u64,
        unit: "triangles",
    }
}

/// Reads and bakes one primitive; `None` for one that draws no triangles (points, lines, no
/// positions), which the caller reports.
pub(crate) fn build(
    buffers: &Buffers<'_>,
    primitive: &gltf::Primitive<'_>,
    place: &Placement<'_>,
    budget: &mut Budget,
) -> Result<Option<Primitive>, MeshError> {
    let what = place.what;
    let Some(positions) = attribute(primitive, &gltf::Semantic::Positions) else {
        return Ok(None);
    };
    let name = |attr: &str| format!("{what} {attr} (accessor)");
    let count = positions.count();
    let positions: Vec<[f32; 3]> = accessor::read_floats(
        buffers,
        &positions,
        &name("POSITION"),
        Components::Float,
        budget.vertices,
    )?;
    let wanted = |semantic, attr| Wanted {
        semantic,
        attr,
        what: name(attr),
        count,
    };
    let normals = optional::<3>(
        buffers,
        primitive,
        wanted(gltf::Semantic::Normals, "NORMAL"),
        Components::Float,
    )?;
    let uvs = optional::<2>(
        buffers,
        primitive,
        wanted(gltf::Semantic::TexCoords(0), "TEXCOORD_0"),
        Components::FloatOrNormalised,
    )?;
    let file_tangents = optional::<4>(
        buffers,
        primitive,
        wanted(gltf::Semantic::Tangents, "TANGENT"),
        Components::Float,
    )?;
    let indices = match primitive.indices() {
        Some(a) => accessor::read_indices(
            buffers,
            &a,
            &format!("{what} indices (accessor {})", a.index()),
            count,
            budget.triangles.saturating_mul(3).saturating_add(2),
        )?,
        None => (0..count as u32).collect(),
    };
    let Some(mut indices) = triangle_list(primitive.mode(), indices) else {
        return Ok(None);
    };
    let triangles = indices.len() / 3;
    if triangles > budget.triangles {
        return Err(budget_error(buffers, what, triangles, budget.triangles));
    }
    budget.vertices -= count;
    budget.triangles -= triangles;
    let world = place.world;
    let normal_matrix = Mat3::from_mat4(world).inverse().transpose();
    let mirrored = Mat3::from_mat4(world).determinant() < 0.0;
    if mirrored {
        // A mirroring matrix turns the faces inside out; the winding follows the normals.
        for triangle in indices.chunks_exact_mut(3) {
            triangle.swap(1, 2);
        }
    }
    let mut vertices: Vec<Vertex> = positions
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let position = world.transform_point3(Vec3::from(*p));
            let normal = normals.as_ref().map_or(Vec3::ZERO, |n| {
                (normal_matrix * Vec3::from(n[k])).normalize_or_zero()
            });
            let uv = uvs
                .as_ref()
                .map_or([0.0; 2], |uv| match &place.uv_transform {
                    Some(t) => t.apply(uv[k]),
                    None => uv[k],
                });
            Vertex {
                position: position.into(),
                normal: normal.into(),
                uv,
                tangent: [0.0; 4],
            }
        })
        .collect();
    let dropped_non_finite = drop_non_finite(&vertices, &mut indices);
    let file_normals = normals.is_some();
    if !file_normals {
        flat_normals(&mut vertices, &mut indices);
    }
    let mut out = Primitive {
        vertices,
        indices,
        material: primitive.material().index(),
        has_uvs: uvs.is_some(),
        file_tangents: false,
        file_normals,
        stats: None,
        dropped_non_finite,
        tangent_fixups: 0,
    };
    finish_tangents(&mut out, file_tangents, place, world, mirrored);
    Ok(Some(out))
}

/// Triangles with a corner at a non-finite position removed; how many.
fn drop_non_finite(vertices: &[Vertex], indices: &mut Vec<u32>) -> usize {
    let finite = |i: u32| {
        vertices
            .get(i as usize)
            .is_some_and(|v| v.position.iter().all(|c| c.is_finite()))
    };
    let before = indices.len() / 3;
    let kept: Vec<u32> = indices
        .chunks_exact(3)
        .filter(|t| t.iter().all(|&i| finite(i)))
        .flatten()
        .copied()
        .collect();
    *indices = kept;
    before - indices.len() / 3
}

/// One vertex per corner with its triangle's normal: the glTF rule for a primitive without
/// normals, and the OBJ loader's for faces without `vn` outside a smoothing group.
fn flat_normals(vertices: &mut Vec<Vertex>, indices: &mut [u32]) {
    let mut flat = Vec::with_capacity(indices.len());
    for triangle in indices.chunks_exact_mut(3) {
        let corner = |k: usize| vertices[triangle[k] as usize];
        let (a, b, c) = (corner(0), corner(1), corner(2));
        let n = (Vec3::from(b.position) - Vec3::from(a.position))
            .cross(Vec3::from(c.position) - Vec3::from(a.position))
            .normalize_or_zero();
        for (k, mut v) in [a, b, c].into_iter().enumerate() {
            v.normal = n.into();
            triangle[k] = flat.len() as u32;
            flat.push(v);
        }
    }
    *vertices = flat;
}

/// The primitive's tangent frames: the file's (baked through the matrix) where it has them and
/// its UVs are untransformed, else generated as the OBJ loader does.
fn finish_tangents(
    out: &mut Primitive,
    file: Option<Vec<[f32; 4]>>,
    place: &Placement<'_>,
    world: Mat4,
    mirrored: bool,
) {
    if !out.has_uvs {
        tangents::arbitrary_frames(&mut out.vertices);
        return;
    }
    // Flat normals re-index the corners, and a UV transform changes the frame the file's
    // tangents describe: then they no longer belong to these vertices.
    let usable = file.filter(|_| out.file_normals && place.uv_transform.is_none());
    if let Some(file) = usable {
        let linear = Mat3::from_mat4(world);
        for (v, t) in out.vertices.iter_mut().zip(&file) {
            let n = Vec3::from(v.normal);
            let t3 = linear * Vec3::new(t[0], t[1], t[2]);
            let t3 = t3 - n * n.dot(t3);
            let sign = if t[3] < 0.0 { -1.0 } else { 1.0 } * if mirrored { -1.0 } else { 1.0 };
            let t3 = match t3.try_normalize() {
                Some(t3) if n.length_squared() > 0.0 => t3,
                _ => {
                    out.tangent_fixups += 1;
                    tangents::fallback_tangent(n.try_normalize().unwrap_or(Vec3::Y))
                }
            };
            v.tangent = [t3.x, t3.y, t3.z, sign];
        }
        out.file_tangents = true;
        return;
    }
    match place.tangents {
        Some(method) => {
            let mut colors = None;
            out.stats = Some(tangents::compute(
                &mut out.vertices,
                &mut out.indices,
                &mut colors,
                method,
                true,
            ));
        }
        None => tangents::arbitrary_frames(&mut out.vertices),
    }
}
