//! `relief plan`: what the renderer builds and runs for a scene — the shading path and why, the
//! passes in order and those left out, the pipeline variants, the textures uploaded and the
//! frame's transient targets, each with its reason and GPU memory — measured by drawing one frame
//! headless (`relief_app::plan` builds and words it). `--json` prints the same as one object.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use relief_app::scenes::DemoAssets;
use relief_material::{Effects, ShadingMethod};
use relief_render::path_choice::PathRequest;
use relief_render::{FrameTarget, GpuContext, OFFSCREEN_FORMAT, OffscreenTarget};

/// Arguments of `relief plan`.
#[derive(Args)]
pub struct PlanArgs {
    /// A scene file (`.toml`, docs/scenes.md), an OBJ or a glTF file (default: the bundled rock
    /// cube).
    pub input: Option<PathBuf>,
    /// An OBJ file (the older spelling of the positional argument).
    #[arg(long, conflicts_with = "input")]
    pub obj: Option<PathBuf>,
    /// Folder with the demo's textures and cube OBJ.
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// Draw every object with this method (default: each object's own: the scene file's, or
    /// parallax_offset for an OBJ or the cube).
    #[arg(long, value_parser = super::method_parser())]
    pub method: Option<ShadingMethod>,
    /// Effects of every material without its own (self_shadow, silhouette, depth_offset).
    #[arg(long, default_value = "")]
    pub effects: Effects,
    /// The shading path: forward, compute, or auto (measure both once here).
    #[arg(long, default_value = "auto", value_parser = super::path_parser())]
    pub path: PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = super::ATTRIBUTES_HELP)]
    pub attributes: relief_render::compute_path::Attributes,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Print the plan as JSON (passes, pipelines, textures, transients, each with its reason, and
    /// gpu_bytes).
    #[arg(long)]
    pub json: bool,
}

/// Loads the input, draws one frame and describes what ran.
pub fn plan(args: &PlanArgs) -> anyhow::Result<relief_app::plan::Plan> {
    let input = args.input.as_ref().or(args.obj.as_ref());
    // Check a scene file before starting the GPU: a typo should not cost an adapter start-up.
    if let Some(path) = input
        && relief_app::FileKind::of(path)? == relief_app::FileKind::Scene
    {
        relief_app::scene_file::load(path)?;
    }
    let gpu = GpuContext::headless()?;
    let choice = args.path.resolve(&gpu, args.size)?;
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    // Path and effects before loading: loading compiles the pipelines they select.
    app.settings.effects = args.effects;
    app.renderer.set_path_choice(&choice, args.attributes);
    match input {
        Some(path) => {
            let bar = super::progress::LoadBar::new();
            let opened = relief_app::FileKind::of(path)
                .and_then(|kind| app.open_with_progress(path, kind, &mut |p| bar.report(p)));
            drop(bar);
            opened.with_context(|| format!("loading {}", path.display()))?;
        }
        None => {
            let assets = match &args.assets {
                Some(dir) => DemoAssets { dir: dir.clone() },
                None => DemoAssets::locate()?,
            };
            app.load_demo_cube(&assets)?;
        }
    }
    let at_load = app.renderer.pipeline_compiles();
    if let Some(method) = args.method {
        app.set_method(method);
    }
    app.update(0.0);
    let target = OffscreenTarget::new(&app.gpu, args.size.0, args.size.1)?;
    let report = app
        .render(
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?
        .clone();
    Ok(relief_app::plan::build(
        &app,
        &report,
        (choice.path, &choice.reason),
        args.size,
        at_load,
    ))
}

/// Runs `relief plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let plan = plan(args)?;
    let out = if args.json {
        serde_json::to_string_pretty(&plan)? + "\n"
    } else {
        relief_app::plan::text(&plan)
    };
    super::output::print(&out)
}
