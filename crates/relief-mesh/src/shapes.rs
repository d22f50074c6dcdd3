//! Procedural meshes. They are built in OBJ conventions (UV origin bottom-left) and go through
//! the same final step as loaded meshes, so the `v` flip and the tangent frames match.

use glam::Vec3;

use crate::build::finish;
use crate::{Mesh, Submesh, TangentMethod, Vertex};

fn make(name: &str, verts: Vec<Vertex>, indices: Vec<u32>) -> Mesh {
    let n = indices.len() as u32;
    finish(
        name.to_owned(),
        verts,
        indices,
        vec![Submesh {
            material: None,
            indices: 0..n,
        }],
        None,
        true,
        Some(TangentMethod::MikkTSpace),
    )
    .0
}

/// The tutorial cube centred at the origin: 24 vertices, every face mapped to the whole
/// texture `[0, 1]²` upright when looked at from outside (side faces: image up = world +Y).
pub fn cube(size: f32) -> Mesh {
    let h = size * 0.5;
    // (normal, tangent = +u direction); bitangent (+v, image up) = cross(normal, tangent).
    let faces = [
        (Vec3::X, Vec3::NEG_Z),
        (Vec3::NEG_X, Vec3::Z),
        (Vec3::Y, Vec3::X),
        (Vec3::NEG_Y, Vec3::X),
        (Vec3::Z, Vec3::X),
        (Vec3::NEG_Z, Vec3::NEG_X),
    ];
    let mut verts = Vec::with_capacity(24);
    let mut indices = Vec::with_capacity(36);
    for (n, t) in faces {
        let b = n.cross(t);
        let base = verts.len() as u32;
        for (su, sv) in [(-1.0f32, -1.0f32), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let p = (n + t * su + b * sv) * h;
            verts.push(Vertex {
                position: p.into(),
                normal: n.into(),
                uv: [(su + 1.0) * 0.5, (sv + 1.0) * 0.5],
                tangent: [0.0; 4],
            });
        }
        indices.extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
    }
    make("cube", verts, indices)
}

/// A square in the XZ plane facing +Y, `size` wide, centred at the origin. Texture `u` runs
/// along +X; image up (OBJ `v`) points to -Z.
pub fn plane(size: f32) -> Mesh {
    let mut m = grid(size, 1);
    m.name = "plane".into();
    m
}

/// [`plane`] split into `subdivisions × subdivisions` quads (at least 1).
pub fn grid(size: f32, subdivisions: u32) -> Mesh {
    let n = subdivisions.max(1);
    let h = size * 0.5;
    let row = n + 1;
    let mut verts = Vec::with_capacity((row * row) as usize);
    for j in 0..=n {
        for i in 0..=n {
            let (fu, fj) = (i as f32 / n as f32, j as f32 / n as f32);
            verts.push(Vertex {
                position: [-h + size * fu, 0.0, -h + size * fj],
                normal: [0.0, 1.0, 0.0],
                uv: [fu, 1.0 - fj],
                tangent: [0.0; 4],
            });
        }
    }
    let mut indices = Vec::with_capacity((n * n * 6) as usize);
    for j in 0..n {
        for i in 0..n {
            let a = j * row + i;
            let b = a + row;
            let c = b + 1;
            let d = a + 1;
            indices.extend_from_slice(&[a, b, c, a, c, d]);
        }
    }
    make("grid", verts, indices)
}
