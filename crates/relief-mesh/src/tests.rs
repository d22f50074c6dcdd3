//! Unit tests of the loader on inline OBJ text.
#![allow(clippy::unwrap_used)]

use super::*;

fn load(text: &str) -> Result<ObjScene, MeshError> {
    load_obj_from_str(
        text,
        Path::new("/nonexistent/inline.obj"),
        &LoadOptions::default(),
    )
}

#[test]
fn quad_with_uvs() {
    let s = load(
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    let m = &s.meshes[0];
    assert_eq!(m.triangle_count(), 2);
    assert_eq!(m.vertices.len(), 4);
    assert!(m.has_uvs && m.has_tangents);
    // v flipped into texture space: OBJ (0,0) bottom-left -> (0,1).
    let v0 = m
        .vertices
        .iter()
        .find(|v| v.position == [0.0, 0.0, 0.0])
        .unwrap();
    assert_eq!(v0.uv, [0.0, 1.0]);
    // Tangent along +u = +X, bitangent along OBJ +v = +Y, normal +Z (generated, flat).
    assert_eq!(v0.normal, [0.0, 0.0, 1.0]);
    assert!(
        (v0.tangent[0] - 1.0).abs() < 1e-6 && v0.tangent[3] == 1.0,
        "{:?}",
        v0.tangent
    );
}

#[test]
fn a_cube_is_closed_a_plane_or_an_opened_cube_is_not() {
    let cube = crate::shapes::cube(1.0);
    // The cube's faces have their own vertices (split normals and UVs): closed by position.
    assert!(cube.is_closed());
    assert!(!crate::shapes::plane(1.0).is_closed());
    assert!(!crate::shapes::grid(1.0, 4).is_closed());
    let mut opened = cube.clone();
    opened.indices.truncate(opened.indices.len() - 6);
    assert!(!opened.is_closed(), "one face removed");
    let mut flipped = cube.clone();
    flipped.indices.swap(0, 1);
    assert!(
        !flipped.is_closed(),
        "a triangle wound against its neighbours"
    );
}
