//! The compute shading pass against the texel-fetch floor: for each method, the shade
//! pass's GPU time, the fetches its pixels issue (measured: a `Steps` render of the same view
//! on the compute path, turned into fetches by the method table's `fetches_per_step`), the floor
//! `pixels × fetches per pixel / texel rate` with the rate from the calibration pass
//! ([`crate::calibrate`]) of the same run, and the ratio.
//!
//! The fetches of the shade pass over a `W × H` frame: `cs_tiles` loads every pixel's draw field
//! (of the G-buffer or the visibility buffer: [`TILES_FETCHES`]);
//! then each batch's dispatch, over the tiles its draws fill, reads the G-buffer at its own pixels
//! ([`COMPUTE_GBUFFER_FETCHES`]) and runs the method
//! ([`MethodSpec::fetches_for_steps`](relief_render::method::MethodSpec::fetches_for_steps)).
//! The pixels of a listed tile that its batch does not cover read one G-buffer texel more each;
//! they are left out, so the floor stays a lower bound. The floor's pixels are the frame's,
//! `W × H`, and its fetches per pixel the pass's total divided by them.

use relief_material::{Effects, ParallaxParams, ShadingMethod};
use relief_render::method::spec;
use serde::Serialize;

use crate::calibrate::{Calibration, FetchFloor};

use crate::probe::StepStats;

/// Texture loads of `cs_shade` (`shaders/compute.wgsl`) at a pixel its draw covers: the
/// G-buffer's two targets and the depth.
pub const COMPUTE_GBUFFER_FETCHES: u32 = 3;

/// Texture loads of `cs_tiles` at every pixel: the draw field (0 where nothing was drawn, which
/// is also how it tells the background).
pub const TILES_FETCHES: u32 = 1;

/// The calibration as reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// Fetches one run issued.
    pub fetches: u64,
    /// Median GPU milliseconds of the runs.
    pub gpu_ms: f64,
    /// Every run's milliseconds.
    pub runs_ms: Vec<f64>,
    /// Median milliseconds by timestamps, where the adapter has them (believed or not).
    pub timestamp_ms: Option<f64>,
    /// Median wall-clock milliseconds from submission to the end of the wait.
    pub wall_ms: f64,
    /// Fetches per second.
    pub texel_rate: f64,
    /// Invocation grid side.
    pub grid_side: u32,
    /// Fetches per invocation.
    pub fetches_per_invocation: u32,
    /// Side of the `R16Float` texture.
    pub texture_size: u32,
    /// How the time was measured (timestamps, or wall clock where the adapter has none).
    pub clock: String,
}

impl From<&Calibration> for CalibrationReport {
    fn from(c: &Calibration) -> Self {
        Self {
            fetches: c.fetches,
            gpu_ms: c.gpu_ms,
            runs_ms: c.runs_ms.clone(),
            timestamp_ms: c.timestamp_ms,
            wall_ms: c.wall_ms,
            texel_rate: c.texel_rate,
            grid_side: c.grid_side,
            fetches_per_invocation: c.settings.fetches_per_invocation,
            texture_size: c.settings.texture_size,
            clock: c.clock.id().to_owned(),
        }
    }
}

/// One method's shade pass against the floor.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MethodFloor {
    /// The method's id.
    pub method: String,
    /// The shade pass's median GPU milliseconds.
    pub shade_ms: f64,
    /// Pixels the method's draws cover.
    pub covered_pixels: usize,
    /// Mean loop iterations per covered pixel (the `Steps` output).
    pub mean_steps: f64,
    /// Mean fetches per covered pixel: the method's fetches at its mean steps plus the G-buffer.
    pub fetches_per_covered_pixel: f64,
    /// Mean fetches per pixel of the dispatch grid (all dispatches).
    pub fetches_per_pixel: f64,
    /// `width × height`.
    pub pixels: u64,
    /// The floor, milliseconds.
    pub floor_ms: f64,
    /// `shade_ms / floor_ms`.
    pub ratio: f64,
    /// Where marching loops run to their bound (`early_exit` off: lavapipe), the same with the
    /// fetches the shader then really issues; `None` where loops leave early.
    pub at_loop_bound: Option<LoopBoundFloor>,
}

/// The floor with every loop run to its bound.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct LoopBoundFloor {
    /// Mean fetches per pixel of the dispatch grid.
    pub fetches_per_pixel: f64,
    /// The floor, milliseconds.
    pub floor_ms: f64,
    /// `shade_ms / floor_ms`.
    pub ratio: f64,
}

/// Fetches of the shade pass at a pixel a draw covers whose method issues `method_fetches`.
pub fn covered_pixel_fetches(method_fetches: f64) -> f64 {
    f64::from(TILES_FETCHES + COMPUTE_GBUFFER_FETCHES) + method_fetches
}

/// Total fetches of the shade pass over a `pixels`-pixel frame, where `covered` pixels run the
/// method at `method_fetches` each (the others load their draw field in `cs_tiles` and no more).
pub fn shade_pass_fetches(pixels: u64, covered: u64, method_fetches: f64) -> f64 {
    let uncovered = pixels.saturating_sub(covered) as f64;
    covered as f64 * covered_pixel_fetches(method_fetches) + uncovered * f64::from(TILES_FETCHES)
}

/// What the frame being measured ran with: the parameters and effects of its materials, and
/// whether its loops leave early (`Renderer::early_exit`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrameSettings {
    /// The materials' parallax parameters.
    pub params: ParallaxParams,
    /// The effects drawn.
    pub effects: Effects,
    /// Whether marching loops leave early (off on lavapipe, where they run to their bound).
    pub early_exit: bool,
}

/// Each method's shade pass (`shade_ms`, from the run being reported) against the floor at
/// `calibration`'s rate; `steps` are the per-pixel loop iterations of the same methods in the
/// same view (a `Steps` render on the compute path, [`crate::probe::step_counts`]).
pub fn method_floors(
    frame: &FrameSettings,
    calibration: &Calibration,
    size: (u32, u32),
    shots: &[(ShadingMethod, Option<f64>)],
    steps: &[Vec<Option<u32>>],
) -> Vec<MethodFloor> {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let FrameSettings {
        params,
        effects,
        early_exit,
    } = *frame;
    shots
        .iter()
        .zip(steps)
        .filter_map(|(&(method, shade_ms), steps)| {
            let shade_ms = shade_ms?;
            let row = spec(method);
            let stats = StepStats::of(steps)?;
            let covered = stats.count as u64;
            let method_fetches = row.fetches_for_steps(stats.mean, &params, effects);
            let total = shade_pass_fetches(pixels, covered, method_fetches);
            let floor = FetchFloor::new(
                pixels,
                total / pixels as f64,
                calibration.texel_rate,
                shade_ms,
            );
            let at_loop_bound = (!early_exit && !row.always_leaves_early()).then(|| {
                let fetches = row.fetches_at_loop_bound(&params, effects);
                let total = shade_pass_fetches(pixels, covered, fetches);
                let bound = FetchFloor::new(
                    pixels,
                    total / pixels as f64,
                    calibration.texel_rate,
                    shade_ms,
                );
                LoopBoundFloor {
                    fetches_per_pixel: bound.fetches_per_pixel,
                    floor_ms: bound.floor_ms,
                    ratio: bound.ratio,
                }
            });
            Some(MethodFloor {
                method: method.id().to_owned(),
                shade_ms,
                covered_pixels: stats.count,
                mean_steps: stats.mean,
                fetches_per_covered_pixel: covered_pixel_fetches(method_fetches),
                fetches_per_pixel: floor.fetches_per_pixel,
                pixels,
                floor_ms: floor.floor_ms,
                ratio: floor.ratio,
                at_loop_bound,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn uncovered_pixels_cost_one_load() {
        // 100 pixels, 30 covered at 10 method fetches: 30 × (1 + 3 + 10) + 70 × 1.
        assert_eq!(shade_pass_fetches(100, 30, 10.0), 420.0 + 70.0);
        assert_eq!(shade_pass_fetches(100, 0, 10.0), 100.0);
    }

    /// The texture loads in the body of entry point `name` of `compute.wgsl`.
    fn loads_in(name: &str) -> u32 {
        let text = include_str!("../../../../shaders/compute.wgsl");
        let start = text.find(&format!("fn {name}(")).expect(name);
        let body = &text[start..];
        let body = &body[..body.find("\n}\n").expect("the function's end")];
        body.matches("textureLoad(").count() as u32
    }

    #[test]
    fn the_gbuffer_loads_are_those_of_cs_tiles_and_cs_shade() {
        assert_eq!(loads_in("cs_shade"), COMPUTE_GBUFFER_FETCHES);
        assert_eq!(loads_in("cs_tiles"), TILES_FETCHES);
    }
}
