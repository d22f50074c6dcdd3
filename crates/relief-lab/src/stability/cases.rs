//! The stability harness's inputs: the height maps, the named hard cases (one factor at a time
//! from a well-behaved base), seeded random records, and the bounds every result must keep.
//!
//! Every case runs every method of the method table with every effect its row supports, so a
//! new method is exercised (and needs its reference, an exhaustive `match`) the day it is added.

use crate::stability::harness::{HarnessParams, HarnessRecord};
use relief_material::{
    Effects, HeightField, MaterialTextures, ParallaxParams, TextureImage, TextureSlot,
};
use relief_render::uniforms::{MAX_CONE_STEPS, MAX_LAYERS, MAX_REFINE_STEPS, MIN_VIEW_COS};

use super::reference::ReferenceMaterial;

/// A height map the cases run on, as the GPU and the reference see it.
pub struct Map {
    /// Short name for reports.
    pub name: &'static str,
    /// The textures the harness uploads (heights; normals baked from them; cones derived).
    pub textures: MaterialTextures,
    /// The same data for the f64 reference.
    pub reference: ReferenceMaterial,
}

impl Map {
    fn from_field(name: &'static str, field: HeightField) -> Self {
        let height = TextureImage::from_height_field(&field);
        let normal_rgb = relief_material::bake::normal_from_height(&field, 0.04, true);
        let normal = TextureImage::normal_from_image(&image::DynamicImage::ImageRgb8(normal_rgb))
            .expect("a baked normal map is RGB");
        let textures =
            MaterialTextures::from_images(name, [None, Some(normal.clone()), Some(height.clone())]);
        let heights = height.height_field(0).expect("an R16Float height texture");
        let cones = textures.image(TextureSlot::Cone).map(|cone| {
            cone.mips[0]
                .chunks_exact(4)
                .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                .collect()
        });
        let normals = Some((
            normal.width,
            normal.height,
            normal.mips[0]
                .chunks_exact(4)
                .map(|t| [0, 1, 2].map(|i| f32::from(t[i]) / 255.0 * 2.0 - 1.0))
                .collect(),
        ));
        Self {
            name,
            textures,
            reference: ReferenceMaterial {
                heights,
                cones,
                normals,
                filter: Default::default(),
            },
        }
    }
}

/// The height maps: constant 0 and 1, a 0/1 checkerboard (a discontinuity at every texel), a
/// single spike, 1×1, a non-power-of-two field (348², Bevy's depth map's size) and a 16-bit ramp.
pub fn maps() -> Vec<Map> {
    vec![
        Map::from_field("constant 0", HeightField::from_fn(16, 16, |_, _| 0.0)),
        Map::from_field("constant 1", HeightField::from_fn(16, 16, |_, _| 1.0)),
        Map::from_field(
            "checkerboard",
            HeightField::from_fn(32, 32, |x, y| ((x + y) % 2) as f32),
        ),
        Map::from_field(
            "spike",
            HeightField::from_fn(32, 32, |x, y| if (x, y) == (16, 16) { 1.0 } else { 0.0 }),
        ),
        Map::from_field("1×1", HeightField::from_fn(1, 1, |_, _| 0.5)),
        Map::from_field(
            "NPOT 348²",
            relief_material::procedural::rock_height(348, 3),
        ),
        Map::from_field(
            "16-bit ramp",
            HeightField::from_fn(1024, 4, |x, _| x as f32 / 1023.0),
        ),
    ]
}

/// One named input: what it is, the parameters it runs with, and its record.
#[derive(Clone, Debug)]
pub struct Case {
    /// What the case tests, for reports ("view 89.9°", "tangent NaN", ...).
    pub name: String,
    /// The group it belongs to in `docs/stability.md` (view, frame, parameters, UV).
    pub group: &'static str,
    /// The uniform values (method filled in per run).
    pub params: HarnessParams,
    /// The record.
    pub record: HarnessRecord,
    /// Whether the f64 reference is expected to agree within the stated tolerance (documented
    /// per case: degenerate inputs have a defined fallback, not a well-conditioned answer).
    pub conditioned: bool,
}

/// The camera's distance from the points (the camera is at the origin).
const DISTANCE: f32 = 2.0;

/// A record at `uv` seen along the tangent-space view vector `view` (towards the eye) on a face
/// with normal +Z and tangent +X.
pub fn record(uv: [f32; 2], view: [f32; 3]) -> HarnessRecord {
    HarnessRecord {
        uv,
        pad: [0.0; 2],
        world_position: [
            -view[0] * DISTANCE,
            -view[1] * DISTANCE,
            -view[2] * DISTANCE,
            0.0,
        ],
        normal: [0.0, 0.0, 1.0, 0.0],
        tangent: [1.0, 0.0, 0.0, 1.0],
        flags: [1, 0, 0, 0],
    }
}

/// The unit view vector at `elevation` degrees above the face, azimuth 30°.
pub fn view_at(elevation: f64) -> [f32; 3] {
    view_towards(elevation, 30.0)
}

/// The unit view vector at `elevation` degrees above the face and `azimuth` degrees from the
/// tangent.
pub fn view_towards(elevation: f64, azimuth: f64) -> [f32; 3] {
    let (e, a) = (elevation.to_radians(), azimuth.to_radians());
    [
        (e.cos() * a.cos()) as f32,
        (e.cos() * a.sin()) as f32,
        e.sin() as f32,
    ]
}

/// The base parameters: s = 0.04 with each method's default bias, every effect on (each method
/// runs those its row supports), a light 45° above the face.
pub fn base_params() -> HarnessParams {
    let mut params = HarnessParams::new(relief_material::ShadingMethod::Flat);
    params.effects = Effects::ALL;
    params.light_position = [1.0, 1.0, 1.4];
    params
}

fn with(params: impl FnOnce(&mut ParallaxParams)) -> HarnessParams {
    let mut base = base_params();
    params(&mut base.params);
    base
}

/// The UV the named cases start from.
const BASE_UV: [f32; 2] = [0.3, 0.7];

/// The named hard cases, one factor at a time from the base (45° view at UV (0.3, 0.7)).
pub fn named_cases() -> Vec<Case> {
    let mut cases = Vec::new();
    let mut push = |group, name: String, params: HarnessParams, record, conditioned| {
        cases.push(Case {
            name,
            group,
            params,
            record,
            conditioned,
        });
    };
    view_cases(&mut push);
    traversal_cases(&mut push);
    frame_cases(&mut push);
    parameter_cases(&mut push);
    uv_cases(&mut push);
    cases
}

/// Views, from straight down to grazing, back-facing and not a direction at all.
fn view_cases(push: &mut impl FnMut(&'static str, String, HarnessParams, HarnessRecord, bool)) {
    let base_uv = BASE_UV;
    // Views: well-conditioned while v.z is above the grazing guard.
    for elevation in [90.0, 45.0, 80.0, 10.0, 89.9] {
        push(
            "view",
            format!("{elevation}° above the face"),
            base_params(),
            record(base_uv, view_at(elevation)),
            true,
        );
    }
    let grazing: [(&str, [f32; 3]); 8] = [
        ("exactly tangent (v.z = 0)", [0.8, 0.6, 0.0]),
        ("slightly back-facing (v.z = −1e-6)", [0.8, 0.6, -1e-6]),
        ("fully back-facing", [0.0, 0.0, -1.0]),
        ("0.1° above the face", view_at(0.1)),
        ("zero length", [0.0, 0.0, 0.0]),
        ("NaN", [f32::NAN, 0.0, 1.0]),
        ("Inf", [f32::INFINITY, 0.0, 1.0]),
        ("denormal components", [1e-40, 1e-40, 1e-40]),
    ];
    for (name, view) in grazing {
        push(
            "view",
            name.to_owned(),
            base_params(),
            record(base_uv, view),
            false,
        );
    }
}

/// Rays that stress a traversal of cells (the exact tracer's, and every march's sampling):
/// along a row of texel centres (a cell boundary of the bilinear surface in maps of 32ⁿ texels),
/// diagonally through texel centres (the corners of cells and of pyramid blocks, where the ray
/// leaves through two faces at once), along the v axis (parallel to a ridge of the checkerboard
/// and the ramp), and 0.5° above the face with the grazing guard lowered to let it through (the
/// exact tracer's ray then crosses more cells than its bound).
fn traversal_cases(
    push: &mut impl FnMut(&'static str, String, HarnessParams, HarnessRecord, bool),
) {
    let centre = 0.5 / 32.0;
    let rays: [(&str, [f32; 2], [f32; 3]); 3] = [
        (
            "along a cell boundary (a texel-centre row, azimuth 0°)",
            [0.3, centre],
            view_towards(30.0, 0.0),
        ),
        (
            "through cell and block corners (azimuth 45° from a texel centre)",
            [centre, centre],
            view_towards(30.0, 45.0),
        ),
        (
            "parallel to a ridge (azimuth 90°)",
            [centre, 0.7],
            view_towards(20.0, 90.0),
        ),
    ];
    for (name, uv, view) in rays {
        push(
            "traversal",
            name.to_owned(),
            base_params(),
            record(uv, view),
            true,
        );
    }
    let mut low_guard = base_params();
    low_guard.min_view_cos = 0.005;
    push(
        "traversal",
        "0.5° above the face, grazing guard 0.005".to_owned(),
        low_guard,
        record(BASE_UV, view_at(0.5)),
        true,
    );
}

/// Tangent frames: degenerate, non-finite, scaled, mirrored, back-facing.
fn frame_cases(push: &mut impl FnMut(&'static str, String, HarnessParams, HarnessRecord, bool)) {
    let base_uv = BASE_UV;
    // Tangent frames.
    let frames: [(&str, [f32; 4], [f32; 4], bool); 9] = [
        (
            "zero tangent",
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 0.0, 1.0],
            false,
        ),
        (
            "tangent parallel to the normal",
            [0.0, 0.0, 1.0, 0.0],
            [0.0, 0.0, 1.0, 1.0],
            false,
        ),
        (
            "NaN tangent",
            [0.0, 0.0, 1.0, 0.0],
            [f32::NAN, 0.0, 0.0, 1.0],
            false,
        ),
        (
            "handedness w = 0",
            [0.0, 0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0, 0.0],
            true,
        ),
        (
            "handedness w = NaN",
            [0.0, 0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0, f32::NAN],
            true,
        ),
        (
            "non-uniform scale 1e-6",
            [0.0, 0.0, 1e-6, 0.0],
            [1e-6, 0.0, 0.0, 1.0],
            true,
        ),
        (
            "non-uniform scale 1e6",
            [0.0, 0.0, 1e6, 0.0],
            [1e6, 0.0, 0.0, 1.0],
            true,
        ),
        (
            "NaN normal",
            [f32::NAN, 0.0, 1.0, 0.0],
            [1.0, 0.0, 0.0, 1.0],
            false,
        ),
        (
            "tangent parallel to a tilted normal",
            [1.0, 1.0, 1.0, 0.0],
            [2.0, 2.0, 2.0, 1.0],
            false,
        ),
    ];
    for (name, normal, tangent, conditioned) in frames {
        let mut r = record(base_uv, view_at(45.0));
        r.normal = normal;
        r.tangent = tangent;
        push("frame", name.to_owned(), base_params(), r, conditioned);
    }
    let mut mirrored = base_params();
    mirrored.mirrored = true;
    push(
        "frame",
        "mirroring model matrix".to_owned(),
        mirrored,
        record(base_uv, view_at(45.0)),
        true,
    );
    let mut back = record(base_uv, view_at(45.0));
    back.flags[0] = 0;
    push("frame", "back face".to_owned(), base_params(), back, false);
}

/// Scales, biases, step counts and grazing guards at and beyond their bounds.
fn parameter_cases(
    push: &mut impl FnMut(&'static str, String, HarnessParams, HarnessRecord, bool),
) {
    let base_uv = BASE_UV;
    // Parameters.
    let scales: [(&str, f32, bool); 9] = [
        ("s = 0", 0.0, true),
        ("s = 1e-7", 1e-7, true),
        ("s = 1", 1.0, true),
        ("s = 100", 100.0, false),
        ("s = NaN", f32::NAN, true),
        ("s = Inf", f32::INFINITY, true),
        ("s = −0.04", -0.04, true),
        ("s = −Inf", f32::NEG_INFINITY, true),
        ("s = 1e38 (finite, beyond any relief)", 1e38, false),
    ];
    for (name, scale, conditioned) in scales {
        push(
            "parameters",
            name.to_owned(),
            with(|p| {
                p.scale = scale;
                p.bias = None;
            }),
            record(base_uv, view_at(45.0)),
            conditioned,
        );
    }
    for (name, bias) in [
        ("b = +0.02 (above [−s, 0])", 0.02),
        ("b = −2s", -0.08),
        ("b = NaN", f32::NAN),
        ("b = −1e38", -1e38),
    ] {
        push(
            "parameters",
            name.to_owned(),
            with(|p| p.bias = Some(bias)),
            record(base_uv, view_at(45.0)),
            true,
        );
    }
    for steps in [0, 1, 2, MAX_LAYERS, MAX_LAYERS + 100, u32::MAX] {
        push(
            "parameters",
            format!("layers = {steps}, refine = cone = shadow = {steps}"),
            with(|p| {
                p.min_layers = steps;
                p.max_layers = steps;
                p.refine_steps = steps;
                p.cone_steps = steps;
                p.shadow_steps = steps;
            }),
            record(base_uv, view_at(30.0)),
            true,
        );
    }
    for (name, cos) in [
        ("grazing guard 0", 0.0),
        ("grazing guard NaN", f32::NAN),
        ("grazing guard 2", 2.0),
    ] {
        let mut params = base_params();
        params.min_view_cos = cos;
        push(
            "parameters",
            name.to_owned(),
            params,
            record(base_uv, view_at(10.0)),
            true,
        );
    }
}

/// UVs: huge, negative, on texel centres and edges, at the ends of the unit square.
fn uv_cases(push: &mut impl FnMut(&'static str, String, HarnessParams, HarnessRecord, bool)) {
    // UVs.
    let uvs: [(&str, [f32; 2], bool); 6] = [
        ("huge UV 1e7 (a far tiled floor)", [1e7, 1e7], false),
        ("negative UV", [-3.25, -7.75], true),
        ("texel centre", [0.5 / 32.0, 0.5 / 32.0], true),
        ("texel edge", [1.0 / 32.0, 2.0 / 32.0], true),
        ("UV 0", [0.0, 0.0], true),
        ("UV 1", [1.0, 1.0], true),
    ];
    for (name, uv, conditioned) in uvs {
        push(
            "uv",
            name.to_owned(),
            base_params(),
            record(uv, view_at(45.0)),
            conditioned,
        );
    }
}

/// A small deterministic generator (SplitMix64): the example and the docs must reproduce the
/// same random records without the test-only `proptest`.
pub struct SplitMix(pub u64);

impl SplitMix {
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A well-conditioned tangent frame for a generated record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameDraw {
    /// The normal's angle from world +Z and its azimuth, radians.
    pub normal_polar: f64,
    /// See [`normal_polar`](Self::normal_polar).
    pub normal_azimuth: f64,
    /// The tangent's turn about the normal, radians.
    pub turn: f64,
    /// How far the tangent leans out of the face's plane towards the normal, radians (below
    /// 60°, Gram–Schmidt stays well conditioned).
    pub lean: f64,
    /// log₁₀ of the tangent's length (a non-uniform scale leaves it unnormalised).
    pub tangent_scale: f64,
    /// log₁₀ of the normal's length.
    pub normal_scale: f64,
    /// Handedness `w = +1`, else `−1`.
    pub right_handed: bool,
}

impl FrameDraw {
    /// The face of [`record`]: normal +Z, tangent +X, unit lengths, right-handed.
    pub const AXES: FrameDraw = FrameDraw {
        normal_polar: 0.0,
        normal_azimuth: 0.0,
        turn: 0.0,
        lean: 0.0,
        tangent_scale: 0.0,
        normal_scale: 0.0,
        right_handed: true,
    };

    /// A frame drawn from `rng`: any normal direction, any turn, a lean up to 45°, lengths from
    /// 10⁻³ to 10³, either handedness.
    pub fn draw(rng: &mut SplitMix) -> Self {
        Self {
            normal_polar: rng.range(0.0, std::f64::consts::PI),
            normal_azimuth: rng.range(0.0, std::f64::consts::TAU),
            turn: rng.range(0.0, std::f64::consts::TAU),
            lean: rng.range(-45.0, 45.0).to_radians(),
            tangent_scale: rng.range(-3.0, 3.0),
            normal_scale: rng.range(-3.0, 3.0),
            right_handed: rng.next_u64().is_multiple_of(2),
        }
    }
}

/// A record at `uv` seen along the tangent-space view vector `view` (towards the eye, unit) on a
/// face with the frame `frame`: the world position is placed so that the view, expressed in the
/// frame the shader builds (the tangent made perpendicular to the normal, the bitangent
/// `w·cross(N, T)`), is `view`.
pub fn framed_record(uv: [f32; 2], view: [f64; 3], frame: FrameDraw) -> HarnessRecord {
    use glam::DVec3;
    let (sp, cp) = frame.normal_polar.sin_cos();
    let (sa, ca) = frame.normal_azimuth.sin_cos();
    let n = DVec3::new(sp * ca, sp * sa, cp);
    let helper = if n.z.abs() < 0.9 { DVec3::Z } else { DVec3::X };
    let e1 = helper.cross(n).normalize();
    let e2 = n.cross(e1);
    let t = e1 * frame.turn.cos() + e2 * frame.turn.sin();
    let w = if frame.right_handed { 1.0 } else { -1.0 };
    let b = n.cross(t) * w;
    let leaned = (t * frame.lean.cos() + n * frame.lean.sin()) * 10f64.powf(frame.tangent_scale);
    let normal = n * 10f64.powf(frame.normal_scale);
    let eye = t * view[0] + b * view[1] + n * view[2];
    let position = -eye * f64::from(DISTANCE);
    HarnessRecord {
        uv,
        pad: [0.0; 2],
        world_position: [position.x as f32, position.y as f32, position.z as f32, 0.0],
        normal: [normal.x as f32, normal.y as f32, normal.z as f32, 0.0],
        tangent: [leaned.x as f32, leaned.y as f32, leaned.z as f32, w as f32],
        flags: [1, 0, 0, 0],
    }
}

/// `n` random well-conditioned records: views from 5° to 90° at any azimuth, UVs anywhere in
/// [−4, 4]², on frames of any orientation, lean, scale and handedness ([`FrameDraw::draw`]).
pub fn random_records(seed: u64, n: usize) -> Vec<HarnessRecord> {
    let mut rng = SplitMix(seed);
    (0..n)
        .map(|_| {
            let (e, a) = (
                rng.range(5.0, 90.0).to_radians(),
                rng.range(0.0, 360.0).to_radians(),
            );
            let view = [e.cos() * a.cos(), e.cos() * a.sin(), e.sin()];
            let uv = [rng.range(-4.0, 4.0) as f32, rng.range(-4.0, 4.0) as f32];
            framed_record(uv, view, FrameDraw::draw(&mut rng))
        })
        .collect()
}

/// The most loop iterations a method's hit may report: its row's loop bound and refinements
/// with every count at the shader's compile-time bound, so no parameters can exceed it.
pub fn loop_bound(method: relief_material::ShadingMethod) -> u32 {
    let most = ParallaxParams {
        max_layers: MAX_LAYERS,
        min_layers: MAX_LAYERS,
        cone_steps: MAX_CONE_STEPS,
        refine_steps: MAX_REFINE_STEPS,
        ..ParallaxParams::default()
    };
    let row = relief_render::method::spec(method);
    row.loop_bound(&most) + row.refine_steps(&most)
}

/// The largest UV offset a method may produce for `params` (UV units): offset limiting moves at
/// most `max(|b|, |s + b|)` (the largest `|s·h + b|`), marching methods that over the grazing
/// guard's `v.z`, with non-finite `s` and `b` read as 0 and the guard clamped to `[1e-3, 1]` as
/// the shader does. Which of the three a method is comes from its row.
pub fn offset_bound(method: relief_material::ShadingMethod, params: &HarnessParams) -> f64 {
    // The shader reads non-finite s and b as 0 and clamps them to ±1000 UV units.
    let finite = |v: f32| {
        if v.is_finite() {
            f64::from(v).clamp(-1000.0, 1000.0)
        } else {
            0.0
        }
    };
    let row = relief_render::method::spec(method);
    let scale = finite(params.params.scale);
    let bias = finite(row.bias(&params.params));
    let reach = bias.abs().max((scale + bias).abs());
    let guard = if params.min_view_cos.is_finite() {
        f64::from(params.min_view_cos).clamp(1e-3, 1.0)
    } else {
        f64::from(MIN_VIEW_COS)
    };
    if !row.offsets_uv() {
        0.0
    } else if row.marches() {
        reach / guard
    } else {
        reach
    }
}
