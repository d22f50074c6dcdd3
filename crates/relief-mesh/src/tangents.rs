//! Tangent frames: MikkTSpace (via `bevy_mikktspace`), a fast per-triangle accumulation
//! (Lengyel), and the one fix-up pass every frame goes through.
//!
//! Convention: `tangent.xyz` points along increasing `u`; the bitangent
//! `tangent.w * cross(normal, tangent.xyz)` points along increasing OBJ `v` (up in the image).
//! The functions here work on OBJ-space UVs (`v` up); [`generate_tangents`] on a finished
//! [`Mesh`] (texture-space UVs) un-flips `v` internally.

use glam::{DVec3, Vec3};
use serde::Serialize;

use crate::{Mesh, Vertex};

/// Which algorithm computes tangent frames.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub enum TangentMethod {
    /// MikkTSpace, byte-compatible with the C reference (what bakers use). Default.
    #[default]
    MikkTSpace,
    /// Per-triangle accumulation (Lengyel), then Gram-Schmidt. Much faster, slightly different
    /// where UV mapping is non-uniform.
    Fast,
}

/// What tangent generation did, for the report.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct TangentStats {
    /// The method used.
    pub method: TangentMethod,
    /// Triangles whose UVs have (numerically) zero area; they contribute no direction.
    pub degenerate_uv_triangles: usize,
    /// Corners MikkTSpace returned no tangent for.
    pub unsolved_corners: usize,
    /// Vertices duplicated because MikkTSpace gave their corners different frames.
    pub split_vertices: usize,
    /// Vertices whose tangent was degenerate and was replaced by a neighbour's.
    pub fixed_from_neighbours: usize,
    /// Vertices whose tangent was degenerate and got the deterministic fallback
    /// (perpendicular to the normal, towards world +X, or +Y when the normal is along X).
    pub fixed_fallback: usize,
    /// Vertices with `w = -1` (mirrored UVs).
    pub mirrored_vertices: usize,
}

impl TangentStats {
    /// Vertices whose tangent had to be fixed up.
    pub fn fixed(&self) -> usize {
        self.fixed_from_neighbours + self.fixed_fallback
    }
}

#[inline]
fn uv_obj(v: &Vertex, texture_space: bool) -> [f32; 2] {
    if texture_space {
        [v.uv[0], 1.0 - v.uv[1]]
    } else {
        v.uv
    }
}

struct MikkGeom<'a> {
    verts: &'a [Vertex],
    indices: &'a [u32],
    texture_space: bool,
    out: Vec<Option<[f32; 4]>>,
}

impl MikkGeom<'_> {
    #[inline]
    fn v(&self, face: usize, vert: usize) -> &Vertex {
        let i = self.indices.get(face * 3 + vert).copied().unwrap_or(0) as usize;
        &self.verts[i.min(self.verts.len().saturating_sub(1))]
    }
}

impl bevy_mikktspace::Geometry for MikkGeom<'_> {
    fn num_faces(&self) -> usize {
        self.indices.len() / 3
    }
    fn num_vertices_of_face(&self, _face: usize) -> usize {
        3
    }
    fn position(&self, face: usize, vert: usize) -> [f32; 3] {
        self.v(face, vert).position
    }
    fn normal(&self, face: usize, vert: usize) -> [f32; 3] {
        self.v(face, vert).normal
    }
    fn tex_coord(&self, face: usize, vert: usize) -> [f32; 2] {
        uv_obj(self.v(face, vert), self.texture_space)
    }
    fn set_tangent(&mut self, t: Option<bevy_mikktspace::TangentSpace>, face: usize, vert: usize) {
        if let Some(slot) = self.out.get_mut(face * 3 + vert) {
            *slot = t.map(|t| t.tangent_encoded());
        }
    }
}

/// Runs MikkTSpace and returns one encoded tangent per corner (`None` = unsolved).
pub(crate) fn mikk_corners(
    verts: &[Vertex],
    indices: &[u32],
    texture_space: bool,
) -> Vec<Option<[f32; 4]>> {
    let mut g = MikkGeom {
        verts,
        indices,
        texture_space,
        out: vec![None; indices.len() / 3 * 3],
    };
    // The error type is uninhabited; nothing to handle.
    let _ = bevy_mikktspace::generate_tangents(&mut g);
    g.out
}

/// MikkTSpace, writing per-corner results into vertices, duplicating vertices whose corners
/// disagree.
fn mikk(
    verts: &mut Vec<Vertex>,
    indices: &mut [u32],
    colors: &mut Option<Vec<[f32; 3]>>,
    texture_space: bool,
    stats: &mut TangentStats,
) -> Vec<bool> {
    let corners = mikk_corners(verts, indices, texture_space);
    let n = verts.len();
    let mut assigned = vec![false; n];
    // Chain of duplicates per original vertex, to reuse an identical copy.
    let mut dup_next: Vec<u32> = vec![u32::MAX; n];
    for (c, t) in corners.iter().enumerate() {
        let Some(t) = *t else {
            stats.unsolved_corners += 1;
            continue;
        };
        let vi = indices[c] as usize;
        if !assigned[vi] {
            verts[vi].tangent = t;
            assigned[vi] = true;
            continue;
        }
        // Find a copy with the same tangent.
        let mut cur = vi;
        loop {
            if verts[cur].tangent == t {
                indices[c] = cur as u32;
                break;
            }
            let next = dup_next[cur];
            if next == u32::MAX {
                let mut copy = verts[vi];
                copy.tangent = t;
                let ni = verts.len();
                verts.push(copy);
                if let Some(cols) = colors.as_mut() {
                    let col = cols.get(vi).copied().unwrap_or([1.0; 3]);
                    cols.push(col);
                }
                assigned.push(true);
                dup_next.push(u32::MAX);
                dup_next[cur] = ni as u32;
                indices[c] = ni as u32;
                stats.split_vertices += 1;
                break;
            }
            cur = next as usize;
        }
    }
    assigned
}

/// Per-triangle accumulation: flat arrays, one pass over triangles, one over vertices.
fn fast(
    verts: &mut [Vertex],
    indices: &[u32],
    texture_space: bool,
    stats: &mut TangentStats,
) -> Vec<bool> {
    let n = verts.len();
    let mut tan = vec![[0f32; 3]; n];
    let mut bit = vec![[0f32; 3]; n];
    let vsign = if texture_space { -1.0f64 } else { 1.0 };
    for t in indices.chunks_exact(3) {
        let (i0, i1, i2) = (t[0] as usize, t[1] as usize, t[2] as usize);
        if i0 >= n || i1 >= n || i2 >= n {
            continue;
        }
        let (a, b, c) = (&verts[i0], &verts[i1], &verts[i2]);
        let p0 = DVec3::from(a.position.map(f64::from));
        let e1 = DVec3::from(b.position.map(f64::from)) - p0;
        let e2 = DVec3::from(c.position.map(f64::from)) - p0;
        let du1 = f64::from(b.uv[0] - a.uv[0]);
        let dv1 = f64::from(b.uv[1] - a.uv[1]) * vsign;
        let du2 = f64::from(c.uv[0] - a.uv[0]);
        let dv2 = f64::from(c.uv[1] - a.uv[1]) * vsign;
        let r = du1 * dv2 - du2 * dv1;
        if r == 0.0 || !r.is_finite() {
            stats.degenerate_uv_triangles += 1;
            continue;
        }
        // Directions only (the 1/r scale cancels under normalisation, its sign does not).
        let s = r.signum();
        let sdir = (e1 * dv2 - e2 * dv1) * s;
        let tdir = (e2 * du1 - e1 * du2) * s;
        let (sl, tl) = (sdir.length(), tdir.length());
        if !(sl > 0.0 && sl.is_finite() && tl > 0.0 && tl.is_finite()) {
            stats.degenerate_uv_triangles += 1;
            continue;
        }
        let sd = (sdir / sl).as_vec3();
        let td = (tdir / tl).as_vec3();
        for &i in &[i0, i1, i2] {
            let ta = &mut tan[i];
            ta[0] += sd.x;
            ta[1] += sd.y;
            ta[2] += sd.z;
            let ba = &mut bit[i];
            ba[0] += td.x;
            ba[1] += td.y;
            ba[2] += td.z;
        }
    }
    let mut ok = vec![false; n];
    for (i, v) in verts.iter_mut().enumerate() {
        let nrm = Vec3::from(v.normal);
        let t = Vec3::from(tan[i]);
        let b = Vec3::from(bit[i]);
        let w = if nrm.cross(t).dot(b) < 0.0 { -1.0 } else { 1.0 };
        v.tangent = [t.x, t.y, t.z, w];
        ok[i] = t.length_squared() > 0.0;
    }
    ok
}

/// A unit vector perpendicular to `n`, deterministic: towards +X, or +Y when `n` is close to X.
pub(crate) fn fallback_tangent(n: Vec3) -> Vec3 {
    let axis = if n.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let t = axis - n * n.dot(axis);
    t.try_normalize().unwrap_or(Vec3::X)
}

#[inline]
fn orthonormalise(n: Vec3, t: Vec3) -> Option<Vec3> {
    if !t.is_finite() {
        return None;
    }
    let t = t - n * n.dot(t);
    let l2 = t.length_squared();
    // Relative threshold: a tangent (almost) parallel to the normal is no tangent.
    if l2.is_finite() && l2 > 1e-12 {
        Some(t / l2.sqrt())
    } else {
        None
    }
}

/// The fix-up pass every frame goes through: normals unit; tangents Gram-Schmidt'ed against
/// the normal; degenerate tangents replaced by a neighbour's (through shared triangles) or by
/// [`fallback_tangent`]; `w` forced to ±1. Leaves no NaN and nothing non-unit.
pub(crate) fn fixup(
    verts: &mut [Vertex],
    indices: &[u32],
    solved: &[bool],
    stats: &mut TangentStats,
) {
    let n = verts.len();
    let mut good = vec![false; n];
    let mut any_bad = false;
    for (i, v) in verts.iter_mut().enumerate() {
        let nrm = Vec3::from(v.normal).try_normalize().unwrap_or(Vec3::Y);
        v.normal = nrm.into();
        let w = if v.tangent[3] < 0.0 { -1.0 } else { 1.0 };
        let t = Vec3::new(v.tangent[0], v.tangent[1], v.tangent[2]);
        match orthonormalise(nrm, t).filter(|_| solved.get(i).copied().unwrap_or(false)) {
            Some(t) => {
                v.tangent = [t.x, t.y, t.z, w];
                good[i] = true;
            }
            None => {
                v.tangent = [0.0, 0.0, 0.0, w];
                any_bad = true;
            }
        }
    }
    if any_bad {
        // Borrow from the good corners of the triangles a bad vertex is part of.
        let mut acc = vec![[0f32; 4]; n];
        for t in indices.chunks_exact(3) {
            for k in 0..3 {
                let i = t[k] as usize;
                if i >= n || good[i] {
                    continue;
                }
                for &j in &[t[(k + 1) % 3] as usize, t[(k + 2) % 3] as usize] {
                    if j < n && good[j] {
                        let tj = verts[j].tangent;
                        let a = &mut acc[i];
                        a[0] += tj[0];
                        a[1] += tj[1];
                        a[2] += tj[2];
                        a[3] += tj[3];
                    }
                }
            }
        }
        for i in 0..n {
            if good[i] {
                continue;
            }
            let nrm = Vec3::from(verts[i].normal);
            let a = acc[i];
            match orthonormalise(nrm, Vec3::new(a[0], a[1], a[2])) {
                Some(t) => {
                    let w = if a[3] < 0.0 { -1.0 } else { 1.0 };
                    verts[i].tangent = [t.x, t.y, t.z, w];
                    stats.fixed_from_neighbours += 1;
                }
                None => {
                    let t = fallback_tangent(nrm);
                    verts[i].tangent = [t.x, t.y, t.z, 1.0];
                    stats.fixed_fallback += 1;
                }
            }
        }
    }
    stats.mirrored_vertices = verts.iter().filter(|v| v.tangent[3] < 0.0).count();
}

/// Computes frames on raw vertex data. `texture_space`: whether `uv` has `v` pointing down
/// (finished meshes) or up (OBJ space, inside the builder).
pub(crate) fn compute(
    verts: &mut Vec<Vertex>,
    indices: &mut [u32],
    colors: &mut Option<Vec<[f32; 3]>>,
    method: TangentMethod,
    texture_space: bool,
) -> TangentStats {
    let mut stats = TangentStats {
        method,
        ..TangentStats::default()
    };
    let solved = match method {
        TangentMethod::MikkTSpace => mikk(verts, indices, colors, texture_space, &mut stats),
        TangentMethod::Fast => fast(verts, indices, texture_space, &mut stats),
    };
    if method == TangentMethod::MikkTSpace {
        // MikkTSpace does not count these itself.
        stats.degenerate_uv_triangles = count_degenerate_uv(verts, indices);
    }
    fixup(verts, indices, &solved, &mut stats);
    stats
}

fn count_degenerate_uv(verts: &[Vertex], indices: &[u32]) -> usize {
    indices
        .chunks_exact(3)
        .filter(|t| {
            let g = |k: usize| verts.get(t[k] as usize).map_or([0.0; 2], |v| v.uv);
            let (a, b, c) = (g(0), g(1), g(2));
            let r = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
            r == 0.0 || !r.is_finite()
        })
        .count()
}

/// Fills deterministic frames for a mesh without UVs (not counted as fixes).
pub(crate) fn arbitrary_frames(verts: &mut [Vertex]) {
    for v in verts {
        let n = Vec3::from(v.normal).try_normalize().unwrap_or(Vec3::Y);
        v.normal = n.into();
        let t = fallback_tangent(n);
        v.tangent = [t.x, t.y, t.z, 1.0];
    }
}

/// (Re)computes the tangent frames of a finished mesh. Vertices may be added (MikkTSpace can
/// give one vertex's corners different frames). A mesh without UVs gets arbitrary but valid
/// frames and keeps `has_tangents == false`.
pub fn generate_tangents(mesh: &mut Mesh, method: TangentMethod) -> TangentStats {
    if !mesh.has_uvs {
        arbitrary_frames(&mut mesh.vertices);
        mesh.has_tangents = false;
        return TangentStats {
            method,
            ..TangentStats::default()
        };
    }
    let stats = compute(
        &mut mesh.vertices,
        &mut mesh.indices,
        &mut mesh.colors,
        method,
        true,
    );
    mesh.has_tangents = true;
    stats
}
