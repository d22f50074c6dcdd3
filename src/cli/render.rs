//! `relief render`: draws a scene file (or an OBJ) headless and writes `frame.png` with
//! `frame.json` — the passes that ran, the pipeline variants, the draws and the GPU time of
//! each pass — so a scene can be checked and measured without a window.

use std::path::PathBuf;

use std::io::Write as _;

use anyhow::Context as _;
use clap::Args;
use relief_render::path_choice::PathRequest;
use relief_render::{GpuContext, OFFSCREEN_FORMAT, OffscreenTarget};

/// Arguments of `relief render`.
#[derive(Args)]
pub struct RenderArgs {
    /// A scene file (`.toml`, see docs/scenes.md) or an OBJ file.
    pub input: PathBuf,
    /// Folder for frame.png and frame.json (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "640x480", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Frames drawn (GPU times are the median over them; the last one is saved).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..=10_000))]
    pub frames: u32,
    /// The shading path: forward, compute, or auto (measure both once here).
    #[arg(long, default_value = "forward", value_parser = super::path_parser())]
    pub path: PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = super::ATTRIBUTES_HELP)]
    pub attributes: relief_render::compute_path::Attributes,
    /// Which raster writes the compute path's visibility buffer: auto (the compute raster for
    /// frames of few triangles), hardware or compute.
    #[arg(long, default_value = "auto")]
    pub raster: relief_render::compute_path::RasterChoice,
}

/// Runs `relief render`.
pub fn run(args: &RenderArgs) -> anyhow::Result<()> {
    let is_obj = args
        .input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("obj"))
        || relief_mesh::is_gltf(&args.input);
    // Check the input before starting the GPU: a typo should not cost an adapter start-up.
    let scene = if is_obj {
        None
    } else {
        Some(relief_app::scene_file::load(&args.input)?)
    };
    let gpu = GpuContext::headless()?;
    let choice = args.path.resolve(&gpu, args.size)?;
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    app.renderer.set_path_choice(&choice, args.attributes);
    app.renderer.set_compute_raster(args.raster);
    let attributes = choice.attributes_or(args.attributes);
    let mut warnings = Vec::new();
    let kind = if scene.is_some() {
        relief_app::FileKind::Scene
    } else {
        relief_app::FileKind::Obj
    };
    let bar = super::progress::LoadBar::new();
    let opened = app.open_with_progress(&args.input, kind, &mut |p| bar.report(p));
    drop(bar);
    match opened {
        Ok(relief_app::Opened::Scene(report)) => warnings = report.warnings,
        Ok(relief_app::Opened::Obj(_)) => {}
        Err(error) if scene.is_some() => return Err(error.into()),
        Err(error) => {
            return Err(
                anyhow::Error::from(error).context(format!("loading {}", args.input.display()))
            );
        }
    }
    app.update(0.0);
    let draws = relief_app::systems::extract_system(&app.world, &app.settings)
        .draws
        .len();
    let target = OffscreenTarget::new(&app.gpu, args.size.0, args.size.1)?;
    let mut timings = Vec::with_capacity(args.frames as usize);
    let started = std::time::Instant::now();
    let mut pixels = None;
    for _ in 0..args.frames {
        let (frame, times) = relief_app::headless::render_to_pixels(&mut app, &target)?;
        timings.push(times);
        pixels = Some(frame);
    }
    let wall_ms = started.elapsed().as_secs_f64() * 1000.0 / f64::from(args.frames);
    let report = app.last_report().clone();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let png = args.out.join("frame.png");
    let json_path = args.out.join("frame.json");
    // Every file the scene read (the scene, its OBJ and MTL files, its textures) is an input.
    let mut inputs: Vec<&std::path::Path> = vec![&args.input];
    inputs.extend(app.source_files().iter().map(std::path::PathBuf::as_path));
    for file in [&png, &json_path] {
        super::output::ensure_not_an_input(file, &inputs)?;
        super::output::writable_target(file)?;
    }
    if let Some(pixels) = &pixels {
        let image = image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba.clone())
            .context("the frame does not match its size")?;
        super::output::save_image(
            &image::DynamicImage::ImageRgba8(image),
            &png,
            image::ImageFormat::Png,
        )?;
    }
    let mut gpu_ms = serde_json::Map::new();
    for pass in &report.passes {
        let mut times: Vec<f64> = timings
            .iter()
            .filter_map(|frame| frame.iter().find(|t| &t.pass == pass))
            .map(|t| t.milliseconds)
            .collect();
        times.sort_by(f64::total_cmp);
        if let Some(median) = times.get(times.len() / 2) {
            gpu_ms.insert(pass.clone(), serde_json::json!(median));
        }
    }
    let variants: Vec<serde_json::Value> = report
        .variants
        .iter()
        .map(|key| {
            serde_json::json!({
                "method": key.method.id(),
                "layout": format!("{:?}", key.layout),
                "effects": key.effects.ids(),
                // Where its draws were shaded: `auto` may leave methods that do not march forward.
                "path": app.renderer.path_of(key.method).id(),
            })
        })
        .collect();
    let json = serde_json::json!({
        "input": args.input.display().to_string(),
        "size": [args.size.0, args.size.1],
        "frames": args.frames,
        "path": format!("{:?}", choice.path),
        "path_reason": choice.reason,
        "compute_scope": choice.scope.id(),
        // The compute path's raster attributes as asked for (or as `auto` measured faster), and
        // why the device cannot run the visibility buffer where it cannot (the passes say which
        // ran).
        "attributes": attributes.id(),
        "raster": args.raster.id(),
        "visibility_unavailable": app.renderer.visibility_unavailable(),
        "draws": draws,
        "passes": report.passes,
        "culled": report.culled,
        // Which raster wrote the visibility buffer (compute path only).
        "raster_used": report.raster.map(|r| r.id()),
        "variants": variants,
        "degraded": report.degraded.iter().map(|f| serde_json::json!({
            "requested": f.requested.id(),
            "used": f.used.id(),
            "why": f.why.to_string(),
        })).collect::<Vec<_>>(),
        // The compute path's dispatches, one per batch: over the tiles its draws cover, or over
        // its bounds; and the draws they shade.
        "compute_tiles": serde_json::json!({
            "listed": report.compute_tiles.listed,
            "by_bounds": report.compute_tiles.by_bounds,
            "capacity": report.compute_tiles.capacity,
            "draws": report.compute_tiles.draws,
        }),
        "auto": relief_app::plan::auto_json(&app),
        "gpu_ms": gpu_ms,
        "wall_ms_per_frame": wall_ms,
        "warnings": warnings,
    });
    let text = serde_json::to_string_pretty(&json)? + "\n";
    super::output::write_atomic(&json_path, |writer| {
        writer.write_all(text.as_bytes())?;
        Ok(())
    })?;
    // Warnings were logged by the load already (stderr, at the default log level).
    super::output::print(&format!(
        "{}: {draws} draws, {} variants, passes {}; wrote {} and {}\n",
        args.input.display(),
        report.variants.len(),
        report.passes.join(" → "),
        png.display(),
        json_path.display()
    ))
}
