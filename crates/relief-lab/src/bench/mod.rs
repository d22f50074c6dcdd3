//! The sweep (what `relief bench` runs): what accuracy costs in time. Every method × step
//! setting × elevation × height map is drawn by the probe machinery ([`crate::probe`]) and
//! measured twice: its GPU time (all
//! passes of the frame, over several frames) and its error against the true-displacement
//! reference at the same view (UV error in texels, the lit image's FLIP and PSNR, loop steps).
//!
//! The results become the texts of `results.csv`, `results.json` and `report.md` (the cheapest
//! setting under each error threshold, in sentences; [`report`]) and one Pareto plot per
//! elevation ([`plot`]); the caller writes them. Options and errors name the `relief bench`
//! flags they come from, so a message reads the same from the command line and from code.

pub mod floor;
pub mod plot;
pub mod report;

use std::path::PathBuf;

use relief_material::{HeightConvention, MaterialError, ParallaxParams, ShadingMethod};
use relief_render::method::{Param, ShadingPath};
use relief_render::path_choice::PathChoice;
use relief_render::{GpuContext, Pixels, RenderError};
use serde::Serialize;

use crate::probe::{ErrorStats, ProbeImage, ProbeMaterial, ProbeView, Prober, StepStats, uv_error};

/// The azimuth every view is taken from: off the face's edges (as `examples/accuracy.rs` does), so
/// no method is favoured by rays running along texel rows.
pub const AZIMUTH: f32 = 20.0;

/// Pixels inside the silhouette skipped by the UV error: parallax cannot move silhouettes, so
/// the border would measure coverage rather than the method.
pub const MARGIN: u32 = 2;

/// The PSNR reported for identical images, where the true value is infinite.
pub const PSNR_CAP: f64 = 100.0;

/// The median UV errors (texels) the report finds the cheapest setting under.
pub const THRESHOLDS: [f64; 3] = [1.0, 0.5, 0.25];

/// What can go wrong setting up or running a sweep; the messages name the flag at fault.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BenchError {
    /// A method id that is not in the method table.
    #[error("--methods: unknown method `{id}` (known: all, {known})")]
    UnknownMethod {
        /// The id given.
        id: String,
        /// The table's ids, comma-separated.
        known: String,
    },
    /// A list option that holds nothing.
    #[error("{0}: the list is empty")]
    EmptyList(&'static str),
    /// A step setting beyond the shaders' loop bound.
    #[error(
        "--steps: {steps} is outside 1 to {max} (the shaders' loop bound{})",
        if *.cones { " for cone steps" } else { "" }
    )]
    StepsOutOfRange {
        /// The setting.
        steps: u32,
        /// The bound.
        max: u32,
        /// Whether the bound is the cone steps' (a cone method is swept).
        cones: bool,
    },
    /// An elevation outside (0°, 90°].
    #[error("--elevations: {0} is not a number of degrees above 0 and at most 90")]
    Elevation(f32),
    /// A height map that is not a file.
    #[error("--heights: {} does not exist or is not a file", .0.display())]
    MissingHeight(PathBuf),
    /// A relief depth that is not a positive number the shaders take.
    #[error("--scale must be a number above 0 and at most {MAX_SCALE}, not {0}")]
    Scale(f32),
    /// Timed frames outside 1 to [`MAX_FRAMES`].
    #[error("--frames must be from 1 to {MAX_FRAMES}, not {0}")]
    Frames(u32),
    /// Warm-up frames above [`MAX_FRAMES`].
    #[error("--warmup must be from 0 to {MAX_FRAMES}, not {0}")]
    Warmup(u32),
    /// An image too small to leave pixels inside the face's silhouette, or larger than the
    /// largest texture.
    #[error("--size {0}x{1}: each side must be from {MIN_SIDE} to {MAX_SIDE} pixels")]
    Size(u32, u32),
    /// A height map that could not be read.
    #[error("reading {}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: MaterialError,
    },
    /// Drawing or reading back failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A case drew no timed frame.
    #[error("no frame was drawn")]
    NoFrame,
}

/// The sweep as asked for, before it is checked; `None` takes the default (or the `quick`
/// default) each field names.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepOptions {
    /// Methods by id, comma-separated, or `all`; the reference and `normal_mapped` are always
    /// added.
    pub methods: String,
    /// Step settings [default: 4,8,16,32,64; quick: 8,32].
    pub steps: Option<Vec<u32>>,
    /// Elevations in degrees [default: 90,60,45,30,15,5; quick: 90,45].
    pub elevations: Option<Vec<f32>>,
    /// Height maps (at least one).
    pub heights: Vec<HeightSpec>,
    /// Relief depth `s` (b = −s).
    pub scale: f32,
    /// Image size [default: 256×256; quick: 128×128].
    pub size: Option<(u32, u32)>,
    /// Timed frames per case [default: 20; quick: 3].
    pub frames: Option<u32>,
    /// Untimed frames before them [default: 3; quick: 1].
    pub warmup: Option<u32>,
    /// What the compute path's raster pass keeps.
    pub attributes: relief_render::compute_path::Attributes,
    /// What writes the compute path's visibility buffer.
    pub raster: relief_render::compute_path::RasterChoice,
    /// The short sweep's defaults.
    pub quick: bool,
}

/// One height map of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightSpec {
    /// The file.
    pub path: PathBuf,
    /// Height or depth map.
    pub convention: HeightConvention,
}

/// The sweep, validated.
#[derive(Clone, Debug, PartialEq)]
pub struct Sweep {
    /// Methods measured (the reference first).
    pub methods: Vec<ShadingMethod>,
    /// Step settings.
    pub steps: Vec<u32>,
    /// Elevations, degrees.
    pub elevations: Vec<f32>,
    /// Height maps.
    pub heights: Vec<HeightSpec>,
    /// `s`.
    pub scale: f32,
    /// Image size.
    pub size: (u32, u32),
    /// Timed frames.
    pub frames: u32,
    /// Warm-up frames.
    pub warmup: u32,
    /// What the compute path's raster pass keeps (the forward path ignores it).
    pub attributes: relief_render::compute_path::Attributes,
    /// What writes the compute path's visibility buffer (the forward path ignores it).
    pub raster: relief_render::compute_path::RasterChoice,
}

/// The most timed or warm-up frames a case takes (as `relief render`'s `--frames`).
pub const MAX_FRAMES: u32 = 10_000;
/// The deepest relief the shaders take (`|s| ≤ 1000` UV units, docs/methods.md).
pub const MAX_SCALE: f32 = 1000.0;
/// The smallest image side: the UV error counts pixels 2 inside the face's silhouette, and a
/// smaller image has none, so its error would be empty.
pub const MIN_SIDE: u32 = 16;
/// The largest image side: wgpu's default maximum texture size.
pub const MAX_SIDE: u32 = 8192;

/// How a method takes the sweep's step settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepKind {
    /// Max layers of the linear search.
    Layers,
    /// Cone steps (the layer floor stays at its default).
    ConeSteps,
    /// No step count: one row.
    None,
}

impl StepKind {
    /// How `method` takes steps, read from the method table's parameters.
    pub fn of(method: ShadingMethod) -> Self {
        let params = relief_render::method::spec(method).params;
        if params.contains(&Param::ConeSteps) {
            Self::ConeSteps
        } else if params.contains(&Param::MaxLayers) {
            Self::Layers
        } else {
            Self::None
        }
    }
}

/// Parses `--methods`: `all` or comma-separated ids; the reference and `normal_mapped` are added
/// first when missing, duplicates dropped.
pub fn parse_methods(text: &str) -> Result<Vec<ShadingMethod>, BenchError> {
    let mut methods = vec![ShadingMethod::Reference, ShadingMethod::NormalMapped];
    if text.trim() == "all" {
        methods.extend(ShadingMethod::ALL.iter().copied());
    } else {
        for id in text.split(',').map(str::trim) {
            let method = ShadingMethod::from_id(id).ok_or_else(|| {
                let known: Vec<&str> = ShadingMethod::ALL.iter().map(|m| m.id()).collect();
                BenchError::UnknownMethod {
                    id: id.to_owned(),
                    known: known.join(", "),
                }
            })?;
            methods.push(method);
        }
    }
    let mut unique = Vec::new();
    for method in methods {
        if !unique.contains(&method) {
            unique.push(method);
        }
    }
    Ok(unique)
}

/// Parses one `--heights` entry, `FILE` or `FILE:depth`.
pub fn parse_height(text: &str) -> HeightSpec {
    match text.strip_suffix(":depth") {
        Some(path) => HeightSpec {
            path: PathBuf::from(path),
            convention: HeightConvention::Depth,
        },
        None => HeightSpec {
            path: PathBuf::from(text),
            convention: HeightConvention::Height,
        },
    }
}

impl Sweep {
    /// The sweep `options` ask for, or an error naming the bad flag.
    pub fn new(options: &SweepOptions) -> Result<Self, BenchError> {
        let quick = options.quick;
        let methods = parse_methods(&options.methods)?;
        let mut steps = options.steps.clone().unwrap_or_else(|| {
            if quick {
                vec![8, 32]
            } else {
                vec![4, 8, 16, 32, 64]
            }
        });
        // Ascending and once each: the plot's lines and the report's rows follow the step order.
        steps.sort_unstable();
        steps.dedup();
        if steps.is_empty() {
            return Err(BenchError::EmptyList("--steps"));
        }
        let cones = methods
            .iter()
            .any(|&m| StepKind::of(m) == StepKind::ConeSteps);
        let max = if cones {
            relief_render::uniforms::MAX_CONE_STEPS
        } else {
            relief_render::uniforms::MAX_LAYERS
        };
        if let Some(&steps) = steps.iter().find(|n| !(1..=max).contains(*n)) {
            return Err(BenchError::StepsOutOfRange { steps, max, cones });
        }
        let elevations = options.elevations.clone().unwrap_or_else(|| {
            if quick {
                vec![90.0, 45.0]
            } else {
                vec![90.0, 60.0, 45.0, 30.0, 15.0, 5.0]
            }
        });
        if elevations.is_empty() {
            return Err(BenchError::EmptyList("--elevations"));
        }
        if let Some(&e) = elevations
            .iter()
            .find(|e| !(e.is_finite() && **e > 0.0 && **e <= 90.0))
        {
            return Err(BenchError::Elevation(e));
        }
        if options.heights.is_empty() {
            return Err(BenchError::EmptyList("--heights"));
        }
        if let Some(height) = options.heights.iter().find(|h| !h.path.is_file()) {
            return Err(BenchError::MissingHeight(height.path.clone()));
        }
        if !(options.scale.is_finite() && options.scale > 0.0 && options.scale <= MAX_SCALE) {
            return Err(BenchError::Scale(options.scale));
        }
        let frames = options.frames.unwrap_or(if quick { 3 } else { 20 });
        if !(1..=MAX_FRAMES).contains(&frames) {
            return Err(BenchError::Frames(frames));
        }
        let warmup = options.warmup.unwrap_or(if quick { 1 } else { 3 });
        if warmup > MAX_FRAMES {
            return Err(BenchError::Warmup(warmup));
        }
        let size = options
            .size
            .unwrap_or(if quick { (128, 128) } else { (256, 256) });
        if ![size.0, size.1]
            .iter()
            .all(|side| (MIN_SIDE..=MAX_SIDE).contains(side))
        {
            return Err(BenchError::Size(size.0, size.1));
        }
        Ok(Self {
            methods,
            steps,
            elevations,
            heights: options.heights.clone(),
            scale: options.scale,
            size,
            frames,
            warmup,
            attributes: options.attributes,
            raster: options.raster,
        })
    }

    /// The step settings `method` is measured at (`None`: one row without a count).
    pub fn settings(&self, method: ShadingMethod) -> Vec<Option<u32>> {
        match StepKind::of(method) {
            StepKind::None => vec![None],
            _ => self.steps.iter().map(|&n| Some(n)).collect(),
        }
    }

    /// Cases in the whole sweep.
    pub fn case_count(&self) -> usize {
        let per_view: usize = self.methods.iter().map(|&m| self.settings(m).len()).sum();
        per_view * self.elevations.len() * self.heights.len()
    }
}

/// One measured case: one row of `results.csv`.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Case {
    /// Method id.
    pub method: String,
    /// The step setting (max layers or cone steps); `None` for methods without one.
    pub steps: Option<u32>,
    /// Degrees above the face.
    pub elevation: f32,
    /// Degrees around the normal.
    pub azimuth: f32,
    /// The height map's file name.
    pub height_map: String,
    /// Median GPU time of the frame's passes, ms (`None` without timestamp queries).
    pub gpu_ms_median: Option<f64>,
    /// 5th percentile.
    pub gpu_ms_p5: Option<f64>,
    /// 95th percentile.
    pub gpu_ms_p95: Option<f64>,
    /// Median GPU time of each pass on its own, ms, in the frame's order: the surface pass
    /// forward; the raster pass (`visibility` or `gbuffer`), `shade` and `copy` on the compute
    /// path (empty without timestamp queries). Medians of each pass, so they need not add up to
    /// [`Case::gpu_ms_median`] exactly.
    pub gpu_pass_ms_median: Vec<(String, f64)>,
    /// Median UV error against the reference, texels (`None` when no interior pixel overlaps).
    pub uv_err_median: Option<f64>,
    /// 95th percentile.
    pub uv_err_p95: Option<f64>,
    /// Largest.
    pub uv_err_max: Option<f64>,
    /// Pixels the UV error was taken over.
    pub uv_err_pixels: usize,
    /// Mean FLIP error of the lit image against the reference's.
    pub flip_mean: f64,
    /// 95th percentile of the FLIP error.
    pub flip_p95: f64,
    /// PSNR of the lit image (RGB, 8-bit) in dB, capped at [`PSNR_CAP`] for identical images.
    pub psnr: f64,
    /// Mean loop iterations per covered pixel.
    pub steps_mean: Option<f64>,
    /// 95th percentile of them.
    pub steps_p95: Option<u32>,
    /// On the compute path, the visibility pass's milliseconds over its floor across the pixels
    /// the probe covers ([`Results::raster_floor_ms`] times the coverage): 1 is the hardware
    /// pass's floor; the compute raster runs below it.
    pub raster_floor_ratio: Option<f64>,
}

/// The reference against itself at twice the grid density: how converged the truth is.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Convergence {
    /// The height map's file name.
    pub height_map: String,
    /// Degrees above the face.
    pub elevation: f32,
    /// Grid steps per triangle side at density 1.
    pub grid_steps: u32,
    /// Grid steps at density 2.
    pub fine_grid_steps: u32,
    /// UV error of density 1 against density 2, texels.
    pub uv_err: Option<ErrorStats>,
}

/// The machine the sweep ran on.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Machine {
    /// Adapter description.
    pub adapter: String,
    /// Driver and its version.
    pub driver: String,
    /// Graphics API backend.
    pub backend: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The day of the sweep, `YYYY-MM-DD` (UTC).
    pub date: String,
    /// The shading path.
    pub path: String,
    /// The compute path's raster attributes that ran (`gbuffer` or `visibility`, the probes'
    /// record of their passes); `None` on the forward path.
    pub attributes: Option<String>,
    /// On the compute path, which methods it shaded (`every`, or `marching` where `--path auto`
    /// measured those that do not march faster forward and drew them there).
    pub compute_scope: Option<String>,
    /// Timed frames per case.
    pub frames: u32,
    /// Warm-up frames per case.
    pub warmup: u32,
    /// `s` (b = −s).
    pub scale: f32,
}

impl Machine {
    /// The path as the report and the plots name it: `forward`, or `compute (visibility)`.
    pub fn path_label(&self) -> String {
        match (&self.attributes, self.compute_scope.as_deref()) {
            (Some(attributes), Some("marching")) => {
                format!(
                    "{} ({attributes}; methods that do not march forward)",
                    self.path
                )
            }
            (Some(attributes), _) => format!("{} ({attributes})", self.path),
            (None, _) => self.path.clone(),
        }
    }
}

/// Everything `results.json` holds.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct Results {
    /// Where it ran.
    pub machine: Machine,
    /// The reference's convergence per elevation and map.
    pub reference_convergence: Vec<Convergence>,
    /// Every case.
    pub cases: Vec<Case>,
    /// On the compute path, the raster floor of the sweep's frame size: a frame-covering
    /// triangle writing 8-byte ids (`crate::raster_floor`), median GPU ms.
    pub raster_floor_ms: Option<f64>,
    /// FLIP error maps (magma colour map) of each method's shaded image against the
    /// reference's, at the elevation nearest 45° and each method's largest step setting: file
    /// name and image. Not part of the JSON.
    #[serde(skip)]
    pub flip_maps: Vec<(String, image::RgbImage)>,
}

/// The probe view of `method` at `steps` and `elevation`.
pub fn view(
    sweep: &Sweep,
    method: ShadingMethod,
    steps: Option<u32>,
    elevation: f32,
    path: ShadingPath,
) -> ProbeView {
    let mut view = ProbeView::new(method, sweep.scale, elevation);
    view.params = ParallaxParams::with_scale_bias(sweep.scale, -sweep.scale);
    match (StepKind::of(method), steps) {
        (StepKind::Layers, Some(n)) => view.params = view.params.with_steps(n),
        (StepKind::ConeSteps, Some(n)) => view.params.cone_steps = n,
        _ => {}
    }
    view.azimuth = AZIMUTH;
    view.size = sweep.size;
    view.path = path;
    view.attributes = sweep.attributes;
    view.raster = sweep.raster;
    view
}

/// The value at quantile `q` of sorted `values` (nearest rank, as [`ErrorStats`] does).
fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    (!sorted.is_empty()).then(|| sorted[((sorted.len() - 1) as f64 * q).round() as usize])
}

/// The shaded-image error of `test` against `truth`.
pub struct ImageError {
    /// FLIP mean.
    pub flip_mean: f64,
    /// FLIP 95th percentile.
    pub flip_p95: f64,
    /// PSNR in dB, capped so identical images stay finite.
    pub psnr: f64,
    /// The FLIP error per pixel in nv-flip's magma colour map (black: no visible difference).
    pub map: image::RgbImage,
}

/// FLIP (mean, 95th percentile and its map) and PSNR of `test` against `truth`, from one FLIP
/// evaluation.
pub fn image_error(truth: &relief_render::Pixels, test: &relief_render::Pixels) -> ImageError {
    let rgb = |p: &relief_render::Pixels| -> Vec<u8> {
        p.rgba
            .chunks_exact(4)
            .flat_map(|c| [c[0], c[1], c[2]])
            .collect()
    };
    let (a, b) = (rgb(truth), rgb(test));
    let error = nv_flip::flip(
        nv_flip::FlipImageRgb8::with_data(truth.width, truth.height, &a),
        nv_flip::FlipImageRgb8::with_data(test.width, test.height, &b),
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&error);
    let colour = error.apply_color_lut(&nv_flip::magma_lut());
    let map = image::RgbImage::from_raw(colour.width(), colour.height(), colour.to_vec())
        .unwrap_or_else(|| image::RgbImage::new(truth.width, truth.height));
    let squared: f64 = a
        .iter()
        .zip(&b)
        .map(|(&x, &y)| (f64::from(x) - f64::from(y)).powi(2))
        .sum();
    let mse = squared / a.len().max(1) as f64;
    let psnr = if mse > 0.0 {
        (10.0 * (255.0f64 * 255.0 / mse).log10()).min(PSNR_CAP)
    } else {
        PSNR_CAP
    };
    ImageError {
        flip_mean: f64::from(pool.mean()),
        flip_p95: f64::from(pool.get_percentile(0.95, false)),
        psnr,
        map,
    }
}

/// The timed frames of one case.
#[derive(Clone)]
struct Timed {
    /// Each frame's GPU ms, sorted.
    times: Vec<f64>,
    /// Each pass's median GPU ms, in the frame's order.
    passes: Vec<(String, f64)>,
}

/// Draws `view` `warmup + frames` times; the timed frames' GPU ms, and the last probe.
fn timed(
    prober: &mut Prober,
    view: &ProbeView,
    sweep: &Sweep,
) -> Result<(Timed, ProbeImage), BenchError> {
    for _ in 0..sweep.warmup {
        prober.probe(view)?;
    }
    let mut times = Vec::new();
    let mut passes: Vec<(String, Vec<f64>)> = Vec::new();
    let mut last = None;
    for _ in 0..sweep.frames {
        let probe = prober.probe(view)?;
        times.extend(probe.setup.gpu_ms);
        for (pass, ms) in &probe.setup.gpu_passes {
            match passes.iter_mut().find(|(name, _)| name == pass) {
                Some((_, all)) => all.push(*ms),
                None => passes.push((pass.clone(), vec![*ms])),
            }
        }
        last = Some(probe);
    }
    times.sort_by(f64::total_cmp);
    let passes = passes
        .into_iter()
        .filter_map(|(pass, mut all)| {
            all.sort_by(f64::total_cmp);
            quantile(&all, 0.5).map(|ms| (pass, ms))
        })
        .collect();
    // `frames` is at least 1 (checked in `Sweep::new`).
    let last = last.ok_or(BenchError::NoFrame)?;
    Ok((Timed { times, passes }, last))
}

/// The visibility pass of `passes` over `floor_ms` (the whole frame's) times the share of a
/// `size` frame that `loops` counted as covered.
fn raster_ratio(
    floor_ms: Option<f64>,
    passes: &[(String, f64)],
    loops: Option<StepStats>,
    size: (u32, u32),
) -> Option<f64> {
    let pass = passes
        .iter()
        .find(|(name, _)| name == relief_render::compute_path::VISIBILITY_PASS)?;
    let coverage = loops?.count as f64 / (f64::from(size.0) * f64::from(size.1)).max(1.0);
    let floor = floor_ms? * coverage;
    (floor > 0.0).then(|| pass.1 / floor)
}

/// One finished case, as the sweep hands it to its caller's progress sink.
#[derive(Clone, Copy, Debug)]
pub struct CaseDone<'a> {
    /// Cases finished, this one included.
    pub done: usize,
    /// Cases in the sweep.
    pub total: usize,
    /// The case.
    pub case: &'a Case,
}

impl CaseDone<'_> {
    /// The progress line `relief bench` prints to stderr for it.
    pub fn line(&self) -> String {
        let case = self.case;
        let raster = case
            .raster_floor_ratio
            .map_or_else(String::new, |r| format!(", visibility/floor {r:.2}"));
        format!(
            "[{}/{}] {} {} {}° {}: {} ms ({}{raster}), UV error median {} texels, FLIP {:.4}",
            self.done,
            self.total,
            case.method,
            case.steps.map_or_else(|| "-".to_owned(), |n| n.to_string()),
            case.elevation,
            case.height_map,
            report::fmt(case.gpu_ms_median, 3),
            report::pass_list(&case.gpu_pass_ms_median),
            report::fmt(case.uv_err_median, 3),
            case.flip_mean,
        )
    }
}

/// The machine `gpu` is, as the results name it, before any case ran.
fn machine(sweep: &Sweep, gpu: &GpuContext, choice: &PathChoice) -> Machine {
    let info = gpu.adapter.get_info();
    Machine {
        adapter: gpu.adapter_description(),
        driver: format!("{} {}", info.driver, info.driver_info)
            .trim()
            .to_owned(),
        backend: format!("{:?}", info.backend),
        width: sweep.size.0,
        height: sweep.size.1,
        date: report::today(),
        path: choice.path.id().to_owned(),
        attributes: None,
        compute_scope: (choice.path == ShadingPath::Compute).then(|| choice.scope.id().to_owned()),
        frames: sweep.frames,
        warmup: sweep.warmup,
        scale: sweep.scale,
    }
}

/// The reference at one view: the truth every case of the view is measured against.
struct Truth {
    times: Timed,
    probe: ProbeImage,
    shaded: Pixels,
}

/// One height map being swept: its prober and what identifies its cases.
struct MapRun<'a> {
    prober: Prober,
    /// The map's file name.
    name: String,
    /// Its larger side in texels: the unit of the UV errors.
    texels: u32,
    sweep: &'a Sweep,
    choice: &'a PathChoice,
    /// [`Results::raster_floor_ms`].
    raster_floor: Option<f64>,
}

/// What the sweep has gathered so far, and where its progress goes.
struct Gathered<'a> {
    results: Results,
    done: usize,
    total: usize,
    /// The swept elevation nearest 45°, where the FLIP maps are drawn.
    heat_elevation: f32,
    progress: &'a mut dyn FnMut(CaseDone<'_>),
}

impl MapRun<'_> {
    /// The reference at `elevation`, and its convergence against twice the grid density.
    fn truth(&mut self, elevation: f32) -> Result<(Truth, Convergence), BenchError> {
        let reference = ShadingMethod::Reference;
        let path = self.choice.path_of(reference);
        let truth_view = view(self.sweep, reference, None, elevation, path);
        let (times, probe) = timed(&mut self.prober, &truth_view, self.sweep)?;
        let shaded = self.prober.shaded(&truth_view)?;
        let mut fine_view = truth_view;
        fine_view.params.grid_density = 2.0;
        let fine = self.prober.probe(&fine_view)?;
        let convergence = Convergence {
            height_map: self.name.clone(),
            elevation,
            grid_steps: probe.setup.grid_steps,
            fine_grid_steps: fine.setup.grid_steps,
            uv_err: uv_error(&probe, &fine, self.texels, MARGIN),
        };
        Ok((
            Truth {
                times,
                probe,
                shaded,
            },
            convergence,
        ))
    }

    /// Measures `method` at `steps` and `elevation` against `truth`; its FLIP map comes back
    /// where `keep_map` asks for it.
    fn case(
        &mut self,
        truth: &Truth,
        (method, steps, elevation): (ShadingMethod, Option<u32>, f32),
        machine: &mut Machine,
        keep_map: bool,
    ) -> Result<(Case, Option<(String, image::RgbImage)>), BenchError> {
        // Each method on the path the choice gives it (`auto` may draw those that do not march
        // forward; each case's record names its path).
        let case_view = view(
            self.sweep,
            method,
            steps,
            elevation,
            self.choice.path_of(method),
        );
        // The reference row is the truth compared with itself: a check that the error pipeline
        // reads zero where nothing differs.
        let (times, probe, shaded) = if method == ShadingMethod::Reference {
            (
                truth.times.clone(),
                truth.probe.clone(),
                truth.shaded.clone(),
            )
        } else {
            let (times, probe) = timed(&mut self.prober, &case_view, self.sweep)?;
            // What the raster pass kept, as the frames ran it (a device without primitive_index
            // keeps the G-buffer when the visibility buffer was asked for; the reference always
            // draws forward).
            machine.attributes = machine
                .attributes
                .take()
                .or_else(|| probe.setup.attributes.clone());
            let shaded = self.prober.shaded(&case_view)?;
            (times, probe, shaded)
        };
        let uv = uv_error(&probe, &truth.probe, self.texels, MARGIN);
        let ImageError {
            flip_mean,
            flip_p95,
            psnr,
            map,
        } = image_error(&truth.shaded, &shaded);
        let map = keep_map.then(|| {
            let stem = std::path::Path::new(&self.name)
                .file_stem()
                .map_or_else(|| "map".to_owned(), |s| s.to_string_lossy().into_owned());
            (format!("flip-{stem}-{}-{elevation}.png", method.id()), map)
        });
        let loops = StepStats::of(&self.prober.steps(&case_view)?);
        let case = Case {
            method: method.id().to_owned(),
            steps,
            elevation,
            azimuth: AZIMUTH,
            height_map: self.name.clone(),
            gpu_ms_median: quantile(&times.times, 0.5),
            gpu_ms_p5: quantile(&times.times, 0.05),
            gpu_ms_p95: quantile(&times.times, 0.95),
            gpu_pass_ms_median: times.passes.clone(),
            uv_err_median: uv.map(|s| s.median),
            uv_err_p95: uv.map(|s| s.p95),
            uv_err_max: uv.map(|s| s.max),
            uv_err_pixels: uv.map_or(0, |s| s.count),
            flip_mean,
            flip_p95,
            psnr,
            steps_mean: loops.map(|s| s.mean),
            steps_p95: loops.map(|s| s.p95),
            raster_floor_ratio: raster_ratio(
                self.raster_floor,
                &times.passes,
                loops,
                self.sweep.size,
            ),
        };
        Ok((case, map))
    }

    /// Every method and setting at `elevation`, gathered into `into`.
    fn elevation(&mut self, elevation: f32, into: &mut Gathered<'_>) -> Result<(), BenchError> {
        let (truth, convergence) = self.truth(elevation)?;
        into.results.reference_convergence.push(convergence);
        for &method in &self.sweep.methods {
            let settings = self.sweep.settings(method);
            for &steps in &settings {
                let keep_map = elevation == into.heat_elevation
                    && settings.last() == Some(&steps)
                    && method != ShadingMethod::Reference;
                let (case, map) = self.case(
                    &truth,
                    (method, steps, elevation),
                    &mut into.results.machine,
                    keep_map,
                )?;
                into.results.flip_maps.extend(map);
                into.done += 1;
                (into.progress)(CaseDone {
                    done: into.done,
                    total: into.total,
                    case: &case,
                });
                into.results.cases.push(case);
            }
        }
        Ok(())
    }
}

/// Runs the sweep on `gpu` (and fresh contexts for further maps), handing each finished case to
/// `progress`.
pub fn measure(
    sweep: &Sweep,
    gpu: GpuContext,
    choice: &PathChoice,
    progress: &mut dyn FnMut(CaseDone<'_>),
) -> Result<Results, BenchError> {
    let mut gathered = Gathered {
        results: Results {
            machine: machine(sweep, &gpu, choice),
            reference_convergence: Vec::new(),
            cases: Vec::new(),
            raster_floor_ms: None,
            flip_maps: Vec::new(),
        },
        done: 0,
        total: sweep.case_count(),
        heat_elevation: sweep
            .elevations
            .iter()
            .copied()
            .min_by(|a, b| (a - 45.0).abs().total_cmp(&(b - 45.0).abs()))
            .unwrap_or(45.0),
        progress,
    };
    // The floor the visibility pass is read against, once per sweep (one size).
    if choice.path == ShadingPath::Compute {
        gathered.results.raster_floor_ms = crate::raster_floor::raster_floor(&gpu, sweep.size, 9)?
            .and_then(|floor| floor.ms(crate::raster_floor::FloorPass::Id64));
    }
    let raster_floor = gathered.results.raster_floor_ms;
    let mut gpu = Some(gpu);
    for height in &sweep.heights {
        let material = ProbeMaterial::load(&height.path, None, sweep.scale, height.convention)
            .map_err(|source| BenchError::Read {
                path: height.path.clone(),
                source,
            })?;
        let texels = material.heights.width.max(material.heights.height);
        let name = height.path.file_name().map_or_else(
            || height.path.display().to_string(),
            |n| n.to_string_lossy().into_owned(),
        );
        let context = match gpu.take() {
            Some(gpu) => gpu,
            None => GpuContext::headless()?,
        };
        let mut run = MapRun {
            prober: Prober::new(context, material)?,
            name,
            texels,
            sweep,
            choice,
            raster_floor,
        };
        for &elevation in &sweep.elevations {
            run.elevation(elevation, &mut gathered)?;
        }
    }
    Ok(gathered.results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_always_include_the_reference_and_the_baseline_once() {
        let methods = parse_methods("occlusion, reference,occlusion").expect("valid ids");
        assert_eq!(
            methods,
            vec![
                ShadingMethod::Reference,
                ShadingMethod::NormalMapped,
                ShadingMethod::Occlusion
            ]
        );
        let all = parse_methods("all").expect("all");
        assert_eq!(all.len(), ShadingMethod::ALL.len());
        let error = parse_methods("occlusion,pom").expect_err("pom is no id");
        assert!(error.to_string().contains("`pom`"), "{error}");
    }

    #[test]
    fn steps_map_to_each_methods_own_count() {
        let sweep = Sweep {
            methods: vec![ShadingMethod::Cone],
            steps: vec![8],
            elevations: vec![45.0],
            heights: Vec::new(),
            scale: 0.04,
            size: (16, 16),
            frames: 1,
            warmup: 0,
            attributes: relief_render::compute_path::Attributes::Visibility,
            raster: Default::default(),
        };
        let path = ShadingPath::Forward;
        let cone = view(&sweep, ShadingMethod::Cone, Some(8), 45.0, path);
        assert_eq!(cone.params.cone_steps, 8);
        assert_eq!(cone.params.max_layers, ParallaxParams::DEFAULT_MAX_LAYERS);
        assert_eq!(
            cone.attributes,
            relief_render::compute_path::Attributes::Visibility
        );
        let relief = view(&sweep, ShadingMethod::Relief, Some(8), 45.0, path);
        assert_eq!(relief.params.max_layers, 8);
        assert_eq!(relief.params.cone_steps, ParallaxParams::DEFAULT_CONE_STEPS);
        assert_eq!(sweep.settings(ShadingMethod::Flat), vec![None]);
        assert_eq!(sweep.settings(ShadingMethod::Reference), vec![None]);
        assert_eq!(sweep.settings(ShadingMethod::Steep), vec![Some(8)]);
        assert_eq!(StepKind::of(ShadingMethod::ConeRelief), StepKind::ConeSteps);
        assert_eq!(StepKind::of(ShadingMethod::ParallaxOffset), StepKind::None);
    }

    #[test]
    fn counts_sizes_and_scales_outside_their_bounds_are_refused_before_any_work() {
        let file = tempfile_height();
        let options = |f: &dyn Fn(&mut SweepOptions)| {
            let mut o = SweepOptions {
                methods: "occlusion".into(),
                steps: Some(vec![8]),
                elevations: Some(vec![45.0]),
                heights: vec![HeightSpec {
                    path: file.clone(),
                    convention: relief_material::HeightConvention::Height,
                }],
                scale: 0.04,
                size: None,
                frames: None,
                warmup: None,
                attributes: Default::default(),
                raster: Default::default(),
                quick: true,
            };
            f(&mut o);
            Sweep::new(&o).map(|_| ()).map_err(|e| e.to_string())
        };
        assert_eq!(options(&|_| {}), Ok(()));
        let refused = [
            (options(&|o| o.frames = Some(4_000_000_000)), "--frames"),
            (options(&|o| o.frames = Some(0)), "--frames"),
            (options(&|o| o.warmup = Some(4_000_000_000)), "--warmup"),
            (options(&|o| o.size = Some((1, 1))), "--size 1x1"),
            (
                options(&|o| o.size = Some((100_000, 64))),
                "--size 100000x64",
            ),
            (options(&|o| o.scale = 1e30), "--scale"),
            (options(&|o| o.scale = f32::NAN), "--scale"),
        ];
        for (result, flag) in refused {
            let message = result.expect_err(flag);
            assert!(message.contains(flag), "{message}");
        }
    }

    /// A small height map on disk (the sweep checks that its files exist).
    fn tempfile_height() -> std::path::PathBuf {
        let path =
            std::env::temp_dir().join(format!("relief-bench-bounds-{}.png", std::process::id()));
        image::GrayImage::from_pixel(4, 4, image::Luma([128]))
            .save(&path)
            .expect("a height map");
        path
    }
}
