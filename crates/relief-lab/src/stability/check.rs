//! What every harness result must satisfy, and the statistics `docs/stability.md` reports.
//!
//! For every record: no output is NaN or infinite; the loop count stays within the method's
//! compile-time bound ([`loop_bound`]); the UV offset stays within the bound the method
//! documents ([`offset_bound`], plus the f32 spacing of the UV itself: at a UV of 1e7 a float
//! moves in whole units); the light visibility lies in [0, 1]. Where the case is well
//! conditioned, the GPU agrees with the f64 reference: the frame and view vector within
//! [`FRAME_TOLERANCE`], the hit within [`UV_TOLERANCE_TEXELS`] plus what the reference derives
//! for this record (the measured filter's effect on the hit, a halving within its noise).
//!
//! A record is not compared where the GPU may take another branch than the reference at a
//! decision that chooses the bracket, each counted under its [`NotCompared`] reason: a
//! clearance exactly 0 or within its own noise (the measured filter error of its taps and the f32 noise of
//! its operands: [`Expected::bracket_margin`] not positive), a layer count within
//! [`LAYER_MARGIN`] of rounding the other way, or a cone step's UV within [`texel_margin`] of a
//! texel with another cone ratio. Both answers are then right to the method's own accuracy;
//! they are simply not the same answer.

use crate::stability::harness::{HarnessOutput, HarnessParams, HarnessRecord};

use super::cases::{loop_bound, offset_bound};
use super::reference::Expected;

/// Largest difference allowed in the unit frame, view vector and visibility (f32 against f64
/// after a normalisation and a few dot products: a few ulps, times the 8-bit bilinear weights
/// for visibility).
pub const FRAME_TOLERANCE: f64 = 1e-4;
/// Largest hit difference allowed, in height-map texels, where the case is well conditioned,
/// beyond what the reference derives per record ([`Expected::hit_error`],
/// [`Expected::refine_slack`]). What it covers: the march's f32 arithmetic over up to 270
/// steps moving the final interpolation, and f16 heights read the same on both sides.
pub const UV_TOLERANCE_TEXELS: f64 = 0.05;
/// A layer count `mix(max, min, v.z)` closer than this to a half-integer may round either way
/// (f32 against f64: ulps of a number below 256, with the view cosine's own rounding).
pub const LAYER_MARGIN: f64 = 1e-4;
/// How many f32 ulps of the UV a cone step's sample position may differ by on the GPU (the ray's
/// `uv₀ + z·d` and the step's accumulated `t`, a few roundings each).
pub const TEXEL_MARGIN_ULPS: f64 = 16.0;

/// The distance from a texel edge, in texels, within which a cone step at `uv` (as large as the
/// record's UV) may sample the texel across it on the GPU: [`TEXEL_MARGIN_ULPS`] ulps of the UV in
/// texels, at least 10⁻³ texel. A cone step that reads another texel's cone ratio steps another
/// distance, and every later step and the secant move with it (on the 16-bit ramp a sample
/// 10⁻⁴ texel from an edge ended 0.16 texel off).
pub fn texel_margin(uv: [f32; 2], texels: f64) -> f64 {
    let magnitude = f64::from(uv[0].abs().max(uv[1].abs()).max(1.0));
    (TEXEL_MARGIN_ULPS * f64::from(f32::EPSILON) * magnitude * texels).max(1e-3)
}
/// Largest difference allowed in the lit colour where the case is well conditioned, on top of
/// [`Expected::color_error`] (the bound of what the GPU's 8-bit filter weights do to the normal,
/// passed on by Blinn–Phong: about 0.03 at most on the rock's steepest edges under the highlight,
/// 0 on a flat map). What it covers: the hit's own difference (up to [`UV_TOLERANCE_TEXELS`]) moving
/// the normal sample, and f32 lighting.
pub const COLOR_TOLERANCE: f64 = 0.015;
/// Largest difference allowed in the light visibility where the case is well conditioned.
pub const LIGHT_TOLERANCE: f64 = 0.02;

/// Why a record was not compared with the reference.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum NotCompared {
    /// A degenerate input with a defined fallback, not a well-conditioned answer (named cases).
    Fallback,
    /// An output was NaN or infinite (a failure in itself).
    NonFinite,
    /// A bracket decision's clearance was exactly 0 ([`Expected::exact_tie`]).
    ExactTie,
    /// A bracket decision's clearance lay within its noise (filter and f32), not exactly 0.
    NearTie,
    /// The layer count lay within [`LAYER_MARGIN`] of rounding the other way.
    LayerRounding,
    /// A cone step's UV lay within [`texel_margin`] of a texel with another cone ratio.
    TexelEdge,
    /// The exact tracer's intersection lies further along the ray than its loop bound may
    /// reach ([`Expected::beyond_bound`]).
    BeyondBound,
}

impl NotCompared {
    /// Every reason, in report order.
    pub const ALL: [NotCompared; 7] = [
        Self::Fallback,
        Self::NonFinite,
        Self::ExactTie,
        Self::NearTie,
        Self::LayerRounding,
        Self::TexelEdge,
        Self::BeyondBound,
    ];

    /// Stable id for reports and JSON.
    pub fn id(self) -> &'static str {
        match self {
            Self::Fallback => "fallback",
            Self::NonFinite => "non_finite",
            Self::ExactTie => "exact_tie",
            Self::NearTie => "decision_within_noise",
            Self::LayerRounding => "layer_count_at_rounding",
            Self::TexelEdge => "cone_step_at_texel_edge",
            Self::BeyondBound => "beyond_loop_bound",
        }
    }
}

/// Running statistics of a set of results (one row of the report).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stats {
    /// Records checked.
    pub records: usize,
    /// Outputs that were NaN or infinite.
    pub non_finite: usize,
    /// The most loop iterations any record reported.
    pub max_steps: u32,
    /// Records compared with the reference.
    pub compared: usize,
    /// The largest hit difference against the reference, in texels.
    pub max_error_texels: f64,
    /// The largest colour difference against the reference.
    pub max_color_error: f64,
    /// The largest UV offset seen relative to the method's bound (≤ 1 passes).
    pub max_offset_ratio: f64,
    /// Compared records whose light (and colour) were not compared: the quantised filter alone
    /// could move the self-shadow past [`LIGHT_TOLERANCE`] there.
    pub light_ill_conditioned: usize,
    /// Records not compared, by reason (indexed as [`NotCompared::ALL`]).
    pub not_compared: [usize; NotCompared::ALL.len()],
}

impl Stats {
    /// Adds `other`'s records.
    pub fn merge(&mut self, other: &Stats) {
        self.records += other.records;
        self.non_finite += other.non_finite;
        self.max_steps = self.max_steps.max(other.max_steps);
        self.compared += other.compared;
        self.max_error_texels = self.max_error_texels.max(other.max_error_texels);
        self.max_color_error = self.max_color_error.max(other.max_color_error);
        self.max_offset_ratio = self.max_offset_ratio.max(other.max_offset_ratio);
        self.light_ill_conditioned += other.light_ill_conditioned;
        for (sum, n) in self.not_compared.iter_mut().zip(other.not_compared) {
            *sum += n;
        }
    }

    /// Records not compared for `reason`.
    pub fn not_compared(&self, reason: NotCompared) -> usize {
        self.not_compared[reason as usize]
    }

    fn skip(&mut self, reason: NotCompared) {
        self.not_compared[reason as usize] += 1;
    }

    /// The share of the records compared (1 for none).
    pub fn compared_share(&self) -> f64 {
        if self.records == 0 {
            1.0
        } else {
            self.compared as f64 / self.records as f64
        }
    }
}

/// Everything about one result that is wrong, as sentences naming the input (empty: passed),
/// and its contribution to `stats`. The method checked is `params.method`.
pub fn check(
    params: &HarnessParams,
    record: &HarnessRecord,
    texels: f64,
    conditioned: bool,
    gpu: &HarnessOutput,
    expected: &Expected,
    stats: &mut Stats,
) -> Vec<String> {
    let method = params.method;
    let mut failures = Vec::new();
    stats.records += 1;
    let values: Vec<f32> =
        bytemuck::cast_slice::<HarnessOutput, f32>(std::slice::from_ref(gpu)).to_vec();
    if values.iter().any(|v| !v.is_finite()) {
        stats.non_finite += 1;
        stats.skip(NotCompared::NonFinite);
        failures.push(format!("{method}: non-finite output {gpu:?}"));
        return failures;
    }
    let steps = gpu.hit[3].max(0.0) as u32;
    stats.max_steps = stats.max_steps.max(steps);
    if steps > loop_bound(method) {
        failures.push(format!(
            "{method}: {steps} loop iterations, more than the bound {}",
            loop_bound(method)
        ));
    }
    let moved = (f64::from(gpu.hit[0]) - f64::from(record.uv[0]))
        .hypot(f64::from(gpu.hit[1]) - f64::from(record.uv[1]));
    // The hit is an f32 UV: near a UV of magnitude m it can only land on multiples of ulp(m).
    let spacing = 4.0
        * f64::from(f32::EPSILON)
        * f64::from(record.uv[0].abs().max(record.uv[1].abs()).max(1.0));
    let bound = offset_bound(method, params);
    stats.max_offset_ratio = stats.max_offset_ratio.max(if bound + spacing > 0.0 {
        moved / (bound + spacing)
    } else {
        0.0
    });
    if moved > bound * (1.0 + 1e-4) + spacing + 1e-6 {
        failures.push(format!(
            "{method}: the UV moved {moved:.6}, beyond the bound {bound:.6}"
        ));
    }
    // Whatever the input, the shading frame is orthonormal: a degenerate frame (a bitangent of
    // zero, a tangent along the normal) shades as if the normal map were not there.
    let dot = |a: [f32; 4], b: [f32; 4]| {
        (0..3)
            .map(|i| f64::from(a[i]) * f64::from(b[i]))
            .sum::<f64>()
    };
    let orthonormal = [
        (dot(gpu.tangent, gpu.tangent) - 1.0).abs(),
        (dot(gpu.bitangent, gpu.bitangent) - 1.0).abs(),
        (dot(gpu.normal, gpu.normal) - 1.0).abs(),
        dot(gpu.tangent, gpu.normal).abs(),
        dot(gpu.bitangent, gpu.normal).abs(),
        dot(gpu.tangent, gpu.bitangent).abs(),
    ]
    .into_iter()
    .fold(0.0, f64::max);
    if orthonormal > 1e-3 {
        failures.push(format!(
            "{method}: the shading frame is not orthonormal (off by {orthonormal:.2e}): {gpu:?}"
        ));
    }
    if !(0.0..=1.0).contains(&gpu.light[0]) {
        failures.push(format!(
            "{method}: light visibility {} outside [0, 1]",
            gpu.light[0]
        ));
    }
    if !conditioned {
        stats.skip(NotCompared::Fallback);
        return failures;
    }
    let frame_error = [
        (gpu.tangent, expected.tangent),
        (gpu.bitangent, expected.bitangent),
        (gpu.normal, expected.normal),
        (gpu.view_ts, expected.view_ts),
    ]
    .iter()
    .flat_map(|(g, e)| (0..3).map(move |i| (f64::from(g[i]) - e[i]).abs()))
    .fold(0.0, f64::max);
    if frame_error > FRAME_TOLERANCE {
        failures.push(format!(
            "{method}: frame or view vector off the reference by {frame_error:.2e}"
        ));
    }
    let skipped = if expected.bracket_margin <= 0.0 && expected.exact_tie {
        Some(NotCompared::ExactTie)
    } else if expected.bracket_margin <= 0.0 {
        Some(NotCompared::NearTie)
    } else if expected.layer_margin < LAYER_MARGIN {
        Some(NotCompared::LayerRounding)
    } else if expected.texel_margin < texel_margin(record.uv, texels) {
        Some(NotCompared::TexelEdge)
    } else if expected.beyond_bound {
        Some(NotCompared::BeyondBound)
    } else {
        None
    };
    if let Some(reason) = skipped {
        stats.skip(reason);
        return failures;
    }
    stats.compared += 1;
    if let Some(failure) = hit_failure(method, gpu, expected, texels, stats) {
        failures.push(failure);
    }
    // Where the quantised filter alone could move the light visibility past its tolerance (next
    // to a step of a discontinuous map, a short first shadow sample), the light and the colour it
    // scales are not compared.
    if expected.light_error > LIGHT_TOLERANCE {
        stats.light_ill_conditioned += 1;
        return failures;
    }
    let color_error = (0..3)
        .map(|i| (f64::from(gpu.color[i]) - expected.color[i]).abs())
        .fold(0.0, f64::max);
    stats.max_color_error = stats.max_color_error.max(color_error);
    if color_error > COLOR_TOLERANCE + expected.color_error {
        failures.push(format!(
            "{method}: colour {:?} is {color_error:.4} from the reference's {:?} (allowed: {COLOR_TOLERANCE} + the filter's {:.4})",
            &gpu.color[..3],
            &expected.color[..3],
            expected.color_error
        ));
    }
    let light_error = (f64::from(gpu.light[0]) - expected.light).abs();
    if light_error > LIGHT_TOLERANCE {
        failures.push(format!(
            "{method}: light visibility {} against the reference's {:.4}",
            gpu.light[0], expected.light
        ));
    }
    failures
}

/// The hit's difference from the reference, as a failure where it exceeds what the record
/// allows, and its contribution to `stats`.
fn hit_failure(
    method: relief_material::ShadingMethod,
    gpu: &HarnessOutput,
    expected: &Expected,
    texels: f64,
    stats: &mut Stats,
) -> Option<String> {
    let error = (f64::from(gpu.hit[0]) - expected.uv[0])
        .hypot(f64::from(gpu.hit[1]) - expected.uv[1])
        * texels;
    stats.max_error_texels = stats.max_error_texels.max(error);
    // The tolerance, how far the quantised filter may move the hit, and how far a halving
    // within its noise may.
    let allowed = UV_TOLERANCE_TEXELS + (expected.hit_error + expected.refine_slack) * texels;
    if error > allowed {
        return Some(format!(
            "{method}: hit {:?} is {error:.3} texels from the reference's {:?} (allowed: \
             {UV_TOLERANCE_TEXELS} + the filter's {:.3} + the halvings' {:.3}; bracket margin \
             {:.2e}, layer margin {:.2e}, texel margin {:.2e}, reference steps {})",
            &gpu.hit[..2],
            expected.uv,
            expected.hit_error * texels,
            expected.refine_slack * texels,
            expected.bracket_margin,
            expected.layer_margin,
            expected.texel_margin,
            expected.steps,
        ));
    }
    None
}
