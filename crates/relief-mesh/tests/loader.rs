//! Loader, tangent and robustness tests on real files (../shared/testdata) and built meshes.
#![allow(clippy::unwrap_used, missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use glam::Vec3;
use proptest::prelude::*;
use relief_mesh::*;

const TESTDATA: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/testdata");

/// The shared test data folder; `None` (skip) when it is missing, unless `CI=true`.
fn testdata() -> Option<PathBuf> {
    let p = PathBuf::from(TESTDATA);
    if p.join("SOURCES.md").is_file() {
        return Some(p);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!(
            "test data folder {} is missing (CI=true, so this fails)",
            p.display()
        );
    }
    eprintln!("skipping: test data folder {} is missing", p.display());
    None
}

/// Runs `f` in a thread and fails if it takes longer than 20 s (a hang would block CI).
fn with_timeout<T: Send + 'static>(f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    match rx.recv_timeout(Duration::from_secs(20)) {
        Ok(v) => v,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("timed out after 20 s"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("worker thread panicked"),
    }
}

fn opts(t: Option<TangentMethod>) -> LoadOptions {
    LoadOptions { tangents: t }
}

fn load_str(text: &str) -> Result<ObjScene, MeshError> {
    load_obj_from_str(
        text,
        Path::new("/nonexistent/inline.obj"),
        &LoadOptions::default(),
    )
}

/// Checks every frame: finite, unit normal, unit tangent orthogonal to it, w = ±1.
fn assert_frames(m: &Mesh, what: &str) {
    for (i, v) in m.vertices.iter().enumerate() {
        let n = Vec3::from(v.normal);
        let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
        assert!(
            v.position
                .iter()
                .chain(&v.normal)
                .chain(&v.uv)
                .chain(&v.tangent)
                .all(|x| x.is_finite()),
            "{what}: vertex {i} not finite: {v:?}"
        );
        assert!(
            (n.length() - 1.0).abs() < 1e-4,
            "{what}: vertex {i} normal not unit: {v:?}"
        );
        assert!(
            (t.length() - 1.0).abs() < 1e-4,
            "{what}: vertex {i} tangent not unit: {v:?}"
        );
        assert!(
            n.dot(t).abs() < 1e-3,
            "{what}: vertex {i} tangent not orthogonal: {v:?}"
        );
        assert!(
            v.tangent[3] == 1.0 || v.tangent[3] == -1.0,
            "{what}: vertex {i} w: {v:?}"
        );
    }
    for idx in &m.indices {
        assert!(
            (*idx as usize) < m.vertices.len(),
            "{what}: index out of range"
        );
    }
    let covered: u32 = m
        .submeshes
        .iter()
        .map(|s| s.indices.end - s.indices.start)
        .sum();
    assert_eq!(
        covered as usize,
        m.indices.len(),
        "{what}: submeshes cover the index buffer"
    );
}

enum Expect {
    /// meshes, vertices, triangles, materials
    Ok(usize, usize, usize, usize),
    Err(&'static str),
}
use Expect::{Err as E, Ok as O};

/// Every OBJ under testdata, with what it really contains. Triangle counts are sum(n - 2)
/// over the faces with n >= 3 (checked independently below); vertex counts are the welded
/// (position, uv, normal) combinations, with flat generated normals splitting per face.
const EXPECTED: &[(&str, Expect)] = &[
    ("bevy_mikktspace/data/cube.obj", O(1, 30, 24, 0)),
    ("bevy_mikktspace/data/doomcone.obj", O(1, 637, 363, 0)),
    (
        "bevy_mikktspace/data/doomcone_smooth.obj",
        O(1, 374, 366, 0),
    ),
    (
        // Repeated corners are dropped before triangulating: 3 fewer zero-area triangles than a
        // fan over the repeats gave.
        "bevy_mikktspace/data/rancid_geometry.obj",
        O(1, 4549, 4100, 0),
    ),
    (
        "tinyobjloader/models/catmark_torus_creases0.obj",
        O(1, 128, 64, 0),
    ),
    (
        "tinyobjloader/models/colorspace-issue-184.obj",
        O(1, 3, 1, 1),
    ),
    ("tinyobjloader/models/cornell_box.obj", O(8, 72, 36, 5)),
    (
        "tinyobjloader/models/cornell_box_multimaterial.obj",
        O(8, 72, 36, 5),
    ),
    (
        "tinyobjloader/models/cube-vertex-w-component.obj",
        O(6, 24, 12, 5),
    ),
    ("tinyobjloader/models/cube-vertexcol.obj", O(6, 24, 12, 5)),
    ("tinyobjloader/models/cube.obj", O(6, 24, 12, 5)),
    (
        "tinyobjloader/models/invalid-face-definition.obj",
        E(
            "invalid-face-definition.obj: no usable geometry: 2 face(s) dropped (fewer than 3 vertices)",
        ),
    ),
    (
        "tinyobjloader/models/invalid-relative-vertex-index.obj",
        E("invalid-relative-vertex-index.obj: line 1: face index -4 out of range (0 vertices)"),
    ),
    ("tinyobjloader/models/issue-138.obj", O(2, 24, 12, 2)),
    (
        "tinyobjloader/models/issue-161-inconsistent-f.obj",
        O(1, 24, 12, 5),
    ),
    (
        "tinyobjloader/models/issue-162-smoothing-group.obj",
        O(2, 24, 12, 2),
    ),
    (
        "tinyobjloader/models/issue-235-usemtl-then-o.obj",
        O(2, 6, 2, 2),
    ),
    (
        "tinyobjloader/models/issue-244-mtl-searchpaths.obj",
        O(2, 6, 2, 0),
    ),
    (
        "tinyobjloader/models/issue-246-usemtl-whitespace.obj",
        O(1, 3, 1, 1),
    ),
    (
        "tinyobjloader/models/issue-248-texres-texopt.obj",
        O(6, 24, 12, 5),
    ),
    (
        "tinyobjloader/models/issue-356-leading-spaces-newmtl.obj",
        E("issue-356-leading-spaces-newmtl.obj: no usable geometry: the file has no faces"),
    ),
    ("tinyobjloader/models/issue-92.obj", O(1, 3, 1, 1)),
    ("tinyobjloader/models/issue-95-2.obj", O(1, 3, 1, 1)),
    ("tinyobjloader/models/issue-95.obj", O(1, 3, 1, 1)),
    (
        "tinyobjloader/models/leading-decimal-dot-issue-201.obj",
        O(1, 3, 1, 1),
    ),
    (
        "tinyobjloader/models/line-prim.obj",
        E("line-prim.obj: no usable geometry: the file has no faces; 2 'l' polylines ignored"),
    ),
    ("tinyobjloader/models/map-bump.obj", O(1, 676, 400, 2)),
    (
        "tinyobjloader/models/missing_material_file.obj",
        O(8, 72, 36, 0),
    ),
    (
        "tinyobjloader/models/mtl filename with whitespace issue46.obj",
        O(6, 24, 12, 1),
    ),
    (
        "tinyobjloader/models/mtllib-multiple-files-issue-112.obj",
        O(1, 3, 1, 1),
    ),
    ("tinyobjloader/models/no_material.obj", O(8, 72, 36, 0)),
    ("tinyobjloader/models/norm-texopt.obj", O(1, 3, 1, 1)),
    ("tinyobjloader/models/pbr-mat-ext.obj", O(1, 4, 2, 1)),
    (
        "tinyobjloader/models/points-prim.obj",
        E("points-prim.obj: no usable geometry: the file has no faces; 1 'p' points ignored"),
    ),
    ("tinyobjloader/models/refl.obj", O(6, 24, 12, 5)),
    ("tinyobjloader/models/skin-weight.obj", O(6, 24, 12, 5)),
    (
        "tinyobjloader/models/smoothing-group-two-squares.obj",
        O(1, 5, 3, 0),
    ),
    ("tinyobjloader/models/smoothing-normal.obj", O(2, 10, 6, 5)),
    (
        "tinyobjloader/models/test-nan.obj",
        E("test-nan.obj: line 14: coordinate '1.#IND' is not a number"),
    ),
    (
        "tinyobjloader/models/texture-filename-with-whitespace.obj",
        O(6, 24, 12, 5),
    ),
    (
        "tinyobjloader/models/texture-options-issue-85.obj",
        O(1, 3, 1, 3),
    ),
    (
        "tinyobjloader/models/tr-and-d-issue-43.obj",
        O(1, 676, 400, 2),
    ),
    ("tinyobjloader/models/usemtl-issue-104.obj", O(1, 12, 6, 5)),
    (
        "tinyobjloader/models/usemtl-issue-68.obj",
        O(1, 676, 400, 2),
    ),
    ("tobj/obj/cornell_box.obj", O(8, 72, 36, 5)),
    ("tobj/obj/empty_name_triangle.obj", O(1, 3, 1, 0)),
    (
        "tobj/obj/invalid_index.obj",
        E("invalid_index.obj: line 12: face index 7 out of range (6 vertices)"),
    ),
    (
        "tobj/obj/lines.obj",
        E("lines.obj: no usable geometry: the file has no faces; 3 'l' polylines ignored"),
    ),
    ("tobj/obj/quad.obj", O(3, 13, 5, 0)),
    ("tobj/obj/quad_colored_merge.obj", O(1, 6, 2, 0)),
    ("tobj/obj/triangle.obj", O(1, 3, 1, 0)),
    ("tobj/obj/triangle_colored.obj", O(1, 3, 1, 0)),
    ("trimesh/models/cube.OBJ", O(1, 36, 12, 0)),
    ("trimesh/models/ico4uv.obj", O(1, 3840, 1280, 1)),
    ("trimesh/models/jacked.obj", O(1, 36, 12, 0)),
    ("trimesh/models/nancolor.obj", O(1, 36, 12, 0)),
    ("trimesh/models/negative_indices.obj", O(1, 24, 12, 0)),
    ("trimesh/models/notenoughindices.obj", O(1, 3, 1, 0)),
    ("trimesh/models/textured_tetrahedron.obj", O(1, 6, 4, 0)),
];

fn walk(d: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(d).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("obj")) {
            out.push(p);
        }
    }
}

/// Independent triangle count: sum of (n - 2) over `f` lines with n >= 3 corners.
fn naive_triangles(path: &Path) -> usize {
    let text = String::from_utf8_lossy(&std::fs::read(path).unwrap()).into_owned();
    text.lines()
        .filter_map(|l| l.trim_start().strip_prefix("f "))
        .map(|r| r.split_whitespace().count())
        .filter(|&n| n >= 3)
        .map(|n| n - 2)
        .sum()
}

#[test]
fn every_testdata_obj_loads_as_expected() {
    let Some(root) = testdata() else { return };
    let mut files = Vec::new();
    walk(&root, &mut files);
    let mut listed: Vec<PathBuf> = EXPECTED.iter().map(|(p, _)| root.join(p)).collect();
    files.sort();
    listed.sort();
    assert_eq!(files, listed, "every OBJ under testdata has an expectation");
    for (rel, exp) in EXPECTED {
        let path = root.join(rel);
        let got = with_timeout({
            let path = path.clone();
            move || load_obj(&path, &LoadOptions::default())
        });
        match (exp, got) {
            (O(meshes, verts, tris, mats), Ok(s)) => {
                let r = &s.report;
                assert_eq!(
                    (
                        s.meshes.len(),
                        r.vertex_count,
                        r.triangle_count,
                        s.materials.len()
                    ),
                    (*meshes, *verts, *tris, *mats),
                    "{rel}"
                );
                assert_eq!(
                    s.meshes.iter().map(Mesh::triangle_count).sum::<usize>(),
                    *tris
                );
                for m in &s.meshes {
                    assert_frames(m, rel);
                }
                // The MikkTSpace samples' degenerate n-gons (repeated/collinear corners) ear-clip
                // to fewer triangles than a fan; notenoughindices has a 2-corner face.
                if !rel.starts_with("bevy_mikktspace") && !rel.contains("notenough") {
                    assert_eq!(naive_triangles(&path), *tris, "{rel}: independent count");
                }
                // The JSON report always serialises.
                serde_json::to_string(r).unwrap();
                assert!(!r.to_string().is_empty());
            }
            (E(msg), Err(e)) => {
                let text = e.to_string();
                assert!(text.contains(msg), "{rel}: got {text:?}, expected {msg:?}");
                assert!(
                    text.starts_with(&path.display().to_string()),
                    "{rel}: names the file: {text}"
                );
            }
            (O(..), Err(e)) => panic!("{rel}: expected success, got {e}"),
            (E(msg), Ok(_)) => panic!("{rel}: expected error {msg:?}, got success"),
        }
    }
}

fn load_td(rel: &str) -> Option<ObjScene> {
    let root = testdata()?;
    Some(load_obj(&root.join(rel), &LoadOptions::default()).unwrap())
}

#[test]
fn w_component_is_not_divided_through() {
    let Some(s) = load_td("tinyobjloader/models/cube-vertex-w-component.obj") else {
        return;
    };
    assert_eq!(s.report.bounds.max, [2.0, 2.0, 2.0]);
    assert_eq!(s.report.stripped.get("'v' w components"), Some(&8));
}

#[test]
fn polylines_are_not_filled() {
    let s = load_str("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nl 1 2 3 4\nf 1 2 3\n").unwrap();
    assert_eq!(s.report.triangle_count, 1);
    assert_eq!(s.report.stripped.get("'l' polylines"), Some(&1));
}

#[test]
fn mixed_vt_object_has_no_uvs_and_warns() {
    let Some(s) = load_td("tinyobjloader/models/issue-161-inconsistent-f.obj") else {
        return;
    };
    assert!(!s.meshes[0].has_uvs && !s.meshes[0].has_tangents);
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("some faces have texture coordinates")),
        "{:?}",
        s.report.warnings
    );
}

#[test]
fn texture_paths_options_and_spaces() {
    let Some(root) = testdata() else { return };
    let s = load_td("tinyobjloader/models/texture-filename-with-whitespace.obj").unwrap();
    let m = s.materials.iter().find(|m| m.name == "white").unwrap();
    let albedo = m.albedo_map.as_ref().unwrap();
    assert_eq!(
        albedo.path,
        root.join("tinyobjloader/models/texture 01.png")
    );
    assert!(!albedo.exists);
    let red = s.materials.iter().find(|m| m.name == "red").unwrap();
    let bump = red.normal_map.as_ref().unwrap();
    assert_eq!(bump.path, root.join("tinyobjloader/models/bump 01.png"));
    assert_eq!(bump.bump_multiplier, 2.0);
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("texture 01.png does not exist"))
    );

    let s = load_td("tinyobjloader/models/norm-texopt.obj").unwrap();
    let n = s.materials[0].normal_map.as_ref().unwrap();
    assert_eq!(n.path.file_name().unwrap(), "normalmap.jpg");
    assert_eq!(n.bump_multiplier, 3.0);

    let s = load_td("tinyobjloader/models/texture-options-issue-85.obj").unwrap();
    let bm2 = s.materials.iter().find(|m| m.name == "bm2").unwrap();
    let n = bm2.normal_map.as_ref().unwrap();
    assert_eq!(
        (
            n.path.file_name().unwrap().to_str().unwrap(),
            n.bump_multiplier
        ),
        ("bumpmap2.jpg", 1.5)
    );
    let bm3 = s.materials.iter().find(|m| m.name == "bm3").unwrap();
    assert_eq!(
        bm3.height_map.as_ref().unwrap().path.file_name().unwrap(),
        "displacement.jpg"
    );
}

#[test]
fn missing_mtl_is_a_warning() {
    let Some(s) = load_td("trimesh/models/jacked.obj") else {
        return;
    };
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("nonexistent.mtl") && w.contains("not loaded")),
        "{:?}",
        s.report.warnings
    );
    let s = load_td("tinyobjloader/models/mtllib-multiple-files-issue-112.obj").unwrap();
    assert_eq!(s.materials.len(), 1);
    assert_eq!(
        s.report
            .warnings
            .iter()
            .filter(|w| w.contains("not loaded"))
            .count(),
        2
    );
}

#[test]
fn vertex_colors_and_nan_colors() {
    let Some(s) = load_td("tinyobjloader/models/cube-vertexcol.obj") else {
        return;
    };
    assert!(s.meshes.iter().all(|m| {
        m.colors
            .as_ref()
            .is_some_and(|c| c.len() == m.vertices.len())
    }));
    let s = load_td("trimesh/models/nancolor.obj").unwrap();
    let c = s.meshes[0].colors.as_ref().unwrap();
    assert!(c.iter().flatten().all(|x| x.is_finite()));
    assert!(
        s.report
            .text_fixes
            .contains_key("vertex colours non-finite")
    );
}

#[test]
fn smoothing_groups_drive_generated_normals() {
    // Two quads folded at 90 degrees sharing an edge: smooth in one group, split when off.
    let base = "v 0 0 0\nv 1 0 0\nv 1 0 -1\nv 0 0 -1\nv 1 1 0\nv 1 1 -1\n";
    let smooth = load_str(&format!("{base}s 1\nf 1 2 3 4\nf 2 5 6 3\n")).unwrap();
    let flat = load_str(&format!("{base}s off\nf 1 2 3 4\nf 2 5 6 3\n")).unwrap();
    assert_eq!(smooth.report.vertex_count, 6);
    assert_eq!(flat.report.vertex_count, 8);
    let shared = smooth.meshes[0]
        .vertices
        .iter()
        .find(|v| v.position == [1.0, 0.0, 0.0])
        .unwrap();
    let n = Vec3::from(shared.normal);
    assert!(
        (n - Vec3::new(-1.0, 1.0, 0.0).normalize()).length() < 1e-5,
        "{n}"
    );
}

#[test]
fn concave_polygon_is_triangulated_by_area() {
    // An L-shaped hexagon (area 3) whose fan from vertex 0 would leave the polygon.
    let s =
        load_str("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 3 4 5 6 1 2\n").unwrap();
    let m = &s.meshes[0];
    assert_eq!(m.triangle_count(), 4);
    let mut area = 0.0;
    for t in m.indices.chunks(3) {
        let p = |k: usize| Vec3::from(m.vertices[t[k] as usize].position);
        let c = (p(1) - p(0)).cross(p(2) - p(0));
        assert!(c.z > 0.0, "winding preserved");
        area += 0.5 * c.length();
    }
    assert!((area - 3.0).abs() < 1e-5, "area {area}");
    assert_eq!(s.report.triangulation_fallbacks, 0);
}

#[test]
fn text_normalisation() {
    let body = "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl \nf 1 2 3\n";
    let mut bytes = b"\xEF\xBB\xBF# caf\xE9 comment\n".to_vec();
    bytes.extend_from_slice(body.replace('\n', "\r").as_bytes());
    bytes.extend_from_slice(b"f 1 \\\n 2 3\n");
    let s = load_obj_from_bytes(&bytes, Path::new("x.obj"), &LoadOptions::default()).unwrap();
    assert_eq!(s.report.triangle_count, 2);
    let t = &s.report.text_fixes;
    assert_eq!(
        (t.get("byte order mark"), t.get("line continuations")),
        (Some(&1), Some(&1))
    );
    assert!(t.contains_key("invalid UTF-8 replaced") && t.contains_key("CR line ends"));
    assert_eq!(s.report.stripped.get("empty 'usemtl'"), Some(&1));
}

#[test]
fn non_finite_positions_drop_faces() {
    let s =
        load_str("v nan 0 0\nv 1 0 0\nv 0 1 0\nv 1e39 0 0\nv 1 1 0\nf 1 2 3\nf 2 5 3\nf 4 2 3\n")
            .unwrap();
    assert_eq!(s.report.triangle_count, 1);
    assert_eq!(s.report.faces_dropped.get("non-finite position"), Some(&2));
    let e = load_str("v inf 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("inline.obj: no usable geometry: 1 face(s) dropped (non-finite position)"),
        "{e}"
    );
}

#[test]
fn bad_input_gives_clear_errors() {
    let cases: &[(&str, &str)] = &[
        ("", "inline.obj: no usable geometry: the file is empty"),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
            "line 4: face corner '0' uses index 0",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
            "line 4: face index 4 out of range (3 vertices)",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n",
            "line 4: face index -4 out of range (3 vertices)",
        ),
        (
            "v 0 0 0\nv 1 0",
            "line 2: a position needs 3 numbers, found 2",
        ),
        (
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
            "line 4: bad face corner 'x'",
        ),
        (
            "vn 0 0 1\nf 1//1 2//1 3//1\n",
            "line 2: face index 1 out of range (0 vertices)",
        ),
    ];
    for (text, msg) in cases {
        match load_str(text) {
            Err(e) => assert!(e.to_string().contains(msg), "{text:?}: {e}"),
            Ok(s) => assert!(msg.is_empty(), "{text:?} loaded: {:?}", s.report.warnings),
        }
    }
    // Truncated mid-corner: `3/` is still a valid corner without vt.
    assert!(load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3/").is_ok());
    let e = load_obj(Path::new("/nonexistent/file.obj"), &LoadOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .starts_with("/nonexistent/file.obj: no such file"),
        "{e}"
    );
}

#[test]
fn truncated_real_files_never_panic() {
    let Some(root) = testdata() else { return };
    let bytes = std::fs::read(root.join("tinyobjloader/models/map-bump.obj")).unwrap();
    with_timeout(move || {
        for cut in (0..bytes.len()).step_by(997) {
            let _ =
                load_obj_from_bytes(&bytes[..cut], Path::new("cut.obj"), &LoadOptions::default());
        }
    });
}

fn mirrored_quads() -> &'static str {
    // Two unit quads side by side in the XY plane facing +Z; the right one's UVs are the
    // left one's mirrored in u. Image up (OBJ +v) is +Y on both.
    "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\nv 2 1 0\n\
     vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n\
     f 1/1 2/2 3/3 4/4\nf 2/2 5/1 6/4 3/3\n"
}

#[test]
fn handedness_on_mirrored_uvs() {
    for method in [TangentMethod::MikkTSpace, TangentMethod::Fast] {
        let s =
            load_obj_from_str(mirrored_quads(), Path::new("m.obj"), &opts(Some(method))).unwrap();
        let m = &s.meshes[0];
        assert_frames(m, "mirrored");
        for t in m.indices.chunks(3) {
            let cx: f32 = t
                .iter()
                .map(|&i| m.vertices[i as usize].position[0])
                .sum::<f32>()
                / 3.0;
            for &i in t {
                let v = m.vertices[i as usize];
                let n = Vec3::from(v.normal);
                let tan = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
                let bit = v.tangent[3] * n.cross(tan);
                assert!(
                    (bit - Vec3::Y).length() < 1e-4,
                    "{method:?}: bitangent {bit} must be +Y (OBJ v up)"
                );
                if cx < 1.0 {
                    assert!(
                        (tan - Vec3::X).length() < 1e-4 && v.tangent[3] == 1.0,
                        "{method:?} left {v:?}"
                    );
                } else {
                    assert!(
                        (tan + Vec3::X).length() < 1e-4 && v.tangent[3] == -1.0,
                        "{method:?} right {v:?}"
                    );
                }
            }
        }
        assert_eq!(s.report.mirrored_vertices, 4, "{method:?}");
    }
}

struct RefGeom {
    pos: Vec<[f32; 3]>,
    nrm: Vec<[f32; 3]>,
    uv: Vec<[f32; 2]>,
    out: Vec<Option<[f32; 4]>>,
}
impl bevy_mikktspace::Geometry for RefGeom {
    fn num_faces(&self) -> usize {
        self.pos.len() / 3
    }
    fn num_vertices_of_face(&self, _: usize) -> usize {
        3
    }
    fn position(&self, f: usize, v: usize) -> [f32; 3] {
        self.pos[f * 3 + v]
    }
    fn normal(&self, f: usize, v: usize) -> [f32; 3] {
        self.nrm[f * 3 + v]
    }
    fn tex_coord(&self, f: usize, v: usize) -> [f32; 2] {
        self.uv[f * 3 + v]
    }
    fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, f: usize, v: usize) {
        self.out[f * 3 + v] = t.map(|t| t.tangent_encoded());
    }
}

fn run_ref(mut g: RefGeom) -> Vec<Option<[f32; 4]>> {
    g.out = vec![None; g.pos.len()];
    bevy_mikktspace::generate_tangents(&mut g).unwrap();
    g.out
}

fn compare(ours: &Mesh, reference: &[Option<[f32; 4]>], what: &str, tol: f32) -> usize {
    let mut compared = 0;
    for (c, r) in reference.iter().enumerate() {
        let Some(r) = r else { continue };
        let rt = Vec3::new(r[0], r[1], r[2]);
        if (rt.length() - 1.0).abs() > 1e-3 {
            continue; // zero-length: ours was fixed up (checked elsewhere)
        }
        let v = ours.vertices[ours.indices[c] as usize];
        let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
        assert!(
            (t - rt).length() < tol,
            "{what}: corner {c}: ours {t} reference {rt}"
        );
        assert_eq!(v.tangent[3], r[3], "{what}: corner {c} sign");
        compared += 1;
    }
    compared
}

/// bevy_mikktspace run directly on the file, read with tobj (cube.obj is all triangles, so
/// no triangulation choice is involved), must equal our loaded frames corner by corner.
#[test]
fn mikktspace_matches_bevy_on_sample_cube() {
    let Some(root) = testdata() else { return };
    let path = root.join("bevy_mikktspace/data/cube.obj");
    let (models, _) = tobj::load_obj(&path, &tobj::LoadOptions::default()).unwrap();
    let m = &models[0].mesh;
    let mut g = RefGeom {
        pos: vec![],
        nrm: vec![],
        uv: vec![],
        out: vec![],
    };
    for c in 0..m.indices.len() {
        let (p, t, n) = (
            m.indices[c] as usize,
            m.texcoord_indices[c] as usize,
            m.normal_indices[c] as usize,
        );
        g.pos.push([
            m.positions[3 * p],
            m.positions[3 * p + 1],
            m.positions[3 * p + 2],
        ]);
        g.uv.push([m.texcoords[2 * t], m.texcoords[2 * t + 1]]);
        g.nrm
            .push([m.normals[3 * n], m.normals[3 * n + 1], m.normals[3 * n + 2]]);
    }
    let reference = with_timeout(move || run_ref(g));
    let s = load_obj(&path, &LoadOptions::default()).unwrap();
    assert_eq!(s.meshes[0].indices.len(), reference.len());
    let n = compare(&s.meshes[0], &reference, "cube.obj", 1e-6);
    // 54 of the 72 corners have a unit reference frame; the rest sit on the file's
    // zero-UV-area triangles (our fix-up pass gives those valid frames, checked elsewhere).
    assert_eq!(n, 54, "compared {n} corners");
}

/// On all four sample meshes (n-gons included): bevy_mikktspace run directly on the corners of
/// our triangulated mesh (UVs un-flipped to OBJ space) equals `generate_tangents` on that mesh:
/// the v flip, the vertex splitting and the fix-up pass must not disturb any solved frame.
#[test]
fn mikktspace_matches_bevy_on_all_sample_data() {
    let Some(root) = testdata() else { return };
    for name in ["cube", "doomcone", "doomcone_smooth", "rancid_geometry"] {
        let path = root.join(format!("bevy_mikktspace/data/{name}.obj"));
        let s = with_timeout({
            let path = path.clone();
            move || load_obj(&path, &LoadOptions::default()).unwrap()
        });
        let m = s.meshes[0].clone();
        let g = RefGeom {
            pos: m
                .indices
                .iter()
                .map(|&i| m.vertices[i as usize].position)
                .collect(),
            nrm: m
                .indices
                .iter()
                .map(|&i| m.vertices[i as usize].normal)
                .collect(),
            uv: m
                .indices
                .iter()
                .map(|&i| {
                    let u = m.vertices[i as usize].uv;
                    [u[0], 1.0 - u[1]]
                })
                .collect(),
            out: vec![],
        };
        let reference = with_timeout(move || run_ref(g));
        let mut regenerated = m.clone();
        let stats = generate_tangents(&mut regenerated, TangentMethod::MikkTSpace);
        assert_eq!(stats.method, TangentMethod::MikkTSpace);
        // 1e-5: the fix-up pass re-orthogonalises against the normalised normal.
        let n = compare(&regenerated, &reference, name, 1e-5);
        assert!(
            n * 2 >= m.indices.len(),
            "{name}: compared only {n} of {}",
            m.indices.len()
        );
    }
}

#[test]
fn rancid_geometry_has_no_nan_with_either_method() {
    let Some(root) = testdata() else { return };
    for method in [TangentMethod::MikkTSpace, TangentMethod::Fast] {
        let path = root.join("bevy_mikktspace/data/rancid_geometry.obj");
        let s = with_timeout(move || load_obj(&path, &opts(Some(method))).unwrap());
        assert_frames(&s.meshes[0], "rancid");
        assert!(
            s.report.tangent_fallbacks > 0,
            "{method:?}: the fix-ups are counted"
        );
        assert!(s.report.zero_area_triangles > 0);
        assert_eq!(s.report.stripped.get("'l' polylines"), Some(&90));
    }
}

#[test]
fn shapes_have_the_documented_frames() {
    let c = shapes::cube(2.0);
    assert_eq!((c.vertices.len(), c.triangle_count()), (24, 12));
    assert_frames(&c, "cube");
    assert_eq!(
        c.bounds(),
        Aabb {
            min: [-1.0; 3],
            max: [1.0; 3]
        }
    );
    for face in c.vertices.chunks(4) {
        let mut uvs: Vec<[f32; 2]> = face.iter().map(|v| v.uv).collect();
        uvs.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert_eq!(uvs, vec![[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]);
        for v in face {
            let n = Vec3::from(v.normal);
            let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
            assert_eq!(v.tangent[3], 1.0);
            // Texture-space u grows along t, v (down) grows along -bitangent.
            let p = Vec3::from(v.position);
            let b = n.cross(t);
            assert!(((p.dot(t) + 1.0) * 0.5 - v.uv[0]).abs() < 1e-6);
            assert!(((1.0 - p.dot(b)) * 0.5 - v.uv[1]).abs() < 1e-6);
            if n.y.abs() < 0.5 {
                assert!(
                    (b - Vec3::Y).length() < 1e-6,
                    "side faces: image up is world up"
                );
            }
        }
    }
    let p = shapes::plane(2.0);
    assert_frames(&p, "plane");
    let far_left = p
        .vertices
        .iter()
        .find(|v| v.position == [-1.0, 0.0, -1.0])
        .unwrap();
    assert_eq!(
        far_left.uv,
        [0.0, 0.0],
        "texture origin top-left at the far-left corner"
    );
    assert_eq!(far_left.normal, [0.0, 1.0, 0.0]);
    assert!(
        (Vec3::new(
            far_left.tangent[0],
            far_left.tangent[1],
            far_left.tangent[2]
        ) - Vec3::X)
            .length()
            < 1e-6
    );
    let g = shapes::grid(4.0, 16);
    assert_eq!((g.vertices.len(), g.triangle_count()), (17 * 17, 512));
    for t in g.indices.chunks(3) {
        let q = |k: usize| Vec3::from(g.vertices[t[k] as usize].position);
        assert!(
            (q(1) - q(0)).cross(q(2) - q(0)).y > 0.0,
            "counter-clockwise seen from +Y"
        );
    }
}

#[test]
fn obj_writer_round_trips() {
    let c = shapes::cube(1.0);
    let text = c.to_obj_string();
    let s = load_obj_from_str(&text, Path::new("rt.obj"), &LoadOptions::default()).unwrap();
    let m = &s.meshes[0];
    assert_eq!((m.vertices.len(), m.triangle_count()), (24, 12));
    for v in &c.vertices {
        let w = m
            .vertices
            .iter()
            .find(|w| w.position == v.position && w.normal == v.normal)
            .unwrap();
        assert_eq!(w.uv, v.uv);
        assert!(
            (Vec3::from_slice(&w.tangent[..3]) - Vec3::from_slice(&v.tangent[..3])).length() < 1e-5
        );
    }
}

#[test]
fn no_uvs_means_flat_shading_report() {
    let s = load_str("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let m = &s.meshes[0];
    assert!(!m.has_uvs && !m.has_tangents);
    assert_frames(m, "no uv");
    assert!(
        s.report
            .warnings
            .iter()
            .any(|w| w.contains("no texture coordinates"))
    );
    let s = load_obj_from_str(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\n",
        Path::new("a.obj"),
        &opts(None),
    )
    .unwrap();
    assert!(s.meshes[0].has_uvs && !s.meshes[0].has_tangents);
}

fn coord() -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(0.0f32),
        Just(1.0),
        Just(1e30),
        Just(-1e30),
        Just(1e-30),
        Just(3.4e38),
        -2.0f32..2.0,
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]
    /// Degenerate meshes (duplicate points, collinear, huge/tiny coordinates, zero-area and
    /// repeated UVs, zero normals): frames are always finite, unit and orthogonal.
    #[test]
    fn degenerate_meshes_give_valid_frames(
        pts in proptest::collection::vec((coord(), coord(), coord(), 0u8..4, 0u8..4, 0u8..3), 3..12),
        tris in proptest::collection::vec((0usize..12, 0usize..12, 0usize..12), 1..16),
        fast in any::<bool>(),
    ) {
        let n = pts.len();
        let vertices: Vec<Vertex> = pts.iter().map(|&(x, y, z, u, v, nk)| Vertex {
            position: [x, y, z],
            normal: [[0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1e-30, 0.0, 1e-30]][nk as usize],
            uv: [f32::from(u) * 0.5, f32::from(v) * 0.25],
            tangent: [0.0; 4],
        }).collect();
        let indices: Vec<u32> = tris.iter().flat_map(|&(a, b, c)| [a % n, b % n, c % n]).map(|i| i as u32).collect();
        let mut mesh = Mesh {
            name: "p".into(),
            submeshes: vec![Submesh { material: None, indices: 0..indices.len() as u32 }],
            vertices, indices, colors: None, has_uvs: true, has_tangents: false,
        };
        let method = if fast { TangentMethod::Fast } else { TangentMethod::MikkTSpace };
        let mesh = with_timeout(move || { generate_tangents(&mut mesh, method); mesh });
        for v in &mesh.vertices {
            let nn = Vec3::from(v.normal);
            let t = Vec3::from_slice(&v.tangent[..3]);
            prop_assert!(v.tangent.iter().chain(&v.normal).all(|x| x.is_finite()));
            prop_assert!((t.length() - 1.0).abs() < 1e-4 && (nn.length() - 1.0).abs() < 1e-4);
            prop_assert!(nn.dot(t).abs() < 1e-3);
        }
    }
}

/// Each library is read once however often `mtllib` names it: 200 repeats of one line would
/// otherwise give 200 copies of every material, and so 200 decodes of every texture.
#[test]
fn a_repeated_mtllib_line_reads_the_library_once() {
    let dir = std::env::temp_dir().join(format!("relief-mtllib-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("a.mtl"),
        "newmtl stone\nKd 1 0 0\nnewmtl moss\nKd 0 1 0\n",
    )
    .unwrap();
    let mut obj = "mtllib a.mtl\n".repeat(200);
    obj.push_str("mtllib ./a.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl moss\nf 1 2 3\n");
    std::fs::write(dir.join("scene.obj"), obj).unwrap();
    let scene = load_obj(&dir.join("scene.obj"), &LoadOptions::default()).unwrap();
    assert_eq!(
        scene.materials.len(),
        2,
        "{:?}",
        scene.materials.iter().map(|m| &m.name).collect::<Vec<_>>()
    );
    let used = scene.meshes[0].submeshes[0].material.expect("a material");
    assert_eq!(scene.materials[used].name, "moss");
    assert!(
        scene
            .report
            .warnings
            .iter()
            .any(|w| w.contains("200 repeated mtllib")),
        "{:?}",
        scene.report.warnings
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A face of 3,000 corners repeating three points once took over a minute, and a concave
/// 10⁵-corner face 6 s (ear clipping is quadratic or worse there). Repeats are dropped first and
/// faces over the corner limit are fanned and counted, so loading stays linear in file size.
/// The timeout is a hang guard (`with_timeout`); the times are in docs/benchmarks.md.
#[test]
fn huge_and_repetitive_faces_load_in_bounded_time_and_are_reported() {
    let mut repeats = String::from("v 0 0 0\nv 1 0 0\nv 0 1 0\nf");
    for i in 0..3000 {
        repeats.push_str(&format!(" {}", 1 + (i / 1000) % 3));
    }
    repeats.push('\n');
    let scene = with_timeout(move || load_str(&repeats)).unwrap();
    assert_eq!(
        scene.report.triangle_count, 1,
        "the repeats collapse to one triangle"
    );

    // A concave comb of 20,000 corners (over the limit): fanned, counted, and finished.
    let n = 20_000;
    let mut comb = String::new();
    for i in 0..n {
        let x = i as f64 / n as f64;
        let y = if i % 2 == 0 { 0.0 } else { 1.0 };
        comb.push_str(&format!("v {x} {y} 0\n"));
    }
    comb.push_str("v 1 -1 0\nv 0 -1 0\nf");
    for i in 1..=n + 2 {
        comb.push_str(&format!(" {i}"));
    }
    comb.push('\n');
    let scene = with_timeout(move || load_str(&comb)).unwrap();
    assert_eq!(scene.report.capped_polygons, 1);
    assert_eq!(scene.report.triangle_count, n);
    assert!(
        scene
            .report
            .to_string()
            .contains("1 over 1024 corners (fanned)")
    );
}

/// A UTF-16 OBJ and a file with NUL bytes say what the file is, and where, rather than reporting
/// "no faces" or a bad index that would send the user looking in the wrong place.
#[test]
fn utf16_and_binary_files_say_what_they_are() {
    let text = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let mut le: Vec<u8> = vec![0xFF, 0xFE];
    le.extend(text.encode_utf16().flat_map(u16::to_le_bytes));
    let mut be: Vec<u8> = vec![0xFE, 0xFF];
    be.extend(text.encode_utf16().flat_map(u16::to_be_bytes));
    let bare: Vec<u8> = text.encode_utf16().flat_map(u16::to_le_bytes).collect();
    for bytes in [le, be, bare] {
        let error = load_obj_from_bytes(&bytes, Path::new("wide.obj"), &LoadOptions::default())
            .expect_err("UTF-16 is refused");
        let message = error.to_string();
        assert!(
            message.contains("wide.obj: line 1: the file is UTF-16 text; convert it to UTF-8"),
            "{message}"
        );
    }
    let error = load_obj_from_bytes(
        b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\0 3\n",
        Path::new("bin.obj"),
        &LoadOptions::default(),
    )
    .expect_err("a NUL byte");
    assert!(
        error
            .to_string()
            .contains("bin.obj: line 4: a NUL byte at column 6"),
        "{error}"
    );
}

/// An over-long `v` line is reported as such, at its line, not as tobj's "color parse error".
#[test]
fn an_over_long_position_line_says_so_with_its_line() {
    for (line, n) in [
        ("v 0 0 0 1 1", 5),
        ("v 0 0 0 1 1 1 1", 7),
        ("v 0 0 0 1 1 1 9 9 9 9", 10),
    ] {
        let text = format!("v 1 0 0\n{line}\nv 0 1 0\nf 1 2 3\n");
        let error = load_str(&text).expect_err("refused");
        let message = error.to_string();
        assert!(
            message.contains("line 2:") && message.contains(&format!("found {n}")),
            "{message}"
        );
        assert!(!message.contains("color parse error"), "{message}");
    }
    assert!(
        load_str("v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n").is_ok(),
        "v x y z r g b stays valid"
    );
}

/// A coordinate that is not a number is reported at its line, naming the token, before tobj
/// would turn it into a "position parse error" without a line.
#[test]
fn a_non_numeric_coordinate_is_reported_at_its_line() {
    for (line, token) in [
        ("v a b c", "a"),
        ("vt x 0.5", "x"),
        ("v 0x10 0 0", "0x10"),
        ("vn 0 1 up", "up"),
    ] {
        let text = format!("v 0 0 0\nv 1 0 0\nv 0 1 0\n{line}\nf 1 2 3\n");
        let message = load_str(&text).expect_err("refused").to_string();
        assert!(
            message.contains("line 4:")
                && message.contains(&format!("coordinate '{token}' is not a number")),
            "{message}"
        );
    }
    // What Rust and tobj read as numbers still loads (non-finite positions are dropped later).
    assert!(load_str("v 0 0 0\nv 1e0 0 0\nv 0 +1 -0\nf 1 2 3\n").is_ok());
}
