//! `relief soak`: many frames of a mixed scene headless, the method switching every few frames
//! through the same path a method key takes, watching for leaks: resident memory (`VmRSS`) after
//! the warm-up and at the end, and the renderer's GPU allocations (transient textures, pipeline
//! compiles, texture uploads), which must not change after the warm-up.
//!
//! The scene is [`super::bench_scene::field_scene`]: cubes whose columns cycle through the
//! surface methods. Half the cubes are selected, so a switch applies to them (as a key does to
//! the selected objects) while the other half keep their own methods: every frame mixes methods.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use relief_material::ShadingMethod;
use relief_render::{FrameTarget, GpuContext, OFFSCREEN_FORMAT, OffscreenTarget, TimingReadback};

/// The largest growth of resident memory from the warm-up to the end the soak accepts.
pub const MAX_RSS_GROWTH: f64 = 0.05;

/// Arguments of `relief soak`.
#[derive(Args)]
pub struct SoakArgs {
    /// Frames drawn in all (the warm-up included).
    #[arg(long, default_value_t = 10_000, value_parser = clap::value_parser!(u64).range(1..=10_000_000))]
    pub frames: u64,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "256x256", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Frames between method switches.
    #[arg(long, default_value_t = 50, value_parser = clap::value_parser!(u64).range(1..))]
    pub switch_every: u64,
    /// Frames before the baseline is taken (default: one full cycle through the methods, so
    /// every variant has been drawn once).
    #[arg(long)]
    pub warmup: Option<u64>,
    /// Cubes in the scene.
    #[arg(long, default_value_t = 18, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    pub objects: u64,
    /// Methods switched through (and the scene's columns cycle through), comma-separated ids.
    #[arg(long, value_delimiter = ',', value_parser = super::method_parser(),
          default_value = "flat,normal_mapped,parallax_offset,occlusion,relief,cone")]
    pub methods: Vec<ShadingMethod>,
    /// Write the figures as JSON to this file.
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// The renderer's GPU-side allocations at one moment.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Allocations {
    /// Transient textures the frame graph allocated since the renderer was made.
    pub transient_textures: usize,
    /// Pipelines compiled since the renderer was made.
    pub pipeline_compiles: usize,
    /// Pipeline variants in the cache.
    pub pipeline_variants: usize,
    /// Textures uploaded, over all materials.
    pub texture_uploads: usize,
}

impl Allocations {
    /// The renderer's counts now.
    pub fn of(renderer: &relief_render::Renderer) -> Self {
        Self {
            transient_textures: renderer.transient_allocations(),
            pipeline_compiles: renderer.pipeline_compiles(),
            pipeline_variants: renderer.compiled_variants().len(),
            texture_uploads: renderer
                .material_ids()
                .into_iter()
                .map(|material| renderer.texture_upload_count(material))
                .sum(),
        }
    }
}

/// One sample of the soak.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Sample {
    /// Frames drawn so far.
    pub frame: u64,
    /// Resident memory, KiB.
    pub rss_kib: u64,
    /// The renderer's allocations.
    pub allocations: Allocations,
    /// Seconds since the soak started.
    pub seconds: f64,
}

/// This process's resident memory in KiB (`VmRSS` of `/proc/self/status`), or `None` where that
/// file does not exist (not Linux).
pub fn resident_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|line| line.strip_prefix("VmRSS:"))
        .and_then(|rest| rest.trim().trim_end_matches("kB").trim().parse().ok())
}

/// Writes the soak's field of `objects` cubes with `methods` into a fresh folder, opens it in
/// `app` and selects half the cubes; the folder lives as long as the returned handle.
fn load_field(
    app: &mut relief_app::App,
    objects: u64,
    methods: &[relief_material::ShadingMethod],
) -> anyhow::Result<tempfile::TempDir> {
    let dir = tempfile::Builder::new()
        .prefix("relief-soak-")
        .tempdir()
        .context("creating a folder for the generated scene")?;
    let scene = super::bench_scene::write_field_scene(dir.path(), objects, methods)?;
    app.open(&scene).context("loading the soak scene")?;
    let entities: Vec<_> = app
        .world
        .iter()
        .filter(|entity| entity.has::<relief_app::Renderable>())
        .map(|entity| entity.entity())
        .collect();
    for &entity in entities.iter().step_by(2) {
        app.world
            .insert_one(entity, relief_app::Selected)
            .context("selecting half the cubes")?;
    }
    Ok(dir)
}

/// Runs `relief soak`.
pub fn run(args: &SoakArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        resident_kib().is_some(),
        "the soak reads resident memory from /proc/self/status, which this system lacks"
    );
    let methods = if args.methods.is_empty() {
        super::bench_scene::DEFAULT_METHODS.to_vec()
    } else {
        args.methods.clone()
    };
    let warmup = warmup_frames(args, methods.len())?;
    super::reference_work::check("soak", &[(args.frames, args.objects)], &methods)?;
    if let Some(path) = &args.json {
        // Refused now, not after the frames.
        super::output::writable_target(path)?;
    }
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_description();
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    // A window's setting: blocking readback would make every frame wait for the GPU's times.
    app.renderer.set_timing_readback(TimingReadback::Latest);
    let _dir = load_field(&mut app, args.objects, &methods)?;
    let target = OffscreenTarget::new(&app.gpu, args.size.0, args.size.1)?;
    let started = std::time::Instant::now();
    let sample = |app: &relief_app::App, frame: u64| Sample {
        frame,
        rss_kib: resident_kib().unwrap_or(0),
        allocations: Allocations::of(&app.renderer),
        seconds: started.elapsed().as_secs_f64(),
    };
    let every = (args.frames / 20).max(1);
    let mut samples = Vec::new();
    let mut baseline = None;
    let mut switches = 0u64;
    let mut last_report = String::new();
    for frame in 0..args.frames {
        if frame > 0 && frame % args.switch_every == 0 {
            switches += 1;
            app.set_method(methods[(switches as usize) % methods.len()]);
        }
        app.update(1.0 / 60.0);
        let report = app.render(
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        if frame + 1 == args.frames {
            last_report = format!(
                "{} draw calls of {} variants, passes {}",
                report.draw_calls,
                report.variants.len(),
                report.passes.join(" → ")
            );
        }
        // Without a readback nothing waits for the GPU; this keeps the queue one frame deep.
        app.gpu.wait_idle()?;
        let drawn = frame + 1;
        if drawn == warmup {
            baseline = Some(sample(&app, drawn));
        }
        if drawn % every == 0 || drawn == args.frames {
            samples.push(sample(&app, drawn));
        }
    }
    // The last frame's pixels prove the frames drew something: pixels unlike the top-left
    // corner's, the background of the auto-framed field.
    let pixels = target.read(&app.gpu)?;
    let background: Vec<u8> = pixels.rgba.iter().take(3).copied().collect();
    let lit = pixels
        .rgba
        .chunks_exact(4)
        .filter(|p| p[..3] != background[..])
        .count();
    let end = sample(&app, args.frames);
    let baseline = baseline.unwrap_or(end);
    let growth = (end.rss_kib as f64 - baseline.rss_kib as f64) / baseline.rss_kib.max(1) as f64;
    let allocations_constant = end.allocations == baseline.allocations;
    let seconds = started.elapsed().as_secs_f64();
    let passed = growth < MAX_RSS_GROWTH && allocations_constant && lit > 0;
    let text = format!(
        "{adapter}; {}x{}; {} cubes; {} frames ({} warm-up), methods switched every {} frames ({switches} switches); {:.1} s ({:.2} ms a frame)\n\
         last frame: {last_report}; {lit} pixels unlike the background\n\
         resident memory: {} KiB after the warm-up, {} KiB at the end: {:+.2} % (limit {:.0} %)\n\
         GPU allocations after the warm-up: {:?}\n\
         GPU allocations at the end:        {:?} ({})\n\
         {}\n",
        args.size.0,
        args.size.1,
        app.world.query::<&relief_app::Renderable>().iter().count(),
        args.frames,
        warmup,
        args.switch_every,
        seconds,
        seconds * 1000.0 / args.frames as f64,
        baseline.rss_kib,
        end.rss_kib,
        growth * 100.0,
        MAX_RSS_GROWTH * 100.0,
        baseline.allocations,
        end.allocations,
        if allocations_constant {
            "constant"
        } else {
            "CHANGED"
        },
        if passed { "PASS" } else { "FAIL" },
    );
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "adapter": adapter,
            "size": [args.size.0, args.size.1],
            "frames": args.frames,
            "warmup": warmup,
            "switch_every": args.switch_every,
            "switches": switches,
            "methods": methods.iter().map(|m| m.id()).collect::<Vec<_>>(),
            "seconds": seconds,
            "baseline": baseline,
            "end": end,
            "rss_growth": growth,
            "allocations_constant": allocations_constant,
            "lit_pixels": lit,
            "passed": passed,
            "samples": samples,
        });
        super::output::write_atomic(path, |writer| {
            use std::io::Write as _;
            writeln!(writer, "{}", serde_json::to_string_pretty(&json)?)?;
            Ok(())
        })?;
    }
    super::output::print(&text)?;
    anyhow::ensure!(
        passed,
        "the soak failed: memory grew {:+.2} % (limit {:.0} %), allocations {}, {lit} lit pixels",
        growth * 100.0,
        MAX_RSS_GROWTH * 100.0,
        if allocations_constant {
            "constant"
        } else {
            "changed"
        }
    );
    Ok(())
}

/// The warm-up's frames: as asked, else one switch of every method, and always fewer than the
/// frames (the growth is measured between the end of the warm-up and the last frame: a warm-up
/// that takes every frame would pass having measured nothing).
fn warmup_frames(args: &SoakArgs, methods: usize) -> anyhow::Result<u64> {
    if let Some(warmup) = args.warmup {
        anyhow::ensure!(
            warmup < args.frames,
            "--warmup {warmup} must be fewer than --frames {}: the frames after the warm-up are what is measured",
            args.frames
        );
    }
    Ok(args
        .warmup
        .unwrap_or(args.switch_every * methods as u64)
        .min(args.frames.saturating_sub(1)))
}
