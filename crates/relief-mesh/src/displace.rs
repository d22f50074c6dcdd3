//! The CPU side of the true-displacement reference: what a GPU needs to turn every triangle of a
//! mesh into a displaced grid without storing the grid.
//!
//! wgpu has no tessellation stage, and a stored grid with one vertex per height texel would take
//! hundreds of megabytes for a cube. Instead each triangle becomes one *instance* carrying its
//! three vertices, and one shared index pattern enumerates the `n × n` sub-triangles of a
//! barycentric grid; the vertex shader places and displaces each grid vertex. The pattern's local
//! vertex id is `row · (n + 1) + column`, where `row` counts steps towards the triangle's third
//! corner and `column` steps towards its second.
//!
//! Faces whose vertices are split (a cube's sharp edges) would crack apart once displaced along
//! their own normals; every such edge becomes a *seam*: an instance holding both sides' edge
//! vertices, drawn as a strip of `n` quads that joins the two displaced edges. Open boundary edges
//! get no seam, so a single quad stays a single displaced patch.

use std::collections::HashMap;

use crate::{Mesh, Vertex};

/// One triangle of the source mesh, as the grid's instance data.
pub type TriangleInstance = [Vertex; 3];

/// Two triangles' copies of one geometric edge, as the seam strip's instance data:
/// `[a0, a1, b0, b1]` with `a0`/`b0` at the same position and `a1`/`b1` at the same position.
pub type SeamInstance = [Vertex; 4];

/// Where three or more split vertices meet (a cube's corner), the seam strips leave a small
/// polygon open between the faces' displaced corners; a cap triangle closes it:
/// `[a, b, c]`, drawn as one triangle (the grid instance layout, undivided).
pub type CapInstance = [Vertex; 3];

/// Everything the GPU needs to draw a mesh as its displaced reference grid.
#[derive(Clone, Debug, PartialEq)]
pub struct DisplacedGrid {
    /// One instance per triangle.
    pub triangles: Vec<TriangleInstance>,
    /// One instance per pair of split edges, ordered by [`seam_owners`](Self::seam_owners).
    pub seams: Vec<SeamInstance>,
    /// For each seam, the index of the triangle its `a` side belongs to (ascending), so a draw of
    /// a range of triangles (one submesh) can draw exactly their seams.
    pub seam_owners: Vec<u32>,
    /// Corner caps, ordered by [`cap_owners`](Self::cap_owners).
    pub caps: Vec<CapInstance>,
    /// For each cap, the lowest-numbered triangle that meets at its corner (ascending).
    pub cap_owners: Vec<u32>,
    /// Object-space length of one UV unit: `sqrt(Σ area / Σ UV area)` over the mesh's
    /// triangles. Displacement `z` (in UV units) moves a vertex `z · uv_length` along its normal.
    /// One value per mesh keeps shared edge vertices bit-identical on both triangles.
    pub uv_length: f32,
    /// The longest extent of any triangle edge along u or along v, in UV units.
    pub max_uv_extent: f32,
    /// Whether every edge is shared by at least two triangles (a closed surface): then faces
    /// turned away from the eye are hidden and may be skipped.
    pub closed: bool,
}

impl DisplacedGrid {
    /// Grid steps per triangle side so that no quad edge spans more than `1 / density` texels
    /// of a `texels`-wide height map along u or v, capped so the whole mesh stays under
    /// `max_triangles` sub-triangles (the cap is reported by comparing with the uncapped value).
    pub fn steps_for(&self, texels: u32, density: f32, max_triangles: u64) -> GridSteps {
        let density = if density.is_finite() && density > 0.0 {
            density
        } else {
            1.0
        };
        let wanted = (f64::from(self.max_uv_extent) * f64::from(texels) * f64::from(density))
            .ceil()
            .clamp(1.0, 65_535.0) as u32;
        let triangles = self.triangles.len().max(1) as u64;
        let affordable = ((max_triangles / triangles) as f64).sqrt().floor().max(1.0) as u32;
        GridSteps {
            wanted,
            used: wanted.min(affordable),
        }
    }
}

/// How finely a reference grid is divided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct GridSteps {
    /// Steps the density asked for.
    pub wanted: u32,
    /// Steps used after the triangle budget.
    pub used: u32,
}

/// An edge by its end positions' bit patterns, smaller first.
type EdgeKey = ([u32; 3], [u32; 3]);
/// One triangle's use of an edge: its two vertex indices (in key order) and the triangle.
type EdgeUse = (u32, u32, u32);

/// How a mesh's UVs sit on it: what the parallax methods need to turn UV-unit heights into object
/// units, and where a silhouette ends.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UvExtent {
    /// Object-space length of one UV unit: `sqrt(area / UV area)` (1 for a mesh without UV area).
    pub uv_length: f32,
    /// The smallest u and v of any vertex.
    pub min: [f32; 2],
    /// The largest u and v of any vertex.
    pub max: [f32; 2],
}

/// The [`UvExtent`] of `mesh`'s indexed triangles; non-finite UVs are skipped.
pub fn uv_extent(mesh: &Mesh) -> UvExtent {
    let vertex = |i: u32| mesh.vertices.get(i as usize).copied().unwrap_or_default();
    let (mut area, mut uv_area) = (0.0f64, 0.0f64);
    let (mut min, mut max) = ([f32::INFINITY; 2], [f32::NEG_INFINITY; 2]);
    for tri in mesh.indices.chunks_exact(3) {
        let [a, b, c] = [vertex(tri[0]), vertex(tri[1]), vertex(tri[2])];
        area += triangle_area(a.position, b.position, c.position);
        uv_area += uv_triangle_area(a.uv, b.uv, c.uv);
        for v in [a, b, c] {
            for axis in 0..2 {
                if v.uv[axis].is_finite() {
                    min[axis] = min[axis].min(v.uv[axis]);
                    max[axis] = max[axis].max(v.uv[axis]);
                }
            }
        }
    }
    if min[0] > max[0] || min[1] > max[1] {
        (min, max) = ([0.0; 2], [1.0; 2]);
    }
    let uv_length = if uv_area > 1e-20 && area > 0.0 && area.is_finite() {
        (area / uv_area).sqrt() as f32
    } else {
        1.0
    };
    UvExtent {
        uv_length,
        min,
        max,
    }
}

/// Builds the reference grid data of `mesh`: its triangles as instances, its split edges as seams.
pub fn displaced_grid(mesh: &Mesh) -> DisplacedGrid {
    let vertex = |i: u32| mesh.vertices.get(i as usize).copied().unwrap_or_default();
    let mut triangles = Vec::with_capacity(mesh.indices.len() / 3);
    let mut max_uv_extent = 0.0f32;
    // Edges keyed by their end positions (bit patterns, smaller first): two triangles that list
    // the same positions with different vertex indices are split there and need a seam.
    let mut edges: HashMap<EdgeKey, Vec<EdgeUse>> = HashMap::new();
    for (triangle, tri) in mesh.indices.chunks_exact(3).enumerate() {
        // One instance per index triple keeps instance numbers equal to triangle numbers, so a
        // submesh's index range maps to an instance range.
        let [a, b, c] = [vertex(tri[0]), vertex(tri[1]), vertex(tri[2])];
        triangles.push([a, b, c]);
        for (p, q) in [(a, b), (b, c), (c, a)] {
            max_uv_extent = max_uv_extent
                .max((p.uv[0] - q.uv[0]).abs())
                .max((p.uv[1] - q.uv[1]).abs());
        }
        for (i, j) in [(tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])] {
            let (pi, pj) = (bits(vertex(i).position), bits(vertex(j).position));
            let (key, edge) = if pi <= pj {
                ((pi, pj), (i, j))
            } else {
                ((pj, pi), (j, i))
            };
            edges
                .entry(key)
                .or_default()
                .push((edge.0, edge.1, triangle as u32));
        }
    }
    let closed = !edges.is_empty() && edges.values().all(|list| list.len() >= 2);
    let (caps, cap_owners) = corner_caps(mesh);
    let mut owned: Vec<(u32, SeamInstance)> = Vec::new();
    for list in edges.values() {
        let [first, rest @ ..] = list.as_slice() else {
            continue;
        };
        // A non-manifold edge shared by more than two triangles joins each to the first.
        for other in rest {
            if (other.0, other.1) == (first.0, first.1) {
                continue;
            }
            owned.push((
                first.2.min(other.2),
                [
                    vertex(first.0),
                    vertex(first.1),
                    vertex(other.0),
                    vertex(other.1),
                ],
            ));
        }
    }
    // Hash order is random; ordering by owner (then position) keeps the buffers reproducible.
    owned.sort_by(|x, y| {
        x.0.cmp(&y.0).then_with(|| {
            bits(x.1[0].position)
                .cmp(&bits(y.1[0].position))
                .then_with(|| bits(x.1[1].position).cmp(&bits(y.1[1].position)))
        })
    });
    let uv_length = uv_extent(mesh).uv_length;
    DisplacedGrid {
        triangles,
        seam_owners: owned.iter().map(|(owner, _)| *owner).collect(),
        seams: owned.into_iter().map(|(_, seam)| seam).collect(),
        caps,
        cap_owners,
        uv_length,
        max_uv_extent,
        closed,
    }
}

impl DisplacedGrid {
    /// The triangles of `range` worth drawing from `eye` (object space), as runs of instances:
    /// all of them on an open surface; on a closed one, those whose plane the eye is not behind
    /// by more than `margin` (the largest displacement), since the rest face away and are hidden.
    pub fn visible_runs(
        &self,
        range: std::ops::Range<u32>,
        eye: [f32; 3],
        margin: f32,
    ) -> Vec<std::ops::Range<u32>> {
        if !self.closed {
            return vec![range];
        }
        let mut runs: Vec<std::ops::Range<u32>> = Vec::new();
        for index in range {
            let Some([a, b, c]) = self.triangles.get(index as usize) else {
                break;
            };
            let sub = |p: [f32; 3], q: [f32; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
            let (u, v, w) = (
                sub(b.position, a.position),
                sub(c.position, a.position),
                sub(eye, a.position),
            );
            let n = [
                u[1] * v[2] - u[2] * v[1],
                u[2] * v[0] - u[0] * v[2],
                u[0] * v[1] - u[1] * v[0],
            ];
            let length = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
            let facing = n[0] * w[0] + n[1] * w[1] + n[2] * w[2];
            // NaN or degenerate: keep it (never lose geometry to a bad number).
            let hidden = length > 0.0 && facing < -margin * length;
            if hidden {
                continue;
            }
            match runs.last_mut() {
                Some(run) if run.end == index => run.end = index + 1,
                _ => runs.push(index..index + 1),
            }
        }
        runs
    }

    /// The caps owned by triangles `first..end`, as a range of [`caps`](Self::caps).
    pub fn caps_of(&self, triangles: std::ops::Range<u32>) -> std::ops::Range<u32> {
        let start = self.cap_owners.partition_point(|&t| t < triangles.start);
        let end = self.cap_owners.partition_point(|&t| t < triangles.end);
        start as u32..end as u32
    }

    /// The seams owned by triangles `first..end`, as a range of [`seams`](Self::seams).
    pub fn seams_of(&self, triangles: std::ops::Range<u32>) -> std::ops::Range<u32> {
        let start = self.seam_owners.partition_point(|&t| t < triangles.start);
        let end = self.seam_owners.partition_point(|&t| t < triangles.end);
        start as u32..end as u32
    }
}

/// Caps for every position where three or more distinct vertices (split normals) meet: a fan
/// over them, ordered by angle around their mean normal so it does not fold over itself.
fn corner_caps(mesh: &Mesh) -> (Vec<CapInstance>, Vec<u32>) {
    let mut corners: HashMap<[u32; 3], (Vec<u32>, u32)> = HashMap::new();
    for (triangle, tri) in mesh.indices.chunks_exact(3).enumerate() {
        for &index in tri {
            let Some(vertex) = mesh.vertices.get(index as usize) else {
                continue;
            };
            let entry = corners
                .entry(bits(vertex.position))
                .or_insert_with(|| (Vec::new(), triangle as u32));
            if !entry.0.contains(&index) {
                entry.0.push(index);
            }
            entry.1 = entry.1.min(triangle as u32);
        }
    }
    let mut caps: Vec<(u32, [u32; 3], CapInstance)> = Vec::new();
    for (key, (indices, owner)) in corners {
        if indices.len() < 3 {
            continue;
        }
        let vertices: Vec<Vertex> = indices.iter().map(|&i| mesh.vertices[i as usize]).collect();
        let mean = vertices.iter().fold([0.0f32; 3], |acc, v| {
            [
                acc[0] + v.normal[0],
                acc[1] + v.normal[1],
                acc[2] + v.normal[2],
            ]
        });
        // Two axes perpendicular to the mean normal; sort the normals by angle in that plane.
        let helper = if mean[0].abs() < 0.9 * (mean[0].abs() + mean[1].abs() + mean[2].abs()) {
            [1.0, 0.0, 0.0]
        } else {
            [0.0, 1.0, 0.0]
        };
        let cross = |a: [f32; 3], b: [f32; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let dot = |a: [f32; 3], b: [f32; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let x = cross(mean, helper);
        let y = cross(mean, x);
        let mut ordered = vertices;
        ordered.sort_by(|a, b| {
            let angle = |v: &Vertex| dot(v.normal, y).atan2(dot(v.normal, x));
            angle(a).total_cmp(&angle(b))
        });
        for k in 1..ordered.len() - 1 {
            caps.push((owner, key, [ordered[0], ordered[k], ordered[k + 1]]));
        }
    }
    caps.sort_by(|a, b| a.0.cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let owners = caps.iter().map(|(owner, _, _)| *owner).collect();
    (caps.into_iter().map(|(_, _, cap)| cap).collect(), owners)
}

fn bits(p: [f32; 3]) -> [u32; 3] {
    // +0.0 and −0.0 are one position.
    p.map(|c| if c == 0.0 { 0 } else { c.to_bits() })
}

fn triangle_area(a: [f32; 3], b: [f32; 3], c: [f32; 3]) -> f64 {
    let d = |p: [f32; 3], q: [f32; 3]| {
        [
            f64::from(q[0] - p[0]),
            f64::from(q[1] - p[1]),
            f64::from(q[2] - p[2]),
        ]
    };
    let (u, v) = (d(a, b), d(a, c));
    let cross = [
        u[1] * v[2] - u[2] * v[1],
        u[2] * v[0] - u[0] * v[2],
        u[0] * v[1] - u[1] * v[0],
    ];
    0.5 * (cross[0] * cross[0] + cross[1] * cross[1] + cross[2] * cross[2]).sqrt()
}

fn uv_triangle_area(a: [f32; 2], b: [f32; 2], c: [f32; 2]) -> f64 {
    let (u, v) = (
        [f64::from(b[0] - a[0]), f64::from(b[1] - a[1])],
        [f64::from(c[0] - a[0]), f64::from(c[1] - a[1])],
    );
    0.5 * (u[0] * v[1] - u[1] * v[0]).abs()
}

/// The shared index pattern of an `n`-step triangle grid (local ids `row · (n + 1) + column`),
/// counter-clockwise like the source triangle.
pub fn grid_pattern(n: u32) -> Vec<u32> {
    let n = n.max(1);
    let id = |row: u32, column: u32| row * (n + 1) + column;
    let mut indices = Vec::with_capacity((n * n * 3) as usize);
    for row in 0..n {
        for column in 0..n - row {
            indices.extend_from_slice(&[id(row, column), id(row, column + 1), id(row + 1, column)]);
            if column + 1 < n - row {
                indices.extend_from_slice(&[
                    id(row, column + 1),
                    id(row + 1, column + 1),
                    id(row + 1, column),
                ]);
            }
        }
    }
    indices
}

/// The shared index pattern of an `n`-step seam strip (local ids `2·step + side`, side 0 = a, 1 = b).
pub fn seam_pattern(n: u32) -> Vec<u32> {
    let n = n.max(1);
    let mut indices = Vec::with_capacity((n * 6) as usize);
    for k in 0..n {
        let (a0, b0, a1, b1) = (2 * k, 2 * k + 1, 2 * k + 2, 2 * k + 3);
        indices.extend_from_slice(&[a0, b0, a1, a1, b0, b1]);
    }
    indices
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shapes;

    #[test]
    fn a_grid_pattern_covers_the_triangle_once() {
        for n in [1, 2, 5, 16] {
            let pattern = grid_pattern(n);
            assert_eq!(pattern.len() as u32, n * n * 3, "n = {n}");
            // Sum of signed areas of sub-triangles in barycentric (column, row) space equals the
            // whole triangle's: no gaps, no overlaps, all counter-clockwise.
            let mut total = 0.0;
            for tri in pattern.chunks_exact(3) {
                let p = [tri[0], tri[1], tri[2]]
                    .map(|id| ((id % (n + 1)) as f64, (id / (n + 1)) as f64));
                let area = 0.5
                    * ((p[1].0 - p[0].0) * (p[2].1 - p[0].1)
                        - (p[2].0 - p[0].0) * (p[1].1 - p[0].1));
                assert!(area > 0.0, "n = {n}: {tri:?} is not counter-clockwise");
                assert!(
                    p.iter().all(|&(c, r)| c + r <= n as f64),
                    "outside the triangle"
                );
                total += area;
            }
            assert!((total - 0.5 * f64::from(n * n)).abs() < 1e-9);
        }
        assert_eq!(seam_pattern(3).len(), 18);
    }

    #[test]
    fn a_cube_has_a_seam_per_edge_and_a_plane_none() {
        let cube = displaced_grid(&shapes::cube(2.0));
        assert_eq!(cube.triangles.len(), 12);
        // 12 geometric edges; the diagonals inside each face share vertex indices.
        assert_eq!(cube.seams.len(), 12);
        for seam in &cube.seams {
            assert_eq!(seam[0].position, seam[2].position);
            assert_eq!(seam[1].position, seam[3].position);
            assert_ne!(
                seam[0].normal, seam[2].normal,
                "the two sides are different faces"
            );
        }
        assert_eq!(cube.seams_of(0..12), 0..12);
        assert_eq!(cube.seams_of(12..12), 12..12);
        assert!(cube.seam_owners.windows(2).all(|w| w[0] <= w[1]));
        assert!(cube.closed);
        assert_eq!(cube.caps.len(), 8, "one cap per corner");
        assert_eq!(cube.caps_of(0..12), 0..8);
        assert!(displaced_grid(&shapes::plane(1.0)).caps.is_empty());
        // From out on +X and up, the cube shows its +X and +Y faces; straight out on +X only one.
        let shown = |eye| -> u32 {
            cube.visible_runs(0..12, eye, 0.01)
                .iter()
                .map(|r| r.end - r.start)
                .sum()
        };
        assert_eq!(shown([10.0, 5.0, 0.0]), 4);
        assert_eq!(shown([10.0, 0.5, 0.0]), 2);
        // Within the displacement margin of a face's plane, that face is kept.
        assert_eq!(
            cube.visible_runs(0..12, [10.0, 0.99, 0.0], 0.05)
                .iter()
                .map(|r| r.end - r.start)
                .sum::<u32>(),
            4
        );
        let plane = displaced_grid(&shapes::plane(1.0));
        assert!(!plane.closed);
        assert_eq!(
            plane.visible_runs(0..2, [0.0, -5.0, 0.0], 0.0),
            vec![0..2],
            "open: never culled"
        );
        assert!(plane.seams.is_empty(), "open boundaries get no seam");
        assert!((plane.uv_length - 1.0).abs() < 1e-6, "{}", plane.uv_length);
        assert_eq!(plane.max_uv_extent, 1.0);
        let big = displaced_grid(&shapes::plane(3.0));
        assert!((big.uv_length - 3.0).abs() < 1e-5);
        assert_eq!(plane.steps_for(1024, 1.0, u64::MAX).used, 1024);
        let capped = plane.steps_for(1024, 1.0, 2 * 100 * 100);
        assert_eq!((capped.wanted, capped.used), (1024, 100));
    }
}
