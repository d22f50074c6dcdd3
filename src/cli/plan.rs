//! `relief plan`: what the renderer builds and runs for a scene — the shading path and why, the
//! passes in order, the pipeline variants, the textures uploaded and the frame's transient
//! targets, with their GPU memory — measured by drawing one frame headless.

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
    /// An OBJ file to plan for (default: the bundled rock cube).
    #[arg(long)]
    pub obj: Option<PathBuf>,
    /// Folder with the demo's textures and cube OBJ.
    #[arg(long)]
    pub assets: Option<PathBuf>,
    /// The method every object is drawn with.
    #[arg(long, default_value = "parallax_offset", value_parser = super::method_parser())]
    pub method: ShadingMethod,
    /// Effects of every material (self_shadow, silhouette, depth_offset).
    #[arg(long, default_value = "")]
    pub effects: Effects,
    /// The shading path: forward, compute, or auto (measure both once here).
    #[arg(long, default_value = "auto", value_parser = super::path_parser())]
    pub path: PathRequest,
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = super::parse_size)]
    pub size: (u32, u32),
}

fn megabytes(bytes: u64) -> String {
    format!("{:.2} MB", bytes as f64 / (1024.0 * 1024.0))
}

/// Bytes per pixel of the frame's transient targets, by graph resource name.
fn transient_bytes(name: &str, size: (u32, u32)) -> Option<u64> {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let shadow = u64::from(relief_render::shadow::SHADOW_MAP_SIZE).pow(2);
    Some(match name {
        "depth" => pixels * 4,
        relief_render::compute_path::GBUFFER_A | relief_render::compute_path::GBUFFER_B => {
            pixels * 16
        }
        relief_render::compute_path::SHADED => pixels * 16,
        "shadow map" => shadow * 4,
        _ => return None,
    })
}

/// Runs `relief plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_description();
    let choice = args.path.resolve(&gpu)?;
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    // Path and effects before loading: loading compiles the pipelines they select.
    app.settings.effects = args.effects;
    app.renderer.set_shading_path(choice.path);
    match &args.obj {
        Some(path) => {
            app.load_obj(path)
                .with_context(|| format!("loading {}", path.display()))?;
        }
        None => {
            let assets = match &args.assets {
                Some(dir) => DemoAssets { dir: dir.clone() },
                None => DemoAssets::locate()?,
            };
            app.load_demo_cube(&assets)?;
        }
    }
    let precompiled = app.renderer.pipeline_compiles();
    app.set_method(args.method);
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
    let mut text = format!("adapter: {adapter}\npath: {}\n", choice.reason);
    let computed = report
        .passes
        .iter()
        .any(|p| p == relief_render::compute_path::GBUFFER_PASS);
    if choice.path == relief_render::method::ShadingPath::Compute && !computed {
        text.push_str("  (no draw's method runs on the compute path: every draw is forward)\n");
    }
    text.push_str(&format!("passes: {}\n", report.passes.join(" → ")));
    if !report.culled.is_empty() {
        text.push_str(&format!("culled: {}\n", report.culled.join(", ")));
    }
    text.push_str("pipeline variants:\n");
    for key in &report.variants {
        let effects = key.effects.ids();
        text.push_str(&format!(
            "  {} · {:?}{}\n",
            key.method.id(),
            key.layout,
            if effects.is_empty() {
                String::new()
            } else {
                format!(" · {}", effects.join(", "))
            }
        ));
    }
    for (requested, used) in &report.degraded {
        text.push_str(&format!(
            "  ({} drawn as {}: the mesh has no usable tangents)\n",
            requested.id(),
            used.id()
        ));
    }
    // What loading compiled: every variant a method key can switch to, so switching never
    // compiles (issue 8).
    let draws: Vec<_> = app
        .world
        .query::<&relief_app::Renderable>()
        .iter()
        .map(|r| (r.mesh, r.material))
        .collect();
    let switchable = app.renderer.switchable_variants(
        draws,
        relief_render::precompile::EffectVariants::CurrentAnd(app.settings.effects),
    );
    text.push_str(&format!(
        "precompiled when the scene loaded ({precompiled} pipelines; the frame compiled {} more):\n",
        app.renderer.pipeline_compiles() - precompiled
    ));
    for key in &switchable {
        let effects = key.effects.ids();
        text.push_str(&format!(
            "  {} · {:?}{}{}\n",
            key.method.id(),
            key.layout,
            if effects.is_empty() {
                String::new()
            } else {
                format!(" · {}", effects.join(", "))
            },
            if report.variants.contains(key) {
                " (drawn)"
            } else {
                ""
            }
        ));
    }
    let mut total = 0u64;
    text.push_str("textures uploaded:\n");
    for material in app.renderer.material_ids() {
        for (slot, bytes) in app.renderer.texture_memory(material) {
            total += bytes;
            text.push_str(&format!(
                "  material {material:?} {slot:?}: {}\n",
                megabytes(bytes)
            ));
        }
    }
    text.push_str("transient targets:\n");
    let mut names: Vec<&str> = vec!["depth"];
    if computed {
        names.extend([
            relief_render::compute_path::GBUFFER_A,
            relief_render::compute_path::GBUFFER_B,
            relief_render::compute_path::SHADED,
        ]);
    }
    if report.passes.iter().any(|p| p == "shadow") {
        names.push("shadow map");
    }
    for name in names {
        if let Some(bytes) = transient_bytes(name, args.size) {
            total += bytes;
            text.push_str(&format!("  {name}: {}\n", megabytes(bytes)));
        }
    }
    text.push_str(&format!("GPU memory of the plan: {}\n", megabytes(total)));
    super::output::print(&text)
}
