//! The stability reference of the exact tracer (`shaders/exact.wgsl`): the ray walked through
//! every cell of the height map's bilinear surface in turn — a plain grid walk, no pyramid, so a
//! fault in the pyramid or in its traversal shows as a disagreement — with each cell's patch
//! solved against the ray in f64, and how well conditioned the answer is.
//!
//! Cell space is the shader's: `q = uv·size − 0.5`, texel `(i, j)` at `q = (i, j)`, cell `(i, j)`
//! the patch over `[i, i+1) × [j, j+1)` between the four texels around it (wrapping). The ray is
//! `q(t) = q0 + t·dq` at height `1 − t` (height units), and the field it meets is `h`, or `1 − h`
//! for a relief below the face (`flip`).

use glam::DVec2;
use relief_material::HeightField;

/// The first intersection and its conditioning.
pub(crate) struct ExactAnswer {
    /// The ray parameter of the first intersection (1: the slab's bottom, below every point), or
    /// the end of the range walked where the ray stayed above the surface over it.
    pub t: f64,
    /// Whether the ray met the surface (always, for a range that ends at the slab's bottom).
    pub found: bool,
    /// Cells of level 0 the walk entered up to it.
    pub cells: u64,
    /// The smallest clearance of the ray over a cell it crossed without meeting the surface
    /// (`H − f` at the patch's closest approach, height units; `+∞` when there was none): where
    /// it is within the GPU's noise, the GPU may meet the surface there instead.
    pub near_miss: f64,
    /// `d(f − H)/dt` at the intersection: how steeply the ray enters the surface (`+∞` at the
    /// slab's bottom, where the bound, not a crossing, decides).
    pub slope: f64,
}

/// The patch of one cell: `f = f00 + a·x + b·y + c·x·y` over `x, y ∈ [0, 1]`.
struct Patch {
    f00: f64,
    a: f64,
    b: f64,
    c: f64,
}

impl Patch {
    fn at(heights: &HeightField, cell: [i64; 2], flip: bool) -> Self {
        let (w, h) = (
            i64::from(heights.width.max(1)),
            i64::from(heights.height.max(1)),
        );
        let texel = |dx: i64, dy: i64| {
            let x = (cell[0] + dx).rem_euclid(w) as usize;
            let y = (cell[1] + dy).rem_euclid(h) as usize;
            let value = heights
                .data
                .get(y * w as usize + x)
                .copied()
                .map_or(0.0, f64::from);
            if flip { 1.0 - value } else { value }
        };
        let (f00, f10, f01, f11) = (texel(0, 0), texel(1, 0), texel(0, 1), texel(1, 1));
        Self {
            f00,
            a: f10 - f00,
            b: f01 - f00,
            c: f00 - f10 - f01 + f11,
        }
    }

    /// `g(τ) = f(p + τ·dq) − (height + rise·τ)` as `(A, B, C)` of `A·τ² + B·τ + C` (`rise`
    /// −1 down the view ray, +1 up towards the light).
    fn against(&self, p: DVec2, dq: DVec2, height: f64, rise: f64) -> (f64, f64, f64) {
        let c0 = self.f00 + self.a * p.x + self.b * p.y + self.c * p.x * p.y - height;
        let b1 = self.a * dq.x + self.b * dq.y + self.c * (p.x * dq.y + p.y * dq.x) - rise;
        (self.c * dq.x * dq.y, b1, c0)
    }
}

/// The smallest `τ ∈ [0, span]` with `g(τ) = 0` reached from below, if any.
fn first_root((a, b, c): (f64, f64, f64), span: f64) -> Option<f64> {
    if c >= 0.0 {
        return Some(0.0);
    }
    let roots: Vec<f64> = if a == 0.0 {
        if b > 0.0 { vec![-c / b] } else { vec![] }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            vec![]
        } else {
            let q = -0.5 * (b + b.signum() * disc.sqrt());
            let mut both = vec![q / a];
            if q != 0.0 {
                both.push(c / q);
            }
            both
        }
    };
    roots
        .into_iter()
        .filter(|&r| (0.0..=span).contains(&r))
        .min_by(f64::total_cmp)
}

/// The largest value of the quadratic over `[0, span]`.
fn largest((a, b, c): (f64, f64, f64), span: f64) -> f64 {
    let value = |t: f64| (a * t + b) * t + c;
    let mut best = value(0.0).max(value(span));
    if a < 0.0 {
        let vertex = -b / (2.0 * a);
        if (0.0..=span).contains(&vertex) {
            best = best.max(value(vertex));
        }
    }
    best
}

/// The ray `q(t) = q0 + t·dq`, `t ∈ [0, 1]`, against the bilinear surface, walking at most
/// `max_cells` cells (`None` beyond: the answer lies further than the GPU's bound may reach).
pub(crate) fn trace(
    heights: &HeightField,
    q0: DVec2,
    dq: DVec2,
    flip: bool,
    max_cells: u64,
) -> Option<ExactAnswer> {
    trace_between(heights, (q0, dq), flip, (0.0, 1.0), max_cells)
}

/// [`trace`] over the part `t ∈ [start, end]` of the ray `(q0, dq)` only.
pub(crate) fn trace_between(
    heights: &HeightField,
    (q0, dq): (DVec2, DVec2),
    flip: bool,
    (start, end): (f64, f64),
    max_cells: u64,
) -> Option<ExactAnswer> {
    let mut near_miss = f64::INFINITY;
    for (cells, (cell, t, t_exit)) in (1..=max_cells).zip(Cells::new(q0, dq, start)) {
        let span = t_exit.min(end) - t;
        let p = q0 + t * dq - DVec2::new(cell[0] as f64, cell[1] as f64);
        let g = Patch::at(heights, cell, flip).against(p, dq, 1.0 - t, -1.0);
        if let Some(root) = first_root(g, span) {
            let (a, b, _) = g;
            return Some(ExactAnswer {
                t: t + root,
                found: true,
                cells,
                near_miss,
                slope: 2.0 * a * root + b,
            });
        }
        near_miss = near_miss.min(-largest(g, span));
        if t_exit >= end {
            // The slab's bottom lies below every surface point: f ≥ 0 = H there.
            return Some(ExactAnswer {
                t: end,
                found: end >= 1.0,
                cells,
                near_miss,
                slope: f64::INFINITY,
            });
        }
    }
    None
}

/// The largest rise of the surface above a ray climbing from height `h0` at 1 per unit of its
/// parameter, `q(t) = q0 + t·dq`, relative to `t`: `max (f(q(t)) − h0 − t) / t` over
/// `t ∈ [start, end]`, each cell's patch maximised exactly (the exact tracer's self-shadow,
/// before its scale to a distance along the ray).
pub(crate) fn largest_rise(
    heights: &HeightField,
    (q0, dq): (DVec2, DVec2),
    flip: bool,
    h0: f64,
    (start, end): (f64, f64),
) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for (cell, t_in, t_exit) in Cells::new(q0, dq, 0.0) {
        if t_exit > start {
            let t_e = t_in.max(start);
            let span = (t_exit.min(end) - t_e).max(0.0);
            let p = q0 + t_e * dq - DVec2::new(cell[0] as f64, cell[1] as f64);
            let g = Patch::at(heights, cell, flip).against(p, dq, h0 + t_e, 1.0);
            best = best.max(largest_ratio(g, t_e, span));
        }
        if t_exit >= end {
            break;
        }
    }
    best
}

/// The largest of `g(u) / (t_e + u)` over `u ∈ [0, span]`: at the ends or where its derivative
/// vanishes, `a·u² + 2a·t_e·u + b·t_e − c = 0`.
fn largest_ratio((a, b, c): (f64, f64, f64), t_e: f64, span: f64) -> f64 {
    let ratio = |u: f64| ((a * u + b) * u + c) / (t_e + u).max(1e-300);
    let mut best = ratio(0.0).max(ratio(span));
    if a != 0.0 {
        let d = t_e * t_e - (b * t_e - c) / a;
        if d >= 0.0 {
            for u in [-t_e - d.sqrt(), -t_e + d.sqrt()] {
                if u > 0.0 && u < span {
                    best = best.max(ratio(u));
                }
            }
        }
    }
    best
}

/// The level-0 cells a ray `q0 + t·dq` crosses from `start` on, each with the `t` it enters at
/// and the `t` it leaves at (a plain grid walk; cells are unbounded integers, wrapped only to
/// read texels).
struct Cells {
    q0: DVec2,
    dq: DVec2,
    cell: [i64; 2],
    step: [i64; 2],
    t: f64,
}

impl Cells {
    fn new(q0: DVec2, dq: DVec2, start: f64) -> Self {
        let first = q0 + start * dq;
        Self {
            q0,
            dq,
            cell: [first.x.floor() as i64, first.y.floor() as i64],
            step: [
                if dq.x > 0.0 { 1 } else { -1 },
                if dq.y > 0.0 { 1 } else { -1 },
            ],
            t: start,
        }
    }

    fn exit(&self, axis: usize) -> f64 {
        let (origin, direction) = (self.q0[axis], self.dq[axis]);
        if direction == 0.0 {
            f64::INFINITY
        } else {
            let face = self.cell[axis] + i64::from(direction > 0.0);
            (face as f64 - origin) / direction
        }
    }
}

impl Iterator for Cells {
    type Item = ([i64; 2], f64, f64);

    fn next(&mut self) -> Option<Self::Item> {
        let (exit_x, exit_y) = (self.exit(0), self.exit(1));
        let t_exit = exit_x.min(exit_y).max(self.t);
        let item = (self.cell, self.t, t_exit);
        let axis = usize::from(exit_x > exit_y);
        self.cell[axis] += self.step[axis];
        self.t = t_exit;
        Some(item)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ramp() -> HeightField {
        // Columns rising 0, 0.25, 0.5, 0.75: bilinear is linear in x within each cell.
        let row = [0.0, 0.25, 0.5, 0.75];
        HeightField::new(4, 1, row.to_vec())
    }

    #[test]
    fn a_frontal_ray_meets_the_surface_at_its_height() {
        // Straight down at q = (1.5, 0): f = 0.375, so H = 1 − t meets it at t = 0.625.
        let answer = trace(&ramp(), DVec2::new(1.5, 0.0), DVec2::ZERO, false, 10).expect("hit");
        assert!((answer.t - 0.625).abs() < 1e-12, "{}", answer.t);
        assert_eq!(answer.cells, 1);
    }

    #[test]
    fn a_slanted_ray_solves_the_line_against_the_ramp_exactly() {
        // From q = (0, 0) moving +x 2 cells per unit t over f = x/4 (cells 0..3): f(t) = 2t/4,
        // H = 1 − t: t/2 = 1 − t at t = 2/3, in cell 1 (x = 4/3).
        let answer = trace(&ramp(), DVec2::ZERO, DVec2::new(2.0, 0.0), false, 10).expect("hit");
        assert!((answer.t - 2.0 / 3.0).abs() < 1e-12, "{}", answer.t);
        assert_eq!(answer.cells, 2);
        assert!((answer.slope - 1.5).abs() < 1e-12, "{}", answer.slope);
    }

    #[test]
    fn a_flipped_relief_meets_one_minus_the_height() {
        // f = 1 − 0.375 = 0.625 at q = 1.5: t = 0.375.
        let answer = trace(&ramp(), DVec2::new(1.5, 0.0), DVec2::ZERO, true, 10).expect("hit");
        assert!((answer.t - 0.375).abs() < 1e-12, "{}", answer.t);
    }

    #[test]
    fn a_thin_spike_between_samples_of_a_march_is_not_stepped_over() {
        // One texel at 1 in a field of 0: the ray passes over it at height just under 1.
        let mut data = vec![0.0; 64];
        data[32] = 1.0;
        let field = HeightField::new(64, 1, data);
        // From q = (20, 0) across 40 cells per unit t: the spike at q = 32 is a tent
        // f = 1 − |x − 32| over its two cells, which a march of 1/8-cell steps in t would see
        // but a layer-by-layer march of 32 layers (1.25 cells each) can step over.
        let answer = trace(
            &field,
            DVec2::new(20.0, 0.0),
            DVec2::new(40.0, 0.0),
            false,
            100,
        )
        .expect("hit");
        // Left flank: f = x − 31 for x ∈ [31, 32]; x − 31 = 1 − t, x = 20 + 40t → t = 12/41.
        assert!((answer.t - 12.0 / 41.0).abs() < 1e-12, "{}", answer.t);
    }

    #[test]
    fn a_ray_beyond_the_cell_budget_has_no_answer() {
        let field = HeightField::new(4, 4, vec![0.0; 16]);
        assert!(trace(&field, DVec2::ZERO, DVec2::new(100.0, 0.0), false, 10).is_none());
    }
}
