//! The names, formats and limits every part of the renderer shares: the frame graph's pass and
//! resource names, the attachment formats, the loop bounds and value ranges the shaders assume.
//! It imports nothing from the crate, so any module may import it without pulling the modules
//! that use the names back in; it must never know how a pass records or what a path does.

// --- The frame graph's resources and passes -------------------------------------------------

/// The graph resource every frame renders into (imported: a swapchain or offscreen view).
pub const FRAME: &str = "frame";
/// The depth buffer, a transient the surface pass (or the compute path's raster pass) creates.
pub const DEPTH: &str = "depth";
/// The pass that draws every mesh with its variant's pipeline.
pub const SURFACE_PASS: &str = "surface";
/// The pass that draws the user interface on top of the frame.
pub const OVERLAY_PASS: &str = "overlay";
/// The shadow map, a transient the shadow pass creates and the surface pass reads.
pub const SHADOW_MAP: &str = "shadow map";
/// The depth pass from the light, planned only when a draw reads the shadow map.
pub const SHADOW_PASS: &str = "shadow";

/// The G-buffer's first target (UV and its derivatives).
pub const GBUFFER_A: &str = "gbuffer a";
/// The G-buffer's second target (normal, tangent, flags, draw index).
pub const GBUFFER_B: &str = "gbuffer b";
/// What the compute pass stores per pixel before the blit.
pub const SHADED: &str = "shaded";
/// The thin raster pass.
pub const GBUFFER_PASS: &str = "gbuffer";
/// The compute shading pass.
pub const SHADE_PASS: &str = "shade";
/// The copy into the frame's format through a shader (the frame's format is not the result's).
pub const BLIT_PASS: &str = "blit";
/// The plain copy of the result into a frame of its own format (probe records).
pub const COPY_PASS: &str = "copy";
/// The visibility buffer's target: the draw's index + 1 (0: no geometry) and the triangle.
pub const VISIBILITY_IDS: &str = "visibility ids";
/// The visibility buffer's raster pass.
pub const VISIBILITY_PASS: &str = "visibility";

// --- Formats --------------------------------------------------------------------------------

/// The depth format of every surface pass.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;
/// The colour format of probe renderers: what each method computed, as 32-bit floats.
pub const PROBE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Float;
/// The colour format of offscreen targets: 8-bit sRGB, like a typical swapchain.
pub const OFFSCREEN_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// The G-buffer targets' format: 4 × 32-bit words each.
pub const GBUFFER_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba32Uint;
/// The visibility buffer's format: 2 × 32-bit words.
pub const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;

// --- Budgets of a frame ---------------------------------------------------------------------

/// The most sub-triangles one mesh's reference grid may have; denser grids are coarsened (and
/// the frame report's `reference_grid` says so). 16.7 M triangles take about 1 s a frame on
/// lavapipe.
pub const REFERENCE_TRIANGLE_BUDGET: u64 = 1 << 24;
/// The most sub-triangles all of a frame's reference grids may have together: each of the
/// frame's reference draws gets an equal share (at most [`REFERENCE_TRIANGLE_BUDGET`]) and is
/// coarsened to it, so a scene of many reference objects costs about 2 s a frame on lavapipe,
/// not minutes. The frame report's `reference_grid` shows the steps wanted and used.
pub const SCENE_REFERENCE_TRIANGLE_BUDGET: u64 = 1 << 25;
/// The most passes one frame times: a split view times two passes a strip (its picture and its
/// records) besides the rest.
pub const MAX_TIMED_PASSES: u32 = 48;
/// The most draws a frame may have for the G-buffer: its draw field is the draw's index + 1 in
/// 16 bits (`gbuffer_pack` in `shaders/visibility.wgsl`). A frame with more takes the forward
/// path (the visibility buffer's draw field has 32 bits).
pub const GBUFFER_MAX_DRAWS: usize = 0xFFFF;
/// The storage buffers `cs_shade_visibility` binds: the draws' entries, the tile lists, the
/// mesh's vertices and indices, and the object slots (for each pixel's transform).
pub const VISIBILITY_STORAGE_BUFFERS: u32 = 5;
/// The most triangle instances a frame hands the compute raster under `--raster auto`
/// (`crate::compute::raster`): each of its 16×16 tiles reads every visible triangle's bounds, so
/// past a few thousand the hardware pass is faster (`docs/gpu-timings.md`, "The compute raster").
pub const COMPUTE_RASTER_MAX_TRIANGLES: u64 = 4096;
/// Dynamic uniform offsets must be multiples of this on every backend we target: one object
/// block a slot.
pub const OBJECT_UNIFORM_STRIDE: u64 = 256;

// --- Loop bounds of the shaders -------------------------------------------------------------

/// The largest layer count any loop runs (a compile-time loop bound in WGSL).
pub const MAX_LAYERS: u32 = 256;
/// The largest refinement count any loop runs.
pub const MAX_REFINE_STEPS: u32 = 16;
/// The largest cone-step count any loop runs.
pub const MAX_CONE_STEPS: u32 = 64;
/// The most iterations of the exact tracer's traversal (`shaders/exact.wgsl`): a ray crossing n
/// cells of the height map takes at most about 2·n + 2·levels of them, so 1024 covers a ray
/// across 500 cells (a 1024² map at s = 0.04 seen from 5° above).
pub const MAX_TRACE_STEPS: u32 = 1024;
/// The largest self-shadow sample count any loop runs.
pub const MAX_SHADOW_STEPS: u32 = 64;
/// The default grazing guard: views flatter than about 87° are marched as if at that angle.
pub const MIN_VIEW_COS: f32 = 0.05;

// --- Value ranges of what reaches the GPU ---------------------------------------------------

/// The largest magnitude of a world or object coordinate that reaches the GPU: camera and light
/// positions, and every element of a model matrix (a scale or translation of a million). Beyond
/// it f32 positions are spaced more than 0.06 apart and relief depths of a few hundredths vanish.
pub const MAX_COORDINATE: f32 = 1e6;
/// The farthest far plane: the diagonal of the `±MAX_COORDINATE` cube is 3.5·10⁶, so a camera
/// anywhere in it still sees everything else.
pub const MAX_FAR: f32 = 1e7;
/// The nearest near plane; closer ones leave no depth precision at all (and 0 none to divide by).
pub const MIN_NEAR: f32 = 1e-6;
/// The narrowest vertical field of view, in radians (about 0.06°); the widest is `π − MIN_FOV_Y`.
pub const MIN_FOV_Y: f32 = 1e-3;
/// The largest light colour channel, ambient strength, base colour channel or specular
/// strength: HDR intensities, but nothing near f32's overflow once multiplied together.
pub const MAX_INTENSITY: f32 = 1e3;
/// The largest Blinn–Phong exponent (OBJ `Ns` files stop at 1000). `pow` is `exp2(y·log2 x)` on
/// GPUs, so an infinite exponent at `n·h = 1` would be `0·∞ = NaN`.
pub const MAX_SPECULAR_EXPONENT: f32 = 1e4;
/// The largest `|s|` and `|b|`, in UV units: a relief a hundred textures deep, the deepest the
/// stability suite exercises. Deeper ones only overflow the marches' UV arithmetic.
pub const MAX_SCALE: f32 = 100.0;
/// The largest `|u|` or `|v|` of a mesh's UV bounds: ten times the far-away tiled floor's 10⁷.
pub const MAX_UV: f32 = 1e8;
/// The most reference-grid steps per triangle side (`DisplacedGrid::steps_for` caps there too;
/// exact in f32).
pub const MAX_GRID_STEPS: u32 = 65_535;

/// `value` made safe for a uniform: NaN becomes `nan`, a subnormal becomes 0 (GPUs flush them to
/// zero anyway; doing it here makes the CPU's view agree with the GPU's), and the rest is clamped
/// to `[min, max]`, so ±∞ land on the bounds. `nan` is returned as given.
pub fn clamp_finite(value: f32, nan: f32, min: f32, max: f32) -> f32 {
    if value.is_nan() {
        return nan;
    }
    let value = if value.is_subnormal() { 0.0 } else { value };
    value.clamp(min, max)
}
