//! Polygon triangulation.
//!
//! `tobj` fan-triangulates, which is wrong for concave polygons. relief projects each polygon
//! onto the plane of its Newell normal and ear-clips it with `earcutr`, then checks the result
//! by area (the triangles' projected areas must add up to the polygon's); on a mismatch
//! (self-intersecting or otherwise broken polygon) it falls back to a fan and says so.
//!
//! Work stays bounded by the polygon's size: repeated consecutive corners are dropped before ear
//! clipping (they made `earcutr` crawl: 1,000 repeats took 9 s), and a polygon of more than
//! [`MAX_EAR_CLIP_CORNERS`] distinct corners is fan-triangulated and counted in the mesh report
//! (`capped_polygons`) instead of ear-clipped (10⁵ concave corners took 6 s, 10⁶ never ended).

use glam::DVec3;

/// How a polygon was triangulated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum TriOutcome {
    /// Triangle, convex quad or ear clipping that passed the area check.
    Ok,
    /// Ear clipping failed or did not cover the polygon's area; a fan was used.
    FanFallback,
    /// The polygon has (numerically) zero area; a fan was used.
    Degenerate,
    /// The polygon has more than [`MAX_EAR_CLIP_CORNERS`] corners; a fan was used.
    Capped,
}

/// The most distinct corners a polygon may have to be ear-clipped; larger ones are fanned.
pub const MAX_EAR_CLIP_CORNERS: usize = 1024;

/// The most corners that revisit an earlier point before a polygon counts as self-touching and
/// is fanned without trying ear clipping.
const MAX_REVISITS: usize = 8;

/// Newell normal of a polygon (length = twice the area for planar polygons).
pub(crate) fn newell(poly: &[DVec3]) -> DVec3 {
    let mut n = DVec3::ZERO;
    for i in 0..poly.len() {
        let a = poly[i];
        let b = poly[(i + 1) % poly.len()];
        n.x += (a.y - b.y) * (a.z + b.z);
        n.y += (a.z - b.z) * (a.x + b.x);
        n.z += (a.x - b.x) * (a.y + b.y);
    }
    n
}

fn fan(n: usize, out: &mut Vec<[u32; 3]>) {
    for i in 1..n.saturating_sub(1) {
        out.push([0, i as u32, i as u32 + 1]);
    }
}

/// Triangulates the polygon `poly` (in order), appending triangles of local corner indices
/// to `out`, wound like the polygon. `scratch` is reused between calls.
pub(crate) fn triangulate(
    poly: &[DVec3],
    out: &mut Vec<[u32; 3]>,
    scratch: &mut Vec<f64>,
) -> TriOutcome {
    let n = poly.len();
    if n < 3 {
        return TriOutcome::Degenerate;
    }
    if n == 3 {
        out.push([0, 1, 2]);
        return TriOutcome::Ok;
    }
    let normal = newell(poly);
    let len = normal.length();
    let scale: f64 = poly
        .iter()
        .zip(poly.iter().skip(1))
        .map(|(a, b)| (*a - *b).length_squared())
        .sum();
    if !len.is_finite() || !scale.is_finite() || len <= 1e-12 * scale {
        fan(n, out);
        return TriOutcome::Degenerate;
    }
    let nz = normal / len;
    if n == 4 {
        // Convex quad: split along the shorter diagonal (order independent, as MikkTSpace
        // recommends).
        let convex = (0..4).all(|i| {
            let a = poly[(i + 3) % 4];
            let b = poly[i];
            let c = poly[(i + 1) % 4];
            (b - a).cross(c - b).dot(nz) > 0.0
        });
        if convex {
            let d02 = (poly[0] - poly[2]).length_squared();
            let d13 = (poly[1] - poly[3]).length_squared();
            if d02 <= d13 {
                out.extend_from_slice(&[[0, 1, 2], [0, 2, 3]]);
            } else {
                out.extend_from_slice(&[[1, 2, 3], [1, 3, 0]]);
            }
            return TriOutcome::Ok;
        }
    }
    // Distinct corners only: a corner equal to the one before it adds nothing but work.
    let mut kept: Vec<usize> = Vec::with_capacity(n);
    for (i, p) in poly.iter().enumerate() {
        if kept.last().is_none_or(|&last| poly[last] != *p) {
            kept.push(i);
        }
    }
    while kept.len() > 1 && poly[kept[0]] == poly[kept[kept.len() - 1]] {
        kept.pop();
    }
    if kept.len() < 3 {
        fan(n, out);
        return TriOutcome::Degenerate;
    }
    // Fans over the distinct corners, so repeats add no zero-area triangles.
    let fan_kept = |out: &mut Vec<[u32; 3]>| {
        for i in 1..kept.len() - 1 {
            out.push([kept[0] as u32, kept[i] as u32, kept[i + 1] as u32]);
        }
    };
    if kept.len() > MAX_EAR_CLIP_CORNERS {
        fan_kept(out);
        return TriOutcome::Capped;
    }
    // A polygon that keeps revisiting the same points (`f 1 2 3 1 2 3 …`) is self-touching:
    // no ear clipping can cover it, and earcutr spends seconds failing (1,000 corners: 3 s).
    let mut distinct = std::collections::HashSet::with_capacity(kept.len());
    let revisits = kept
        .iter()
        .filter(|&&i| !distinct.insert(poly[i].to_array().map(f64::to_bits)))
        .count();
    if revisits > MAX_REVISITS {
        fan_kept(out);
        return TriOutcome::FanFallback;
    }
    let original = |local: usize| kept[local] as u32;
    let n = kept.len();
    // Project onto the plane.
    let u = nz.any_orthonormal_vector();
    let v = nz.cross(u);
    let origin = poly[kept[0]];
    scratch.clear();
    for &i in &kept {
        let d = poly[i] - origin;
        scratch.push(d.dot(u));
        scratch.push(d.dot(v));
    }
    let pt = |i: usize, s: &[f64]| (s[2 * i], s[2 * i + 1]);
    let mut poly_area = 0.0;
    for i in 0..n {
        let (x0, y0) = pt(i, scratch);
        let (x1, y1) = pt((i + 1) % n, scratch);
        poly_area += x0 * y1 - x1 * y0;
    }
    poly_area = 0.5 * poly_area.abs();
    let start = out.len();
    if let Ok(tris) = earcutr::earcut(scratch, &[], 2) {
        let mut area = 0.0;
        for t in tris.chunks_exact(3) {
            let (a, b, c) = (t[0], t[1], t[2]);
            let (ax, ay) = pt(a, scratch);
            let (bx, by) = pt(b, scratch);
            let (cx, cy) = pt(c, scratch);
            let cross = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay);
            area += 0.5 * cross.abs();
            // (u, v, n) is right-handed, so positive 2D area = counter-clockwise about n,
            // which is the polygon's winding.
            if cross >= 0.0 {
                out.push([original(a), original(b), original(c)]);
            } else {
                out.push([original(a), original(c), original(b)]);
            }
        }
        if (area - poly_area).abs() <= 1e-4 * poly_area.max(f64::MIN_POSITIVE) {
            return TriOutcome::Ok;
        }
    }
    out.truncate(start);
    fan_kept(out);
    TriOutcome::FanFallback
}

#[cfg(test)]
mod tests {
    use super::*;

    fn area(poly: &[DVec3], tris: &[[u32; 3]]) -> f64 {
        tris.iter()
            .map(|t| {
                let (a, b, c) = (
                    poly[t[0] as usize],
                    poly[t[1] as usize],
                    poly[t[2] as usize],
                );
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }

    #[test]
    fn concave_polygon_area_is_preserved() {
        // An arrow whose fan from vertex 0 would leave the polygon.
        let poly: Vec<DVec3> = [(0.0, 0.0), (2.0, 1.0), (0.0, 2.0), (1.0, 1.0)]
            .iter()
            .map(|&(x, y)| DVec3::new(x, y, 0.0))
            .collect();
        // A fan from vertex 0 would cover the notch at (1, 1) and leave the polygon.
        let mut out = Vec::new();
        let mut s = Vec::new();
        assert_eq!(triangulate(&poly, &mut out, &mut s), TriOutcome::Ok);
        let expected = 0.5 * newell(&poly).length();
        assert!((area(&poly, &out) - expected).abs() < 1e-9, "{out:?}");
        for t in &out {
            let (a, b, c) = (
                poly[t[0] as usize],
                poly[t[1] as usize],
                poly[t[2] as usize],
            );
            assert!((b - a).cross(c - a).z > 0.0, "winding kept");
        }
    }

    #[test]
    fn collinear_polygon_is_degenerate() {
        let poly: Vec<DVec3> = (0..5).map(|i| DVec3::new(i as f64, 0.0, 0.0)).collect();
        let mut out = Vec::new();
        assert_eq!(
            triangulate(&poly, &mut out, &mut Vec::new()),
            TriOutcome::Degenerate
        );
        assert_eq!(out.len(), 3);
    }

    mod properties {
        use proptest::prelude::*;

        use super::*;

        /// A star-shaped (hence simple) polygon: corner k at angle 2πk/n, radius r_k, with
        /// `repeats[k]` extra copies of corner k right after it.
        fn star(radii: &[f64], repeats: &[u8]) -> (Vec<DVec3>, usize) {
            let n = radii.len();
            let mut poly = Vec::new();
            for (k, r) in radii.iter().enumerate() {
                let angle = std::f64::consts::TAU * k as f64 / n as f64;
                let p = DVec3::new(r * angle.cos(), r * angle.sin(), 0.0);
                for _ in 0..=repeats.get(k).copied().unwrap_or(0) {
                    poly.push(p);
                }
            }
            (poly, n)
        }

        fn shoelace(poly: &[DVec3]) -> f64 {
            0.5 * newell(poly).length()
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(200))]

            /// Simple polygons, with or without repeated corners: n − 2 triangles over the
            /// distinct corners, covering exactly the polygon's area, wound like it.
            #[test]
            fn simple_polygons_are_covered_exactly(
                radii in prop::collection::vec(0.3f64..2.0, 3..60),
                repeats in prop::collection::vec(0u8..3, 0..60),
            ) {
                let (poly, distinct) = star(&radii, &repeats);
                let mut out = Vec::new();
                let mut scratch = Vec::new();
                let outcome = triangulate(&poly, &mut out, &mut scratch);
                prop_assert_eq!(outcome, TriOutcome::Ok);
                prop_assert_eq!(out.len(), distinct - 2);
                let expected = shoelace(&poly);
                prop_assert!((area(&poly, &out) - expected).abs() <= 1e-9 * expected.max(1.0));
                let normal = newell(&poly);
                for t in &out {
                    prop_assert!(t.iter().all(|&i| (i as usize) < poly.len()));
                    let (a, b, c) = (poly[t[0] as usize], poly[t[1] as usize], poly[t[2] as usize]);
                    prop_assert!((b - a).cross(c - a).dot(normal) >= 0.0, "wound like the polygon");
                }
            }

            /// Self-touching corner sequences (revisits anywhere): never a panic, every index
            /// valid, never more than n − 2 triangles, and bounded work (the test harness's
            /// time limit would catch a quadratic crawl on the 3,000-corner cases).
            #[test]
            fn self_touching_polygons_end_with_valid_triangles(
                points in prop::collection::vec((0i8..4, 0i8..4), 3..12),
                order in prop::collection::vec(0usize..12, 3..3000),
            ) {
                let poly: Vec<DVec3> = order
                    .iter()
                    .map(|&i| {
                        let (x, y) = points[i % points.len()];
                        DVec3::new(f64::from(x), f64::from(y), 0.0)
                    })
                    .collect();
                let mut out = Vec::new();
                let mut scratch = Vec::new();
                let _ = triangulate(&poly, &mut out, &mut scratch);
                prop_assert!(out.len() <= poly.len().saturating_sub(2));
                prop_assert!(out.iter().flatten().all(|&i| (i as usize) < poly.len()));
            }
        }
    }
}
