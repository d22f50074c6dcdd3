//! The tutorial's cube: a lit, rock-textured cube turning under a point light, shaded (a) flat,
//! (b) with normal mapping or (c) with normal mapping plus offset-limited parallax.
//!
//! `cargo run --release --example cube` opens a window (keys 1/2/3, click to cycle, drag to
//! orbit, wheel to zoom, Space pauses, F1 hides the overlay, Esc quits). Without a display, or
//! with `--headless`, it renders each mode to a PNG instead.

use std::path::PathBuf;

use anyhow::Context;
use clap::Parser;
use relief::app::headless::render_methods;
use relief::app::scenes::DemoAssets;
use relief::app::window::{WindowError, WindowOptions};
use relief::app::{App, load_keymap};
use relief::floor;
use relief::material::ShadingMethod;
use relief::render::compute_path::SHADE_PASS;
use relief::render::{GpuContext, OFFSCREEN_FORMAT};

#[derive(Parser)]
#[command(about = "The rock cube in the tutorial's three shading modes")]
struct Args {
    /// Render each mode to a PNG instead of opening a window.
    #[arg(long)]
    headless: bool,
    /// Folder for headless PNGs.
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// Image size (default 512x512) or initial window size (default 1024x720), WIDTHxHEIGHT.
    #[arg(long, value_parser = relief::cli::parse_size)]
    size: Option<(u32, u32)>,
    /// Draw this OBJ file (with its MTL materials) instead of the rock cube.
    #[arg(long)]
    obj: Option<PathBuf>,
    /// Folder with the demo's textures and cube OBJ (default: this repository's `assets/`).
    #[arg(long)]
    assets: Option<PathBuf>,
    /// A key map file whose bindings replace the defaults of the actions it lists.
    #[arg(long)]
    keymap: Option<PathBuf>,
    /// Frames rendered per mode in headless runs; GPU times are the median over them.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=relief::app::headless::MAX_FRAMES as i64))]
    frames: u32,
    /// Methods to render headless, comma-separated ids (default: every method).
    #[arg(long, value_delimiter = ',', value_parser = relief::cli::method_parser())]
    methods: Vec<ShadingMethod>,
    /// Effects of the cube's material, comma-separated: self_shadow, silhouette, depth_offset
    /// (each method runs those it supports; headless images are named cube_EFFECTS_METHOD.png).
    #[arg(long, default_value = "")]
    effects: relief::material::Effects,
    /// Shading path: forward (a fragment shader per pixel), compute (a thin raster pass,
    /// then the methods in a compute pass) or auto (measure both here once); the overlay says
    /// which and why.
    #[arg(long, default_value = "forward", value_parser = relief::cli::path_parser())]
    path: relief::render::path_choice::PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = relief::cli::ATTRIBUTES_HELP)]
    attributes: relief::render::compute_path::Attributes,
}

fn demo_assets(args: &Args) -> anyhow::Result<DemoAssets> {
    Ok(match args.assets.clone() {
        Some(dir) => DemoAssets { dir },
        None => DemoAssets::locate()?,
    })
}

fn load(app: &mut App, args: &Args) -> anyhow::Result<()> {
    match &args.obj {
        Some(path) => {
            let report = app
                .load_obj(path)
                .with_context(|| format!("loading {}", path.display()))?;
            println!("{report}");
        }
        None => app.load_demo_cube(&demo_assets(args)?)?,
    }
    Ok(())
}

fn run_headless(args: &Args) -> anyhow::Result<()> {
    let gpu = GpuContext::headless()?;
    println!("adapter: {}", gpu.adapter_description());
    let mut app = App::new(gpu, OFFSCREEN_FORMAT, load_keymap(args.keymap.as_deref())?)?;
    // Path and effects before loading: loading compiles the pipelines they select.
    app.settings.effects = args.effects;
    let size = args.size.unwrap_or((512, 512));
    let path = args.path.resolve(&app.gpu, size)?;
    println!("path: {}", path.reason);
    app.renderer.set_path_choice(&path, args.attributes);
    let asked = path.attributes_or(args.attributes);
    let attributes = app.renderer.runnable_attributes();
    if let Some(why) = app
        .renderer
        .visibility_unavailable()
        .filter(|_| attributes != asked)
    {
        println!("attributes: {attributes}, not {asked}: {why}");
    }
    if path.path == relief::render::method::ShadingPath::Compute {
        println!("attributes: {attributes}");
    }
    load(&mut app, args)?;
    let methods = if args.methods.is_empty() {
        ShadingMethod::ALL
    } else {
        &args.methods
    };
    let shots = render_methods(
        &mut app,
        methods,
        size,
        args.frames as usize,
        &args.out,
        &if args.effects.is_none() {
            "cube".to_owned()
        } else {
            format!("cube_{}", args.effects.ids().join("+"))
        },
    )?;
    let mut summary = Vec::new();
    for shot in &shots {
        let surface = shot.median_ms(relief::render::SURFACE_PASS);
        let time = surface.map_or_else(
            || "not timed (no timestamp queries)".to_owned(),
            |ms| format!("{ms:.3} ms"),
        );
        println!(
            "{:<40} {}  surface pass (median of {}): {time}",
            relief::render::method::spec(shot.method).label,
            shot.path.display(),
            shot.timings.len()
        );
        // Every pass's median: the compute path's G-buffer, shading and blit passes too.
        let mut passes = serde_json::Map::new();
        for timing in shot.timings.first().into_iter().flatten() {
            if let Some(ms) = shot.median_ms(&timing.pass) {
                passes.insert(timing.pass.clone(), serde_json::json!(ms));
            }
        }
        summary.push(serde_json::json!({
            "method": shot.method.id(),
            "image": shot.path,
            "surface_pass_median_ms": surface,
            "pass_median_ms": passes,
            "frames": shot.timings.len(),
        }));
    }
    let mut report = serde_json::json!({
        "adapter": app.gpu.adapter_description(),
        "path": path.path.id(),
        "path_reason": path.reason,
        "attributes": attributes.id(),
        "raster": app.renderer.compute_raster().id(),
        "size": [size.0, size.1],
        "methods": summary,
    });
    // What a frame-covering raster pass costs here with shaders that do nothing, per kind of
    // output: the floor the raster pass of either path is read against (docs/gpu-timings.md).
    let raster_floor = relief::lab::raster_floor::raster_floor(&app.gpu, size, 9)?;
    if let Some(floor) = &raster_floor {
        let listed: Vec<String> = floor
            .median_ms
            .iter()
            .map(|(id, ms)| format!("{id} {ms:.3} ms"))
            .collect();
        println!(
            "raster floor at {}x{}: {}",
            size.0,
            size.1,
            listed.join(", ")
        );
        report["raster_floor_ms"] = floor
            .median_ms
            .iter()
            .map(|(id, ms)| (id.clone(), serde_json::json!(ms)))
            .collect::<serde_json::Map<_, _>>()
            .into();
    }
    if path.path == relief::render::method::ShadingPath::Compute {
        compute_floors(
            &app,
            args,
            (methods, size),
            (&shots, raster_floor.as_ref()),
            &mut report,
        )?;
    }
    let report_path = args.out.join("timings.json");
    std::fs::write(&report_path, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("writing {}", report_path.display()))?;
    Ok(())
}

/// The compute path's two passes against their floors: the shade pass against the texel-fetch
/// floor of its counted fetches (`relief::floor`), the visibility pass against the raster floor
/// over the pixels the cube covers (its coverage from the same step counts).
fn compute_floors(
    app: &App,
    args: &Args,
    (methods, size): (&[ShadingMethod], (u32, u32)),
    (shots, raster_floor): (
        &[relief::app::headless::MethodShot],
        Option<&relief::lab::raster_floor::RasterFloor>,
    ),
    report: &mut serde_json::Value,
) -> anyhow::Result<()> {
    let calibration = relief::lab::calibrate::calibrate(&app.gpu, Default::default())?;
    let steps = floor::step_counts(app, &|app| load(app, args), methods, size)?;
    let shade: Vec<_> = shots
        .iter()
        .map(|shot| (shot.method, shot.median_ms(SHADE_PASS)))
        .collect();
    let floors = floor::method_floors(app, &calibration, size, &shade, &steps);
    println!(
        "texel rate: {:.3e} fetches/s ({} fetches in {:.3} ms, {})",
        calibration.texel_rate,
        calibration.fetches,
        calibration.gpu_ms,
        calibration.clock.id()
    );
    for f in &floors {
        println!(
            "{:<16} shade {:.3} ms, {:.1} fetches/pixel, floor {:.3} ms, ratio {:.2}",
            f.method, f.shade_ms, f.fetches_per_pixel, f.floor_ms, f.ratio
        );
    }
    report["calibration"] = serde_json::to_value(floor::CalibrationReport::from(&calibration))?;
    report["fetch_floor"] = serde_json::to_value(&floors)?;
    // The visibility buffer's ids are 8 bytes a pixel: the id64 floor, over the covered pixels.
    let mut ratios = Vec::new();
    for (shot, counts) in shots.iter().zip(&steps) {
        let covered = counts.iter().filter(|c| c.is_some()).count();
        let coverage = covered as f64 / counts.len().max(1) as f64;
        let pass_ms = shot.median_ms(relief::render::compute_path::VISIBILITY_PASS);
        let ratio = raster_floor.zip(pass_ms).and_then(|(floor, ms)| {
            floor.ratio(relief::lab::raster_floor::FloorPass::Id64, ms, coverage)
        });
        let Some(ratio) = ratio else { continue };
        let raster = shot.raster.map_or("", |r| r.id());
        println!(
            "{:<16} visibility {:.3} ms ({raster} raster) over {:.1} % of the frame, floor {:.3} ms, ratio {:.2}",
            shot.method.id(),
            ratio.pass_ms,
            ratio.coverage * 100.0,
            ratio.floor_ms,
            ratio.ratio
        );
        ratios.push(
            serde_json::json!({"method": shot.method.id(), "raster": raster, "ratio": ratio}),
        );
    }
    report["raster_floor_ratio"] = ratios.into();
    Ok(())
}

/// Warnings by default, relief's one-line notices about what it generates or measures, and not
/// the GL backend's EGL probe, which reports an error on every machine without a GL driver while
/// the Vulkan adapter serves (a GL failure that matters surfaces as relief's own "no adapter"
/// error; `RUST_LOG=wgpu_hal=warn` shows the probe's).
const DEFAULT_LOG: &str =
    "warn,relief_app::device_table=info,relief_app::assets=info,wgpu_hal::gles::egl=off";

fn main() -> anyhow::Result<()> {
    relief::cli::runtime::ensure_private_runtime_dir();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(DEFAULT_LOG)).init();
    let args = Args::parse();
    if args.headless {
        return run_headless(&args);
    }
    let options = WindowOptions {
        size: args.size.unwrap_or((1024, 720)),
        obj: args.obj.clone(),
        keymap: args.keymap.clone(),
        assets: args.assets.clone(),
        path: args.path,
    };
    match relief::app::window::run(options) {
        Err(WindowError::NoDisplay(reason)) => {
            eprintln!("No display is available ({reason}).");
            eprintln!(
                "Rendering each mode headless to {} instead.",
                args.out.display()
            );
            run_headless(&args)
        }
        other => other.map_err(Into::into),
    }
}
