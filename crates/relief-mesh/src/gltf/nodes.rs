//! The node hierarchy of the file's scene walked once, each node's world matrix the product of
//! its ancestors', and every node with a mesh baked into one [`Mesh`] of world-space vertices
//! (the scene model places whole files, not their nodes). A node reached twice (a second parent
//! or a cycle, both invalid glTF) is refused, so the walk is linear in the nodes.

use glam::Mat4;

use super::accessor::Buffers;
use super::material::UvTransform;
use super::primitive::{self, Budget, Placement, Primitive};
use crate::tangents::TangentMethod;
use crate::{Mesh, MeshError, Submesh};

/// What the walk built, for the report.
#[derive(Default)]
pub(crate) struct Walked {
    /// Each mesh with whether its tangents and normals came from the file.
    pub meshes: Vec<(Mesh, bool, bool)>,
    pub primitives: Vec<Primitive>,
    pub skipped_primitives: usize,
}

/// How the walk builds primitives.
pub(crate) struct WalkOptions<'a> {
    pub uv_transforms: &'a [Option<UvTransform>],
    pub tangents: Option<TangentMethod>,
}

/// The root nodes drawn: the default scene's, else the first scene's, else every node no other
/// node names as a child.
fn roots(document: &gltf::Document) -> Vec<usize> {
    if let Some(scene) = document
        .default_scene()
        .or_else(|| document.scenes().next())
    {
        return scene.nodes().map(|n| n.index()).collect();
    }
    let mut is_child = vec![false; document.nodes().len()];
    for node in document.nodes() {
        for child in node.children() {
            is_child[child.index()] = true;
        }
    }
    (0..is_child.len()).filter(|&i| !is_child[i]).collect()
}

/// Walks the scene and builds every node's mesh.
pub(crate) fn walk(
    buffers: &Buffers<'_>,
    document: &gltf::Document,
    options: &WalkOptions<'_>,
    budget: &mut Budget,
) -> Result<Walked, MeshError> {
    let nodes: Vec<gltf::Node<'_>> = document.nodes().collect();
    let mut seen = vec![false; nodes.len()];
    let mut stack: Vec<(usize, Mat4)> = roots(document)
        .into_iter()
        .rev()
        .map(|i| (i, Mat4::IDENTITY))
        .collect();
    let mut walked = Walked::default();
    while let Some((index, parent)) = stack.pop() {
        if std::mem::replace(&mut seen[index], true) {
            return Err(MeshError::GltfData {
                path: buffers.path.to_owned(),
                what: format!("node {index}"),
                problem: "is reached twice (a node has one parent and is not its own ancestor)"
                    .into(),
            });
        }
        let node = &nodes[index];
        let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if let Some(mesh) = node.mesh() {
            let name = node
                .name()
                .or(mesh.name())
                .map_or_else(|| format!("node {index}"), str::to_owned);
            build_mesh(buffers, &mesh, &name, world, options, budget, &mut walked)?;
        }
        for child in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((child.index(), world));
        }
    }
    Ok(walked)
}

/// One node's mesh: each primitive built, consecutive ones alike in UVs, tangent source and
/// normal source merged into one [`Mesh`] with a submesh per primitive.
fn build_mesh(
    buffers: &Buffers<'_>,
    mesh: &gltf::Mesh<'_>,
    name: &str,
    world: Mat4,
    options: &WalkOptions<'_>,
    budget: &mut Budget,
    walked: &mut Walked,
) -> Result<(), MeshError> {
    let mut current: Option<(Mesh, bool, bool)> = None;
    for primitive in mesh.primitives() {
        let what = format!("mesh '{name}' primitive {}", primitive.index());
        let uv_transform = primitive
            .material()
            .index()
            .and_then(|m| options.uv_transforms.get(m).copied().flatten());
        let place = Placement {
            world,
            uv_transform,
            tangents: options.tangents,
            what: &what,
        };
        let Some(mut built) = primitive::build(buffers, &primitive, &place, budget)? else {
            walked.skipped_primitives += 1;
            continue;
        };
        let key = (built.has_uvs, built.file_tangents, built.file_normals);
        let fits = current
            .as_ref()
            .is_some_and(|(m, t, n)| (m.has_uvs, *t, *n) == key);
        if !fits {
            walked.meshes.extend(current.take());
            current = Some((
                Mesh {
                    name: name.to_owned(),
                    vertices: Vec::new(),
                    indices: Vec::new(),
                    submeshes: Vec::new(),
                    colors: None,
                    has_uvs: built.has_uvs,
                    has_tangents: built.has_uvs
                        && (built.file_tangents || options.tangents.is_some()),
                },
                built.file_tangents,
                built.file_normals,
            ));
        }
        if let Some((target, _, _)) = current.as_mut() {
            let base = target.vertices.len() as u32;
            let start = target.indices.len() as u32;
            target
                .indices
                .extend(built.indices.iter().map(|i| i + base));
            target.vertices.append(&mut built.vertices);
            target.submeshes.push(Submesh {
                material: built.material,
                indices: start..target.indices.len() as u32,
            });
        }
        // Only the counts are kept for the report: the data now lives in the mesh.
        built.indices = Vec::new();
        walked.primitives.push(built);
    }
    walked.meshes.extend(current);
    Ok(())
}
