//! A glTF writer for round trips and tests: one mesh as a `.gltf` JSON text with its buffer
//! embedded as a `data:` URI, so a test builds glTF input from the same [`Mesh`] it compares
//! with, without binary fixtures.

use base64::Engine as _;
use serde_json::json;

use crate::Mesh;

/// What [`Mesh::to_gltf_string`] writes besides the geometry.
#[derive(Clone, Debug, Default)]
pub struct GltfWriteOptions {
    /// Write the tangents as a `TANGENT` attribute (else the reader generates them).
    pub tangents: bool,
    /// A chain of nodes from the root down, each with its column-major matrix; the mesh hangs
    /// on the last. Empty: one node without a transform.
    pub node_matrices: Vec<[f32; 16]>,
    /// The JSON of each material, indexed by the submeshes' materials; a submesh without one
    /// gets none.
    pub materials: Vec<serde_json::Value>,
    /// The `textures` array as JSON.
    pub textures: Vec<serde_json::Value>,
    /// The `images` array.
    pub images: Vec<serde_json::Value>,
}

fn push_f32s(bytes: &mut Vec<u8>, values: impl IntoIterator<Item = f32>) {
    for v in values {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
}

impl Mesh {
    /// A mesh of one submesh drawn with `material`, from vertices taken as they are (UVs in
    /// texture space, tangents as given, `has_tangents` when any is non-zero): how tests and
    /// round trips state a file's own vertex data.
    pub fn from_vertices(
        name: &str,
        vertices: Vec<crate::Vertex>,
        indices: Vec<u32>,
        material: Option<usize>,
    ) -> Mesh {
        let has_tangents = vertices.iter().any(|v| v.tangent != [0.0; 4]);
        Mesh {
            name: name.to_owned(),
            vertices,
            submeshes: vec![crate::Submesh {
                material,
                indices: 0..indices.len() as u32,
            }],
            indices,
            colors: None,
            has_uvs: true,
            has_tangents,
        }
    }

    /// The mesh as glTF JSON: one primitive per submesh, UVs as stored (texture space is glTF's
    /// UV space), indices as `UNSIGNED_INT`.
    pub fn to_gltf_string(&self, options: &GltfWriteOptions) -> String {
        let mut bytes = Vec::new();
        let mut views = Vec::new();
        let mut accessors = Vec::new();
        let mut add = |bytes: &mut Vec<u8>, data: Vec<u8>, accessor: serde_json::Value| {
            views.push(json!({"buffer": 0, "byteOffset": bytes.len(), "byteLength": data.len()}));
            bytes.extend(data);
            let mut accessor = accessor;
            accessor["bufferView"] = json!(views.len() - 1);
            accessors.push(accessor);
            accessors.len() - 1
        };
        let count = self.vertices.len();
        let attribute = |f: &dyn Fn(&crate::Vertex) -> Vec<f32>| {
            let mut data = Vec::new();
            for v in &self.vertices {
                push_f32s(&mut data, f(v));
            }
            data
        };
        let (min, max) = (self.bounds().min, self.bounds().max);
        let mut attributes = serde_json::Map::new();
        let position = add(
            &mut bytes,
            attribute(&|v| v.position.to_vec()),
            json!({"componentType": 5126, "count": count, "type": "VEC3", "min": min, "max": max}),
        );
        attributes.insert("POSITION".into(), json!(position));
        let normal = add(
            &mut bytes,
            attribute(&|v| v.normal.to_vec()),
            json!({"componentType": 5126, "count": count, "type": "VEC3"}),
        );
        attributes.insert("NORMAL".into(), json!(normal));
        if self.has_uvs {
            let uv = add(
                &mut bytes,
                attribute(&|v| v.uv.to_vec()),
                json!({"componentType": 5126, "count": count, "type": "VEC2"}),
            );
            attributes.insert("TEXCOORD_0".into(), json!(uv));
        }
        if options.tangents {
            let tangent = add(
                &mut bytes,
                attribute(&|v| v.tangent.to_vec()),
                json!({"componentType": 5126, "count": count, "type": "VEC4"}),
            );
            attributes.insert("TANGENT".into(), json!(tangent));
        }
        let mut primitives = Vec::new();
        for submesh in &self.submeshes {
            let range = submesh.indices.start as usize..submesh.indices.end as usize;
            let mut data = Vec::new();
            for i in &self.indices[range.clone()] {
                data.extend_from_slice(&i.to_le_bytes());
            }
            let indices = add(
                &mut bytes,
                data,
                json!({"componentType": 5125, "count": range.len(), "type": "SCALAR"}),
            );
            let mut primitive = json!({"attributes": attributes, "indices": indices});
            if let Some(m) = submesh.material.filter(|&m| m < options.materials.len()) {
                primitive["material"] = json!(m);
            }
            primitives.push(primitive);
        }
        let mut nodes: Vec<serde_json::Value> = options
            .node_matrices
            .iter()
            .enumerate()
            .map(|(k, m)| json!({"matrix": m, "children": [k + 1]}))
            .collect();
        nodes.push(json!({"name": self.name, "mesh": 0}));
        let uri = format!(
            "data:application/octet-stream;base64,{}",
            base64::engine::general_purpose::STANDARD.encode(&bytes)
        );
        let mut root = json!({
            "asset": {"version": "2.0", "generator": "relief-mesh"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": nodes,
            "meshes": [{"name": self.name, "primitives": primitives}],
            "buffers": [{"byteLength": bytes.len(), "uri": uri}],
            "bufferViews": views,
            "accessors": accessors,
        });
        for (key, list) in [
            ("materials", &options.materials),
            ("textures", &options.textures),
            ("images", &options.images),
        ] {
            if !list.is_empty() {
                root[key] = json!(list);
            }
        }
        root.to_string()
    }
}

/// The binary (`.glb`) form of glTF JSON as [`Mesh::to_gltf_string`] writes it: the first
/// buffer's `data:` URI moved into the BIN chunk. `None` when the JSON is not such a file.
pub fn glb_from_gltf(text: &str) -> Option<Vec<u8>> {
    let mut root: serde_json::Value = serde_json::from_str(text).ok()?;
    let buffer = root.get_mut("buffers")?.get_mut(0)?.as_object_mut()?;
    let uri = buffer.remove("uri")?;
    let payload = uri.as_str()?.split_once(";base64,")?.1;
    let mut bin = base64::engine::general_purpose::STANDARD
        .decode(payload)
        .ok()?;
    let mut json = root.to_string().into_bytes();
    // Chunks are padded to 4 bytes: JSON with spaces, BIN with zeros.
    json.resize(json.len().next_multiple_of(4), b' ');
    bin.resize(bin.len().next_multiple_of(4), 0);
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&u32::try_from(total).ok()?.to_le_bytes());
    for (kind, chunk) in [(*b"JSON", &json), (*b"BIN\0", &bin)] {
        out.extend_from_slice(&u32::try_from(chunk.len()).ok()?.to_le_bytes());
        out.extend_from_slice(&kind);
        out.extend_from_slice(chunk);
    }
    Some(out)
}
