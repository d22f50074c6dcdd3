//! The glTF reader against the OBJ loader on equivalent files, and its refusals of bad files.
#![allow(clippy::unwrap_used)]

use std::path::Path;

use serde_json::json;

use crate::{
    GltfWriteOptions, LoadOptions, Mesh, MeshError, ObjScene, Vertex, glb_from_gltf, load_gltf,
    load_gltf_from_bytes, load_obj_from_str,
};

const AT: &str = "/nonexistent/scene.gltf";

fn obj(text: &str) -> Mesh {
    let mut scene = load_obj_from_str(
        text,
        Path::new("/nonexistent/a.obj"),
        &LoadOptions::default(),
    )
    .unwrap();
    scene.meshes.swap_remove(0)
}

fn gltf(text: &str) -> Result<ObjScene, MeshError> {
    load_gltf_from_bytes(text.as_bytes(), Path::new(AT), &LoadOptions::default())
}

/// A quad in glTF's own terms: positions, the normal, glTF UVs (origin top-left) and, when
/// given, the file's tangents.
fn quad(uvs: [[f32; 2]; 4], tangent: Option<[f32; 4]>) -> Mesh {
    let positions = [
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [1.0, 1.0, 0.0],
        [0.0, 1.0, 0.0],
    ];
    let vertices = (0..4)
        .map(|k| Vertex {
            position: positions[k],
            normal: [0.0, 0.0, 1.0],
            uv: uvs[k],
            tangent: tangent.unwrap_or_default(),
        })
        .collect();
    Mesh::from_vertices("quad", vertices, vec![0, 1, 2, 0, 2, 3], None)
}

/// Vertices in a fixed order, rounded so that float noise in the last bit does not count.
fn sorted(mesh: &Mesh) -> Vec<[i64; 12]> {
    let mut out: Vec<[i64; 12]> = mesh
        .vertices
        .iter()
        .map(|v| {
            let mut k = [0i64; 12];
            let all = v
                .position
                .iter()
                .chain(&v.normal)
                .chain(&v.uv)
                .chain(&v.tangent);
            for (slot, x) in k.iter_mut().zip(all) {
                *slot = (f64::from(*x) * 1e5).round() as i64;
            }
            k
        })
        .collect();
    out.sort_unstable();
    out
}

const OBJ_QUAD: &str = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvn 0 0 1\n";

#[test]
fn a_plane_gives_the_vertex_data_of_the_same_obj() {
    // glTF's v runs down the image: the OBJ's bottom-left (0, 0) is glTF's (0, 1).
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let text = quad(uvs, None).to_gltf_string(&GltfWriteOptions::default());
    let scene = gltf(&text).unwrap();
    let reference = obj(&format!(
        "{OBJ_QUAD}vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
    ));
    assert_eq!(sorted(&scene.meshes[0]), sorted(&reference));
    let v0 = scene.meshes[0].vertices[0];
    assert_eq!((v0.uv, v0.tangent), ([0.0, 1.0], [1.0, 0.0, 0.0, 1.0]));
    assert!(!scene.report.meshes[0].tangents_from_file);
}

#[test]
fn file_tangents_of_a_mirrored_quad_give_the_objs_generated_frames() {
    // u runs along −x: the tangent is −x, and the bitangent (the normal map's green, up in the
    // image, +y) is −cross(n, t), so glTF's w is −1, as MikkTSpace gives the OBJ.
    let uvs = [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];
    let options = GltfWriteOptions {
        tangents: true,
        ..GltfWriteOptions::default()
    };
    let text = quad(uvs, Some([-1.0, 0.0, 0.0, -1.0])).to_gltf_string(&options);
    let scene = gltf(&text).unwrap();
    let reference = obj(&format!(
        "{OBJ_QUAD}vt 1 0\nvt 0 0\nvt 0 1\nvt 1 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n"
    ));
    assert_eq!(sorted(&scene.meshes[0]), sorted(&reference));
    assert!(reference.vertices.iter().all(|v| v.tangent[3] == -1.0));
    assert!(scene.report.meshes[0].tangents_from_file);
    assert_eq!(scene.report.mirrored_vertices, 4);
    assert!(scene.report.to_string().contains("tangents: from the file"));
    // Without the attribute the frames are generated, and the same.
    let generated = gltf(&quad(uvs, None).to_gltf_string(&GltfWriteOptions::default())).unwrap();
    assert_eq!(sorted(&generated.meshes[0]), sorted(&reference));
}

#[test]
fn a_two_node_hierarchy_is_baked_like_the_transformed_obj() {
    // Parent: move by (2, 0, 0) and scale by 2; child: a quarter turn about +z.
    let parent = [
        2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 2.0, 0.0, 2.0, 0.0, 0.0, 1.0,
    ];
    let child = [
        0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let options = GltfWriteOptions {
        node_matrices: vec![parent, child],
        ..GltfWriteOptions::default()
    };
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let scene = gltf(&quad(uvs, None).to_gltf_string(&options)).unwrap();
    // (x, y) → (−y, x) → 2·(−y, x) + (2, 0).
    let reference = obj(
        "v 2 0 0\nv 2 2 0\nv 0 2 0\nv 0 0 0\nvn 0 0 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\n",
    );
    assert_eq!(sorted(&scene.meshes[0]), sorted(&reference));
    let v0 = scene.meshes[0].vertices[0];
    assert_eq!(
        v0.tangent,
        [0.0, 1.0, 0.0, 1.0],
        "the tangent turns with the node"
    );
}

#[test]
fn a_glb_and_an_external_buffer_load_like_the_embedded_gltf() {
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let text = quad(uvs, None).to_gltf_string(&GltfWriteOptions::default());
    let embedded = gltf(&text).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let glb = dir.path().join("quad.glb");
    std::fs::write(&glb, glb_from_gltf(&text).unwrap()).unwrap();
    let binary = load_gltf(&glb, &LoadOptions::default()).unwrap();
    assert_eq!(binary.meshes, embedded.meshes);
    let (json, bin) = external(&text);
    std::fs::write(dir.path().join("quad.bin"), bin).unwrap();
    let file = dir.path().join("quad.gltf");
    std::fs::write(&file, json).unwrap();
    assert_eq!(
        load_gltf(&file, &LoadOptions::default()).unwrap().meshes,
        embedded.meshes
    );
}

/// The JSON with its buffer moved to `quad.bin`, and the buffer's bytes.
fn external(text: &str) -> (String, Vec<u8>) {
    let glb = glb_from_gltf(text).unwrap();
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut root: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    root["buffers"][0]["uri"] = json!("quad.bin");
    (root.to_string(), glb[20 + json_len + 8..].to_vec())
}

fn quad_json() -> serde_json::Value {
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    serde_json::from_str(&quad(uvs, None).to_gltf_string(&GltfWriteOptions::default())).unwrap()
}

fn error_of(root: &serde_json::Value) -> String {
    match gltf(&root.to_string()) {
        Ok(_) => panic!("loaded"),
        Err(error) => error.to_string(),
    }
}

#[test]
fn bad_files_are_refused_naming_the_file_and_the_problem() {
    let mut root = quad_json();
    root["accessors"][0]["count"] = json!(5);
    let text = error_of(&root);
    assert!(
        text.starts_with(AT) && text.contains("do not fit buffer view 0"),
        "{text}"
    );

    let mut root = quad_json();
    root["accessors"][0]["count"] = json!(4_294_967_296u64);
    let text = error_of(&root);
    assert!(
        text.contains("4294967296 vertices, over the budget"),
        "{text}"
    );

    let mut root = quad_json();
    root["buffers"][0]["uri"] = json!("../outside.bin");
    let text = error_of(&root);
    assert!(
        text.contains("buffer 0 \"../outside.bin\"") && text.contains("'..'"),
        "{text}"
    );

    let mut root = quad_json();
    root["buffers"][0]["uri"] = json!("missing.bin");
    let text = error_of(&root);
    assert!(
        text.contains("buffer 0 \"missing.bin\"") && text.contains("no such file"),
        "{text}"
    );

    let mut root = quad_json();
    root["meshes"][0]["primitives"][0]["indices"] = json!(9);
    let text = error_of(&root);
    assert!(text.contains("not a valid glTF file"), "{text}");

    let text = gltf("{\"asset\": {\"version\": \"2.0\"},")
        .err()
        .unwrap()
        .to_string();
    assert!(
        text.starts_with(AT) && text.contains("not a valid glTF file"),
        "{text}"
    );
}

#[test]
fn an_index_past_the_vertices_is_refused() {
    let quad = quad([[0.0; 2]; 4], None);
    let mut bad = quad.clone();
    bad.indices[5] = 7;
    let text = gltf(&bad.to_gltf_string(&GltfWriteOptions::default()))
        .err()
        .unwrap()
        .to_string();
    assert!(
        text.contains("index 7 (element 5) is out of range: the primitive has 4 vertices"),
        "{text}"
    );
}

#[test]
fn a_truncated_glb_is_refused_by_its_lengths() {
    let text = quad([[0.0; 2]; 4], None).to_gltf_string(&GltfWriteOptions::default());
    let glb = glb_from_gltf(&text).unwrap();
    let path = Path::new("/nonexistent/cut.glb");
    for cut in [5, 40, glb.len() - 3] {
        let error = load_gltf_from_bytes(&glb[..cut], path, &LoadOptions::default())
            .err()
            .unwrap()
            .to_string();
        assert!(
            error.starts_with("/nonexistent/cut.glb: not a valid glTF file"),
            "{error}"
        );
    }
    let mut short = glb.clone();
    short[8..12].copy_from_slice(&4u32.to_le_bytes());
    let error = load_gltf_from_bytes(&short, path, &LoadOptions::default())
        .err()
        .unwrap()
        .to_string();
    assert!(error.contains("header says 4 bytes"), "{error}");
}

fn with_material(material: serde_json::Value) -> serde_json::Value {
    let mut root = quad_json();
    root["meshes"][0]["primitives"][0]["material"] = json!(0);
    root["materials"] = json!([material]);
    root["images"] = json!([{"uri": "albedo.png"}, {"uri": "normal.png"}, {"uri": "height.png"}]);
    root["textures"] = json!([{"source": 0}, {"source": 1}, {"source": 2}]);
    root
}

#[test]
fn relief_extras_give_the_height_map_and_parameters() {
    let root = with_material(json!({
        "name": "stone",
        "pbrMetallicRoughness": {"baseColorTexture": {"index": 0,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}}}},
        "normalTexture": {"index": 1, "scale": 0.5,
            "extensions": {"KHR_texture_transform": {"offset": [0.5, 0.0]}}},
        "occlusionTexture": {"index": 0},
        "extras": {"relief": {"height": 2, "scale": 0.03, "bias": -0.03, "method": "occlusion"}}
    }));
    let scene = gltf(&root.to_string()).unwrap();
    let m = &scene.materials[0];
    assert_eq!(m.name, "stone");
    assert!(m.height_map.as_ref().unwrap().path.ends_with("height.png"));
    assert_eq!(m.normal_map.as_ref().unwrap().normal_scale, 0.5);
    assert_eq!((m.relief.scale, m.relief.bias), (Some(0.03), Some(-0.03)));
    assert_eq!(m.relief.method.as_deref(), Some("occlusion"));
    let warnings = scene.report.warnings.join("\n");
    assert!(
        warnings.contains("material 'stone': ignored: occlusionTexture"),
        "{warnings}"
    );
    // The offset is baked into the UVs: u moves by a half.
    let us: Vec<f32> = scene.meshes[0].vertices.iter().map(|v| v.uv[0]).collect();
    assert_eq!(us, [0.5, 1.5, 1.5, 0.5]);
}

#[test]
fn malformed_relief_extras_name_the_material_and_the_key() {
    for (relief, expected) in [
        (json!({"scale": 0.1}), "needs `height`"),
        (
            json!({"height": 7}),
            "height must be a texture index from 0 to 2, not 7",
        ),
        (
            json!({"height": 2, "scale": "deep"}),
            "scale must be a number",
        ),
        (json!({"height": 2, "bias": 1e9}), "bias must be a number"),
        (json!({"height": 2, "method": 3}), "method must be a string"),
        (json!({"height": 2, "depth": 1}), "unknown key \"depth\""),
        (json!([2]), "must be an object"),
    ] {
        let root = with_material(json!({"name": "wall", "extras": {"relief": relief}}));
        let text = error_of(&root);
        assert!(
            text.starts_with(&format!("{AT}: material 'wall': extras.relief: "))
                && text.contains(expected),
            "{text}"
        );
    }
}
