//! glTF files beside OBJ: a glTF plane with a normal map and `extras` heights, a mirrored quad
//! with the file's tangents and a two-node hierarchy each draw the picture of the equivalent
//! OBJ; a scene's `gltf` key and `height` override draw it too; broken files fail `relief
//! render` with the file and the problem named.

use std::path::{Path, PathBuf};
use std::process::Command;

use relief::app::headless::render_to_pixels;
use relief::material::ShadingMethod;
use relief::mesh::{GltfWriteOptions, Mesh, Vertex};
use relief::render::{OffscreenTarget, Pixels};
use serde_json::json;

use super::support::{empty_app, flip_error, scratch};

/// The side of the pictures compared.
const SIZE: u32 = 160;
/// Two loads of one scene differ by driver noise only; an OBJ and its glTF must stay within it.
const MAX_FLIP_MEAN: f32 = 0.002;

/// The rock's maps at 64², written into `dir` (height, normal, albedo PNGs).
fn write_maps(dir: &Path) {
    let height = relief::material::procedural::rock_height(64, 7);
    image::DynamicImage::ImageLuma16(height.to_luma16())
        .save(dir.join("height.png"))
        .expect("height");
    relief::material::bake::normal_from_height(&height, 0.04, true)
        .save(dir.join("normal.png"))
        .expect("normal");
    relief::material::procedural::rock_albedo(&height, 7)
        .save(dir.join("albedo.png"))
        .expect("albedo");
}

/// The file drawn with `method`, from the camera that frames it, as pixels.
fn picture(path: &Path, method: ShadingMethod) -> Pixels {
    let mut app = empty_app().expect("a GPU adapter (lavapipe)");
    app.settings.method = method;
    app.open(path)
        .unwrap_or_else(|e| panic!("{} opens: {e}", path.display()));
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, SIZE, SIZE).expect("offscreen target");
    render_to_pixels(&mut app, &target).expect("renders").0
}

fn assert_same_picture(obj: &Path, gltf: &Path, method: ShadingMethod) {
    let (reference, test) = (picture(obj, method), picture(gltf, method));
    let background = &reference.rgba[..4];
    let covered = reference
        .rgba
        .chunks_exact(4)
        .filter(|p| *p != background)
        .count();
    assert!(covered > 2000, "the OBJ covers only {covered} pixels");
    let (mean, p99) = flip_error(&reference, &test);
    println!("{}: FLIP mean {mean:.5}, p99 {p99:.4}", gltf.display());
    assert!(
        mean <= MAX_FLIP_MEAN,
        "{} differs from {} (FLIP mean {mean:.4}, p99 {p99:.4})",
        gltf.display(),
        obj.display()
    );
}

/// A unit quad in the XY plane facing +z, in glTF's terms (UVs with the origin top-left).
fn quad(uvs: [[f32; 2]; 4], tangent: Option<[f32; 4]>, material: Option<usize>) -> Mesh {
    let positions = [
        [-1.0, -1.0, 0.0],
        [1.0, -1.0, 0.0],
        [1.0, 1.0, 0.0],
        [-1.0, 1.0, 0.0],
    ];
    let vertices = (0..4)
        .map(|k| Vertex {
            position: positions[k],
            normal: [0.0, 0.0, 1.0],
            uv: uvs[k],
            tangent: tangent.unwrap_or_default(),
        })
        .collect();
    Mesh::from_vertices("quad", vertices, vec![0, 1, 2, 0, 2, 3], material)
}

/// The quad's OBJ with its MTL (`map_Kd`, `norm`, `disp` of the maps in the folder); `vts` are
/// the four OBJ texture coordinates (origin bottom-left).
fn write_obj(dir: &Path, name: &str, positions: &str, vts: [[f32; 2]; 4]) -> PathBuf {
    std::fs::write(
        dir.join(format!("{name}.mtl")),
        "newmtl rock\nKd 1 1 1\nmap_Kd albedo.png\nnorm normal.png\ndisp height.png\n",
    )
    .expect("mtl");
    let mut text = format!("mtllib {name}.mtl\n{positions}vn 0 0 1\n");
    for [u, v] in vts {
        text.push_str(&format!("vt {u} {v}\n"));
    }
    text.push_str("usemtl rock\nf 1/1/1 2/2/1 3/3/1 4/4/1\n");
    let path = dir.join(format!("{name}.obj"));
    std::fs::write(&path, text).expect("obj");
    path
}

const QUAD_POSITIONS: &str = "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n";

/// The glTF material of the rock maps: albedo, normal map and `extras` heights.
fn rock_material(relief: serde_json::Value) -> GltfWriteOptions {
    GltfWriteOptions {
        materials: vec![json!({
            "name": "rock",
            "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}},
            "normalTexture": {"index": 1},
            "extras": {"relief": relief}
        })],
        textures: vec![
            json!({"source": 0}),
            json!({"source": 1}),
            json!({"source": 2}),
        ],
        images: vec![
            json!({"uri": "albedo.png"}),
            json!({"uri": "normal.png"}),
            json!({"uri": "height.png"}),
        ],
        ..GltfWriteOptions::default()
    }
}

#[test]
fn a_gltf_plane_with_extras_heights_draws_the_picture_of_the_same_obj() {
    let dir = scratch("gltf-plane");
    write_maps(&dir);
    let obj = write_obj(
        &dir,
        "plane",
        QUAD_POSITIONS,
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
    );
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let options = rock_material(json!({"height": 2, "scale": 0.04, "method": "occlusion"}));
    let gltf = dir.join("plane.gltf");
    std::fs::write(&gltf, quad(uvs, None, Some(0)).to_gltf_string(&options)).expect("gltf");
    // The glTF's method comes from its extras, the OBJ's from the settings.
    let obj_picture = picture(&obj, ShadingMethod::Occlusion);
    let gltf_picture = picture(&gltf, ShadingMethod::NormalMapped);
    let (mean, p99) = flip_error(&obj_picture, &gltf_picture);
    println!("plane: FLIP mean {mean:.5}, p99 {p99:.4}");
    assert!(mean <= MAX_FLIP_MEAN, "FLIP mean {mean:.4}, p99 {p99:.4}");
    // The same glTF as a .glb draws the same.
    let glb = dir.join("plane.glb");
    let text = std::fs::read_to_string(&gltf).expect("read back");
    std::fs::write(&glb, relief::mesh::glb_from_gltf(&text).expect("glb")).expect("write glb");
    assert_same_picture(&obj, &glb, ShadingMethod::Occlusion);
}

#[test]
fn a_mirrored_quad_with_file_tangents_draws_the_picture_of_the_same_obj() {
    let dir = scratch("gltf-mirrored");
    write_maps(&dir);
    // u runs along −x: MikkTSpace gives the OBJ tangent −x and w = −1; the glTF file says so.
    let obj = write_obj(
        &dir,
        "mirrored",
        QUAD_POSITIONS,
        [[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [1.0, 1.0]],
    );
    let uvs = [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];
    let options = GltfWriteOptions {
        tangents: true,
        ..rock_material(json!({"height": 2}))
    };
    let gltf = dir.join("mirrored.gltf");
    let mesh = quad(uvs, Some([-1.0, 0.0, 0.0, -1.0]), Some(0));
    std::fs::write(&gltf, mesh.to_gltf_string(&options)).expect("gltf");
    assert_same_picture(&obj, &gltf, ShadingMethod::Relief);
}

#[test]
fn a_two_node_hierarchy_draws_the_picture_of_the_baked_obj() {
    let dir = scratch("gltf-nodes");
    write_maps(&dir);
    // Parent: up by 0.5 and half size; child: a quarter turn about +z.
    let parent = [
        0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.5, 0.0, 1.0,
    ];
    let child = [
        0.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ];
    let options = GltfWriteOptions {
        node_matrices: vec![parent, child],
        ..rock_material(json!({"height": 2}))
    };
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let gltf = dir.join("nodes.gltf");
    std::fs::write(&gltf, quad(uvs, None, Some(0)).to_gltf_string(&options)).expect("gltf");
    // (x, y) → (−y, x) → 0.5·(−y, x) + (0, 0.5).
    let baked = "v 0.5 0 0\nv 0.5 1 0\nv -0.5 1 0\nv -0.5 0 0\n";
    let obj = write_obj(
        &dir,
        "nodes",
        baked,
        [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
    );
    assert_same_picture(&obj, &gltf, ShadingMethod::Occlusion);
}

#[test]
fn a_scene_draws_a_gltf_object_with_the_height_its_material_override_names() {
    let dir = scratch("gltf-scene");
    write_maps(&dir);
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let with_extras = dir.join("extras.gltf");
    let mesh = quad(uvs, None, Some(0));
    std::fs::write(
        &with_extras,
        mesh.to_gltf_string(&rock_material(json!({"height": 2}))),
    )
    .expect("gltf");
    let mut bare = rock_material(json!({"height": 2}));
    bare.materials[0]
        .as_object_mut()
        .expect("object")
        .remove("extras");
    std::fs::write(dir.join("bare.gltf"), mesh.to_gltf_string(&bare)).expect("gltf");
    let scene = |name: &str, object: &str| {
        let path = dir.join(name);
        std::fs::write(&path, format!("[[objects]]\n{object}\n")).expect("scene");
        path
    };
    let extras = scene("extras.toml", "gltf = \"extras.gltf\"");
    let overridden = scene(
        "override.toml",
        "gltf = \"bare.gltf\"\nmaterial = { height = \"height.png\" }",
    );
    assert_same_picture(&extras, &overridden, ShadingMethod::Occlusion);
    let flat = scene("flat.toml", "gltf = \"bare.gltf\"");
    let (mean, _) = flip_error(
        &picture(&extras, ShadingMethod::Occlusion),
        &picture(&flat, ShadingMethod::Occlusion),
    );
    assert!(
        mean > 0.01,
        "without heights the picture must differ (FLIP mean {mean:.4})"
    );
}

/// `relief render FILE` in `dir`: its exit code and standard error.
fn render(dir: &Path, file: &str) -> (Option<i32>, String) {
    let output = Command::new(env!("CARGO_BIN_EXE_relief"))
        .current_dir(dir)
        .args(["render", file, "--size", "32x32", "--out"])
        .arg(dir.join("out"))
        .output()
        .expect("relief runs");
    (
        output.status.code(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

#[test]
fn broken_gltf_files_fail_relief_render_naming_the_file_and_the_problem() {
    let dir = scratch("gltf-broken");
    let uvs = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
    let text = quad(uvs, None, None).to_gltf_string(&GltfWriteOptions::default());
    let glb = relief::mesh::glb_from_gltf(&text).expect("glb");
    std::fs::write(dir.join("broken.glb"), &glb[..glb.len() / 2]).expect("write");
    let mut root: serde_json::Value = serde_json::from_str(&text).expect("json");
    root["buffers"][0]["uri"] = json!("gone.bin");
    std::fs::write(dir.join("missing.gltf"), root.to_string()).expect("write");
    root["buffers"][0]["uri"] = json!("../outside.bin");
    std::fs::write(dir.join("escape.gltf"), root.to_string()).expect("write");
    std::fs::write(dir.join("bad.gltf"), "{\"asset\": ").expect("write");
    for (file, problem) in [
        ("broken.glb", "broken.glb: not a valid glTF file: truncated"),
        ("missing.gltf", "missing.gltf: buffer 0 \"gone.bin\""),
        (
            "escape.gltf",
            "'..' step leads outside the glTF file's folder",
        ),
        ("bad.gltf", "bad.gltf: not a valid glTF file"),
    ] {
        let (code, stderr) = render(&dir, file);
        assert_eq!(code, Some(1), "{file}: {stderr}");
        assert!(stderr.contains(problem), "{file}: {stderr}");
        assert!(!stderr.contains("panicked"), "{file}: {stderr}");
    }
}
