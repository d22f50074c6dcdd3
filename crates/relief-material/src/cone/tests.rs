use std::path::Path;

use image::{ImageBuffer, Luma};

use super::*;
use crate::procedural::rock_height;

// ---------------------------------------------------------------------------------------------
// Fields

fn checkerboard(width: u32, height: u32, square: u32) -> HeightField {
    HeightField::from_fn(width, height, |x, y| ((x / square + y / square) % 2) as f32)
}

fn spike(size: u32) -> HeightField {
    HeightField::from_fn(size, size, |x, y| {
        if (x, y) == (size / 3, size / 2) {
            1.0
        } else {
            0.2
        }
    })
}

/// A smooth, non-square, non-periodic field with a few bumps and a ridge.
fn bumps(width: u32, height: u32) -> HeightField {
    HeightField::from_fn(width, height, |x, y| {
        let (u, v) = (x as f32 / width as f32, y as f32 / height as f32);
        let s = (u * 9.0).sin() * (v * 7.0).cos();
        (0.5 + 0.4 * s + 0.1 * ((u + v) * 23.0).sin()).clamp(0.0, 1.0)
    })
}

fn bevy_depth_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../../shared/testdata/bevy/assets/textures/parallax_example/cube_depth.png")
}

fn rock_asset_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/rock_height.png")
}

/// Independent random heights per texel (saddles and spikes everywhere); `levels` = 2 gives 0/1.
fn noise(width: u32, height: u32, seed: u64, levels: u32) -> HeightField {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    HeightField::from_fn(width, height, |_, _| {
        let v = rng.next();
        if levels == 0 {
            v as f32
        } else {
            (v * f64::from(levels)).floor() as f32 / (levels - 1) as f32
        }
    })
}

fn bits(map: &ConeMap) -> Vec<u32> {
    map.ratio.iter().map(|c| c.to_bits()).collect()
}

// ---------------------------------------------------------------------------------------------
// 1. The fast baker is exact

fn assert_bakers_agree(name: &str, field: &HeightField) {
    for wrap in [true, false] {
        let fast = bake(field, wrap);
        let slow = bake_brute_force(field, wrap);
        assert_eq!((fast.width, fast.height), (field.width, field.height));
        let (fast_bits, slow_bits) = (bits(&fast), bits(&slow));
        if fast_bits != slow_bits {
            let first = fast_bits
                .iter()
                .zip(&slow_bits)
                .position(|(a, b)| a != b)
                .unwrap_or(0);
            panic!(
                "{name} (wrap {wrap}): texel {first} ({}, {}) fast {} vs brute force {}",
                first % field.width as usize,
                first / field.width as usize,
                fast.ratio[first],
                slow.ratio[first]
            );
        }
        assert!(
            fast.ratio.iter().all(|c| (0.0..=C_MAX).contains(c)),
            "{name}: ratios in 0..=C_MAX"
        );
    }
}

#[test]
fn fast_baker_matches_brute_force_on_smooth_fields() {
    assert_bakers_agree("rock 32", &rock_height(32, 3));
    assert_bakers_agree("rock 64", &rock_height(64, 7));
    assert_bakers_agree("bumps 48x32", &bumps(48, 32));
    assert_bakers_agree("bumps 32x48", &bumps(32, 48));
}

#[test]
fn fast_baker_matches_brute_force_on_discontinuities() {
    assert_bakers_agree("checker 1 (32)", &checkerboard(32, 32, 1));
    assert_bakers_agree("checker 4 (64)", &checkerboard(64, 64, 4));
    assert_bakers_agree("checker 3 (48x32)", &checkerboard(48, 32, 3));
    assert_bakers_agree("spike 32", &spike(32));
    assert_bakers_agree("spike 64", &spike(64));
    assert_bakers_agree("noise 32", &noise(32, 32, 1, 0));
    assert_bakers_agree("binary noise 40x24", &noise(40, 24, 2, 2));
}

#[test]
fn fast_baker_matches_brute_force_on_thin_strips() {
    // Strips wrap onto themselves every texel across: the brute force searches every periodic
    // image the cone can reach, the fast baker only the nearest ones.
    assert_bakers_agree(
        "rock row 128x1",
        &HeightField::from_fn(128, 1, |x, _| ((x * 37 % 101) as f32) / 100.0),
    );
    assert_bakers_agree(
        "rock column 1x96",
        &HeightField::from_fn(1, 96, |_, y| ((y * 53 % 89) as f32) / 88.0),
    );
    assert_bakers_agree("checker 64x2", &checkerboard(64, 2, 1));
    assert_bakers_agree(
        "spike 3x80",
        &HeightField::from_fn(3, 80, |x, y| if (x, y) == (1, 40) { 1.0 } else { 0.0 }),
    );
}

#[test]
fn constant_fields_have_the_widest_cones() {
    for value in [0.0, 0.37, 1.0] {
        let field = HeightField::from_fn(32, 32, |_, _| value);
        assert_bakers_agree("constant", &field);
        for wrap in [true, false] {
            assert!(
                bake(&field, wrap).ratio.iter().all(|&c| c == C_MAX),
                "constant {value}, wrap {wrap}"
            );
        }
    }
}

#[test]
fn a_spike_narrows_the_cones_around_it() {
    let field = spike(32);
    let map = bake(&field, true);
    let (sx, sy) = (32 / 3, 32 / 2);
    // Nothing is above the spike's centre, but the corners of its square are at 0.4: a ray
    // there can climb over the peak and leave it again, so its cone is the near field's,
    // 1 / hypot(0.8, 0.8) texels.
    let rise = 1.0 - f64::from(0.2f32);
    assert_eq!(map.get(sx, sy), round_down(1.0 / rise.hypot(rise) / 32.0));
    // Its right neighbour: the far cells left of the spike are 0.5 texel from the neighbour's
    // square and 0.8 higher (the near field allows 1 / hypot(0.8, 0.8) = 0.88 texel), over 32
    // texels per UV unit.
    let expected = round_down(0.5 / (1.0 - 0.2f32 as f64) / 32.0);
    assert_eq!(map.get(sx + 1, sy), expected);
    // Farther texels are constrained less, and a texel across the tile is constrained through
    // the wrapped image (distance 16 either way).
    assert!(map.get(sx + 5, sy) > map.get(sx + 1, sy));
    let no_wrap = bake(&field, false);
    assert!(no_wrap.get(31, sy) >= map.get(31, sy));
}

// ---------------------------------------------------------------------------------------------
// 2. No overshoot: a CPU march exactly as the shader does it

/// A height map as the shader samples it: bilinear between texel centres with repeat (or clamp)
/// addressing, and the cone ratio of the texel containing a UV (`textureLoad`), as decoded from
/// its 16-bit encoding.
struct Scene {
    name: String,
    width: usize,
    height: usize,
    wrap: bool,
    heights: Vec<f64>,
    cones: Cones,
}

enum Cones {
    /// The whole map, baked.
    Baked(Vec<f64>),
    /// Computed texel by texel on first use (large maps in unoptimised test builds).
    Lazy(
        Baker,
        std::sync::Mutex<std::collections::HashMap<(usize, usize), f64>>,
    ),
}

impl Scene {
    fn new(name: &str, field: &HeightField, wrap: bool, lazy: bool) -> Self {
        let cones = if lazy {
            Cones::Lazy(Baker::new(field, wrap), Default::default())
        } else {
            let map = bake(field, wrap).quantized();
            Cones::Baked(map.ratio.iter().map(|&c| f64::from(c)).collect())
        };
        Self {
            name: name.to_owned(),
            width: field.width as usize,
            height: field.height as usize,
            wrap,
            heights: field.data.iter().map(|&h| f64::from(h)).collect(),
            cones,
        }
    }

    fn texel(&self, x: i64, y: i64) -> (usize, usize) {
        let (w, h) = (self.width as i64, self.height as i64);
        if self.wrap {
            (x.rem_euclid(w) as usize, y.rem_euclid(h) as usize)
        } else {
            (x.clamp(0, w - 1) as usize, y.clamp(0, h - 1) as usize)
        }
    }

    fn height_at(&self, [u, v]: [f64; 2]) -> f64 {
        let x = u * self.width as f64 - 0.5;
        let y = v * self.height as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let (x0, y0) = (x0 as i64, y0 as i64);
        let h = |dx, dy| {
            let (tx, ty) = self.texel(x0 + dx, y0 + dy);
            self.heights[ty * self.width + tx]
        };
        let top = h(0, 0) + fx * (h(1, 0) - h(0, 0));
        let bottom = h(0, 1) + fx * (h(1, 1) - h(0, 1));
        top + fy * (bottom - top)
    }

    fn cone_at(&self, [u, v]: [f64; 2]) -> f64 {
        let (x, y) = self.texel(
            (u * self.width as f64).floor() as i64,
            (v * self.height as f64).floor() as i64,
        );
        match &self.cones {
            Cones::Baked(cones) => cones[y * self.width + x],
            Cones::Lazy(baker, memo) => {
                if let Some(&c) = memo.lock().expect("memo").get(&(x, y)) {
                    return c;
                }
                let c = f64::from(decode(encode(baker.ratio(x, y, &mut Vec::new()))));
                memo.lock().expect("memo").insert((x, y), c);
                c
            }
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Ray {
    uv0: [f64; 2],
    /// Unit direction in UV space.
    dir: [f64; 2],
    /// UV distance per unit of height descended.
    w: f64,
}

impl Ray {
    fn uv(&self, t: f64) -> [f64; 2] {
        [
            self.uv0[0] + t * self.w * self.dir[0],
            self.uv0[1] + t * self.w * self.dir[1],
        ]
    }
}

/// What one ray's march did.
struct Outcome {
    ray: Ray,
    /// Steps until the march landed below the surface or converged (or the step bound).
    steps: usize,
    finished: bool,
    /// `|t − t*|` where the march stopped.
    error: f64,
    /// `|t − t*|` after `BUDGET` steps (or where it stopped, if earlier).
    error_at_budget: f64,
    t_star: f64,
}

/// The fixed budget at which the cone march is compared with a linear search of as many layers.
const BUDGET: usize = 16;

/// Heights within this of the surface count as on it (f64 rounding in the bilinear sample).
const TOLERANCE: f64 = 1e-9;
/// The march stops when the ray is this close above the surface (converged).
const CONVERGED: f64 = 1e-4;
const MAX_STEPS: usize = 64;

fn clearance(scene: &Scene, ray: &Ray, t: f64) -> f64 {
    (1.0 - t) - scene.height_at(ray.uv(t))
}

/// Fine samples of the ray: every 1/16 texel horizontally and at least 4096 in t.
fn samples(scene: &Scene, ray: &Ray) -> usize {
    let texels = ray.w * scene.width.max(scene.height) as f64;
    ((texels * 16.0).ceil() as usize).max(4096)
}

/// The ray's true first intersection: the first fine sample at or below the surface, bisected.
fn first_hit(scene: &Scene, ray: &Ray, n: usize) -> f64 {
    let mut previous = 0.0;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        if clearance(scene, ray, t) <= 0.0 {
            if k == 0 {
                return 0.0;
            }
            let (mut lo, mut hi) = (previous, t);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if clearance(scene, ray, mid) <= 0.0 {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            return hi;
        }
        previous = t;
    }
    1.0
}

/// Marches `ray` as the shader does and checks that no step leaves the solid after entering it.
fn march(scene: &Scene, ray: &Ray) -> Result<Outcome, String> {
    let n = samples(scene, ray);
    let t_star = first_hit(scene, ray, n);
    let mut t = 0.0;
    let mut error_at_budget = None;
    let outcome = |steps: usize, finished: bool, t: f64, at_budget: Option<f64>| Outcome {
        ray: *ray,
        steps,
        finished,
        error: (t - t_star).abs(),
        error_at_budget: at_budget.unwrap_or((t - t_star).abs()),
        t_star,
    };
    for step in 0..MAX_STEPS {
        if step == BUDGET {
            error_at_budget = Some((t - t_star).abs());
        }
        let gap = clearance(scene, ray, t);
        if gap <= 0.0 || gap < CONVERGED {
            return Ok(outcome(step, true, t, error_at_budget));
        }
        let c = scene.cone_at(ray.uv(t));
        let next = t + c * gap / (ray.w + c);
        if next >= t_star {
            let landed = clearance(scene, ray, next);
            let first = (t_star * n as f64).ceil() as usize;
            let last = (next * n as f64).floor() as usize;
            let left = (first..=last)
                .map(|k| k as f64 / n as f64)
                .find(|&s| clearance(scene, ray, s) > TOLERANCE);
            if landed > TOLERANCE || left.is_some() {
                return Err(format!(
                    "{}: ray {ray:?} step {step} from t = {t} (uv {:?}, clearance {gap}, cone {c}) \
                     to t = {next}: first hit t* = {t_star} (uv {:?}); clearance there {landed}, \
                     above the surface again at t = {left:?}",
                    scene.name,
                    ray.uv(t),
                    ray.uv(t_star)
                ));
            }
        }
        t = next;
    }
    Ok(outcome(MAX_STEPS, false, t, error_at_budget))
}

/// The error of a linear search with `layers` layers: the first layer at or below the surface.
fn linear_error(scene: &Scene, ray: &Ray, t_star: f64, layers: usize) -> f64 {
    (1..=layers)
        .map(|k| k as f64 / layers as f64)
        .find(|&t| clearance(scene, ray, t) <= 0.0)
        .map_or(1.0, |t| (t - t_star).abs())
}

/// A small deterministic generator (xorshift64*), so failures reproduce.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `entries` entry points × 16 azimuths × the given widths; without wrap, only rays that stay
/// inside the map (a clamped border is not part of the definition).
fn rays(seed: u64, entries: usize, widths: &[f64], wrap: bool) -> Vec<Ray> {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let mut rays = Vec::new();
    while rays.len() < entries * 16 * widths.len() {
        let uv0 = [rng.next(), rng.next()];
        let jitter = rng.next();
        for a in 0..16 {
            let angle = (f64::from(a) + jitter) / 16.0 * std::f64::consts::TAU;
            for &w in widths {
                let ray = Ray {
                    uv0,
                    dir: [angle.cos(), angle.sin()],
                    w,
                };
                let end = ray.uv(1.0);
                if wrap || end.iter().all(|e| (0.0..=1.0).contains(e)) {
                    rays.push(ray);
                }
            }
        }
    }
    rays
}

const WIDTHS: [f64; 8] = [0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0];

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_unstable_by(f64::total_cmp);
    values[((values.len() - 1) as f64 * p).round() as usize]
}

/// Marches every ray, fails on the first overshoot, and prints the step statistics per ray
/// width `w`.
fn assert_no_overshoot(scene: &Scene, rays: &[Ray]) {
    let outcomes: Vec<Result<Outcome, String>> = rays.par_iter().map(|r| march(scene, r)).collect();
    let mut failures = outcomes.iter().filter_map(|o| o.as_ref().err());
    let count = failures.clone().count();
    if let Some(first) = failures.next() {
        panic!("{count} of {} rays overshoot; first: {first}", rays.len());
    }
    let outcomes: Vec<&Outcome> = outcomes.iter().filter_map(|o| o.as_ref().ok()).collect();
    println!(
        "{}: {} rays, no overshoot. Per w: rays | cone steps to land or converge (mean, p95, \
         unfinished after {MAX_STEPS}) | median |t - t*| there | linear layers for that error \
         (median) | median |t - t*| after {BUDGET} cone steps vs {BUDGET} linear layers",
        scene.name,
        rays.len()
    );
    let mut widths: Vec<f64> = outcomes.iter().map(|o| o.ray.w).collect();
    widths.sort_unstable_by(f64::total_cmp);
    widths.dedup();
    for w in widths.into_iter().map(Some).chain([None]) {
        let group: Vec<&&Outcome> = outcomes
            .iter()
            .filter(|o| w.is_none_or(|w| o.ray.w == w))
            .collect();
        let mut steps: Vec<f64> = group.iter().map(|o| o.steps as f64).collect();
        let mean = steps.iter().sum::<f64>() / steps.len() as f64;
        let p95 = percentile(&mut steps, 0.95);
        let unfinished = group.iter().filter(|o| !o.finished).count();
        let mut errors: Vec<f64> = group.iter().map(|o| o.error).collect();
        // A linear search needs t*/error layers to reach the hit with layers that thin.
        let mut linear: Vec<f64> = group
            .iter()
            .map(|o| (o.t_star / o.error.max(1e-6)).ceil())
            .collect();
        let mut at_budget: Vec<f64> = group.iter().map(|o| o.error_at_budget).collect();
        let mut linear_at_budget: Vec<f64> = group
            .iter()
            .map(|o| linear_error(scene, &o.ray, o.t_star, BUDGET))
            .collect();
        println!(
            "  {:>8}: {:>5} | {mean:>5.1} {p95:>3} {:>5.1}% | {:.1e} | {:>6} | {:.1e} vs {:.1e}",
            w.map_or("all".to_owned(), |w| format!("w {w}")),
            group.len(),
            100.0 * unfinished as f64 / group.len() as f64,
            percentile(&mut errors, 0.5),
            percentile(&mut linear, 0.5),
            percentile(&mut at_budget, 0.5),
            percentile(&mut linear_at_budget, 0.5),
        );
    }
}

#[test]
fn no_overshoot_on_rock() {
    let field = rock_height(256, 7);
    let scene = Scene::new("rock 256", &field, true, false);
    assert_no_overshoot(&scene, &rays(1, 48, &WIDTHS, true));
    let scene = Scene::new("rock 256, no wrap", &field, false, false);
    assert_no_overshoot(&scene, &rays(2, 16, &WIDTHS, false));
}

#[test]
fn no_overshoot_on_rock_asset() {
    let image = decode_image(rock_asset_path()).expect("assets/rock_height.png");
    let field = HeightField::from_image(&image, HeightConvention::Height);
    let scene = Scene::new("rock asset 1024", &field, true, true);
    assert_no_overshoot(&scene, &rays(3, 3, &WIDTHS, true));
}

#[test]
fn no_overshoot_on_checkerboards() {
    for square in [8, 1] {
        let field = checkerboard(64, 64, square);
        let scene = Scene::new(&format!("checker {square}"), &field, true, false);
        assert_no_overshoot(&scene, &rays(4 + u64::from(square), 32, &WIDTHS, true));
    }
}

#[test]
fn no_overshoot_on_noise_and_non_square_maps() {
    let scene = Scene::new("noise 64", &noise(64, 64, 3, 0), true, false);
    assert_no_overshoot(&scene, &rays(7, 16, &WIDTHS, true));
    let scene = Scene::new("binary noise 64", &noise(64, 64, 4, 2), true, false);
    assert_no_overshoot(&scene, &rays(8, 16, &WIDTHS, true));
    let scene = Scene::new("bumps 96x64", &bumps(96, 64), true, false);
    assert_no_overshoot(&scene, &rays(9, 16, &WIDTHS, true));
    let scene = Scene::new("bumps 96x64, no wrap", &bumps(96, 64), false, false);
    assert_no_overshoot(&scene, &rays(10, 16, &WIDTHS, false));
}

#[test]
fn no_overshoot_on_bevy_depth_map() {
    let path = bevy_depth_path();
    let image = decode_image(&path).expect("Bevy's cube_depth.png");
    let field = HeightField::from_image(&image, HeightConvention::Depth);
    let scene = Scene::new("bevy depth 348", &field, true, false);
    assert_no_overshoot(&scene, &rays(6, 32, &WIDTHS, true));
}

// ---------------------------------------------------------------------------------------------
// 3. Encoding, files and bad input

#[test]
fn encoding_never_widens_a_cone() {
    let mut rng = Rng(42);
    let values = (0..10_000)
        .map(|_| (rng.next() as f32).powi(3) * C_MAX)
        .chain([0.0, C_MAX, 1e-12, f32::MIN_POSITIVE]);
    for c in values {
        let code = encode(c);
        assert!(decode(code) <= c, "{c} -> {code} -> {}", decode(code));
        if code < u16::MAX {
            assert!(decode(code + 1) > c, "{c}: code {code} is not the largest");
        }
    }
    assert_eq!(encode(C_MAX), u16::MAX);
    assert_eq!(decode(u16::MAX), C_MAX);
    assert_eq!(encode(f32::NAN), 0);
}

fn write_png(path: &Path, image: DynamicImage) {
    image
        .save_with_format(path, image::ImageFormat::Png)
        .expect("write test png");
}

#[test]
fn a_cone_map_file_round_trips() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("cones.png");
    let map = bake(&rock_height(32, 1), true);
    write_png(&path, DynamicImage::ImageLuma16(map.to_luma16()));
    let loaded = ConeMap::load(&path, (32, 32)).expect("load");
    assert_eq!(loaded, map.quantized());
}

#[test]
fn a_cone_map_of_another_size_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("small.png");
    write_png(
        &path,
        DynamicImage::ImageLuma16(bake(&rock_height(8, 1), true).to_luma16()),
    );
    let error = ConeMap::load(&path, (16, 12)).expect_err("size mismatch");
    let message = error.to_string();
    assert!(
        matches!(error, MaterialError::ConeMapSize { .. }),
        "{error}"
    );
    for part in ["small.png", "8x8", "16x12"] {
        assert!(message.contains(part), "{message} should name {part}");
    }
    let one = dir.path().join("one.png");
    write_png(
        &one,
        DynamicImage::ImageLuma16(ImageBuffer::from_pixel(1, 1, Luma([7u16]))),
    );
    let error = ConeMap::load(&one, (2, 2)).expect_err("1x1 for 2x2");
    assert!(error.to_string().contains("1x1"), "{error}");
}

#[test]
fn a_corrupt_cone_map_is_refused_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("corrupt.png");
    std::fs::write(&path, b"\x89PNG\r\n\x1a\n this is not the rest of a png").expect("write");
    let error = ConeMap::load(&path, (4, 4)).expect_err("corrupt");
    assert!(error.to_string().contains("corrupt.png"), "{error}");
    let missing = ConeMap::load(dir.path().join("missing.png"), (4, 4)).expect_err("missing");
    assert!(
        matches!(missing, MaterialError::NotFound { .. }),
        "{missing}"
    );
}

#[test]
fn an_8_bit_cone_map_is_refused() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("eight.png");
    write_png(
        &path,
        DynamicImage::ImageLuma8(ImageBuffer::from_pixel(4, 4, Luma([200u8]))),
    );
    let error = ConeMap::load(&path, (4, 4)).expect_err("8-bit");
    assert!(
        matches!(error, MaterialError::ConeMapFormat { .. }),
        "{error}"
    );
    let message = error.to_string();
    assert!(
        message.contains("eight.png") && message.contains("16-bit"),
        "{message}"
    );
    let rgb = dir.path().join("rgb16.png");
    write_png(
        &rgb,
        DynamicImage::ImageRgb16(ImageBuffer::from_pixel(4, 4, image::Rgb([1u16, 2, 3]))),
    );
    let error = ConeMap::load(&rgb, (4, 4)).expect_err("colour");
    assert!(
        matches!(error, MaterialError::ConeMapFormat { .. }),
        "{error}"
    );
}

#[test]
fn tiny_and_degenerate_fields_bake() {
    for wrap in [true, false] {
        let one = HeightField::new(1, 1, vec![0.3]);
        assert_eq!(bake(&one, wrap).ratio, vec![C_MAX]);
        assert_eq!(bake_brute_force(&one, wrap).ratio, vec![C_MAX]);
        for (w, h) in [(1, 5), (5, 1), (2, 2)] {
            let field = HeightField::from_fn(w, h, |x, y| ((x * 3 + y * 5) % 4) as f32 / 3.0);
            assert_bakers_agree("tiny", &field);
        }
        let empty = HeightField::new(0, 0, Vec::new());
        assert!(bake(&empty, wrap).ratio.is_empty());
    }
}

#[test]
fn nan_heights_count_as_zero() {
    let mut field = rock_height(16, 2);
    field.data[17] = f32::NAN;
    field.data[40] = f32::INFINITY;
    field.data[41] = -3.0;
    let mut clean = field.clone();
    clean.data[17] = 0.0;
    clean.data[40] = 1.0;
    clean.data[41] = 0.0;
    for wrap in [true, false] {
        let map = bake(&field, wrap);
        assert!(map.ratio.iter().all(|c| (0.0..=C_MAX).contains(c)));
        assert_eq!(map, bake(&clean, wrap));
        assert_eq!(map, bake_brute_force(&field, wrap));
    }
}

#[test]
fn statistics() {
    let map = ConeMap {
        width: 2,
        height: 2,
        wrap: true,
        ratio: vec![0.4, 0.1, 0.3, 0.2],
    };
    let stats = map.stats();
    assert_eq!((stats.min, stats.max, stats.median), (0.1, 0.4, 0.2));
    assert!((stats.mean - 0.25).abs() < 1e-7);
}

// ---------------------------------------------------------------------------------------------
// The cache

fn write_height(path: &Path, field: &HeightField) {
    write_png(path, DynamicImage::ImageLuma16(field.to_luma16()));
}

#[test]
fn the_second_call_hits_the_cache() {
    let dir = tempfile::tempdir().expect("tempdir");
    let height = dir.path().join("rock.png");
    write_height(&height, &rock_height(32, 5));
    let dirs = [dir.path().to_owned()];
    let (first, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("1");
    let ConeSource::Baked(path) = source else {
        panic!("first call bakes: {source:?}");
    };
    assert_eq!(path.parent(), Some(dir.path()));
    let name = path.file_name().and_then(|n| n.to_str()).expect("name");
    assert!(
        name.starts_with("rock.cone-") && name.ends_with(".png") && name.len() == 30,
        "{name}"
    );
    let (second, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("2");
    assert_eq!(source, ConeSource::Cached(path.clone()));
    assert_eq!(first, second);
    // Another convention or wrap is another map.
    let (_, source) = cone_map_in(&height, HeightConvention::Depth, true, &dirs).expect("3");
    assert!(
        matches!(source, ConeSource::Baked(ref p) if *p != path),
        "{source:?}"
    );
    let (no_wrap, source) =
        cone_map_in(&height, HeightConvention::Height, false, &dirs).expect("4");
    assert!(
        matches!(source, ConeSource::Baked(ref p) if *p != path),
        "{source:?}"
    );
    assert!(!no_wrap.wrap);
    // Nothing but the cache files was left behind (no temporary files).
    let files = std::fs::read_dir(dir.path()).expect("list").count();
    assert_eq!(files, 4);
}

#[test]
fn changed_heights_are_baked_again() {
    let dir = tempfile::tempdir().expect("tempdir");
    let height = dir.path().join("h.png");
    let dirs = [dir.path().to_owned()];
    write_height(&height, &rock_height(16, 1));
    let (_, first) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("1");
    write_height(&height, &rock_height(16, 2));
    let (_, second) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("2");
    match (first, second) {
        (ConeSource::Baked(a), ConeSource::Baked(b)) => assert_ne!(a, b),
        other => panic!("both bake: {other:?}"),
    }
}

#[test]
fn an_unwritable_folder_falls_back() {
    let dir = tempfile::tempdir().expect("tempdir");
    let height = dir.path().join("h.png");
    write_height(&height, &rock_height(16, 3));
    // A regular file where a folder should be cannot be written, even by root.
    let blocked = dir.path().join("blocked");
    std::fs::write(&blocked, b"not a folder").expect("write");
    let fallback = dir.path().join("cache/relief");
    let dirs = [blocked.clone(), fallback.clone()];
    let (baked, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("1");
    let ConeSource::Baked(path) = source else {
        panic!("bakes into the fallback: {source:?}");
    };
    assert_eq!(path.parent(), Some(fallback.as_path()));
    let (cached, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("2");
    assert_eq!(source, ConeSource::Cached(path));
    assert_eq!(baked, cached);
    // Nothing writable: the map still comes back.
    let (map, source) =
        cone_map_in(&height, HeightConvention::Height, true, &[blocked]).expect("3");
    assert!(
        matches!(source, ConeSource::BakedNotCached(ref reason) if reason.contains("blocked")),
        "{source:?}"
    );
    assert_eq!(map, baked);
}

#[test]
fn a_corrupt_cache_file_is_baked_again() {
    let dir = tempfile::tempdir().expect("tempdir");
    let height = dir.path().join("h.png");
    write_height(&height, &rock_height(16, 4));
    let dirs = [dir.path().to_owned()];
    let (good, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("1");
    let ConeSource::Baked(path) = source else {
        panic!("{source:?}");
    };
    for junk in [&b"garbage"[..], &[]] {
        std::fs::write(&path, junk).expect("corrupt the cache");
        let (again, source) =
            cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("2");
        assert_eq!(source, ConeSource::Baked(path.clone()));
        assert_eq!(again, good);
        assert_eq!(ConeMap::load(&path, (16, 16)).expect("rewritten"), good);
    }
    // A cached file of the wrong size is not used either.
    write_png(
        &path,
        DynamicImage::ImageLuma16(ImageBuffer::from_pixel(3, 3, Luma([0u16]))),
    );
    let (again, source) = cone_map_in(&height, HeightConvention::Height, true, &dirs).expect("3");
    assert_eq!(source, ConeSource::Baked(path));
    assert_eq!(again, good);
}

#[test]
fn a_bad_height_map_is_an_error() {
    let dir = tempfile::tempdir().expect("tempdir");
    let missing = dir.path().join("missing.png");
    let error = cone_map_for(&missing, HeightConvention::Height, true).expect_err("missing");
    assert!(matches!(error, MaterialError::NotFound { .. }), "{error}");
    let corrupt = dir.path().join("corrupt.png");
    std::fs::write(&corrupt, b"not an image").expect("write");
    let error = cone_map_for(&corrupt, HeightConvention::Height, true).expect_err("corrupt");
    assert!(error.to_string().contains("corrupt.png"), "{error}");
}

#[test]
fn cache_folders_start_next_to_the_height_map() {
    let dirs = cache_dirs(Path::new("/some/where/rock.png"));
    assert_eq!(dirs[0], Path::new("/some/where"));
    assert!(dirs.iter().skip(1).all(|d| d.ends_with("relief")));
    assert_eq!(cache_dirs(Path::new("rock.png"))[0], Path::new("."));
}
