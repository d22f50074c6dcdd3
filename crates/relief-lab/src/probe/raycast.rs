//! An independent f64 CPU ray caster for checking the probe.
//!
//! `relief probe` renders a face with a height map and writes its setup to `PATH.json`. This
//! module recomputes, on the CPU and in f64, what each pixel of that image should see: it casts
//! the pixel's camera ray against the displaced height field and returns the first intersection,
//! so the GPU's true-displacement reference and the parallax methods can be checked against it.
//! It shares no code with the renderer and depends only on `glam` (which the crate already uses).
//!
//! # Surface convention
//!
//! The height map `h ∈ [0, 1]` (white = high) describes the surface
//! `face_origin + u·u_axis + v·v_axis + (s·h(u, v) + b)·L·normal` over the face's UV square
//! `[0, 1]²`, where `L = |u_axis|` is the world length of one UV unit, `s` the scale and `b` the
//! bias. Heights are therefore measured in UV units along the normal, and the relief lies in the
//! slab `z ∈ [min(b, b + s), max(b, b + s)]`.
//!
//! # Method
//!
//! A pixel's ray starts at the camera position and runs along the line through the pixel centre
//! unprojected at depth 0 and depth 1. The caster takes the part of the ray that is inside the
//! slab and above the UV square, marches it in steps of at most 1/8 texel in UV (texels counted
//! with the larger of the height map's width and height), and at the first sample at or below the
//! surface refines the crossing with 40 bisection steps between it and the previous sample above.
//! The height field is sampled with wrapping, but the region outside the square is empty: a
//! crossing outside the square is never a hit, and a ray that enters the column over the square
//! from its side while below the surface has not crossed the surface there.

use glam::{DMat3, DMat4, DVec2, DVec3, DVec4};

/// Bisection steps used to refine a crossing between the last sample above and the first below.
const BISECTION_STEPS: u32 = 40;
/// Samples per texel along the ray's UV track: steps are at most 1/8 texel long.
const SAMPLES_PER_TEXEL: f64 = 8.0;
/// Rays whose direction has a smaller cosine with the face normal count as parallel to the face.
const PARALLEL_COSINE: f64 = 1e-12;
/// Rounding slack allowed when checking that a refined hit lies in the UV square.
const SQUARE_SLACK: f64 = 1e-12;
/// Upper bound on the number of march steps for one ray (never reached for sane inputs: the
/// march is clipped to the UV square, so it takes at most about 11.4 steps per texel).
const MAX_STEPS: f64 = 16_777_216.0;

/// A height map sampled the way the GPU does: bilinear, texel centres at (i + 0.5)/w, wrapping in
/// both directions.
#[derive(Clone, Debug, PartialEq)]
pub struct Heights {
    /// Number of texels along `u` (columns).
    pub width: u32,
    /// Number of texels along `v` (rows).
    pub height: u32,
    /// Heights in `[0, 1]`, row-major; row 0 is at texture `v` near 0 (the top of the image).
    /// Texels missing from a too-short vector read as 0.
    pub data: Vec<f32>,
}

impl Heights {
    /// Samples the map bilinearly at `(u, v)` with wrapping in both directions; `u` runs along the
    /// width and `v` along the height (`v = 0` is row 0). An empty map, or a non-finite
    /// coordinate, samples as 0.
    pub fn sample(&self, u: f64, v: f64) -> f64 {
        let (width, height) = (self.width as usize, self.height as usize);
        if width == 0 || height == 0 || !u.is_finite() || !v.is_finite() {
            return 0.0;
        }
        let (x0, x1, fx) = bilinear_axis(u, width);
        let (y0, y1, fy) = bilinear_axis(v, height);
        let texel = |x: usize, y: usize| {
            y.checked_mul(width)
                .and_then(|row| row.checked_add(x))
                .and_then(|i| self.data.get(i))
                .map_or(0.0, |&h| f64::from(h))
        };
        let top = texel(x0, y0) * (1.0 - fx) + texel(x1, y0) * fx;
        let bottom = texel(x0, y1) * (1.0 - fx) + texel(x1, y1) * fx;
        top * (1.0 - fy) + bottom * fy
    }
}

/// The two wrapped texel indices around `coord` along an axis of `size` texels, and the weight
/// of the second.
fn bilinear_axis(coord: f64, size: usize) -> (usize, usize, f64) {
    let x = coord.rem_euclid(1.0) * size as f64 - 0.5;
    let floor = x.floor();
    let i0 = (floor as i64).rem_euclid(size as i64) as usize;
    (i0, (i0 + 1) % size, x - floor)
}

/// The probe's setup, as `relief probe` writes it into `PATH.json`.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeSetup {
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Column-major 4×4 matrix from world space to wgpu clip space (x, y in [-1, 1] with y up;
    /// depth in [0, 1]).
    pub view_proj: [f32; 16],
    /// World position of the camera: the origin of every pixel's ray.
    pub camera_position: [f64; 3],
    /// World point of UV (0, 0).
    pub face_origin: [f64; 3],
    /// World vector from UV (0, 0) to UV (1, 0); its length is the world length `L` of one UV unit.
    pub u_axis: [f64; 3],
    /// World vector from UV (0, 0) to UV (0, 1).
    pub v_axis: [f64; 3],
    /// Unit face normal, towards the side from which the relief is seen.
    pub normal: [f64; 3],
    /// Height scale `s`: the surface is at `z = s·h + b` in UV units along the normal.
    pub scale: f64,
    /// Height bias `b`: the surface is at `z = s·h + b` in UV units along the normal.
    pub bias: f64,
}

/// What one pixel's ray hit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    /// Face `u` of the hit, in [0, 1].
    pub u: f64,
    /// Face `v` of the hit, in [0, 1].
    pub v: f64,
    /// Height of the hit point above the face plane along the normal, in UV units (the ray's own
    /// height there, which equals `s·h(u, v) + b` to within the bisection's tolerance).
    pub z: f64,
}

/// Casts the ray of pixel (x, y) (row 0 at the top of the image) and returns its first
/// intersection with the displaced surface inside the face's UV square `[0,1]²`, or None when it
/// misses.
///
/// Only a crossing from above (the ray going from above the surface to at or below it) is a hit:
/// the surface seen from behind (a ray coming up through it from below, or a camera that starts
/// below it) is not, though such a ray can still hit a later slope from above. None is also
/// returned for a pixel outside the image, for rays parallel to the face, and for a degenerate
/// setup (a singular or non-finite `view_proj`, a zero or degenerate face frame, non-finite
/// numbers).
pub fn cast_pixel(setup: &ProbeSetup, heights: &Heights, x: u32, y: u32) -> Option<RayHit> {
    Caster::new(setup, heights)?.cast(x, y)
}

/// cast_pixel for every pixel, row-major, row 0 first.
///
/// The rows are shared among the available CPU cores; the result does not depend on how many.
pub fn cast_all(setup: &ProbeSetup, heights: &Heights) -> Vec<Option<RayHit>> {
    let width = setup.width as usize;
    let count = width * setup.height as usize;
    let mut hits = vec![None; count];
    let Some(caster) = Caster::new(setup, heights) else {
        return hits;
    };
    if count == 0 {
        return hits;
    }
    let threads = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, setup.height as usize);
    let chunk_len = (setup.height as usize).div_ceil(threads) * width;
    std::thread::scope(|scope| {
        for (chunk_index, chunk) in hits.chunks_mut(chunk_len).enumerate() {
            let caster = &caster;
            scope.spawn(move || {
                for (offset, slot) in chunk.iter_mut().enumerate() {
                    let index = chunk_index * chunk_len + offset;
                    *slot = caster.cast((index % width) as u32, (index / width) as u32);
                }
            });
        }
    });
    hits
}

/// A point on a ray during the march: ray parameter `t` (world distance from the camera) and the
/// ray's height `z` there in UV units.
#[derive(Clone, Copy)]
struct Sample {
    t: f64,
    z: f64,
}

/// Everything about a setup that does not depend on the pixel.
struct Caster<'a> {
    heights: &'a Heights,
    width: u32,
    height: u32,
    inv_view_proj: DMat4,
    camera: DVec3,
    /// The camera in face coordinates (u, v, z).
    camera_face: DVec3,
    /// World vector -> face coordinates (u, v, z): the inverse of [u_axis | v_axis | L·normal].
    to_face: DMat3,
    normal: DVec3,
    scale: f64,
    bias: f64,
    z_low: f64,
    z_high: f64,
    step_uv: f64,
}

impl<'a> Caster<'a> {
    fn new(setup: &ProbeSetup, heights: &'a Heights) -> Option<Self> {
        let view_proj = DMat4::from_cols_array(&setup.view_proj.map(f64::from));
        let det = view_proj.determinant();
        if !view_proj.is_finite() || !det.is_finite() || det == 0.0 {
            return None;
        }
        let inv_view_proj = view_proj.inverse();
        let camera = DVec3::from_array(setup.camera_position);
        let origin = DVec3::from_array(setup.face_origin);
        let u_axis = DVec3::from_array(setup.u_axis);
        let v_axis = DVec3::from_array(setup.v_axis);
        let normal = DVec3::from_array(setup.normal).normalize_or_zero();
        let finite = inv_view_proj.is_finite()
            && camera.is_finite()
            && origin.is_finite()
            && u_axis.is_finite()
            && v_axis.is_finite()
            && setup.scale.is_finite()
            && setup.bias.is_finite()
            && (setup.bias + setup.scale).is_finite();
        let length = u_axis.length();
        if !finite || normal == DVec3::ZERO || !(length > 0.0 && length.is_finite()) {
            return None;
        }
        let frame = DMat3::from_cols(u_axis, v_axis, normal * length);
        let frame_det = frame.determinant();
        if !frame_det.is_finite() || frame_det.abs() <= 1e-12 * length * length * v_axis.length() {
            return None;
        }
        let to_face = frame.inverse();
        let camera_face = to_face * (camera - origin);
        if !to_face.is_finite() || !camera_face.is_finite() {
            return None;
        }
        let (b, top) = (setup.bias, setup.bias + setup.scale);
        let texels = f64::from(heights.width.max(heights.height).max(1));
        Some(Self {
            heights,
            width: setup.width,
            height: setup.height,
            inv_view_proj,
            camera,
            camera_face,
            to_face,
            normal,
            scale: setup.scale,
            bias: setup.bias,
            z_low: b.min(top),
            z_high: b.max(top),
            step_uv: 1.0 / (SAMPLES_PER_TEXEL * texels),
        })
    }

    /// The unit world direction of pixel (x, y)'s ray, pointing away from the camera.
    fn direction(&self, x: u32, y: u32) -> Option<DVec3> {
        let ndc_x = (f64::from(x) + 0.5) / f64::from(self.width) * 2.0 - 1.0;
        let ndc_y = 1.0 - (f64::from(y) + 0.5) / f64::from(self.height) * 2.0;
        let near = self.inv_view_proj * DVec4::new(ndc_x, ndc_y, 0.0, 1.0);
        let far = self.inv_view_proj * DVec4::new(ndc_x, ndc_y, 1.0, 1.0);
        if near.w == 0.0 || far.w == 0.0 {
            return None;
        }
        let (near, far) = (near.truncate() / near.w, far.truncate() / far.w);
        let mut direction = far - near;
        // With a standard depth range `far - near` already points away from the camera; flip it
        // should a matrix map depth the other way round.
        if direction.dot(0.5 * (near + far) - self.camera) < 0.0 {
            direction = -direction;
        }
        let direction = direction.normalize_or_zero();
        (direction != DVec3::ZERO).then_some(direction)
    }

    fn cast(&self, x: u32, y: u32) -> Option<RayHit> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let world_direction = self.direction(x, y)?;
        if world_direction.dot(self.normal).abs() < PARALLEL_COSINE {
            return None;
        }
        let ray = Ray {
            origin: self.camera_face,
            direction: self.to_face * world_direction,
        };
        let dz = ray.direction.z;
        if dz == 0.0 || !ray.direction.is_finite() {
            return None;
        }

        // The part of the ray inside the slab, ordered along the ray.
        let descending = dz < 0.0;
        let at_high = Sample {
            t: (self.z_high - ray.origin.z) / dz,
            z: self.z_high,
        };
        let at_low = Sample {
            t: (self.z_low - ray.origin.z) / dz,
            z: self.z_low,
        };
        let (mut start, mut end) = if descending {
            (at_high, at_low)
        } else {
            (at_low, at_high)
        };
        // Only a ray entering through the slab's top can meet the surface at its first sample;
        // a ray that starts inside the slab or enters the column over the square from the side
        // while below the surface has not crossed the surface there.
        let mut entry_can_hit = descending;
        if end.t.is_nan() || end.t < 0.0 {
            return None;
        }
        if start.t < 0.0 {
            start = ray.sample(0.0);
            entry_can_hit = false;
        }

        // Clip to the column over the UV square: outside it there is no surface.
        for axis in 0..2 {
            let (p, q) = (ray.origin[axis], ray.direction[axis]);
            if q == 0.0 {
                if !(0.0..=1.0).contains(&p) {
                    return None;
                }
                continue;
            }
            let (a, b) = (-p / q, (1.0 - p) / q);
            let (enter, exit) = (a.min(b), a.max(b));
            if enter > start.t {
                start = ray.sample(enter);
                entry_can_hit = false;
            }
            if exit < end.t {
                end = ray.sample(exit);
            }
        }
        if !(start.t.is_finite() && end.t.is_finite()) || start.t > end.t {
            return None;
        }

        let uv_length = ray.direction.truncate().length() * (end.t - start.t);
        let steps = (uv_length / self.step_uv).ceil();
        let steps = if steps.is_finite() {
            steps.clamp(1.0, MAX_STEPS) as u32
        } else {
            1
        };

        let mut above = start;
        let mut gap = self.gap(&ray, start);
        if gap <= 0.0
            && entry_can_hit
            && let Some(hit) = self.hit(&ray, start)
        {
            return Some(hit);
        }
        for i in 1..=steps {
            let sample = if i == steps {
                end
            } else {
                let f = f64::from(i) / f64::from(steps);
                Sample {
                    t: start.t + (end.t - start.t) * f,
                    z: start.z + (end.z - start.z) * f,
                }
            };
            let next_gap = self.gap(&ray, sample);
            if gap > 0.0
                && next_gap <= 0.0
                && let Some(hit) = self.refine(&ray, above, sample)
            {
                return Some(hit);
            }
            above = sample;
            gap = next_gap;
        }
        None
    }

    /// The ray's height above the surface at `sample` (at or below the surface when <= 0).
    fn gap(&self, ray: &Ray, sample: Sample) -> f64 {
        let uv = ray.uv(sample.t);
        sample.z - (self.scale * self.heights.sample(uv.x, uv.y) + self.bias)
    }

    /// Bisects the crossing between a sample above the surface and one at or below it.
    fn refine(&self, ray: &Ray, mut above: Sample, mut below: Sample) -> Option<RayHit> {
        for _ in 0..BISECTION_STEPS {
            let mid = Sample {
                t: 0.5 * (above.t + below.t),
                z: 0.5 * (above.z + below.z),
            };
            if self.gap(ray, mid) <= 0.0 {
                below = mid;
            } else {
                above = mid;
            }
        }
        self.hit(ray, below)
    }

    /// The hit at `sample`, if it is finite and lies in the UV square.
    fn hit(&self, ray: &Ray, sample: Sample) -> Option<RayHit> {
        let uv = ray.uv(sample.t);
        let inside = |c: f64| (-SQUARE_SLACK..=1.0 + SQUARE_SLACK).contains(&c);
        (sample.z.is_finite() && inside(uv.x) && inside(uv.y)).then_some(RayHit {
            u: uv.x.clamp(0.0, 1.0),
            v: uv.y.clamp(0.0, 1.0),
            z: sample.z,
        })
    }
}

/// A ray in face coordinates (u, v, z), parametrised by world distance from the camera.
struct Ray {
    origin: DVec3,
    direction: DVec3,
}

impl Ray {
    fn uv(&self, t: f64) -> DVec2 {
        self.origin.truncate() + self.direction.truncate() * t
    }

    fn sample(&self, t: f64) -> Sample {
        Sample {
            t,
            z: self.origin.z + self.direction.z * t,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FACE_ORIGIN: DVec3 = DVec3::new(-1.0, 0.0, -1.0);
    const U_AXIS: DVec3 = DVec3::new(2.0, 0.0, 0.0);
    const V_AXIS: DVec3 = DVec3::new(0.0, 0.0, 2.0);
    const NORMAL: DVec3 = DVec3::Y;
    /// World length of one UV unit on the test face.
    const L: f64 = 2.0;

    struct Camera {
        eye: DVec3,
        target: DVec3,
        up: DVec3,
        fov_y_degrees: f64,
        width: u32,
        height: u32,
    }

    impl Camera {
        fn aspect(&self) -> f64 {
            f64::from(self.width) / f64::from(self.height)
        }

        fn setup(&self, scale: f64, bias: f64) -> ProbeSetup {
            let view_proj =
                DMat4::perspective_rh(self.fov_y_degrees.to_radians(), self.aspect(), 0.05, 50.0)
                    * DMat4::look_at_rh(self.eye, self.target, self.up);
            ProbeSetup {
                width: self.width,
                height: self.height,
                view_proj: view_proj.to_cols_array().map(|c| c as f32),
                camera_position: self.eye.to_array(),
                face_origin: FACE_ORIGIN.to_array(),
                u_axis: U_AXIS.to_array(),
                v_axis: V_AXIS.to_array(),
                normal: NORMAL.to_array(),
                scale,
                bias,
            }
        }

        /// The ideal direction of pixel (x, y) from the camera's parameters, with no matrix and
        /// no f32 rounding.
        fn ideal_direction(&self, x: u32, y: u32) -> DVec3 {
            let (ndc_x, ndc_y) = ndc(self.width, self.height, x, y);
            let forward = (self.target - self.eye).normalize();
            let right = forward.cross(self.up).normalize();
            let up = right.cross(forward);
            let half = (0.5 * self.fov_y_degrees.to_radians()).tan();
            (forward + ndc_x * half * self.aspect() * right + ndc_y * half * up).normalize()
        }
    }

    fn ndc(width: u32, height: u32, x: u32, y: u32) -> (f64, f64) {
        (
            (f64::from(x) + 0.5) / f64::from(width) * 2.0 - 1.0,
            1.0 - (f64::from(y) + 0.5) / f64::from(height) * 2.0,
        )
    }

    /// Pixel (x, y)'s ray, unprojected here independently of the module: (origin, unit direction).
    fn test_ray(setup: &ProbeSetup, x: u32, y: u32) -> (DVec3, DVec3) {
        let inverse = DMat4::from_cols_array(&setup.view_proj.map(f64::from)).inverse();
        let (ndc_x, ndc_y) = ndc(setup.width, setup.height, x, y);
        let near = inverse.project_point3(DVec3::new(ndc_x, ndc_y, 0.0));
        let far = inverse.project_point3(DVec3::new(ndc_x, ndc_y, 1.0));
        (
            DVec3::from_array(setup.camera_position),
            (far - near).normalize(),
        )
    }

    /// Where the ray meets the plane at height `z` (UV units) over the test face, as UV.
    fn plane_uv(origin: DVec3, direction: DVec3, z: f64) -> Option<DVec2> {
        let t = (z * L - origin.y) / direction.y;
        let p = origin + t * direction;
        (t >= 0.0).then_some(DVec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0))
    }

    /// Inside the UV square by at least `margin`.
    fn well_inside(uv: DVec2, margin: f64) -> bool {
        uv.cmpge(DVec2::splat(margin)).all() && uv.cmple(DVec2::splat(1.0 - margin)).all()
    }

    /// Outside the UV square by at least `margin`.
    fn well_outside(uv: DVec2, margin: f64) -> bool {
        uv.x < -margin || uv.y < -margin || uv.x > 1.0 + margin || uv.y > 1.0 + margin
    }

    fn constant(c: f32) -> Heights {
        Heights {
            width: 4,
            height: 4,
            data: vec![c; 16],
        }
    }

    fn assert_all_finite(hits: &[Option<RayHit>]) {
        for hit in hits.iter().flatten() {
            assert!(hit.u.is_finite() && hit.v.is_finite() && hit.z.is_finite());
            assert!((0.0..=1.0).contains(&hit.u) && (0.0..=1.0).contains(&hit.v));
        }
    }

    #[test]
    fn sample_hits_texel_centres_means_and_wraps() {
        // 4 x 2, power-of-two sizes so texel centres and midpoints are exact in binary.
        let data = vec![0.0, 0.25, 0.5, 1.0, 0.125, 0.375, 0.75, 0.0625];
        let map = Heights {
            width: 4,
            height: 2,
            data: data.clone(),
        };
        let centre = |i: u32, n: u32| (f64::from(i) + 0.5) / f64::from(n);
        let texel = |x: usize, y: usize| f64::from(data[y * 4 + x]);
        for y in 0..2 {
            for x in 0..4 {
                assert_eq!(
                    map.sample(centre(x, 4), centre(y, 2)),
                    texel(x as usize, y as usize)
                );
            }
        }
        // Halfway between horizontal and between vertical neighbours.
        assert_eq!(
            map.sample(0.25, centre(0, 2)),
            0.5 * (texel(0, 0) + texel(1, 0))
        );
        assert_eq!(
            map.sample(0.75, centre(1, 2)),
            0.5 * (texel(2, 1) + texel(3, 1))
        );
        assert_eq!(
            map.sample(centre(2, 4), 0.5),
            0.5 * (texel(2, 0) + texel(2, 1))
        );
        // u = 0 lies halfway between the last column's centre (wrapped) and the first's.
        assert_eq!(
            map.sample(0.0, centre(0, 2)),
            0.5 * (texel(0, 0) + texel(3, 0))
        );
        assert_eq!(
            map.sample(1.0, centre(1, 2)),
            0.5 * (texel(0, 1) + texel(3, 1))
        );
        // v = 0 likewise between the last and first rows.
        assert_eq!(
            map.sample(centre(3, 4), 0.0),
            0.5 * (texel(3, 0) + texel(3, 1))
        );
        // Periodic in both directions.
        for (u, v) in [(0.1, 0.2), (0.37, 0.81), (0.93, 0.05)] {
            let s = map.sample(u, v);
            for (du, dv) in [(1.0, 0.0), (-1.0, 2.0), (-3.0, -1.0), (5.0, 7.0)] {
                assert!((map.sample(u + du, v + dv) - s).abs() < 1e-12);
            }
        }
        // Bilinear, not nearest: a quarter of the way between two centres.
        let quarter = map.sample(centre(1, 4) + 0.25 / 4.0, centre(0, 2));
        assert!((quarter - (0.75 * texel(1, 0) + 0.25 * texel(2, 0))).abs() < 1e-15);
    }

    #[test]
    fn sample_non_power_of_two_and_degenerate_maps() {
        let data: Vec<f32> = (0..15).map(|i| i as f32 / 14.0).collect();
        let map = Heights {
            width: 3,
            height: 5,
            data: data.clone(),
        };
        for y in 0..5u32 {
            for x in 0..3u32 {
                let u = (f64::from(x) + 0.5) / 3.0;
                let v = (f64::from(y) + 0.5) / 5.0;
                let want = f64::from(data[(y * 3 + x) as usize]);
                assert!((map.sample(u, v) - want).abs() < 1e-12);
            }
        }
        let empty = Heights {
            width: 0,
            height: 0,
            data: Vec::new(),
        };
        assert_eq!(empty.sample(0.3, 0.4), 0.0);
        let short = Heights {
            width: 2,
            height: 2,
            data: vec![1.0],
        };
        assert_eq!(short.sample(0.25, 0.25), 1.0);
        assert_eq!(short.sample(0.75, 0.75), 0.0);
        assert_eq!(map.sample(f64::NAN, 0.5), 0.0);
    }

    #[test]
    fn frontal_view_of_constant_map_hits_the_plane() {
        let camera = Camera {
            eye: DVec3::new(0.0, 3.0, 0.0),
            target: DVec3::ZERO,
            up: DVec3::new(0.0, 0.0, -1.0),
            fov_y_degrees: 60.0,
            width: 40,
            height: 30,
        };
        // (c, s, b): inside the slab, at its bottom, at its top, negative scale, zero scale.
        for (c, s, b) in [
            (0.75f32, 0.2, -0.1),
            (0.0, 0.2, -0.1),
            (1.0, 0.2, -0.1),
            (0.3, -0.25, 0.1),
            (0.6, 0.0, 0.05),
        ] {
            let setup = camera.setup(s, b);
            let heights = constant(c);
            let zc = s * f64::from(c) + b;
            let (mut hits, mut misses) = (0, 0);
            for y in 0..camera.height {
                for x in 0..camera.width {
                    let (origin, direction) = test_ray(&setup, x, y);
                    let Some(want) = plane_uv(origin, direction, zc) else {
                        panic!("test ray misses the plane");
                    };
                    let got = cast_pixel(&setup, &heights, x, y);
                    if well_inside(want, 1e-6) {
                        let Some(got) = got else {
                            panic!("pixel ({x}, {y}) missed, want {want} (c {c}, s {s})");
                        };
                        assert!((got.u - want.x).abs() < 1e-9, "{got:?} vs {want}");
                        assert!((got.v - want.y).abs() < 1e-9, "{got:?} vs {want}");
                        assert!((got.z - zc).abs() < 1e-9, "{got:?} vs z {zc}");
                        // The matrix went through f32; the ideal ray agrees to that precision.
                        let ideal = camera.ideal_direction(x, y);
                        let Some(ideal) = plane_uv(camera.eye, ideal, zc) else {
                            panic!("ideal ray misses the plane");
                        };
                        assert!((DVec2::new(got.u, got.v) - ideal).length() < 1e-5);
                        hits += 1;
                    } else if well_outside(want, 1e-6) {
                        assert_eq!(got, None, "pixel ({x}, {y}) outside the face");
                        misses += 1;
                    }
                }
            }
            assert!(hits > 100 && misses > 100, "{hits} hits, {misses} misses");
        }
    }

    #[test]
    fn oblique_view_offsets_hit_by_height_times_slope() {
        let elevation = 45f64.to_radians();
        let camera = Camera {
            eye: 3.0 * DVec3::new(0.0, elevation.sin(), elevation.cos()),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_degrees: 40.0,
            width: 65,
            height: 49,
        };
        let (s, b, c) = (0.2, -0.1, 0.75f32);
        let setup = camera.setup(s, b);
        let heights = constant(c);
        let z = s * f64::from(c) + b;
        let (u_hat, v_hat) = (U_AXIS / L, V_AXIS / L);
        let mut checked = 0;
        for y in 0..camera.height {
            for x in 0..camera.width {
                let (origin, d) = test_ray(&setup, x, y);
                let Some(at_zero) = plane_uv(origin, d, 0.0) else {
                    panic!("test ray misses the face plane");
                };
                let want = at_zero + z * DVec2::new(d.dot(u_hat), d.dot(v_hat)) / d.dot(NORMAL);
                if !well_inside(want, 1e-6) {
                    continue;
                }
                let Some(got) = cast_pixel(&setup, &heights, x, y) else {
                    panic!("pixel ({x}, {y}) missed, want {want}");
                };
                assert!((DVec2::new(got.u, got.v) - want).abs().max_element() < 1e-9);
                assert!((got.z - z).abs() < 1e-9);
                checked += 1;
            }
        }
        assert!(checked > 1000, "{checked}");
        // The centre pixel looks at the face centre at 45°: its hit moves towards the camera
        // (+v) by exactly z.
        let Some(centre) = cast_pixel(&setup, &heights, 32, 24) else {
            panic!("centre pixel missed");
        };
        assert!((centre.u - 0.5).abs() < 1e-6);
        assert!((centre.v - (0.5 + z)).abs() < 1e-6, "{centre:?}");
    }

    /// 16 x 16, columns 0..8 at 0 and 8..16 at 1: bilinear makes the wall a linear ramp between
    /// the centres of columns 7 and 8, u in [0.5 - 1/32, 0.5 + 1/32].
    fn step_map() -> Heights {
        Heights {
            width: 16,
            height: 16,
            data: (0..256)
                .map(|i| if i % 16 >= 8 { 1.0 } else { 0.0 })
                .collect(),
        }
    }

    #[test]
    fn grazing_ray_hits_the_step_wall() {
        let (s, b) = (0.2, 0.0);
        // Face centre, halfway up the wall: u = v = 0.5, z = 0.1 (world y = 0.2).
        let target = DVec3::new(0.0, 0.1 * L, 0.0);
        let elevation = 15f64.to_radians();
        let camera = Camera {
            eye: target + 3.0 * DVec3::new(-elevation.cos(), elevation.sin(), 0.0),
            target,
            up: DVec3::Y,
            fov_y_degrees: 30.0,
            width: 65,
            height: 49,
        };
        let setup = camera.setup(s, b);
        let heights = step_map();
        let (ramp_start, ramp_end) = (7.5 / 16.0, 8.5 / 16.0);
        for y in 21..=27 {
            let (origin, d) = test_ray(&setup, 32, y);
            // On the ramp the surface is at world height L·s·16·(u - ramp_start), u = (x + 1)/2.
            let k = L * s * 16.0;
            let t = (k * ((origin.x + 1.0) / 2.0 - ramp_start) - origin.y) / (d.y - k * d.x / 2.0);
            let p = origin + t * d;
            let want = DVec2::new((p.x + 1.0) / 2.0, (p.z + 1.0) / 2.0);
            assert!(
                want.x > ramp_start && want.x < ramp_end,
                "test geometry: row {y} meets the ramp's line off the ramp at {want}"
            );
            let Some(got) = cast_pixel(&setup, &heights, 32, y) else {
                panic!("row {y} missed the wall");
            };
            assert!(got.u >= ramp_start && got.u <= ramp_end, "row {y}: {got:?}");
            assert!((got.u - want.x).abs() < 1e-9, "row {y}: {got:?} vs {want}");
            assert!((got.v - want.y).abs() < 1e-9, "row {y}: {got:?} vs {want}");
            assert!(
                (got.z - p.y / L).abs() < 1e-9,
                "row {y}: {got:?} vs {}",
                p.y / L
            );
        }
        let Some(centre) = cast_pixel(&setup, &heights, 32, 24) else {
            panic!("centre pixel missed the wall");
        };
        assert!((centre.u - 0.5).abs() < 1e-5 && (centre.v - 0.5).abs() < 1e-5);
        assert!((centre.z - 0.1).abs() < 1e-5, "{centre:?}");
    }

    #[test]
    fn ray_continues_past_a_crossing_outside_the_square() {
        // 16 x 16, columns 12..16 (u in [0.75, 1]) high: by wrapping, the field just outside
        // the square's u = 0 edge is high too; inside, columns 0..12 are a floor at z = 0.
        let heights = Heights {
            width: 16,
            height: 16,
            data: (0..256)
                .map(|i| if i % 16 >= 12 { 1.0 } else { 0.0 })
                .collect(),
        };
        let (s, b) = (0.2, 0.0);
        // A ray descending at slope 1/4 (in UV units) towards +u, through (u, z) = (-0.25, 0.2)
        // (entering the slab over the wrapped ramp), (0, 0.1375) and the floor at (0.55, 0): it
        // dips under the wrapped plateau outside the square, comes out above it where the field
        // falls at u = 0, and hits the floor inside.
        let slope = 0.25f64;
        let target = DVec3::new(0.55 * L - 1.0, 0.0, 0.0);
        let camera = Camera {
            eye: target + 3.0 * DVec3::new(-1.0, slope, 0.0).normalize(),
            target,
            up: DVec3::Y,
            fov_y_degrees: 20.0,
            width: 33,
            height: 25,
        };
        let setup = camera.setup(s, b);
        let (origin, d) = test_ray(&setup, 16, 12);
        // Test geometry: the ray does pass under the (wrapped) surface outside the square.
        let under_outside = (0..1000).any(|i| {
            let p = origin + f64::from(i) * 0.003 * d - FACE_ORIGIN;
            let (u, v, z) = (p.x / L, p.z / L, p.y / L);
            u < 0.0 && z < s * heights.sample(u, v) + b
        });
        assert!(
            under_outside,
            "test geometry: no crossing outside the square"
        );
        let Some(want) = plane_uv(origin, d, 0.0) else {
            panic!("test ray misses the floor");
        };
        let Some(got) = cast_pixel(&setup, &heights, 16, 12) else {
            panic!("the ray stopped at the crossing outside the square");
        };
        assert!(
            (DVec2::new(got.u, got.v) - want).abs().max_element() < 1e-9,
            "{got:?}"
        );
        assert!((got.u - 0.55).abs() < 1e-5 && got.z.abs() < 1e-9, "{got:?}");
    }

    #[test]
    fn crossings_outside_the_square_are_skipped() {
        let elevation = 30f64.to_radians();
        let camera = Camera {
            eye: 2.5 * DVec3::new(0.0, elevation.sin(), elevation.cos()),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov_y_degrees: 50.0,
            width: 48,
            height: 40,
        };
        let (s, b) = (0.2, 0.0);
        let setup = camera.setup(s, b);

        // Surface at the slab's top: a ray crossing it beyond the far edge passes under the
        // face's edge and sees nothing, even though it meets the base plane inside the square.
        let top = constant(1.0);
        let mut under_edge = 0;
        // Surface at the slab's bottom: a ray entering the slab outside the square still hits
        // inside it.
        let bottom = constant(0.0);
        let mut entered_outside = 0;
        for y in 0..camera.height {
            for x in 0..camera.width {
                let (origin, d) = test_ray(&setup, x, y);
                let (Some(high), Some(low)) = (plane_uv(origin, d, s), plane_uv(origin, d, 0.0))
                else {
                    continue;
                };
                let got_top = cast_pixel(&setup, &top, x, y);
                if well_inside(high, 1e-6) {
                    let Some(got) = got_top else {
                        panic!("pixel ({x}, {y}) missed the top plane at {high}");
                    };
                    assert!((DVec2::new(got.u, got.v) - high).abs().max_element() < 1e-9);
                } else if well_outside(high, 1e-6) {
                    assert_eq!(got_top, None, "pixel ({x}, {y})");
                    if well_inside(low, 1e-6) {
                        under_edge += 1;
                    }
                }
                let got_bottom = cast_pixel(&setup, &bottom, x, y);
                if well_inside(low, 1e-6) {
                    let Some(got) = got_bottom else {
                        panic!("pixel ({x}, {y}) missed the bottom plane at {low}");
                    };
                    assert!((DVec2::new(got.u, got.v) - low).abs().max_element() < 1e-9);
                    if well_outside(high, 1e-6) {
                        entered_outside += 1;
                    }
                } else if well_outside(low, 1e-6) {
                    assert_eq!(got_bottom, None, "pixel ({x}, {y})");
                }
            }
        }
        assert!(under_edge > 20, "{under_edge}");
        assert!(entered_outside > 20, "{entered_outside}");
    }

    #[test]
    fn misses_are_none() {
        let heights = constant(0.5);
        let (s, b) = (0.2, 0.0);
        let cameras = [
            // Looking straight up, away from the face.
            (
                DVec3::new(0.0, 1.0, 0.0),
                DVec3::new(0.0, 5.0, 0.0),
                DVec3::Z,
            ),
            // Below the face, looking up at its back.
            (DVec3::new(0.0, -3.0, 0.0), DVec3::ZERO, DVec3::Z),
            // Inside the relief (below the surface at z = 0.1), looking down.
            (
                DVec3::new(0.0, 0.1, 0.0),
                DVec3::new(0.0, -1.0, 0.0),
                DVec3::Z,
            ),
            // Level with the slab, below the surface, outside the square: its centre row is
            // (nearly) parallel to the face, and every ray enters the square's column from the
            // side under the surface or rises above it.
            (
                DVec3::new(-3.0, 0.1, 0.0),
                DVec3::new(3.0, 0.1, 0.0),
                DVec3::Y,
            ),
        ];
        for (eye, target, up) in cameras {
            let camera = Camera {
                eye,
                target,
                up,
                fov_y_degrees: 60.0,
                width: 33,
                height: 25,
            };
            let setup = camera.setup(s, b);
            let hits = cast_all(&setup, &heights);
            assert_eq!(hits.len(), 33 * 25);
            assert!(hits.iter().all(Option::is_none), "camera at {eye}");
        }

        // A view that does see the face, and pixels outside the image.
        let camera = Camera {
            eye: DVec3::new(0.0, 3.0, 0.0),
            target: DVec3::ZERO,
            up: DVec3::new(0.0, 0.0, -1.0),
            fov_y_degrees: 30.0,
            width: 9,
            height: 7,
        };
        let setup = camera.setup(s, b);
        assert!(cast_pixel(&setup, &heights, 4, 3).is_some());
        assert_eq!(cast_pixel(&setup, &heights, 9, 3), None);
        assert_eq!(cast_pixel(&setup, &heights, 4, 7), None);

        // Degenerate setups.
        let mut singular = setup.clone();
        singular.view_proj = [0.0; 16];
        assert_eq!(cast_pixel(&singular, &heights, 4, 3), None);
        let mut no_face = setup.clone();
        no_face.u_axis = [0.0; 3];
        assert!(cast_all(&no_face, &heights).iter().all(Option::is_none));
        let mut flat = setup.clone();
        flat.v_axis = flat.u_axis;
        assert_eq!(cast_pixel(&flat, &heights, 4, 3), None);
        let mut nan = setup.clone();
        nan.scale = f64::NAN;
        assert_eq!(cast_pixel(&nan, &heights, 4, 3), None);
        let mut empty = setup;
        empty.width = 0;
        assert!(cast_all(&empty, &heights).is_empty());
    }

    /// A smooth-ish pseudo-random 8 x 8 map.
    fn bumpy_map() -> Heights {
        let mut state = 0x2545_f491_u32;
        let data = (0..64)
            .map(|_| {
                state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                (state >> 8) as f32 / (1u32 << 24) as f32
            })
            .collect();
        Heights {
            width: 8,
            height: 8,
            data,
        }
    }

    #[test]
    fn hits_on_a_bumpy_map_are_first_crossings() {
        let (s, b) = (0.3, -0.1);
        let elevation = 35f64.to_radians();
        let azimuth = 20f64.to_radians();
        let camera = Camera {
            eye: 2.6
                * DVec3::new(
                    elevation.cos() * azimuth.sin(),
                    elevation.sin(),
                    elevation.cos() * azimuth.cos(),
                ),
            target: DVec3::new(0.1, 0.0, -0.05),
            up: DVec3::Y,
            fov_y_degrees: 50.0,
            width: 48,
            height: 36,
        };
        let setup = camera.setup(s, b);
        let heights = bumpy_map();
        let surface = |uv: DVec2| s * heights.sample(uv.x, uv.y) + b;
        let hits = cast_all(&setup, &heights);
        assert_all_finite(&hits);
        // The march samples every 1/8 texel (1/64 UV here), so a grazing ray can pass under a
        // bilinear ridge between two samples that are both above it. Along a ray the surface's
        // slope is at most s·8 per UV unit on either side of a ridge, so such a dip is at most
        // (2·s·8)·(1/64)/4 deep.
        let max_dip = 2.0 * s * 8.0 / 64.0 / 4.0;
        let mut grazed = 0;
        let mut count = 0;
        for y in 0..camera.height {
            for x in 0..camera.width {
                let (origin, d) = test_ray(&setup, x, y);
                // (uv, z) of the ray at world distance t.
                let at = |t: f64| {
                    let p = origin + t * d - FACE_ORIGIN;
                    (DVec2::new(p.x / L, p.z / L), p.y / L)
                };
                let hit = hits[(y * camera.width + x) as usize];
                // Where the ray crosses the slab's top and bottom (world y = z·L).
                let top_t = ((b + s) * L - origin.y) / d.y;
                let bottom_t = (b * L - origin.y) / d.y;
                assert!(top_t > 0.0 && bottom_t > top_t, "test geometry");
                match hit {
                    Some(hit) => {
                        count += 1;
                        assert!((hit.z - surface(DVec2::new(hit.u, hit.v))).abs() < 1e-9);
                        // The hit lies on the pixel's ray.
                        let p = FACE_ORIGIN + hit.u * U_AXIS + hit.v * V_AXIS + hit.z * L * NORMAL;
                        assert!((p - origin).cross(d).length() < 1e-9, "{hit:?} off the ray");
                        // No earlier point of the ray over the square is under the surface,
                        // except by grazing a ridge between two march samples.
                        let mut dipped = false;
                        let hit_t = (p - origin).dot(d);
                        let n = 4000;
                        for i in 0..n {
                            let t = top_t + (hit_t - top_t) * f64::from(i) / f64::from(n);
                            let (uv, z) = at(t);
                            if well_inside(uv, 0.0) {
                                let depth = surface(uv) - z;
                                assert!(
                                    depth < max_dip,
                                    "pixel ({x}, {y}) passes under by {depth}"
                                );
                                if depth > 1e-9 {
                                    dipped = true;
                                }
                            }
                        }
                        grazed += usize::from(dipped);
                    }
                    None => {
                        // A ray entering the slab's top and leaving its bottom over the square
                        // must cross the surface.
                        let (entry, _) = at(top_t);
                        let (exit, _) = at(bottom_t);
                        assert!(
                            !(well_inside(entry, 1e-6) && well_inside(exit, 1e-6)),
                            "pixel ({x}, {y}) missed"
                        );
                    }
                }
            }
        }
        assert!(count > 500, "{count}");
        assert!(
            grazed * 50 <= count,
            "{grazed} of {count} hits grazed under a ridge"
        );
    }

    #[test]
    fn cast_all_is_row_major_cast_pixel() {
        let camera = Camera {
            eye: DVec3::new(0.4, 1.8, 1.6),
            target: DVec3::new(-0.1, 0.0, 0.1),
            up: DVec3::Y,
            fov_y_degrees: 55.0,
            width: 23,
            height: 17,
        };
        let setup = camera.setup(0.25, -0.05);
        let heights = bumpy_map();
        let hits = cast_all(&setup, &heights);
        assert_eq!(hits.len(), 23 * 17);
        for y in 0..17 {
            for x in 0..23 {
                assert_eq!(
                    hits[(y * 23 + x) as usize],
                    cast_pixel(&setup, &heights, x, y)
                );
            }
        }
        assert!(hits.iter().any(Option::is_some) && hits.iter().any(Option::is_none));
    }
}
