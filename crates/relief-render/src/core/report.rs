//! What a frame reports and where it is drawn: [`FrameTarget`], [`FrameReport`] with the CPU
//! stages' times, and the figures the compare views and the compute path's tile lists add to it.
//! Plain data every path fills in; it must never know how the figures are measured.

use relief_material::ShadingMethod;
use relief_mesh::displace::GridSteps;

use crate::core::method::Fallback;
use crate::core::timing::PassTiming;
use crate::core::variant::VariantKey;

/// Where a frame is drawn.
pub struct FrameTarget<'a> {
    /// The colour view (a swapchain image or an offscreen texture) in the renderer's colour format.
    pub view: &'a wgpu::TextureView,
    /// Its size in pixels.
    pub size: (u32, u32),
}

/// What happened while drawing a frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct FrameReport {
    /// Passes in the order they ran.
    pub passes: Vec<String>,
    /// Passes the graph culled because no output needed them.
    pub culled: Vec<String>,
    /// The pipeline variants the draws used, in draw order, without repeats.
    pub variants: Vec<VariantKey>,
    /// Methods that could not run on some mesh or material (no tangent frame, a map the method
    /// needs missing), the method used instead and why, each once.
    pub degraded: Vec<Fallback>,
    /// GPU time of each pass, when the device supports timestamp queries.
    pub timings: Vec<PassTiming>,
    /// The compare view's figures per strip (empty in the single view): the newest the GPU has
    /// finished, this frame's when timings are read back blocking.
    pub view_stats: Vec<ViewStat>,
    /// The reference grid's steps per triangle side, for each mesh drawn as the reference (the
    /// density asked for and what the triangle budget allowed).
    pub reference_grid: Vec<GridSteps>,
    /// CPU time the calling thread spent on this frame, by stage (single view only).
    pub cpu: CpuTimes,
    /// Draw calls recorded into the surface (or G-buffer) pass (single view only).
    pub draw_calls: usize,
    /// On the compute path, how its draws' shading was dispatched, one dispatch per batch: over
    /// listed tiles or over their bounds (single view only).
    pub compute_tiles: TileUse,
    /// On the compute path, which raster wrote the visibility buffer (or the G-buffer: always
    /// the hardware pass); `None` on the forward path (single view only).
    pub raster: Option<crate::core::formats::Raster>,
}

/// CPU time of one frame's stages on the calling thread, in milliseconds; the GPU's own work is
/// not in it (`relief bench-scene` reports these). Zero in the compare views.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CpuTimes {
    /// Resolving draws (pipelines, materials, object uniforms), the light's shadow bounds, and
    /// building and compiling the frame graph with its transients.
    pub prepare_ms: f64,
    /// Encoding the passes into a command buffer.
    pub record_ms: f64,
    /// Handing the command buffer to the queue and collecting pass timings.
    pub submit_ms: f64,
}

impl CpuTimes {
    /// The three stages together.
    pub fn total_ms(&self) -> f64 {
        self.prepare_ms + self.record_ms + self.submit_ms
    }
}

/// The figures of one strip (split view) or of the whole frame (error and heat views).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewStat {
    /// The strip's method; `None` for the error and heat views (every object's own method).
    pub method: Option<ShadingMethod>,
    /// The strip's columns, `x0..x1`.
    pub columns: (u32, u32),
    /// Median over covered pixels: UV error in texels (split and error views) or loop
    /// iterations (heat view). Error bins are 5.9 % wide, so it is exact to that.
    pub median: f32,
    /// 95th percentile, as `median`.
    pub p95: f32,
    /// Pixels covered by both the method and the reference (or by the method, in the heat view).
    pub covered: u32,
    /// Pixels covered by one of the two only: silhouettes the method draws wrongly.
    pub mismatched: u32,
    /// GPU milliseconds of the strip's own shading pass, when timestamps are available.
    pub gpu_ms: Option<f64>,
}

/// How a frame's computed draws were dispatched ([`crate::FrameReport::compute_tiles`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TileUse {
    /// Dispatches (batches) over their listed tiles.
    pub listed: usize,
    /// Dispatches (batches) over their projected bounds (their segment did not fit the budget).
    pub by_bounds: usize,
    /// Tile entries the segments hold in all.
    pub capacity: u32,
    /// The draws those dispatches shade.
    pub draws: usize,
}
