//! `relief bench-scene`: CPU time per frame of scenes of many cubes with mixed methods, split
//! into extract (ECS → `FrameScene`), prepare (the renderer's per-frame resolution of draws and
//! the frame graph) and record (encoding the passes), with the draw calls per frame.
//!
//! The scene goes through the scene-file path users take: a field of cubes written as a TOML
//! scene (one object per method, each a grid of instances, the methods interleaved column by
//! column), loaded with [`relief_app::App::load_scene`]. The GPU's work is kept out of the
//! figures: each frame is submitted, its CPU stages are timed, and only then does the bench
//! wait for the GPU (untimed), so lavapipe's rasteriser threads do not run during the measured
//! part of the next frame on a small machine.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::Args;
use relief_material::ShadingMethod;
use relief_render::{FrameTarget, GpuContext, OFFSCREEN_FORMAT, OffscreenTarget, TimingReadback};

/// The methods a bench scene cycles through by default: every surface method (the reference is
/// a GPU-geometry benchmark of its own, its displaced grid dwarfs any CPU cost).
pub const DEFAULT_METHODS: [ShadingMethod; 6] = [
    ShadingMethod::Flat,
    ShadingMethod::NormalMapped,
    ShadingMethod::ParallaxOffset,
    ShadingMethod::Occlusion,
    ShadingMethod::Relief,
    ShadingMethod::Cone,
];

/// Arguments of `relief bench-scene`.
#[derive(Args)]
pub struct BenchSceneArgs {
    /// Scene sizes to measure, in cubes (each from 1 to the scene limit, 10,000).
    #[arg(long, value_delimiter = ',', default_value = "100,1000,10000")]
    pub objects: Vec<u64>,
    /// Frames measured per scene (after the warm-up).
    #[arg(long, default_value_t = 60, value_parser = clap::value_parser!(u32).range(1..=100_000))]
    pub frames: u32,
    /// Frames drawn first and not measured (pipelines, textures, buffers settle).
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(0..=10_000))]
    pub warmup: u32,
    /// Frame size, WIDTHxHEIGHT (small: the bench measures the CPU, not the rasteriser).
    #[arg(long, default_value = "256x256", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Methods the cubes cycle through, column by column (comma-separated method ids).
    #[arg(long, value_delimiter = ',', value_parser = super::method_parser(),
          default_value = "flat,normal_mapped,parallax_offset,occlusion,relief,cone")]
    pub methods: Vec<ShadingMethod>,
    /// Spin every cube, so every object's transform changes every frame (nothing can be reused
    /// from the previous frame); the animation step itself is not timed.
    #[arg(long)]
    pub moving: bool,
    /// Write the figures as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// The shading path: forward, compute, or auto (measure both once here). On the compute
    /// path the table counts its shading dispatches too (one per batch of instanced draws).
    #[arg(long, default_value = "forward", value_parser = super::path_parser())]
    pub path: relief_render::path_choice::PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = super::ATTRIBUTES_HELP)]
    pub attributes: relief_render::compute_path::Attributes,
}

/// Statistics of one CPU stage over the measured frames, in milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct Stat {
    /// The median frame.
    pub median: f64,
    /// The 90th percentile.
    pub p90: f64,
    /// The mean.
    pub mean: f64,
}

impl Stat {
    /// The statistics of `samples` (all zero for none).
    pub fn of(samples: &[f64]) -> Self {
        if samples.is_empty() {
            return Self::default();
        }
        let mut sorted = samples.to_vec();
        sorted.sort_by(f64::total_cmp);
        let at = |q: f64| sorted[((sorted.len() - 1) as f64 * q).round() as usize];
        Self {
            median: at(0.5),
            p90: at(0.9),
            mean: sorted.iter().sum::<f64>() / sorted.len() as f64,
        }
    }
}

/// What one scene size measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SceneFigures {
    /// Cubes in the scene.
    pub objects: usize,
    /// Draw items the extract system produced per frame.
    pub draws: usize,
    /// Draw calls the renderer recorded per frame.
    pub draw_calls: usize,
    /// The compute path's shading dispatches per frame (0 on the forward path).
    pub dispatches: usize,
    /// Distinct pipeline variants the frame used.
    pub variants: usize,
    /// Frames measured.
    pub frames: usize,
    /// ECS → `FrameScene`.
    pub extract_ms: Stat,
    /// The renderer's per-frame preparation (draws, uniforms, graph compile, transients).
    pub prepare_ms: Stat,
    /// Encoding the passes.
    pub record_ms: Stat,
    /// `queue.submit` and timing collection.
    pub submit_ms: Stat,
    /// extract + prepare + record + submit, per frame.
    pub total_ms: Stat,
    /// Wall time of the whole `Renderer::render` call as the caller sees it.
    pub render_call_ms: Stat,
}

/// A scene file of `objects` unit cubes in a square-ish field (rows × columns with rows the
/// largest divisor of `objects` not above its square root), the columns cycling through
/// `methods`: one scene object per method, each a grid of instances, so the file stays a few
/// lines at any size. Every cube shares the bundled rock material.
pub fn field_scene(objects: u64, methods: &[ShadingMethod]) -> String {
    let objects = objects.max(1);
    let methods = if methods.is_empty() {
        &DEFAULT_METHODS[..]
    } else {
        methods
    };
    let rows = (1..=objects.isqrt())
        .rev()
        .find(|&r| objects.is_multiple_of(r))
        .unwrap_or(1);
    let columns = objects / rows;
    let spacing = 1.5_f64;
    let x0 = -(columns as f64 - 1.0) * spacing / 2.0;
    let stride = methods.len() as u64;
    let mut text = format!(
        "# {objects} cubes, {rows} rows × {columns} columns cycling through {} methods \
         (written by `relief bench-scene`).\nambient = 0.1\ncamera = \"auto\"\n\n\
         [[lights]]\nposition = [3.0, 8.0, 4.0]\nintensity = 1.2\n",
        methods.len()
    );
    for (index, method) in methods.iter().enumerate() {
        let index = index as u64;
        if index >= columns {
            break;
        }
        // Columns index, index + stride, … carry this method.
        let count = (columns - index).div_ceil(stride);
        let first = x0 + index as f64 * spacing;
        let centre = first + (count as f64 - 1.0) * stride as f64 * spacing / 2.0;
        text.push_str(&format!(
            "\n[[objects]]\nshape = \"cube\"\ntranslation = [{centre}, 0.0, 0.0]\n\
             rotation = [0.0, 30.0, 0.0]\nmaterial = {{ method = \"{}\" }}\n\
             instances = {{ grid = [{count}, 1, {rows}], spacing = [{}, 0.0, {spacing}] }}\n",
            method.id(),
            stride as f64 * spacing
        ));
    }
    text
}

/// Writes [`field_scene`] to `dir/field_<objects>.toml` and returns its path.
pub fn write_field_scene(
    dir: &Path,
    objects: u64,
    methods: &[ShadingMethod],
) -> anyhow::Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join(format!("field_{objects}.toml"));
    std::fs::write(&path, field_scene(objects, methods))
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// Draws the app's scene `warmup + frames` times into `target` and measures the CPU stages of
/// the last `frames`. Each frame: extract, render (its stages timed inside the renderer), then an
/// untimed wait for the GPU.
pub fn measure(
    app: &mut relief_app::App,
    target: &OffscreenTarget,
    warmup: u32,
    frames: u32,
    moving: bool,
) -> anyhow::Result<SceneFigures> {
    if moving {
        let entities: Vec<_> = app
            .world
            .iter()
            .filter(|entity| entity.has::<relief_app::Renderable>())
            .map(|entity| entity.entity())
            .collect();
        for entity in entities {
            app.world
                .insert_one(
                    entity,
                    relief_app::Spin {
                        axis: glam::Vec3::Y,
                        radians_per_second: 1.0,
                    },
                )
                .context("spinning the cubes")?;
        }
    }
    // Blocking readback would wait for the GPU inside `render`, in the measured part.
    app.renderer.set_timing_readback(TimingReadback::Latest);
    app.update(0.0);
    let mut stages: [Vec<f64>; 6] = Default::default();
    let mut figures = SceneFigures {
        objects: app.world.query::<&relief_app::Renderable>().iter().count(),
        draws: 0,
        draw_calls: 0,
        dispatches: 0,
        variants: 0,
        frames: frames as usize,
        extract_ms: Stat::default(),
        prepare_ms: Stat::default(),
        record_ms: Stat::default(),
        submit_ms: Stat::default(),
        total_ms: Stat::default(),
        render_call_ms: Stat::default(),
    };
    for frame in 0..warmup + frames {
        if moving {
            app.update(1.0 / 60.0);
        }
        let started = std::time::Instant::now();
        let scene = relief_app::systems::extract_system(&app.world, &app.settings);
        let extract_ms = started.elapsed().as_secs_f64() * 1000.0;
        let call = std::time::Instant::now();
        let report = app.renderer.render(
            &app.gpu,
            &scene,
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        let render_call_ms = call.elapsed().as_secs_f64() * 1000.0;
        app.gpu.wait_idle()?;
        if frame < warmup {
            continue;
        }
        figures.draws = scene.draws.len();
        figures.draw_calls = report.draw_calls;
        figures.dispatches = report.compute_tiles.listed + report.compute_tiles.by_bounds;
        figures.variants = report.variants.len();
        let cpu = report.cpu;
        for (samples, value) in stages.iter_mut().zip([
            extract_ms,
            cpu.prepare_ms,
            cpu.record_ms,
            cpu.submit_ms,
            extract_ms + cpu.total_ms(),
            render_call_ms,
        ]) {
            samples.push(value);
        }
    }
    let [extract, prepare, record, submit, total, call] = &stages;
    figures.extract_ms = Stat::of(extract);
    figures.prepare_ms = Stat::of(prepare);
    figures.record_ms = Stat::of(record);
    figures.submit_ms = Stat::of(submit);
    figures.total_ms = Stat::of(total);
    figures.render_call_ms = Stat::of(call);
    Ok(figures)
}

/// Runs `relief bench-scene`.
pub fn run(args: &BenchSceneArgs) -> anyhow::Result<()> {
    let limit = relief_app::scene_file::MAX_INSTANCES;
    if let Some(&bad) = args.objects.iter().find(|&&n| n == 0 || n > limit) {
        anyhow::bail!("--objects {bad}: each scene size must be from 1 to {limit} cubes");
    }
    let frames = u64::from(args.warmup) + u64::from(args.frames);
    let runs: Vec<(u64, u64)> = args.objects.iter().map(|&n| (frames, n)).collect();
    super::reference_work::check("bench-scene", &runs, &args.methods)?;
    if let Some(path) = &args.json {
        // Refused now, not after the measurements.
        super::output::writable_target(path)?;
    }
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_description();
    let choice = args.path.resolve(&gpu, args.size)?;
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    app.renderer.set_path_choice(&choice, args.attributes);
    let shading = match choice.path {
        relief_render::method::ShadingPath::Forward => "forward path".to_owned(),
        relief_render::method::ShadingPath::Compute => {
            format!("compute path ({})", app.renderer.runnable_attributes())
        }
    };
    let target = OffscreenTarget::new(&app.gpu, args.size.0, args.size.1)?;
    let dir = tempfile::Builder::new()
        .prefix("relief-bench-scene-")
        .tempdir()
        .context("creating a folder for the generated scenes")?;
    let profile = if cfg!(debug_assertions) {
        "debug"
    } else {
        "release"
    };
    let mut text = format!(
        "{adapter}; {profile} build; {shading}; {}x{} target; {} warm-up + {} measured frames; {}; methods {}\n\
         CPU ms per frame, median (p90)\n\n\
         | objects | draw calls | dispatches | variants | extract | prepare | record | submit | total | total/object |\n\
         |---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        args.size.0,
        args.size.1,
        args.warmup,
        args.frames,
        if args.moving {
            "every cube spinning"
        } else {
            "static cubes"
        },
        args.methods
            .iter()
            .map(|m| m.id())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let mut results = Vec::new();
    for &objects in &args.objects {
        let scene = write_field_scene(dir.path(), objects, &args.methods)?;
        app.open(&scene)
            .with_context(|| format!("loading the {objects}-cube scene"))?;
        let figures = measure(&mut app, &target, args.warmup, args.frames, args.moving)?;
        let cell = |s: Stat| format!("{:.3} ({:.3})", s.median, s.p90);
        text.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} µs |\n",
            figures.objects,
            figures.draw_calls,
            figures.dispatches,
            figures.variants,
            cell(figures.extract_ms),
            cell(figures.prepare_ms),
            cell(figures.record_ms),
            cell(figures.submit_ms),
            cell(figures.total_ms),
            figures.total_ms.median * 1000.0 / figures.objects.max(1) as f64,
        ));
        results.push(figures);
    }
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "adapter": adapter,
            "profile": profile,
            "path": shading,
            "size": [args.size.0, args.size.1],
            "warmup": args.warmup,
            "frames": args.frames,
            "moving": args.moving,
            "methods": args.methods.iter().map(|m| m.id()).collect::<Vec<_>>(),
            "results": results,
        });
        super::output::write_atomic(path, |writer| {
            use std::io::Write as _;
            writeln!(writer, "{}", serde_json::to_string_pretty(&json)?)?;
            Ok(())
        })?;
        text.push_str(&format!("\nwrote {}\n", path.display()));
    }
    super::output::print(&text)
}
