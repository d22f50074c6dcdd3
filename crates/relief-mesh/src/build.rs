//! Mesh building: from `tobj`'s multi-index models to welded, triangulated meshes with
//! normals, then (in [`finish`]) tangents and the single `v` flip. Procedural shapes go
//! through [`finish`] too.

use glam::{DVec3, Vec3};

use crate::report::NormalSource;
use crate::tangents::{self, TangentMethod, TangentStats};
use crate::text::FaceInfo;
use crate::triangulate::{TriOutcome, triangulate};
use crate::{Mesh, Submesh, Vertex};

const NONE: u32 = u32::MAX;

/// Counters of the build step (summed over all models).
#[derive(Debug, Default, Clone)]
pub(crate) struct BuildStats {
    pub dropped_too_few: usize,
    pub dropped_non_finite: usize,
    pub fan_fallbacks: usize,
    pub capped_polygons: usize,
    pub degenerate_polygons: usize,
    pub zero_area_triangles: usize,
    pub normal_fixups: usize,
    pub color_fixups: usize,
    pub texcoord_fixups: usize,
    pub warnings: Vec<String>,
}

/// One `tobj` model turned into triangles (OBJ-space UVs, no tangents yet).
pub(crate) struct Part {
    pub name: String,
    pub material: Option<usize>,
    pub verts: Vec<Vertex>,
    pub indices: Vec<u32>,
    pub colors: Option<Vec<[f32; 3]>>,
    pub has_uvs: bool,
    pub normals: NormalSource,
}

#[inline]
fn p3(a: &[f32], i: usize) -> [f32; 3] {
    match a.get(3 * i..3 * i + 3) {
        Some(s) => [s[0], s[1], s[2]],
        None => [f32::NAN; 3],
    }
}

#[inline]
fn corner_angle(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let (u, v) = (b - a, c - a);
    let d = u.length() * v.length();
    if d > 0.0 && d.is_finite() {
        (u.dot(v) / d).clamp(-1.0, 1.0).acos()
    } else {
        0.0
    }
}

/// One model's faces as triangles of corner indices, the face each came from, and whether its
/// texture coordinates and normals can be taken from the file.
struct Faces {
    tris: Vec<[u32; 3]>,
    tri_face: Vec<u32>,
    has_uvs: bool,
    file_normals: bool,
}

/// Builds one model. `infos` are the pre-pass face records for this model's faces, if they
/// could be matched up.
pub(crate) fn build_part(
    model: &tobj::Model,
    infos: Option<&[FaceInfo]>,
    st: &mut BuildStats,
) -> Part {
    let m = &model.mesh;
    let faces = triangulate_faces(model, infos, st);
    let (nid, nnid) = normal_ids(m, &faces, infos);
    let normals = normal_values(m, &faces, &nid, nnid, st);
    let (verts, indices, colors) = weld(m, &faces, &nid, &normals, st);
    for t in indices.chunks_exact(3) {
        let p = |k: usize| DVec3::from(verts[t[k] as usize].position.map(f64::from));
        let cr = (p(1) - p(0)).cross(p(2) - p(0));
        if cr.length_squared() == 0.0 {
            st.zero_area_triangles += 1;
        }
    }
    Part {
        name: model.name.clone(),
        material: model.mesh.material_id,
        verts,
        indices,
        colors,
        has_uvs: faces.has_uvs,
        normals: if faces.file_normals {
            NormalSource::File
        } else {
            NormalSource::Generated
        },
    }
}

/// Every face with at least three finite corners, triangulated (polygons by ear clipping).
fn triangulate_faces(
    model: &tobj::Model,
    infos: Option<&[FaceInfo]>,
    st: &mut BuildStats,
) -> Faces {
    let m = &model.mesh;
    let npos = m.positions.len() / 3;
    let ntex = m.texcoords.len() / 2;
    let nnrm = m.normals.len() / 3;
    let corners = m.indices.len();
    let arity = |f: usize| -> usize {
        if m.face_arities.is_empty() {
            3
        } else {
            m.face_arities[f] as usize
        }
    };
    let nfaces = if m.face_arities.is_empty() {
        corners / 3
    } else {
        m.face_arities.len()
    };
    let pos_ok: Vec<bool> = (0..npos)
        .map(|i| p3(&m.positions, i).iter().all(|x| x.is_finite()))
        .collect();

    // Triangles as corner triples, and their face.
    let mut tris: Vec<[u32; 3]> =
        Vec::with_capacity(corners.saturating_sub(2 * nfaces).max(corners / 3));
    let mut tri_face: Vec<u32> = Vec::with_capacity(tris.capacity());
    let mut local: Vec<[u32; 3]> = Vec::new();
    let mut poly: Vec<DVec3> = Vec::new();
    let mut scratch: Vec<f64> = Vec::new();
    let (mut all_vt, mut any_vt, mut all_vn, mut any_vn) = (true, false, true, false);
    let mut kept_faces = 0usize;
    let mut start = 0usize;
    for f in 0..nfaces {
        let n = arity(f);
        let end = (start + n).min(corners);
        let idx = &m.indices[start..end];
        let s0 = start;
        start = end;
        if idx.len() < 3 {
            st.dropped_too_few += 1;
            continue;
        }
        if !idx
            .iter()
            .all(|&v| pos_ok.get(v as usize).copied().unwrap_or(false))
        {
            st.dropped_non_finite += 1;
            continue;
        }
        kept_faces += 1;
        let (has_vt, has_vn) = match infos {
            Some(i) => (i[f].has_vt, i[f].has_vn),
            None => (ntex > 0, nnrm > 0),
        };
        all_vt &= has_vt;
        any_vt |= has_vt;
        all_vn &= has_vn;
        any_vn |= has_vn;
        if idx.len() == 3 {
            tris.push([s0 as u32, s0 as u32 + 1, s0 as u32 + 2]);
            tri_face.push(f as u32);
            continue;
        }
        poly.clear();
        poly.extend(
            idx.iter()
                .map(|&v| DVec3::from(p3(&m.positions, v as usize).map(f64::from))),
        );
        local.clear();
        match triangulate(&poly, &mut local, &mut scratch) {
            TriOutcome::Ok => {}
            TriOutcome::FanFallback => st.fan_fallbacks += 1,
            TriOutcome::Degenerate => st.degenerate_polygons += 1,
            TriOutcome::Capped => st.capped_polygons += 1,
        }
        for t in &local {
            tris.push(t.map(|k| s0 as u32 + k));
            tri_face.push(f as u32);
        }
    }
    let has_uvs = kept_faces > 0 && all_vt && ntex > 0 && m.texcoord_indices.len() == corners;
    if any_vt && !has_uvs {
        st.warnings.push(format!(
            "object '{}': some faces have texture coordinates and some do not; treated as having none",
            model.name
        ));
    }
    let file_normals = kept_faces > 0 && all_vn && nnrm > 0 && m.normal_indices.len() == corners;
    if any_vn && !file_normals {
        st.warnings.push(format!(
            "object '{}': some faces have normals and some do not; all normals regenerated",
            model.name
        ));
    }

    Faces {
        tris,
        tri_face,
        has_uvs,
        file_normals,
    }
}

/// A normal id per corner: the file's normal index, or one id per (position, smoothing group)
/// for smooth faces and one per face for flat ones. Returns the ids and how many there are.
fn normal_ids(m: &tobj::Mesh, faces: &Faces, infos: Option<&[FaceInfo]>) -> (Vec<u32>, u32) {
    let npos = m.positions.len() / 3;
    let nnrm = m.normals.len() / 3;
    let corners = m.indices.len();
    let (tris, tri_face, file_normals) = (
        faces.tris.as_slice(),
        faces.tri_face.as_slice(),
        faces.file_normals,
    );
    let mut nid: Vec<u32> = vec![NONE; corners];
    let mut nnid = 0u32;
    if file_normals {
        for t in tris {
            for &c in t {
                nid[c as usize] = m.normal_indices[c as usize];
            }
        }
        nnid = nnrm as u32;
    } else {
        // Smoothing groups: corners of smooth faces share an id per (position, group); a
        // face with smoothing off gets its own id (flat).
        let mut head: Vec<u32> = vec![NONE; npos];
        let mut chain_next: Vec<u32> = Vec::new();
        let mut chain_group: Vec<u32> = Vec::new();
        let mut last_face = NONE;
        let mut flat_id = NONE;
        for (t, &f) in tris.iter().zip(tri_face) {
            let group = infos.map_or(0, |i| i[f as usize].smoothing);
            if group == 0 && f != last_face {
                flat_id = nnid;
                nnid += 1;
                chain_next.push(NONE);
                chain_group.push(0);
            }
            last_face = f;
            for &c in t {
                let c = c as usize;
                if nid[c] != NONE {
                    continue;
                }
                if group == 0 {
                    nid[c] = flat_id;
                    continue;
                }
                let v = m.indices[c] as usize;
                let mut cur = head[v];
                let mut found = NONE;
                while cur != NONE {
                    if chain_group[cur as usize] == group {
                        found = cur;
                        break;
                    }
                    cur = chain_next[cur as usize];
                }
                if found == NONE {
                    found = nnid;
                    nnid += 1;
                    chain_next.push(head[v]);
                    chain_group.push(group);
                    head[v] = found;
                }
                nid[c] = found;
            }
        }
    }
    (nid, nnid)
}

/// The normal of each id: the file's where it is usable, else the angle-weighted average of
/// the faces around it.
fn normal_values(
    m: &tobj::Mesh,
    faces: &Faces,
    nid: &[u32],
    nnid: u32,
    st: &mut BuildStats,
) -> Vec<Vec3> {
    let (tris, file_normals) = (faces.tris.as_slice(), faces.file_normals);
    let mut normals: Vec<Vec3> = vec![Vec3::ZERO; nnid as usize];
    let mut need_acc = !file_normals;
    if file_normals {
        for (i, n) in normals.iter_mut().enumerate() {
            let v = Vec3::from(p3(&m.normals, i));
            match v.try_normalize() {
                Some(u) => *n = u,
                None => need_acc = true,
            }
        }
    }
    if need_acc {
        let mut acc: Vec<DVec3> = vec![DVec3::ZERO; nnid as usize];
        for t in tris {
            let p = t.map(|c| {
                DVec3::from(p3(&m.positions, m.indices[c as usize] as usize).map(f64::from))
            });
            let Some(fnrm) = (p[1] - p[0]).cross(p[2] - p[0]).try_normalize() else {
                continue;
            };
            for k in 0..3 {
                let w = corner_angle(p[k], p[(k + 1) % 3], p[(k + 2) % 3]);
                if let Some(a) = acc.get_mut(nid[t[k] as usize] as usize) {
                    *a += fnrm * w;
                }
            }
        }
        for (i, n) in normals.iter_mut().enumerate() {
            if file_normals && *n != Vec3::ZERO {
                continue;
            }
            let computed = acc[i].try_normalize().map(|u| u.as_vec3());
            if file_normals || computed.is_none() {
                // A zero / non-finite file normal, or a vertex only on zero-area triangles.
                st.normal_fixups += 1;
            }
            *n = computed.unwrap_or(Vec3::Y);
        }
    }

    normals
}

/// Vertices welded from each corner's (position, texcoord, normal id), the triangles' indices
/// into them, and the vertex colours where the file has them.
type Welded = (Vec<Vertex>, Vec<u32>, Option<Vec<[f32; 3]>>);

fn weld(
    m: &tobj::Mesh,
    faces: &Faces,
    nid: &[u32],
    normals: &[Vec3],
    st: &mut BuildStats,
) -> Welded {
    let npos = m.positions.len() / 3;
    let (tris, has_uvs) = (faces.tris.as_slice(), faces.has_uvs);
    let mut head: Vec<u32> = vec![NONE; npos];
    let mut next: Vec<u32> = Vec::with_capacity(npos + npos / 2);
    let mut key_vt: Vec<u32> = Vec::with_capacity(npos + npos / 2);
    let mut key_n: Vec<u32> = Vec::with_capacity(npos + npos / 2);
    let mut verts: Vec<Vertex> = Vec::with_capacity(npos + npos / 2);
    let has_colors = m.vertex_color.len() >= npos * 3 && npos > 0;
    let mut colors: Vec<[f32; 3]> = Vec::new();
    let mut indices: Vec<u32> = Vec::with_capacity(tris.len() * 3);
    for t in tris {
        for &c in t {
            let c = c as usize;
            let v = m.indices[c];
            let vt = if has_uvs { m.texcoord_indices[c] } else { NONE };
            let n = nid[c];
            let mut cur = head[v as usize];
            while cur != NONE {
                let cu = cur as usize;
                if key_vt[cu] == vt && key_n[cu] == n {
                    break;
                }
                cur = next[cu];
            }
            if cur == NONE {
                cur = verts.len() as u32;
                next.push(head[v as usize]);
                head[v as usize] = cur;
                key_vt.push(vt);
                key_n.push(n);
                let mut uv = [0.0f32; 2];
                if vt != NONE {
                    if let Some(s) = m.texcoords.get(2 * vt as usize..2 * vt as usize + 2) {
                        uv = [s[0], s[1]];
                    }
                    if !uv.iter().all(|x| x.is_finite()) {
                        st.texcoord_fixups += 1;
                        uv = [0.0; 2];
                    }
                }
                verts.push(Vertex {
                    position: p3(&m.positions, v as usize),
                    normal: normals.get(n as usize).copied().unwrap_or(Vec3::Y).into(),
                    uv,
                    tangent: [0.0; 4],
                });
                if has_colors {
                    let mut col = p3(&m.vertex_color, v as usize);
                    if !col.iter().all(|x| x.is_finite()) {
                        st.color_fixups += 1;
                        col = [1.0; 3];
                    }
                    colors.push(col);
                }
            }
            indices.push(cur);
        }
    }
    for t in indices.chunks_exact(3) {
        let p = |k: usize| DVec3::from(verts[t[k] as usize].position.map(f64::from));
        let cr = (p(1) - p(0)).cross(p(2) - p(0));
        if cr.length_squared() == 0.0 {
            st.zero_area_triangles += 1;
        }
    }
    (verts, indices, has_colors.then_some(colors))
}

/// Groups consecutive parts of the same object (tobj splits an object at every `usemtl`)
/// into meshes with one submesh per material.
pub(crate) fn merge_parts(parts: Vec<Part>) -> Vec<(Part, Vec<Submesh>)> {
    let mut out: Vec<(Part, Vec<Submesh>)> = Vec::new();
    for p in parts {
        if p.indices.is_empty() {
            continue;
        }
        if let Some((acc, subs)) = out.last_mut()
            && acc.name == p.name
            && acc.has_uvs == p.has_uvs
            && acc.normals == p.normals
        {
            {
                let base = acc.verts.len() as u32;
                let start = acc.indices.len() as u32;
                acc.indices.extend(p.indices.iter().map(|i| i + base));
                let end = acc.indices.len() as u32;
                match (&mut acc.colors, p.colors) {
                    (Some(a), Some(b)) => a.extend(b),
                    (Some(a), None) => a.extend(std::iter::repeat_n([1.0; 3], p.verts.len())),
                    (None, Some(b)) => {
                        let mut a = vec![[1.0; 3]; acc.verts.len()];
                        a.extend(b);
                        acc.colors = Some(a);
                    }
                    (None, None) => {}
                }
                acc.verts.extend(p.verts);
                match subs.last_mut() {
                    Some(last) if last.material == p.material && last.indices.end == start => {
                        last.indices.end = end;
                    }
                    _ => subs.push(Submesh {
                        material: p.material,
                        indices: start..end,
                    }),
                }
                continue;
            }
        }
        let subs = vec![Submesh {
            material: p.material,
            indices: 0..p.indices.len() as u32,
        }];
        out.push((p, subs));
    }
    out
}

/// The last step of every mesh: tangent frames computed in OBJ UV space, then the one and
/// only `v` flip into texture space (`v_tex = 1 - v_obj`).
pub(crate) fn finish(
    name: String,
    mut verts: Vec<Vertex>,
    mut indices: Vec<u32>,
    submeshes: Vec<Submesh>,
    mut colors: Option<Vec<[f32; 3]>>,
    has_uvs: bool,
    method: Option<TangentMethod>,
) -> (Mesh, Option<TangentStats>) {
    let stats = match (has_uvs, method) {
        (true, Some(m)) => Some(tangents::compute(
            &mut verts,
            &mut indices,
            &mut colors,
            m,
            false,
        )),
        _ => {
            tangents::arbitrary_frames(&mut verts);
            None
        }
    };
    if has_uvs {
        for v in &mut verts {
            v.uv[1] = 1.0 - v.uv[1];
        }
    }
    let mesh = Mesh {
        name,
        vertices: verts,
        indices,
        submeshes,
        colors,
        has_uvs,
        has_tangents: stats.is_some(),
    };
    (mesh, stats)
}
