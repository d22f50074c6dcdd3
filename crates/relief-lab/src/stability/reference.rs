//! The f64 reference of the stability harness ([`super::harness`]): for one
//! [`HarnessRecord`] and its batch's [`HarnessParams`], what every output of the harness's
//! compute entry point should be.
//!
//! It is written from the formulas of `docs/methods.md` ("The formulas", "Effects", "Loop
//! bounds, mip levels and the grazing guard") and ARCHITECTURE.md ("The surface every method
//! describes": `z = s·h + b` in UV units along the normal, u along T, texture v against B), not
//! from the WGSL: what it takes from the shaders is only their documented conventions and guards
//! (the fallbacks of `safe_normalize` and `finite_or`, the grazing floor and its clamp, the loop
//! bounds, which layer counts as a hit, how steps are counted), so a shader that drifts from its
//! documentation disagrees with this module.
//!
//! Everything is computed in f64 from the f32 inputs, except where the GPU's data is itself
//! quantised: heights are the `R16Float` values as uploaded, cone ratios the `R32Float` ones,
//! normals the `RGBA8` ones, and parameters are read as the uniform block holds them (f32, the
//! method's default bias computed as the harness computes it). GPU rounding is *not* reproduced;
//! instead [`Expected`] says how close each discrete decision came to going the other way, so a
//! caller comparing with tolerances knows where an exact comparison is meaningless:
//!
//! - [`Expected::margin`]: clearances at the march's decisions (see its documentation for what
//!   counts, per method);
//! - [`Expected::layer_margin`]: how close the layer count came to rounding the other way;
//! - [`Expected::texel_margin`]: how close a cone step's UV came to a texel with another cone;
//! - [`Expected::frame_margin`]: how well conditioned Gram–Schmidt was;
//! - [`Expected::shadow_margin`]: how well conditioned the self-shadow ratio was.
//!
//! Harness conventions assumed (the module documentation of [`super::harness`]): the
//! camera at the origin, zero UV derivatives (every fetch reads mip 0 with the linear filter and
//! repeat addressing), white albedo, a white point light with ambient 0.1, Blinn–Phong exponent
//! 32 and strength 0.25, and no displaced geometry (`displaced_z = 0`).

use crate::stability::harness::{HarnessParams, HarnessRecord};
use glam::{DVec2, DVec3};
use relief_material::cone::C_MAX;
use relief_material::{
    HeightField, MaterialTextures, ShadingMethod, TexelFormat, TextureImage, TextureSlot,
};
use relief_render::method::{MainLoop, NormalSource, VertexStage, spec};
use relief_render::uniforms::{
    MAX_CONE_STEPS, MAX_LAYERS, MAX_REFINE_STEPS, MAX_SHADOW_STEPS, MAX_TRACE_STEPS,
};

use super::filter::FilterModel;

/// `finite_or`'s bound: a parameter at or above it (or NaN) is not a number the shader uses.
const FINITE_BOUND: f32 = 3.0e38;
/// The largest |s| and |b| the shaders take (docs/methods.md, "Loop bounds").
const MAX_RELIEF: f64 = 1000.0;
/// `safe_normalize` accepts squared lengths strictly between these.
const MIN_LENGTH_SQUARED: f64 = 1e-20;
const MAX_LENGTH_SQUARED: f64 = 1e30;
/// The grazing guard when the block's own is not a number, and the range it is clamped to.
const DEFAULT_MIN_VIEW_COS: f32 = 0.05;
const MIN_VIEW_COS_RANGE: (f32, f32) = (1e-3, 1.0);
/// Below this, a secant's clearance span (and a cone step's reach) counts as zero.
const SPAN_EPSILON: f64 = 1e-12;
/// The self-shadow march: the light must be this far above the face's plane (l.z), and the
/// distance travelled is never taken shorter than this (UV units).
const LIGHT_Z_GATE: f64 = 1e-4;
const MIN_TRAVEL: f64 = 1e-6;
/// A blocker rising 1/16 of the distance travelled above the shadow ray shadows fully.
const SHADOW_SOFTNESS: f64 = 16.0;
/// The harness's lighting (module documentation of `super::harness`).
const AMBIENT: f64 = 0.1;
const SPECULAR_EXPONENT: f64 = 32.0;
const SPECULAR_STRENGTH: f64 = 0.25;
/// The renderer's neutral normal texture `(128, 128, 255)` decoded as the GPU decodes `RGBA8`
/// (`c / 255 · 2 − 1`): not exactly `(0, 0, 1)`, and the GPU samples exactly this.
const NEUTRAL_NORMAL: [f32; 3] = [1.0 / 255.0, 1.0 / 255.0, 1.0];

/// The textures as the GPU samples them.
#[derive(Clone, Debug, PartialEq)]
pub struct ReferenceMaterial {
    /// Heights in 0..=1 as uploaded (the R16Float level 0 decoded back:
    /// [`TextureImage::height_field`]`(0)` on the material's height image), row-major, top row
    /// first.
    pub heights: HeightField,
    /// Cone ratios (UV units per unit height), row-major, same size as the heights; `None` →
    /// every cone is [`C_MAX`] (the renderer's neutral cone texture). A ratio missing from a
    /// short vector reads as 0 (no cone step), the safe side.
    pub cones: Option<Vec<f32>>,
    /// Tangent-space normals decoded from the normal map's level 0 (RGBA8: `n = rgb/255·2−1`),
    /// row-major, with its width and height; `None` → the renderer's neutral normal texture,
    /// `(128, 128, 255)`, which decodes to `(1/255, 1/255, 1)` rather than exactly `(0, 0, 1)`.
    pub normals: Option<(u32, u32, Vec<[f32; 3]>)>,
    /// How far the adapter's linear filter may move a fetched value ([`super::filter`]
    /// measures it; the default is 8 weight bits rounded to nearest and an exact sum).
    pub filter: FilterModel,
}

impl ReferenceMaterial {
    /// A material of `heights` only: neutral cones and normals.
    pub fn from_heights(heights: HeightField) -> Self {
        Self {
            heights,
            cones: None,
            normals: None,
            filter: FilterModel::default(),
        }
    }

    /// The level-0 data of `textures` as the harness uploads it: its height image (or the
    /// neutral height 0), its cone map (derived from the heights on first use, as the harness
    /// derives it) and its normal map. `None` when an image has an unexpected format or the cone
    /// map's size differs from the heights'.
    pub fn from_textures(textures: &MaterialTextures) -> Option<Self> {
        let heights = match textures.image(TextureSlot::Height) {
            Some(image) => image.height_field(0)?,
            None => TextureImage::neutral(TextureSlot::Height).height_field(0)?,
        };
        let cones = match textures.image(TextureSlot::Cone) {
            Some(image) => {
                if image.format != TexelFormat::R32Float
                    || (image.width, image.height) != (heights.width, heights.height)
                {
                    return None;
                }
                let ratios = image
                    .mips
                    .first()?
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
                    .collect();
                Some(ratios)
            }
            None => None,
        };
        let normals = match textures.image(TextureSlot::Normal) {
            Some(image) => {
                if image.format != TexelFormat::Rgba8Unorm {
                    return None;
                }
                let decode = |c: u8| f32::from(c) / 255.0 * 2.0 - 1.0;
                let texels = image
                    .mips
                    .first()?
                    .chunks_exact(4)
                    .map(|t| [decode(t[0]), decode(t[1]), decode(t[2])])
                    .collect();
                Some((image.width, image.height, texels))
            }
            None => None,
        };
        Some(Self {
            heights,
            cones,
            normals,
            filter: FilterModel::default(),
        })
    }

    fn height(&self, uv: DVec2) -> f64 {
        bilinear(&self.heights, [uv.x, uv.y])
    }

    /// The largest minus the smallest of the four texels a linear filter reads at `uv`.
    fn height_spread(&self, uv: DVec2) -> f64 {
        let field = &self.heights;
        let values = taps(field.width, field.height, [uv.x, uv.y])
            .map(|(index, _)| field.data.get(index).copied().map_or(0.0, f64::from));
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        (max - min).max(0.0)
    }

    /// A bound on the height's change per UV unit near `uv`: the four taps' spread across one
    /// texel of the larger side.
    fn height_gradient(&self, uv: DVec2) -> f64 {
        self.height_spread(uv) * f64::from(self.heights.width.max(self.heights.height))
    }

    /// The cone ratio of the texel under `uv` (nearest texel, repeat addressing, never negative)
    /// and how far, in texels, `uv` is from a texel whose ratio differs.
    fn cone(&self, uv: DVec2) -> (f64, f64) {
        let Some(cones) = &self.cones else {
            return (f64::from(C_MAX), f64::INFINITY);
        };
        let (width, height) = (self.heights.width, self.heights.height);
        if width == 0 || height == 0 {
            return (0.0, f64::INFINITY);
        }
        let ratio = |x: u32, y: u32| {
            let c = cones
                .get(y as usize * width as usize + x as usize)
                .copied()
                .unwrap_or(0.0);
            // The cone texture holds non-finite ratios as 0 and negative ones are read as 0.
            if c.is_finite() { c.max(0.0) } else { 0.0 }
        };
        let axis = |coordinate: f64, size: u32| {
            // Non-finite coordinates read texel 0, as the shader's guard replaces them by 0.
            let coordinate = if coordinate.abs() < f64::from(FINITE_BOUND) {
                coordinate
            } else {
                0.0
            };
            let position = (coordinate - coordinate.floor()) * f64::from(size);
            let texel = (position.floor() as u32).min(size - 1);
            let within = position - f64::from(texel);
            // The nearer edge and the texel across it.
            if within < 0.5 {
                (texel, (texel + size - 1) % size, within)
            } else {
                (texel, (texel + 1) % size, 1.0 - within)
            }
        };
        let (x, next_x, edge_x) = axis(uv.x, width);
        let (y, next_y, edge_y) = axis(uv.y, height);
        let c = ratio(x, y);
        let mut margin = f64::INFINITY;
        if ratio(next_x, y) != c {
            margin = margin.min(edge_x);
        }
        if ratio(x, next_y) != c {
            margin = margin.min(edge_y);
        }
        if ratio(next_x, next_y) != c {
            margin = margin.min(edge_x.max(edge_y));
        }
        (f64::from(c), margin)
    }

    /// The largest distance between two of the four normal texels a linear filter reads at `uv`
    /// (0 for the neutral normal texture).
    fn normal_spread(&self, uv: DVec2) -> f64 {
        let Some((width, height, texels)) = &self.normals else {
            return 0.0;
        };
        let normals = taps(*width, *height, [uv.x, uv.y]).map(|(index, _)| {
            DVec3::from(
                texels
                    .get(index)
                    .copied()
                    .unwrap_or([0.0, 0.0, 1.0])
                    .map(f64::from),
            )
        });
        let mut spread: f64 = 0.0;
        for a in &normals {
            for b in &normals {
                spread = spread.max(a.distance(*b));
            }
        }
        spread
    }

    fn normal(&self, uv: DVec2) -> DVec3 {
        let Some((width, height, texels)) = &self.normals else {
            return DVec3::from(NEUTRAL_NORMAL.map(f64::from));
        };
        let mut sum = DVec3::ZERO;
        for (index, weight) in taps(*width, *height, [uv.x, uv.y]) {
            let n = texels.get(index).copied().unwrap_or([0.0, 0.0, 1.0]);
            sum += weight * DVec3::from(n.map(f64::from));
        }
        sum
    }
}

/// What the harness should output for one record, with how well conditioned each discrete
/// decision on the way was.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Expected {
    /// The re-orthogonalised tangent (unit, perpendicular to the normal).
    pub tangent: [f64; 3],
    /// The bitangent: handedness · cross(normal, tangent), the handedness flipped by `w < 0` and
    /// by a mirrored transform.
    pub bitangent: [f64; 3],
    /// The frame's normal, turned towards the viewer on back faces.
    pub normal: [f64; 3],
    /// The unit view vector in tangent space (x along T, y along B, z along N).
    pub view_ts: [f64; 3],
    /// The method's hit UV (texture space).
    pub uv: [f64; 2],
    /// The method's height of the hit, `z` in UV units.
    pub z: f64,
    /// The method's loop iterations, counted as the shaders count them.
    pub steps: u32,
    /// Light visibility in `[0, 1]` (1 when self-shadowing is off).
    pub light: f64,
    /// Silhouettes: false when the hit UV left the UV bounds (true when the effect is off).
    pub keep: bool,
    /// `safe_normalize(world_position, (0, 0, 1))`.
    pub safe_unit: [f64; 3],
    /// `shade()`: white albedo × (ambient + diffuse · light) + specular, alpha 1.
    pub color: [f64; 4],
    /// The shading normal (vertex normal or normal map at the hit UV, through the frame).
    pub shading_normal: [f64; 3],
    /// How close the march came to a different decision: over every comparison whose outcome
    /// shaped the hit, the smallest |value| minus that value's uncertainty on the GPU (the
    /// filter's [`FilterModel::height_error`] of the taps' spread, plus [`F32_NOISE_ULPS`] ulps of
    /// the operands and of the sample's position times the height's gradient), each in its own
    /// decision's units: UV units for the linear search and `relief`'s halvings, height units
    /// (`s` = 1) for cone steps and `cone_relief`'s halvings, and for the secants of `occlusion`
    /// and `cone` the distance of their clearance span from the 1e-12 below which it counts as
    /// zero. The slab's bottom layer, a hit by definition, decides nothing. Positive: every
    /// decision lies outside its noise. `+∞` when the method makes no such decision (flat,
    /// normal mapping, offset limiting, the reference, cone methods with `s ≤ 0`).
    pub margin: f64,
    /// [`margin`](Self::margin) over the decisions that choose the bracket (a layer or a cone
    /// step, and the secant's span), without the binary-search halvings: what the harness gates
    /// on. A halving within its noise is covered by [`refine_slack`](Self::refine_slack)
    /// instead.
    pub bracket_margin: f64,
    /// Where a binary-search halving was within its noise, the UV width of the interval it
    /// halved (the widest such): a flipped halving keeps the other half, and every later halving
    /// stays inside the interval, so the GPU's hit may lie that far from [`Expected::uv`] and no
    /// further. 0 when every halving was well conditioned.
    pub refine_slack: f64,
    /// Whether a bracket decision's value was exactly 0 in f64: the surface passes exactly
    /// through a sample of the march (a constant map at the slab's top or bottom, a layer at
    /// height 0.5 on the 1×1 map or at a checkerboard's texel edge), so which way the GPU goes
    /// is decided by the last bit of its arithmetic: ill-conditioned by construction.
    pub exact_tie: bool,
    /// How close the layer count `mix(max, min, v.z)` came to rounding to another count: its
    /// distance from the nearest half-integer, in layers (`+∞` for methods without layers, or
    /// when both counts are equal).
    pub layer_margin: f64,
    /// Whether the exact tracer's intersection lies further along the ray than its loop bound
    /// may reach (about `MAX_TRACE_STEPS / 2` cells less the pyramid's climbs): the GPU shades
    /// where its traversal stopped, which nothing here predicts.
    pub beyond_bound: bool,
    /// Cone methods: the smallest distance, in texels, from the UV of a cone step that moved the
    /// ray to a texel edge (or corner) beyond which the cone ratio differs; `+∞` otherwise.
    pub texel_margin: f64,
    /// How far the GPU's hit may lie from [`Expected::uv`] because its filtered heights are
    /// quantised (UV units): offset limiting's shift moves with the height's [`FilterModel::height_error`],
    /// and the secants of `occlusion` and `cone` move with their two clearances' errors. On a
    /// smooth map it is a small fraction of a texel, except where the ray meets the surface at a
    /// grazing angle (the clearances nearly equal), where the secant amplifies it. 0 for methods
    /// whose hit is a bracket's midpoint or the face itself.
    pub hit_error: f64,
    /// The sine of the angle between the record's tangent and the frame's normal: near 0,
    /// Gram–Schmidt divides rounding error by it (in f32 the projection of a tangent along a
    /// normal that is not an axis leaves a residue of about 1e-8, above `safe_normalize`'s
    /// threshold, so the GPU's tangent is that residue's direction, not the fallback). `+∞` for a
    /// zero or non-finite tangent, whose fallback is certain.
    pub frame_margin: f64,
    /// Self-shadowing: the smaller of |l.z − 1e-4| (the gate below which the face blocks the
    /// light) and the shortest distance travelled along the shadow ray at a sample (UV units),
    /// which divides the error of a clearance (visibility's error ≈ 16 · clearance error / it).
    /// `+∞` when the effect is off.
    pub shadow_margin: f64,
    /// Self-shadowing: how far the GPU's light visibility may lie from [`Expected::light`]
    /// because its filtered heights are quantised ([`FilterModel::height_error`] of the spread of each
    /// sample's four texels, at the samples and at the hit), divided by the distance travelled
    /// as visibility divides it. On a smooth map it is tiny; next to a step of a discontinuous
    /// map (a checkerboard) with a short first sample it exceeds the light tolerance, and the
    /// light and colour are not compared there. 0 when the effect is off.
    pub light_error: f64,
    /// How far the GPU's colour may lie from [`Expected::color`] because its filtered normal is
    /// quantised ([`FilterModel::height_error`] of the spread of its four texels), divided by the filtered
    /// normal's length where it is normalised; Blinn–Phong passes a normal's
    /// error on times `1 + 0.25 · 32 · (n·h)³¹`, and the light visibility scales both. 0 where the
    /// shading normal is the vertex normal.
    pub color_error: f64,
}

/// Bilinear sample at texture-space `uv` with repeat addressing, texel centres at
/// `(i + 0.5) / W`, as a GPU's linear filter on mip 0 (f64). A non-finite `uv` reads as 0 (a GPU
/// is free to return anything there; nothing should be compared at such a UV), and an empty
/// field reads 0.
pub fn bilinear(field: &HeightField, uv: [f64; 2]) -> f64 {
    taps(field.width, field.height, uv)
        .into_iter()
        .map(|(index, weight)| weight * field.data.get(index).copied().map_or(0.0, f64::from))
        .sum()
}

/// The four texels a linear filter reads at `uv` and their weights (row-major indices).
fn taps(width: u32, height: u32, uv: [f64; 2]) -> [(usize, f64); 4] {
    if width == 0 || height == 0 {
        return [(0, 0.0); 4];
    }
    let axis = |coordinate: f64, size: u32| {
        let coordinate = if coordinate.is_finite() {
            coordinate
        } else {
            0.0
        };
        let size = f64::from(size);
        let position = coordinate * size - 0.5;
        let lower = position.floor();
        let weight = position - lower;
        // Repeat addressing, in f64 so that huge UVs (a far-away tiled floor) cannot overflow.
        let first = lower.rem_euclid(size) as usize;
        let second = (lower + 1.0).rem_euclid(size) as usize;
        (first, second, weight)
    };
    let (x0, x1, fx) = axis(uv[0], width);
    let (y0, y1, fy) = axis(uv[1], height);
    let row = width as usize;
    [
        (y0 * row + x0, (1.0 - fx) * (1.0 - fy)),
        (y0 * row + x1, fx * (1.0 - fy)),
        (y1 * row + x0, (1.0 - fx) * fy),
        (y1 * row + x1, fx * fy),
    ]
}

/// `value` when it is a number the shaders use (finite and below `finite_or`'s bound).
fn finite_or(value: f32, fallback: f32) -> f32 {
    if value.abs() < FINITE_BOUND {
        value
    } else {
        fallback
    }
}

/// A unit vector, or `fallback` when `v` is zero, tiny, huge or not a number.
fn safe_normalize(v: DVec3, fallback: DVec3) -> DVec3 {
    let length_squared = v.dot(v);
    if length_squared > MIN_LENGTH_SQUARED && length_squared < MAX_LENGTH_SQUARED {
        v / length_squared.sqrt()
    } else {
        fallback
    }
}

fn xyz(v: [f32; 4]) -> DVec3 {
    DVec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
}

struct Frame {
    tangent: DVec3,
    bitangent: DVec3,
    normal: DVec3,
}

impl Frame {
    fn to_tangent_space(&self, v: DVec3) -> DVec3 {
        DVec3::new(
            v.dot(self.tangent),
            v.dot(self.bitangent),
            v.dot(self.normal),
        )
    }
}

/// The re-orthogonalised frame (ARCHITECTURE.md: MikkTSpace's, bitangent = w · cross(N, T)) and
/// its conditioning.
fn tangent_frame(record: &HarnessRecord, mirrored: bool) -> (Frame, f64) {
    let front_facing = record.flags[0] != 0;
    let interpolated = safe_normalize(xyz(record.normal), DVec3::Z);
    // Faces are two-sided: a back face shades with its normal turned to the viewer. A mirror
    // flips every triangle's winding, so the rasteriser's front-facing flag means the opposite.
    let normal = if front_facing != mirrored {
        interpolated
    } else {
        -interpolated
    };
    let tangent_in = xyz(record.tangent);
    let projected = tangent_in - normal * normal.dot(tangent_in);
    // Any unit vector perpendicular to the normal will do; pick an axis far from it.
    let helper = if normal.x.abs() > 0.9 {
        DVec3::Y
    } else {
        DVec3::X
    };
    let fallback = helper.cross(normal).normalize();
    // docs/methods.md: a tangent within 1e-4 (relative) of the normal's direction is no
    // direction; the fallback is taken.
    let usable = projected.length_squared() > 1e-8 * tangent_in.length_squared();
    let tangent = if usable {
        safe_normalize(projected, fallback)
    } else {
        fallback
    };
    let handedness = if record.tangent[3] < 0.0 { -1.0 } else { 1.0 };
    let orientation = if mirrored { -1.0 } else { 1.0 };
    let bitangent = handedness * orientation * normal.cross(tangent);
    let length = tangent_in.length();
    let margin = if tangent_in.is_finite() && length > 0.0 {
        projected.length() / length
    } else {
        f64::INFINITY
    };
    (
        Frame {
            tangent,
            bitangent,
            normal,
        },
        margin,
    )
}

/// The method's uniform block as the shader reads it, its guards applied.
struct Block {
    scale: f64,
    bias: f64,
    floor_cos: f64,
    min_layers: u32,
    max_layers: u32,
    refine_steps: u32,
    cone_steps: u32,
    shadow_steps: u32,
}

impl Block {
    fn new(params: &HarnessParams) -> Self {
        let p = &params.params;
        // The block holds the bias the harness writes: the material's, or the method's default
        // computed in f32 from the unsanitised scale.
        let bias = spec(params.method).bias(p);
        let floor_cos = finite_or(params.min_view_cos, DEFAULT_MIN_VIEW_COS)
            .clamp(MIN_VIEW_COS_RANGE.0, MIN_VIEW_COS_RANGE.1);
        Self {
            // docs/methods.md: |s|, |b| ≤ MAX_RELIEF = 1000 UV units.
            scale: f64::from(finite_or(p.scale, 0.0)).clamp(-MAX_RELIEF, MAX_RELIEF),
            bias: f64::from(finite_or(bias, 0.0)).clamp(-MAX_RELIEF, MAX_RELIEF),
            floor_cos: f64::from(floor_cos),
            min_layers: p.min_layers.clamp(1, MAX_LAYERS),
            max_layers: p.max_layers.clamp(1, MAX_LAYERS),
            refine_steps: p.refine_steps.min(MAX_REFINE_STEPS),
            cone_steps: p.cone_steps.clamp(1, MAX_CONE_STEPS),
            shadow_steps: p.shadow_steps.clamp(1, MAX_SHADOW_STEPS),
        }
    }

    fn surface_z(&self, h: f64) -> f64 {
        self.scale * h + self.bias
    }

    /// How far the GPU's `surface_z` at `uv` may lie from the exact one: the quantised filter's
    /// [`FilterModel::height_error`] of the four texels' spread, scaled as `z` scales `h`.
    fn z_error(&self, material: &ReferenceMaterial, uv: DVec2) -> f64 {
        self.scale.abs() * material.filter.height_error(material.height_spread(uv))
    }

    /// How far f32 arithmetic may move the GPU's clearance `z − surface_z` of a sample at `uv`
    /// taken at height `z` (UV units): [`f32_noise`] of the values it combines, and the height's
    /// change over the f32 noise of the sample's position.
    fn z_noise(&self, material: &ReferenceMaterial, uv: DVec2, z: f64) -> f64 {
        f32_noise(z.abs() + self.scale.abs() + self.bias.abs())
            + self.scale.abs() * material.height_gradient(uv) * position_noise(uv)
    }

    /// The relief slab's top and bottom.
    fn z_top(&self) -> f64 {
        self.bias.max(self.scale + self.bias)
    }

    fn z_bottom(&self) -> f64 {
        self.bias.min(self.scale + self.bias)
    }

    /// `n = round(mix(max_layers, min_layers, v.z))` with the grazing count never below the
    /// frontal one (WGSL's `round` breaks ties to even), and how far `mix` was from a tie.
    fn layer_count(&self, view_cos: f64) -> (u32, f64) {
        let frontal = f64::from(self.min_layers);
        let grazing = f64::from(self.max_layers).max(frontal);
        let c = view_cos.clamp(0.0, 1.0);
        let layers = grazing * (1.0 - c) + frontal * c;
        let n = (layers.round_ties_even() as u32).clamp(1, MAX_LAYERS);
        let margin = if grazing == frontal {
            f64::INFINITY
        } else {
            (layers - layers.floor() - 0.5).abs()
        };
        (n, margin)
    }
}

/// The view ray through the slab: at height `z` it lies at `uv0 + z·d`, `d = (v.x, −v.y)/v.z`
/// with `v.z` floored by the grazing guard.
struct Ray {
    uv0: DVec2,
    d: DVec2,
    z_top: f64,
    z_bottom: f64,
    view_cos: f64,
}

impl Ray {
    fn new(uv0: DVec2, view_ts: DVec3, block: &Block) -> Self {
        // Smaller, negative and NaN cosines all march as the most grazing view allowed.
        let view_cos = if view_ts.z > block.floor_cos {
            view_ts.z.min(1.0)
        } else {
            block.floor_cos
        };
        Self {
            uv0,
            d: DVec2::new(view_ts.x, -view_ts.y) / view_cos,
            z_top: block.z_top(),
            z_bottom: block.z_bottom(),
            view_cos,
        }
    }

    /// The height at parameter `t` (0 = the slab's top, 1 = its bottom).
    fn z(&self, t: f64) -> f64 {
        self.z_top * (1.0 - t) + self.z_bottom * t
    }

    fn uv(&self, t: f64) -> DVec2 {
        self.uv0 + self.z(t) * self.d
    }

    fn hit(&self, t: f64, steps: u32) -> Hit {
        Hit {
            uv: self.uv(t),
            z: self.z(t),
            steps,
        }
    }
}

struct Hit {
    uv: DVec2,
    z: f64,
    steps: u32,
}

/// How many f32 ulps of its largest operand a decision's value may be off on the GPU: a
/// clearance is about eight roundings away from the inputs (the layer's `t`, `mix` to `z`, the
/// sample's `uv₀ + z·d`, the filter's texel coordinate, `s·h + b`, the difference), each within
/// one ulp of the largest magnitude it combines; twice that.
pub const F32_NOISE_ULPS: f64 = 16.0;

/// [`F32_NOISE_ULPS`] ulps of `magnitude`.
fn f32_noise(magnitude: f64) -> f64 {
    F32_NOISE_ULPS * f64::from(f32::EPSILON) * magnitude.abs()
}

/// [`F32_NOISE_ULPS`] ulps of a sample's UV (at least of 1: the sum `uv₀ + z·d` that makes it
/// may hold larger terms than the result).
fn position_noise(uv: DVec2) -> f64 {
    f32_noise(uv.abs().max_element().max(1.0))
}

/// The conditioning of the march's decisions (see [`Expected`]).
struct Margins {
    clearance: f64,
    bracket: f64,
    layers: f64,
    texels: f64,
    /// How far the GPU's quantised filter may move the hit (UV units).
    hit_error: f64,
    /// Where a halving was within its noise: the UV width of the interval it halved.
    refine_slack: f64,
    /// Whether a bracket decision's value was exactly 0.
    exact_tie: bool,
    /// Whether the exact tracer's answer lies beyond its loop bound.
    beyond_bound: bool,
}

impl Margins {
    /// A decision of the linear search or of a cone step: it can change the bracket.
    fn clearance(&mut self, value: f64) {
        self.clearance_within(value, 0.0);
    }

    /// [`clearance`](Self::clearance) of a value the GPU knows only to within `uncertainty` (a
    /// filtered height's [`FilterModel::height_error`]): its distance from the decision's edge counts from
    /// that band, so a decision inside it is ill-conditioned whatever its own size.
    fn clearance_within(&mut self, value: f64, uncertainty: f64) {
        let margin = value.abs() - uncertainty;
        self.clearance = self.clearance.min(margin);
        self.bracket = self.bracket.min(margin);
        self.exact_tie |= value == 0.0;
    }

    /// A binary-search decision of `value`, known to within `uncertainty`, halving an interval
    /// `width` UV units wide. A flipped halving keeps the other half, so both answers stay in
    /// the interval it halved: where the decision is within its noise, the hit may move by that
    /// width (and no more: every later halving stays inside it).
    fn refinement(&mut self, value: f64, uncertainty: f64, width: f64) {
        let margin = value.abs() - uncertainty;
        self.clearance = self.clearance.min(margin);
        if margin <= 0.0 {
            self.refine_slack = self.refine_slack.max(width);
        }
    }
}

/// The linear search's bracket: the last layer above the surface and the first at or below it.
struct Bracket {
    t_above: f64,
    clearance_above: f64,
    t_below: f64,
    clearance_below: f64,
    steps: u32,
}

/// Steep parallax's march: layers `t_i = i/n`, the first with `z_i ≤ s·h(uv_i) + b` wins; the
/// bottom layer lies below every surface point, so it is a hit whatever rounding says.
fn linear_search(
    ray: &Ray,
    block: &Block,
    material: &ReferenceMaterial,
    m: &mut Margins,
) -> Bracket {
    let (n, layer_margin) = block.layer_count(ray.view_cos);
    m.layers = m.layers.min(layer_margin);
    let mut t_above = 0.0;
    let mut clearance_above = 0.0;
    let mut k = 0;
    loop {
        let t = f64::from(k) / f64::from(n);
        let z = ray.z(t);
        let sample = ray.uv0 + z * ray.d;
        let clearance = z - block.surface_z(material.height(sample));
        if k == n {
            // A hit by definition: its clearance decides nothing.
            return Bracket {
                t_above,
                clearance_above,
                t_below: t,
                clearance_below: clearance,
                steps: k + 1,
            };
        }
        let uncertainty = block.z_error(material, sample) + block.z_noise(material, sample, z);
        if clearance.abs() <= uncertainty && next_layer_is_below(ray, block, material, k + 1, n) {
            // Within its noise, but the next layer is clearly below the surface: stopping here
            // or there, the bracket lies in [t_{k−1}, t_{k+1}] and the hit with it.
            let from = f64::from(k.saturating_sub(1)) / f64::from(n);
            let to = f64::from(k + 1) / f64::from(n);
            let uv_per_t = (ray.z(1.0) - ray.z(0.0)).abs() * ray.d.length();
            m.refinement(clearance, uncertainty, (to - from) * uv_per_t);
        } else {
            m.clearance_within(clearance, uncertainty);
        }
        if clearance <= 0.0 {
            if k == 0 {
                // The ray meets the surface at the slab's top: the bracket is that one point.
                t_above = t;
                clearance_above = clearance;
            }
            return Bracket {
                t_above,
                clearance_above,
                t_below: t,
                clearance_below: clearance,
                steps: k + 1,
            };
        }
        t_above = t;
        clearance_above = clearance;
        k += 1;
    }
}

/// Whether layer `k` of `n` lies below the surface by more than its noise (the bottom layer is
/// a hit by definition).
fn next_layer_is_below(
    ray: &Ray,
    block: &Block,
    material: &ReferenceMaterial,
    k: u32,
    n: u32,
) -> bool {
    if k >= n {
        return true;
    }
    let z = ray.z(f64::from(k) / f64::from(n));
    let sample = ray.uv0 + z * ray.d;
    let clearance = z - block.surface_z(material.height(sample));
    clearance < -(block.z_error(material, sample) + block.z_noise(material, sample, z))
}

/// The secant between a point above the surface and one at or below it: where the straight line
/// through their clearances crosses zero, as a weight from `above` (0) to `below` (1). A span
/// that is (nearly) zero gives 0.
fn secant_weight(clearance_above: f64, clearance_below: f64, m: &mut Margins) -> f64 {
    let span = clearance_above - clearance_below;
    m.clearance(span - SPAN_EPSILON);
    if span > SPAN_EPSILON {
        (clearance_above / span).clamp(0.0, 1.0)
    } else {
        0.0
    }
}

/// The secant's crossing between `t.0` (above the surface, clearance `clearance.0`) and `t.1`
/// (at or below it), recording its margin and how far the clearances' `error`s move the hit
/// ([`secant_error`], times `uv_per_t`, the UV the ray moves per unit of `t`).
fn secant(
    t: (f64, f64),
    clearance: (f64, f64),
    error: (f64, f64),
    uv_per_t: f64,
    m: &mut Margins,
) -> f64 {
    let w = secant_weight(clearance.0, clearance.1, m);
    m.hit_error = m
        .hit_error
        .max(secant_error(t, clearance, error) * uv_per_t);
    t.0 + (t.1 - t.0) * w
}

/// How far a secant's crossing `t` may move when each clearance is off by up to its error:
/// `t = t_a + (t_b − t_a) · c_a / (c_a − c_b)`, so `|Δt| ≤ (t_b − t_a) · (|c_b| δ_a + |c_a| δ_b) /
/// (c_a − c_b)²`. Zero for a (nearly) empty span, which the secant does not divide by.
fn secant_error(t: (f64, f64), clearance: (f64, f64), error: (f64, f64)) -> f64 {
    let span = clearance.0 - clearance.1;
    if span <= SPAN_EPSILON {
        return 0.0;
    }
    (t.1 - t.0).abs() * (clearance.1.abs() * error.0 + clearance.0.abs() * error.1) / (span * span)
}

/// `refine_steps` halvings of `[above, below]`, keeping the half whose ends straddle the surface;
/// `clearance(t)` is the ray's clearance at `t` and its uncertainty, `uv_per_t` the UV the ray
/// moves per unit of `t`. Returns the final midpoint.
fn bisect(
    mut above: f64,
    mut below: f64,
    steps: u32,
    uv_per_t: f64,
    m: &mut Margins,
    mut clearance: impl FnMut(f64) -> (f64, f64),
) -> f64 {
    for _ in 0..steps {
        let mid = 0.5 * (above + below);
        let (c, uncertainty) = clearance(mid);
        m.refinement(c, uncertainty, (below - above).abs() * uv_per_t);
        if c <= 0.0 {
            below = mid;
        } else {
            above = mid;
        }
    }
    0.5 * (above + below)
}

/// Relaxed cone stepping in height units: `t` from the slab's top, the ray at height `1 − t`.
struct ConeMarch {
    t_above: f64,
    clearance_above: f64,
    t_below: f64,
    clearance_below: f64,
    /// Where the march ended: the first point at or below the surface, or the last point reached.
    t_end: f64,
    found: bool,
    steps: u32,
    /// How far (in t) the GPU's points may have drifted from these: each cone step's length is
    /// `c·clearance/(w + c)`, so a clearance known to within its uncertainty moves every later
    /// point by up to `c/(w + c)` times it (to first order, summed over the steps).
    drift: f64,
}

fn cone_march(
    ray: &Ray,
    block: &Block,
    material: &ReferenceMaterial,
    m: &mut Margins,
) -> ConeMarch {
    let (layers, layer_margin) = block.layer_count(ray.view_cos);
    m.layers = m.layers.min(layer_margin);
    // UV moved per unit of t.
    let w = ray.d.length() * block.scale.max(0.0);
    // No step shorter than one layer of the linear search at this view.
    let min_dt = 1.0 / f64::from(layers);
    let mut march = ConeMarch {
        // Before any step there is no point above: a hit at t = 0 gives t = 0 whatever these are.
        t_above: 0.0,
        clearance_above: 1.0,
        t_below: 1.0,
        clearance_below: 0.0,
        t_end: 0.0,
        found: false,
        steps: 0,
        drift: 0.0,
    };
    let texels = material.heights.width.max(material.heights.height);
    let mut t: f64 = 0.0;
    for i in 0..block.cone_steps {
        let uv = ray.uv0 + (ray.z_top - t * block.scale) * ray.d;
        let h = material.height(uv);
        let clearance = (1.0 - t) - h;
        march.steps = i + 1;
        let uncertainty = cone_uncertainty(material, uv);
        // Within its noise, a found or missed surface here moves the march by at most the floor
        // step (the cone step from a clearance within noise is shorter than it): where the point
        // a floor step on lies clearly below the surface, or is the slab's bottom (where a missed
        // surface ends the march at the same point), both brackets lie in [t_above, that point].
        let next = (t + min_dt).min(1.0);
        let next_below = t >= 1.0 || next >= 1.0 || {
            let uv = ray.uv0 + (ray.z_top - next * block.scale) * ray.d;
            (1.0 - next) - material.height(uv) < -cone_uncertainty(material, uv)
        };
        if clearance.abs() <= uncertainty && next_below {
            m.refinement(clearance, uncertainty, (next - march.t_above) * w);
        } else {
            m.clearance_within(clearance, uncertainty);
        }
        if clearance <= 0.0 {
            march.found = true;
            march.t_below = t;
            march.clearance_below = clearance;
            break;
        }
        march.t_above = t;
        march.clearance_above = clearance;
        let (c, texel_margin) = material.cone(uv);
        // The GPU's sample lies up to the drift from this one: an edge closer than that may be
        // on either side of it.
        m.texels = m
            .texels
            .min(texel_margin - march.drift * w * f64::from(texels));
        // The step to the cone's side: w·dt = c·(clearance − dt).
        let reach = w + c;
        m.clearance(reach - SPAN_EPSILON);
        let (dt, per_clearance) = if reach > SPAN_EPSILON {
            (c * clearance / reach, c / reach)
        } else {
            (clearance, 1.0)
        };
        if dt > min_dt {
            // The step's length moves with the clearance's error (a floor step does not).
            march.drift += per_clearance * uncertainty;
        }
        t = (t + dt.max(min_dt)).min(1.0);
    }
    march.t_end = if march.found { march.t_below } else { t };
    march
}

/// How far the GPU's clearance `(1 − t) − h` of a cone step at `uv` may lie from the exact one
/// (height units): the filter's error, the f32 noise of the subtraction and of the sample's
/// position times the height's gradient.
fn cone_uncertainty(material: &ReferenceMaterial, uv: DVec2) -> f64 {
    material.filter.height_error(material.height_spread(uv))
        + f32_noise(2.0)
        + material.height_gradient(uv) * position_noise(uv)
}

/// The hit of every method, by an exhaustive match: a new method does not compile until its
/// reference is written here.
fn method_hit(
    method: ShadingMethod,
    uv0: DVec2,
    view_ts: DVec3,
    block: &Block,
    material: &ReferenceMaterial,
    m: &mut Margins,
) -> Hit {
    let flat = Hit {
        uv: uv0,
        z: 0.0,
        steps: 0,
    };
    match method {
        ShadingMethod::Flat | ShadingMethod::NormalMapped => flat,
        ShadingMethod::ParallaxOffset => {
            // One fetch, the shift not divided by v.z: bounded by |s·h + b| at any angle.
            let z = block.surface_z(material.height(uv0));
            // The shift is z times v.xy: the filtered height's error moves it that much.
            m.hit_error = m
                .hit_error
                .max(block.z_error(material, uv0) * view_ts.truncate().length());
            Hit {
                uv: uv0 + z * DVec2::new(view_ts.x, -view_ts.y),
                z,
                steps: 1,
            }
        }
        ShadingMethod::Steep => {
            let ray = Ray::new(uv0, view_ts, block);
            let b = linear_search(&ray, block, material, m);
            ray.hit(b.t_below, b.steps)
        }
        ShadingMethod::Occlusion => {
            let ray = Ray::new(uv0, view_ts, block);
            let b = linear_search(&ray, block, material, m);
            let t = if b.steps > 1 {
                let error = |t: f64| block.z_error(material, ray.uv(t));
                secant(
                    (b.t_above, b.t_below),
                    (b.clearance_above, b.clearance_below),
                    (error(b.t_above), error(b.t_below)),
                    (ray.z(1.0) - ray.z(0.0)).abs() * ray.d.length(),
                    m,
                )
            } else {
                b.t_below
            };
            ray.hit(t, b.steps)
        }
        ShadingMethod::Relief => {
            let ray = Ray::new(uv0, view_ts, block);
            let b = linear_search(&ray, block, material, m);
            let uv_per_t = (ray.z(1.0) - ray.z(0.0)).abs() * ray.d.length();
            let t = bisect(b.t_above, b.t_below, block.refine_steps, uv_per_t, m, |t| {
                let z = ray.z(t);
                let sample = ray.uv0 + z * ray.d;
                (
                    z - block.surface_z(material.height(sample)),
                    block.z_error(material, sample) + block.z_noise(material, sample, z),
                )
            });
            ray.hit(t, b.steps + block.refine_steps)
        }
        ShadingMethod::Cone | ShadingMethod::ConeRelief => {
            let ray = Ray::new(uv0, view_ts, block);
            if block.scale <= 0.0 {
                // An upside-down (or flat) relief is not what the cone map describes: the plane
                // at the slab's top.
                return ray.hit(0.0, 0);
            }
            let march = cone_march(&ray, block, material, m);
            if !march.found {
                // Short of the surface after every step: the point reached.
                return ray.hit(march.t_end, march.steps);
            }
            let uv_per_t = block.scale * ray.d.length();
            if method == ShadingMethod::Cone {
                let t = if march.steps > 1 {
                    let uv = |t: f64| ray.uv0 + (ray.z_top - t * block.scale) * ray.d;
                    let error =
                        |t: f64| material.filter.height_error(material.height_spread(uv(t)));
                    secant(
                        (march.t_above, march.t_below),
                        (march.clearance_above, march.clearance_below),
                        (error(march.t_above), error(march.t_below)),
                        block.scale * ray.d.length(),
                        m,
                    )
                } else {
                    march.t_below
                };
                // The bracket's ends may lie the march's drift from these on the GPU.
                m.hit_error += march.drift * uv_per_t;
                ray.hit(t, march.steps)
            } else {
                // The GPU halves a bracket shifted by that drift: both final intervals hold the
                // crossing, so the answers lie within one final interval of each other.
                m.hit_error += march.drift * uv_per_t
                    + (march.t_below - march.t_above).abs() * uv_per_t
                        / 2f64.powi(block.refine_steps as i32);
                let t = bisect(
                    march.t_above,
                    march.t_below,
                    block.refine_steps,
                    uv_per_t,
                    m,
                    |t| {
                        let uv = ray.uv0 + (ray.z_top - t * block.scale) * ray.d;
                        (
                            (1.0 - t) - material.height(uv),
                            cone_uncertainty(material, uv),
                        )
                    },
                );
                ray.hit(t, march.steps + block.refine_steps)
            }
        }
        ShadingMethod::Exact => exact_hit(uv0, view_ts, block, material, m),
        // In the harness the reference's geometry is not displaced (displaced_z = 0): the
        // rasterised point is the hit.
        ShadingMethod::Reference => flat,
    }
}

/// The exact tracer's hit: the f64 grid walk of [`super::exact`], with the GPU's noise on each
/// patch's clearance (f32 arithmetic on heights and on cell-space positions as large as the
/// ray's reach) gating its decisions, and moving its crossing by that noise over the crossing's
/// slope. No filter enters: the shader reads the four texels with `textureGather`.
fn exact_hit(
    uv0: DVec2,
    view_ts: DVec3,
    block: &Block,
    material: &ReferenceMaterial,
    m: &mut Margins,
) -> Hit {
    let ray = Ray::new(uv0, view_ts, block);
    let field = &material.heights;
    if block.scale == 0.0 || field.width == 0 || field.height == 0 {
        return ray.hit(0.0, 0);
    }
    let size = DVec2::new(f64::from(field.width), f64::from(field.height));
    let q0 = ray.uv(0.0) * size - 0.5;
    let dq = -block.scale.abs() * ray.d * size;
    let levels = relief_material::texture::mip_count(field.width, field.height) + 1;
    let cells = u64::from(MAX_TRACE_STEPS / 2 - 2 * levels);
    let Some(answer) = super::exact::trace(field, q0, dq, block.scale < 0.0, cells) else {
        m.beyond_bound = true;
        return ray.hit(1.0, 0);
    };
    let noise = cell_noise(q0, dq, size);
    m.clearance_within(answer.near_miss, noise);
    if answer.slope.is_finite() {
        // The crossing is a decision too: over one cell's length of t the ray must enter the
        // surface by more than the noise.
        let cell_t = 1.0 / dq.abs().max_element().max(1.0);
        m.clearance_within(answer.slope * cell_t, noise);
        let uv_per_t = block.scale.abs() * ray.d.length();
        m.hit_error += noise / answer.slope.max(f64::MIN_POSITIVE) * uv_per_t;
    }
    ray.hit(answer.t, answer.cells as u32)
}

/// How far f32 arithmetic may move the exact walk's clearance of a patch (height units):
/// positions in cell space are as large as the ray's origin, its reach and the map; heights are
/// O(1).
fn cell_noise(q0: DVec2, dq: DVec2, size: DVec2) -> f64 {
    let reach = q0.abs().max_element() + dq.abs().max_element() + size.max_element();
    f32_noise(4.0) + f32_noise(reach)
}

/// The light's tangent-space direction and how far `l.z` is from the gate below which the face
/// itself blocks it; `Err` with that distance where it does (a light at or below the plane).
fn light_above_face(
    frame: &Frame,
    position: DVec3,
    light_position: DVec3,
) -> Result<(DVec3, f64), f64> {
    let l = frame.to_tangent_space(safe_normalize(light_position - position, frame.normal));
    let gate_margin = (l.z - LIGHT_Z_GATE).abs();
    if l.z.is_nan() || l.z <= LIGHT_Z_GATE {
        Err(gate_margin)
    } else {
        Ok((l, gate_margin))
    }
}

/// The exact tracer's self-shadow (`exact_shadow` in `shaders/exact.wgsl`): the soft shadow's
/// penumbra with its largest rise over the continuous ray from the first sample's height on,
/// by the f64 grid walk of [`super::exact::largest_rise`]. No filter enters; its error is the
/// f32 noise of the patches' clearances over the shortest distance it divides by.
fn exact_shadow(
    frame: &Frame,
    (position, light_position): (DVec3, DVec3),
    hit: &Hit,
    block: &Block,
    material: &ReferenceMaterial,
) -> (f64, f64, f64) {
    let (l, gate_margin) = match light_above_face(frame, position, light_position) {
        Ok(light) => light,
        Err(gate_margin) => return (0.0, gate_margin, 0.0),
    };
    let field = &material.heights;
    if block.scale == 0.0 || field.width == 0 || field.height == 0 {
        return (1.0, gate_margin, 0.0);
    }
    let light_cos = l.z.max(block.floor_cos);
    // From the surface at the hit, as the shader starts (the patch there, not z − b).
    let h = material.height(hit.uv);
    let h0 = if block.scale < 0.0 { 1.0 - h } else { h }.clamp(0.0, 1.0);
    let end = 1.0 - h0;
    if end <= 0.0 {
        return (1.0, gate_margin, 0.0);
    }
    let start = end / f64::from(block.shadow_steps);
    let size = DVec2::new(f64::from(field.width), f64::from(field.height));
    let q0 = hit.uv * size - 0.5;
    let dq = DVec2::new(l.x, -l.y) / light_cos * block.scale.abs() * size;
    let rise = super::exact::largest_rise(field, (q0, dq), block.scale < 0.0, h0, (start, end));
    let blocked = rise.max(0.0) * light_cos;
    let light_error = SHADOW_SOFTNESS * cell_noise(q0, dq, size) * light_cos / start;
    let visibility = 1.0 - (blocked * SHADOW_SOFTNESS).clamp(0.0, 1.0);
    (visibility, gate_margin, light_error)
}

/// Soft self-shadowing through the height field (docs/methods.md, "Effects"), and its
/// conditioning.
fn soft_shadow(
    frame: &Frame,
    position: DVec3,
    light_position: DVec3,
    hit_uv: DVec2,
    block: &Block,
    material: &ReferenceMaterial,
) -> (f64, f64, f64) {
    let (l, gate_margin) = match light_above_face(frame, position, light_position) {
        Ok(light) => light,
        Err(gate_margin) => return (0.0, gate_margin, 0.0),
    };
    let z_top = block.z_top();
    // From the surface at the hit's UV: a steep layer below the surface must not shadow itself.
    let z0 = block.surface_z(material.height(hit_uv)).min(z_top);
    // A filtered height's error on the GPU, in z: the filter's weight step times its taps' spread.
    let z_error =
        |uv: DVec2| block.scale.abs() * material.filter.height_error(material.height_spread(uv));
    let z0_error = z_error(hit_uv);
    let mut light_error: f64 = 0.0;
    // The grazing guard applies to the light's direction as to the view's.
    let light_cos = l.z.max(block.floor_cos);
    let uv_per_z = DVec2::new(l.x, -l.y) / light_cos;
    let n = block.shadow_steps;
    let dz = (z_top - z0) / f64::from(n);
    let mut blocked: f64 = 0.0;
    let mut shortest = f64::INFINITY;
    for i in 1..=n {
        let rise = dz * f64::from(i);
        let sample = hit_uv + rise * uv_per_z;
        let above = block.surface_z(material.height(sample)) - (z0 + rise);
        let travelled = (rise / light_cos).max(MIN_TRAVEL);
        shortest = shortest.min(travelled);
        blocked = blocked.max(above / travelled);
        light_error = light_error.max(SHADOW_SOFTNESS * (z_error(sample) + z0_error) / travelled);
    }
    let visibility = 1.0 - (blocked * SHADOW_SOFTNESS).clamp(0.0, 1.0);
    (visibility, gate_margin.min(shortest), light_error)
}

/// The normal map's normal at `uv` through the frame (the frame's normal when it degenerates).
fn mapped_normal(frame: &Frame, material: &ReferenceMaterial, uv: DVec2) -> DVec3 {
    let n = material.normal(uv);
    safe_normalize(
        frame.tangent * n.x + frame.bitangent * n.y + frame.normal * n.z,
        frame.normal,
    )
}

/// Blinn–Phong with the harness's white point light, white albedo and ambient 0.1; `visibility`
/// scales the direct part.
fn shade(normal: DVec3, position: DVec3, light_position: DVec3, visibility: f64) -> [f64; 4] {
    let (light_dir, half_dir) = light_and_half(normal, position, light_position);
    let visibility = visibility.clamp(0.0, 1.0);
    let diffuse = normal.dot(light_dir).max(0.0) * visibility;
    // No highlight where the light does not reach the surface.
    let specular = if diffuse > 0.0 {
        normal.dot(half_dir).max(0.0).powf(SPECULAR_EXPONENT) * visibility
    } else {
        0.0
    };
    let lit = AMBIENT + diffuse + specular * SPECULAR_STRENGTH;
    [lit, lit, lit, 1.0]
}

/// Blinn–Phong's unit light and half vectors at `position` (the camera at the origin), falling
/// back to `normal` where they degenerate.
fn light_and_half(normal: DVec3, position: DVec3, light_position: DVec3) -> (DVec3, DVec3) {
    let light_dir = safe_normalize(light_position - position, normal);
    let view_dir = safe_normalize(-position, DVec3::Z);
    (light_dir, safe_normalize(light_dir + view_dir, normal))
}

/// How much [`shade`]'s colour moves per unit of error in its (unit) normal, at most: the diffuse
/// term by `|l|`, the highlight by its derivative `strength · exponent · (n·h)^(exponent − 1)`,
/// both scaled by the visibility.
fn shade_sensitivity(
    normal: DVec3,
    position: DVec3,
    light_position: DVec3,
    visibility: f64,
) -> f64 {
    let (_, half_dir) = light_and_half(normal, position, light_position);
    let highlight = SPECULAR_STRENGTH
        * SPECULAR_EXPONENT
        * normal.dot(half_dir).max(0.0).powf(SPECULAR_EXPONENT - 1.0);
    (1.0 + highlight) * visibility.clamp(0.0, 1.0)
}

/// What the harness should output for `record` under `params` with `material`'s textures.
pub fn expected(
    record: &HarnessRecord,
    params: &HarnessParams,
    material: &ReferenceMaterial,
) -> Expected {
    let row = spec(params.method);
    let effects = params.effects.masked(row.effects);
    let position = xyz(record.world_position);
    let light_position = DVec3::from(params.light_position.map(f64::from));
    let uv0 = DVec2::new(f64::from(record.uv[0]), f64::from(record.uv[1]));
    let (frame, frame_margin) = tangent_frame(record, params.mirrored);
    // The camera is at the origin; a zero or non-finite view vector falls back to world +Z.
    let view_ts = frame.to_tangent_space(safe_normalize(-position, DVec3::Z));
    let block = Block::new(params);
    let mut margins = Margins {
        clearance: f64::INFINITY,
        bracket: f64::INFINITY,
        layers: f64::INFINITY,
        texels: f64::INFINITY,
        hit_error: 0.0,
        refine_slack: 0.0,
        exact_tie: false,
        beyond_bound: false,
    };
    let hit = method_hit(params.method, uv0, view_ts, &block, material, &mut margins);
    let keep = !effects.silhouette || {
        let [min_u, min_v, max_u, max_v] = params.uv_bounds.map(f64::from);
        hit.uv.x >= min_u && hit.uv.y >= min_v && hit.uv.x <= max_u && hit.uv.y <= max_v
    };
    let (light, shadow_margin, light_error) = match (effects.self_shadow, row.vertex) {
        (false, _) => (1.0, f64::INFINITY, 0.0),
        (true, VertexStage::Surface) if row.main_loop == MainLoop::Trace => {
            exact_shadow(&frame, (position, light_position), &hit, &block, material)
        }
        (true, VertexStage::Surface) => {
            soft_shadow(&frame, position, light_position, hit.uv, &block, material)
        }
        // The reference's shadows are a shadow map the harness does not have: nothing of the
        // height field to compare with.
        (true, VertexStage::DisplacedGrid) => (1.0, f64::INFINITY, 0.0),
    };
    let (shading_normal, color_error) = match row.normal {
        NormalSource::Vertex => (frame.normal, 0.0),
        NormalSource::NormalMap => {
            let normal = mapped_normal(&frame, material, hit.uv);
            let filtered = material.normal(hit.uv).length();
            let normal_error = if filtered > 0.0 {
                material
                    .filter
                    .weight_only_error(material.normal_spread(hit.uv))
                    / filtered
            } else {
                0.0
            };
            let error = normal_error * shade_sensitivity(normal, position, light_position, light);
            (normal, error)
        }
    };
    let color = shade(shading_normal, position, light_position, light);
    Expected {
        tangent: frame.tangent.to_array(),
        bitangent: frame.bitangent.to_array(),
        normal: frame.normal.to_array(),
        view_ts: view_ts.to_array(),
        uv: hit.uv.to_array(),
        z: hit.z,
        steps: hit.steps,
        light,
        keep,
        safe_unit: safe_normalize(position, DVec3::Z).to_array(),
        color,
        shading_normal: shading_normal.to_array(),
        margin: margins.clearance,
        bracket_margin: margins.bracket,
        layer_margin: margins.layers,
        beyond_bound: margins.beyond_bound,
        texel_margin: margins.texels,
        hit_error: margins.hit_error,
        refine_slack: margins.refine_slack,
        exact_tie: margins.exact_tie,
        frame_margin,
        shadow_margin,
        light_error,
        color_error,
    }
}

#[cfg(test)]
mod tests {
    use relief_material::{Effects, ParallaxParams};

    use super::*;

    /// A constant field of `h` as the GPU holds it (rounded to f16).
    fn constant(h: f32) -> ReferenceMaterial {
        let field = HeightField::from_fn(4, 4, |_, _| h);
        let uploaded = TextureImage::from_height_field(&field)
            .height_field(0)
            .expect("a height texture decodes");
        ReferenceMaterial::from_heights(uploaded)
    }

    /// The uploaded (f16) value of `h`.
    fn quantised(h: f32) -> f64 {
        f64::from(constant(h).heights.data[0])
    }

    fn record(
        uv: [f32; 2],
        position: [f32; 3],
        normal: [f32; 3],
        tangent: [f32; 4],
    ) -> HarnessRecord {
        HarnessRecord {
            uv,
            world_position: [position[0], position[1], position[2], 1.0],
            normal: [normal[0], normal[1], normal[2], 0.0],
            tangent,
            flags: [1, 0, 0, 0],
            ..Default::default()
        }
    }

    /// A face in the plane z = −1 seen straight on from the camera at the origin.
    fn frontal(uv: [f32; 2]) -> HarnessRecord {
        record(uv, [0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0])
    }

    fn params(method: ShadingMethod) -> HarnessParams {
        HarnessParams::new(method)
    }

    fn assert_close(actual: f64, expected: f64, tolerance: f64, what: &str) {
        assert!(
            (actual - expected).abs() <= tolerance,
            "{what}: {actual} is not within {tolerance} of {expected}"
        );
    }

    fn length(v: [f64; 3]) -> f64 {
        DVec3::from(v).length()
    }

    fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
        DVec3::from(a).dot(DVec3::from(b))
    }

    fn all_finite(e: &Expected) -> bool {
        let vectors = [
            e.tangent,
            e.bitangent,
            e.normal,
            e.view_ts,
            e.safe_unit,
            e.shading_normal,
        ];
        vectors.iter().flatten().all(|c| c.is_finite())
            && e.uv.iter().all(|c| c.is_finite())
            && e.color.iter().all(|c| c.is_finite())
            && e.z.is_finite()
            && e.light.is_finite()
    }

    #[test]
    fn frontal_view_on_a_constant_height_hits_exactly() {
        let material = constant(0.3);
        let h = quantised(0.3);
        let uv = [0.25, 0.75];
        for method in [
            ShadingMethod::ParallaxOffset,
            ShadingMethod::Occlusion,
            ShadingMethod::Relief,
            ShadingMethod::Cone,
            ShadingMethod::ConeRelief,
        ] {
            let p = params(method);
            let s = f64::from(p.params.scale);
            let b = f64::from(spec(method).bias(&p.params));
            let e = expected(&frontal(uv), &p, &material);
            assert_eq!(e.view_ts, [0.0, 0.0, 1.0], "{method}: the view is frontal");
            // A frontal ray does not move across the texture, whatever its depth.
            assert_eq!(e.uv, [0.25, 0.75], "{method}: the UV stays");
            // Relief and cone_relief end at the midpoint of their last bracket, halved 6 times:
            // within half of that of its lower end. Relief's bracket is one layer of 8;
            // cone_relief's is its one cone step, which landed exactly on the surface (t = 1 − h)
            // and the bisection moves off it again.
            let tolerance = match method {
                ShadingMethod::Relief => s / 8.0 / 128.0,
                ShadingMethod::ConeRelief => s * (1.0 - h) / 128.0 + 1e-12,
                _ => 1e-12,
            };
            assert_close(e.z, s * h + b, tolerance, method.id());
        }
        // The cone map's widest cones take a frontal ray onto the surface in one step, then the
        // secant of a linear clearance is exact.
        let e = expected(&frontal(uv), &params(ShadingMethod::Cone), &material);
        assert!(e.steps <= 3, "cone steps: {}", e.steps);
    }

    #[test]
    fn offset_limiting_shifts_by_the_surface_height_along_the_view() {
        // The eye sees the point along (0.3, −0.4, 1)/√1.25; T = x, B = N × T = y.
        let r = record(
            [0.5, 0.5],
            [-0.3, 0.4, -1.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let material = constant(0.75);
        let e = expected(&r, &params(ShadingMethod::ParallaxOffset), &material);
        let root = 1.25f64.sqrt();
        for (actual, hand) in e.view_ts.iter().zip([0.3 / root, -0.4 / root, 1.0 / root]) {
            assert_close(*actual, hand, 1e-7, "view_ts");
        }
        // z = s·h + b with the tutorial's b = −s/2: 0.04·0.75 − 0.02 = 0.01 (0.75 is exact in
        // f16), and the shift is z·(v.x, −v.y) = 0.01·(0.3, 0.4)/√1.25.
        assert_close(e.z, 0.01, 1e-9, "z");
        assert_close(e.uv[0] - 0.5, 0.002_683_281_6, 1e-9, "u shift");
        assert_close(e.uv[1] - 0.5, 0.003_577_708_8, 1e-9, "v shift");
        assert_eq!(e.steps, 1);
        assert_eq!(e.margin, f64::INFINITY, "no decision to make");
    }

    #[test]
    fn steep_on_a_constant_field_stops_at_the_first_layer_below() {
        let p = params(ShadingMethod::Steep);
        // Frontal: 8 layers at z_k = −0.005·k; the surface 0.04·0.3 − 0.04 ≈ −0.028 lies between
        // layers 5 and 6, so layer 6 (the 7th sampled) wins.
        let e = expected(&frontal([0.5, 0.5]), &p, &constant(0.3));
        assert_eq!(e.steps, 7);
        assert_close(e.z, -0.03, 1e-9, "layer 6");
        assert_eq!(e.uv, [0.5, 0.5]);
        assert_eq!(e.layer_margin, 0.5, "8 layers exactly at a frontal view");
        // A surface at the slab's top is met by the first layer, at its bottom by the last.
        let top = expected(&frontal([0.5, 0.5]), &p, &constant(1.0));
        assert_eq!((top.steps, top.z), (1, 0.0));
        let bottom = expected(&frontal([0.5, 0.5]), &p, &constant(0.0));
        assert_eq!(bottom.steps, 9);
        assert_close(bottom.z, -0.04, 1e-9, "the slab's bottom");
        // Relief's halvings come closer to the surface than any layer did: its bracket margin is
        // that of the layers (layer 6 lies 0.002 below the surface), its margin smaller.
        let relief = expected(
            &frontal([0.5, 0.5]),
            &params(ShadingMethod::Relief),
            &constant(0.3),
        );
        assert_close(relief.bracket_margin, 0.002, 1e-5, "layer 6's clearance");
        assert!(relief.margin < relief.bracket_margin);
        // A layer exactly on the surface is a decision the GPU's rounding can flip: within its
        // f32 noise. The next layer lies clearly below, so stopping at either bounds the hit to
        // the layers around it: the bracket stays comparable.
        let tie = expected(&frontal([0.5, 0.5]), &p, &constant(0.5));
        assert_eq!(tie.steps, 5);
        assert!(tie.margin <= 0.0 && tie.margin > -1e-6, "{}", tie.margin);
        assert!(tie.bracket_margin > 0.0, "{}", tie.bracket_margin);
        assert!(!tie.exact_tie);

        // 60° from the normal: v = (sin 60°, 0, 1/2), round(32·(1 − ½) + 8·½) = 20 layers at
        // z_k = −0.002·k; the surface 0.04·h − 0.04 for h = f16(0.31) ≈ −0.0276 is first
        // passed at layer 14.
        let (sin, cos) = (60f32.to_radians().sin(), 60f32.to_radians().cos());
        let r = record(
            [0.5, 0.5],
            [-sin, 0.0, -cos],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let e = expected(&r, &p, &constant(0.31));
        assert_eq!(e.steps, 15);
        assert_close(e.z, -0.028, 1e-9, "layer 14");
        // uv = uv₀ + z·(v.x, −v.y)/v.z.
        assert_close(e.uv[0], 0.5 - 0.028 * 3f64.sqrt(), 1e-6, "u");
        assert_close(e.uv[1], 0.5, 1e-9, "v");
        assert!(e.margin > 1e-4, "well away from a tie: {}", e.margin);
    }

    #[test]
    fn tangent_frame_fallbacks_are_orthonormal_and_finite() {
        let normals = [
            [0.0, 0.0, 1.0],
            [1.0, 1.0, 1.0],
            [1.0, 0.0, 0.0],
            [0.0, 0.0, 0.0],
        ];
        let material = constant(0.5);
        for normal in normals {
            let tangents = [
                [0.0, 0.0, 0.0, 1.0],
                // Parallel to the normal (and, for the zero normal, to its fallback +z).
                [
                    normal[0] * 2.0,
                    normal[1] * 2.0,
                    normal[2] * 2.0 + 1e-30,
                    1.0,
                ],
                [0.0, 0.0, 3.0, -1.0],
                [f32::NAN, 0.0, 0.0, 1.0],
                [f32::INFINITY, 1.0, 0.0, 1.0],
                [1.0, 0.0, 0.0, 0.0],
                [1.0, 0.0, 0.0, f32::NAN],
                [1e-30, 0.0, 0.0, 1.0],
                [1e20, 0.0, 0.0, 1.0],
            ];
            for tangent in tangents {
                let r = record([0.5, 0.5], [0.1, 0.2, -1.0], normal, tangent);
                let e = expected(&r, &params(ShadingMethod::NormalMapped), &material);
                let what = format!("normal {normal:?}, tangent {tangent:?}");
                assert!(all_finite(&e), "{what}: {e:?}");
                for v in [e.tangent, e.bitangent, e.normal] {
                    assert_close(length(v), 1.0, 1e-12, &what);
                }
                assert_close(dot(e.tangent, e.normal), 0.0, 1e-12, &what);
                assert_close(dot(e.bitangent, e.normal), 0.0, 1e-12, &what);
                assert_close(dot(e.tangent, e.bitangent), 0.0, 1e-12, &what);
                assert_close(length(e.view_ts), 1.0, 1e-12, &what);
            }
        }
        // w = 0 and w = NaN count as right-handed: B = N × T.
        for w in [0.0, f32::NAN] {
            let r = record(
                [0.5, 0.5],
                [0.0, 0.0, -1.0],
                [0.0, 0.0, 1.0],
                [1.0, 0.0, 0.0, w],
            );
            let e = expected(&r, &params(ShadingMethod::NormalMapped), &material);
            assert_eq!(e.bitangent, [0.0, 1.0, 0.0], "w = {w}");
        }
        // The degenerate cases are flagged: a tangent along the normal has no direction left.
        let r = record(
            [0.5, 0.5],
            [0.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
            [0.0, 0.0, 2.0, 1.0],
        );
        let e = expected(&r, &params(ShadingMethod::NormalMapped), &material);
        assert_eq!(e.frame_margin, 0.0);
        assert_eq!(
            e.tangent,
            [0.0, -1.0, 0.0],
            "x × N, the helper axis's fallback"
        );
    }

    #[test]
    fn mirrored_transforms_flip_the_bitangent() {
        let material = constant(0.5);
        let plain = frontal([0.5, 0.5]);
        let unmirrored = expected(&plain, &params(ShadingMethod::NormalMapped), &material);
        // A mirror flips the winding, so the rasteriser calls the face that looks at the camera
        // a back face: flags.x = 0.
        let mut mirrored_record = plain;
        mirrored_record.flags[0] = 0;
        let mirrored_params = HarnessParams {
            mirrored: true,
            ..params(ShadingMethod::NormalMapped)
        };
        let mirrored = expected(&mirrored_record, &mirrored_params, &material);
        assert_eq!(mirrored.normal, unmirrored.normal);
        assert_eq!(mirrored.tangent, unmirrored.tangent);
        assert_eq!(
            mirrored.bitangent,
            unmirrored.bitangent.map(|c| -c),
            "cross(N, T) changes sign"
        );
        // The view's y in tangent space flips with B.
        let r = record(
            [0.5, 0.5],
            [0.0, 0.3, -1.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let mut mirrored_r = r;
        mirrored_r.flags[0] = 0;
        let a = expected(&r, &params(ShadingMethod::NormalMapped), &material);
        let b = expected(&mirrored_r, &mirrored_params, &material);
        assert_eq!(a.view_ts[1], -b.view_ts[1]);
        // A front-facing flag under a mirror is the far side of the face: the normal turns.
        let back = expected(&plain, &mirrored_params, &material);
        assert_eq!(back.normal, [0.0, 0.0, -1.0]);
    }

    #[test]
    fn non_finite_and_zero_view_vectors_give_finite_results() {
        let material = constant(0.4);
        let effects = Effects::ALL;
        for position in [
            [f32::NAN, 0.0, -1.0],
            [f32::INFINITY, 0.0, -1.0],
            [0.0, 0.0, 0.0],
            [1e-30, 0.0, 0.0],
            [f32::MAX, f32::MAX, f32::MAX],
        ] {
            for &method in ShadingMethod::ALL {
                let r = record([0.5, 0.5], position, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0]);
                let p = HarnessParams {
                    effects,
                    ..params(method)
                };
                let e = expected(&r, &p, &material);
                assert!(all_finite(&e), "{method} at {position:?}: {e:?}");
                // The view falls back to world +z, here the face's normal.
                assert_eq!(e.view_ts, [0.0, 0.0, 1.0], "{method} at {position:?}");
                assert_eq!(e.safe_unit, [0.0, 0.0, 1.0]);
            }
        }
        // On a face whose normal is +x the same fallback lies in the face's plane: the most
        // grazing view, marched at the guard's floor.
        let r = record(
            [0.5, 0.5],
            [f32::NAN, 0.0, 0.0],
            [1.0, 0.0, 0.0],
            [0.0, 1.0, 0.0, 1.0],
        );
        let e = expected(&r, &params(ShadingMethod::Relief), &material);
        assert!(all_finite(&e));
        assert_eq!(e.view_ts[2], 0.0);
    }

    #[test]
    fn hard_parameters_stay_finite_within_the_documented_bounds() {
        let checker = HeightField::from_fn(8, 8, |x, y| ((x + y) % 2) as f32);
        let cones: Vec<f32> = (0..64).map(|i| (i % 3) as f32 * 0.01).collect();
        let material = ReferenceMaterial {
            cones: Some(cones),
            ..ReferenceMaterial::from_heights(checker)
        };
        let uv0: [f32; 2] = [0.3, -2.7];
        let scales = [
            0.0,
            1e-7,
            0.04,
            1.0,
            100.0,
            -0.04,
            f32::NAN,
            f32::INFINITY,
            3.1e38,
        ];
        let biases = [None, Some(0.5), Some(-7.0), Some(f32::NAN)];
        let layers = [(0, 0), (1, 1), (2, 1), (8, 32), (32, 8), (1000, 5000)];
        let floors = [0.05, 0.0, -1.0, 2.0, f32::NAN];
        let positions = [
            [0.0, 0.0, -1.0],
            [-0.7, 0.2, -0.7],
            [-1.0, 0.0, 0.0],
            [-1.0, 0.0, 1e-6],
            [0.3, 0.1, 1.0],
        ];
        for &method in ShadingMethod::ALL {
            for scale in scales {
                for bias in biases {
                    for (min_layers, max_layers) in layers {
                        for floor in floors {
                            let p = HarnessParams {
                                effects: Effects::ALL,
                                params: ParallaxParams {
                                    scale,
                                    bias,
                                    min_layers,
                                    max_layers,
                                    refine_steps: max_layers,
                                    cone_steps: max_layers,
                                    shadow_steps: min_layers,
                                    ..ParallaxParams::default()
                                },
                                min_view_cos: floor,
                                ..params(method)
                            };
                            let block = Block::new(&p);
                            let reach =
                                block.z_top().abs().max(block.z_bottom().abs()) / block.floor_cos;
                            for position in positions {
                                let r =
                                    record(uv0, position, [0.0, 0.0, 1.0], [1.0, 0.0, 0.0, 1.0]);
                                let e = expected(&r, &p, &material);
                                let what = format!("{method}, {p:?}, {position:?}");
                                assert!(all_finite(&e), "{what}: {e:?}");
                                assert!((0.0..=1.0).contains(&e.light), "{what}");
                                let bound = MAX_LAYERS + 1 + MAX_REFINE_STEPS;
                                assert!(e.steps <= bound, "{what}: {} steps", e.steps);
                                let moved = (DVec2::from(e.uv)
                                    - DVec2::new(f64::from(uv0[0]), f64::from(uv0[1])))
                                .length();
                                assert!(
                                    moved <= reach * (1.0 + 1e-12),
                                    "{what}: moved {moved} > {reach}"
                                );
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn self_shadow_sees_the_light_above_and_not_below() {
        let material = constant(0.5);
        let p = |light: [f32; 3]| HarnessParams {
            effects: Effects::ALL,
            light_position: light,
            ..params(ShadingMethod::Occlusion)
        };
        let e = expected(&frontal([0.5, 0.5]), &p([0.0, 0.0, 5.0]), &material);
        assert_eq!(e.light, 1.0, "a flat surface does not shadow itself");
        let e = expected(&frontal([0.5, 0.5]), &p([0.0, 0.0, -5.0]), &material);
        assert_eq!(e.light, 0.0, "a light behind the face");
        assert_eq!(e.color, [AMBIENT, AMBIENT, AMBIENT, 1.0], "ambient only");
        // A wall next to the point, between it and a low light: fully shadowed.
        let wall = HeightField::from_fn(16, 16, |x, _| if x >= 9 { 1.0 } else { 0.0 });
        let material = ReferenceMaterial::from_heights(wall);
        let r = frontal([0.5, 0.5]);
        let e = expected(&r, &p([2.0, 0.0, -0.5]), &material);
        assert_eq!(e.light, 0.0);
        // Nothing to compare where the effect is not in the method's row.
        let flat = HarnessParams {
            effects: Effects::ALL,
            ..params(ShadingMethod::Flat)
        };
        let e = expected(&r, &flat, &material);
        assert_eq!(
            (e.light, e.keep, e.shadow_margin),
            (1.0, true, f64::INFINITY)
        );
    }

    #[test]
    fn silhouettes_drop_hits_outside_the_uv_bounds() {
        // The eye on the −u side at a grazing angle, the point at the face's u = 0 edge: the ray
        // goes on under the face away from the eye, towards −u, and leaves [0, 1]².
        let r = record(
            [0.001, 0.5],
            [-0.9, 0.0, -0.3],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let p = HarnessParams {
            effects: Effects::ALL,
            ..params(ShadingMethod::Relief)
        };
        let e = expected(&r, &p, &constant(0.0));
        assert!(e.uv[0] < 0.0 && !e.keep, "{e:?}");
        let e = expected(&r, &params(ShadingMethod::Relief), &constant(0.0));
        assert!(e.keep, "no silhouettes without the effect");
    }

    #[test]
    fn shading_normals_follow_the_method_row() {
        let material = constant(0.5);
        let r = frontal([0.5, 0.5]);
        let flat = expected(&r, &params(ShadingMethod::Flat), &material);
        assert_eq!(flat.shading_normal, [0.0, 0.0, 1.0]);
        // The neutral normal texture is (128, 128, 255): 1/255 off (0, 0, 1) in x and y.
        let mapped = expected(&r, &params(ShadingMethod::NormalMapped), &material);
        let expected_normal = DVec3::new(1.0 / 255.0, 1.0 / 255.0, 1.0).normalize();
        for (a, b) in mapped.shading_normal.iter().zip(expected_normal.to_array()) {
            assert_close(*a, b, 1e-7, "neutral normal");
        }
        // A normal map tilted towards +u, through the frame.
        let tilted = ReferenceMaterial {
            normals: Some((1, 1, vec![[0.6, 0.0, 0.8]])),
            ..constant(0.5)
        };
        let e = expected(&r, &params(ShadingMethod::NormalMapped), &tilted);
        for (a, b) in e.shading_normal.iter().zip([0.6, 0.0, 0.8]) {
            assert_close(*a, b, 1e-7, "tilted normal");
        }
    }

    #[test]
    fn cone_steps_land_on_the_surface_and_stop_at_their_bound() {
        let material = constant(0.25);
        let h = quantised(0.25);
        // Oblique, with the widest cones: the first step goes to the cone's side at
        // Δt = c·(1 − h)/(w + c).
        let r = record(
            [0.5, 0.5],
            [-0.5, 0.0, -1.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let e = expected(&r, &params(ShadingMethod::Cone), &material);
        let s = f64::from(ParallaxParams::DEFAULT_SCALE);
        assert_close(
            e.z,
            s * h - s,
            1e-9,
            "the secant of a constant field is exact",
        );
        // One cone step and no floor: then the march never reaches the surface.
        let p = HarnessParams {
            params: ParallaxParams {
                cone_steps: 1,
                ..ParallaxParams::default()
            },
            ..params(ShadingMethod::ConeRelief)
        };
        let e = expected(&r, &p, &material);
        assert_eq!(e.steps, 1, "no refinement when the surface was not reached");
        assert!(e.z > s * h - s, "short of the surface");
        // s ≤ 0: the plane at the slab's top.
        let p = HarnessParams {
            params: ParallaxParams::with_scale_bias(-0.04, 0.01),
            ..params(ShadingMethod::Cone)
        };
        let e = expected(&r, &p, &material);
        assert_eq!(e.steps, 0);
        assert_close(e.z, 0.01, 1e-9, "z = max(b, s + b)");
    }

    #[test]
    fn cone_margins_flag_texel_edges_between_different_cones() {
        let material = ReferenceMaterial {
            cones: Some(vec![0.1, 0.2, 0.2, 0.1]),
            ..ReferenceMaterial::from_heights(HeightField::from_fn(2, 2, |_, _| 0.25))
        };
        let (c, margin) = material.cone(DVec2::new(0.49, 0.25));
        assert_eq!(c, 0.1f32 as f64);
        assert_close(margin, 0.02, 1e-12, "0.01 UV from the edge is 0.02 texels");
        let (c, margin) = material.cone(DVec2::new(-0.25, 1.25));
        assert_eq!((c, margin), (0.2f32 as f64, 0.5), "wraps to texel (1, 0)");
    }

    #[test]
    fn colour_error_follows_the_normal_maps_spread_at_the_hit() {
        // Two pairs of columns of normals, tilted ±0.3 in x: a frontal view at the first
        // column's centre reads the first pair (one normal), one on the middle edge both.
        let tilted = |x: f32| {
            let n = (x * x + 1.0).sqrt();
            [x / n, 0.0, 1.0 / n]
        };
        let material = ReferenceMaterial {
            normals: Some((4, 1, [0.3, 0.3, -0.3, -0.3].map(tilted).to_vec())),
            ..ReferenceMaterial::from_heights(HeightField::from_fn(4, 1, |_, _| 0.5))
        };
        let spread = f64::from(tilted(0.3)[0] - tilted(-0.3)[0]);
        let mapped = params(ShadingMethod::NormalMapped);
        let centre = expected(&frontal([0.125, 0.5]), &mapped, &material);
        let edge = expected(&frontal([0.5, 0.5]), &mapped, &material);
        assert_eq!(centre.color_error, 0.0, "one normal: nothing to blend");
        // At least the diffuse term's share: twice the weight step times the spread over the
        // blended normal's length (the z components, 1/√1.09), and at most 1 + 8 times that.
        let least = FilterModel::default().height_error(spread) * 1.09f64.sqrt();
        assert!(
            edge.color_error >= least * 0.99 && edge.color_error <= least * 9.01,
            "{} against {least}",
            edge.color_error
        );
        // The vertex normal has no filter to err.
        let flat = expected(
            &frontal([0.5, 0.5]),
            &params(ShadingMethod::Flat),
            &material,
        );
        assert_eq!(flat.color_error, 0.0);
    }

    #[test]
    fn hit_error_follows_the_height_maps_spread_where_the_hit_moves_with_it() {
        // A ramp along u: every filter footprint spans one texel's rise.
        let ramp =
            ReferenceMaterial::from_heights(HeightField::from_fn(64, 1, |x, _| x as f32 / 64.0));
        // The camera at the origin sees the face at 45° (v.z = v.x = 1/√2).
        let oblique = record(
            [0.3, 0.5],
            [1.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let offset = params(ShadingMethod::ParallaxOffset);
        let e = expected(&oblique, &offset, &ramp);
        let spread = ramp.height_spread(DVec2::new(0.3, 0.5));
        assert!(spread > 0.0);
        // The shift is z · v.xy: off by |s| · the filter's height error · |v.xy|.
        let want = f64::from(offset.params.scale)
            * FilterModel::default().height_error(spread)
            * 0.5f64.sqrt();
        assert_close(e.hit_error, want, 1e-9, "offset limiting's hit error");
        // The secant's error on the same ramp is positive and a small fraction of a texel.
        let occlusion = expected(&oblique, &params(ShadingMethod::Occlusion), &ramp);
        assert!(
            occlusion.hit_error > 0.0 && occlusion.hit_error * 64.0 < 0.05,
            "{}",
            occlusion.hit_error
        );
        // A constant map has no spread: nothing for the filter to move.
        let flat = expected(&oblique, &offset, &constant(0.3));
        assert_eq!(flat.hit_error, 0.0);
        // A decision inside the filter's band counts as ill-conditioned: on a checkerboard
        // (spread 1 at its edges) a cone step near an edge has a margin under the harness's.
        let checker = ReferenceMaterial::from_heights(HeightField::from_fn(8, 8, |x, y| {
            ((x + y) % 2) as f32
        }));
        let exact = ReferenceMaterial::from_heights(HeightField::from_fn(8, 8, |_, _| 0.5));
        let edge = record(
            [0.25, 0.3],
            [1.0, 0.0, -1.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, 1.0],
        );
        let cone = params(ShadingMethod::Cone);
        assert!(expected(&edge, &cone, &checker).margin < expected(&edge, &cone, &exact).margin);
    }

    #[test]
    fn bilinear_matches_hand_values_on_a_two_by_two_field() {
        // a b
        // c d   texel centres at 1/4 and 3/4.
        let (a, b, c, d) = (0.0, 1.0, 0.25, 0.5);
        let field = HeightField::new(2, 2, vec![a, b, c, d]);
        let at = |u: f64, v: f64| bilinear(&field, [u, v]);
        let cases = [
            ((0.25, 0.25), 0.0),
            ((0.75, 0.25), 1.0),
            ((0.25, 0.75), 0.25),
            ((0.75, 0.75), 0.5),
            // Half way between centres.
            ((0.5, 0.25), 0.5),
            ((0.25, 0.5), 0.125),
            ((0.5, 0.5), 0.4375),
            // A quarter of the way from a to b.
            ((0.375, 0.25), 0.25),
            // Wrap-around: u = 0 sits between b (wrapped) and a; the corner between all four.
            ((0.0, 0.25), 0.5),
            ((1.0, 0.25), 0.5),
            ((0.0, 0.0), 0.4375),
            ((0.25, 1.0), 0.125),
            // Whole periods away, either side.
            ((-0.75, 0.25), 0.0),
            ((3.75, -1.25), 0.5),
            ((1e7 + 0.25, 0.25), 0.0),
            // Non-finite coordinates read as 0 (and do not panic).
            ((f64::NAN, 0.25), 0.5),
        ];
        for ((u, v), hand) in cases {
            assert_close(at(u, v), hand, 1e-9, &format!("({u}, {v})"));
        }
        let one = HeightField::new(1, 1, vec![0.7]);
        assert_close(
            bilinear(&one, [12.3, -4.5]),
            f64::from(0.7f32),
            1e-12,
            "1×1",
        );
    }

    #[test]
    fn materials_read_back_their_uploaded_textures() {
        let field = HeightField::from_fn(4, 2, |x, y| (x + 4 * y) as f32 / 7.0);
        let textures = MaterialTextures::from_images(
            "ramp",
            [None, None, Some(TextureImage::from_height_field(&field))],
        );
        let material = ReferenceMaterial::from_textures(&textures).expect("formats match");
        assert_eq!((material.heights.width, material.heights.height), (4, 2));
        for (uploaded, original) in material.heights.data.iter().zip(&field.data) {
            assert!((uploaded - original).abs() < 1e-3, "f16 of {original}");
        }
        assert_eq!(
            material.cones.as_ref().map(Vec::len),
            Some(8),
            "derived cones"
        );
        assert!(material.normals.is_none());
        let empty = MaterialTextures::from_images("empty", [None, None, None]);
        let material = ReferenceMaterial::from_textures(&empty).expect("neutral");
        assert_eq!(material.heights.data, [0.0]);
        assert!(material.cones.is_none());
    }
}
