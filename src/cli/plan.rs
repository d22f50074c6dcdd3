//! `relief plan`: what the renderer builds and runs for a scene — the shading path and why, the
//! passes in order and those left out, the pipeline variants, the textures uploaded and the
//! frame's transient targets, each with its reason and GPU memory — measured by drawing one frame
//! headless. `--json` prints the same as one object.

use std::path::PathBuf;

use anyhow::Context as _;
use clap::Args;
use relief_app::scenes::DemoAssets;
use relief_material::{Effects, ShadingMethod, TextureSlot};
use relief_render::method::{ShadingPath, spec};
use relief_render::path_choice::PathRequest;
use relief_render::{FrameTarget, GpuContext, OFFSCREEN_FORMAT, OffscreenTarget, VariantKey};
use serde::Serialize;

/// Arguments of `relief plan`.
#[derive(Args)]
pub struct PlanArgs {
    /// A scene file (`.toml`, docs/scenes.md) or an OBJ file (default: the bundled rock cube).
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
    /// Frame size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1280x720", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Print the plan as JSON (passes, pipelines, textures, transients, each with its reason, and
    /// gpu_bytes).
    #[arg(long)]
    pub json: bool,
}

/// The plan of one frame, as `--json` prints it.
#[derive(Debug, Serialize)]
pub struct Plan {
    /// The adapter it was measured on.
    pub adapter: String,
    /// Frame size in pixels.
    pub size: (u32, u32),
    /// The shading path and why.
    pub path: Reasoned,
    /// Passes in the order they run.
    pub passes: Vec<Reasoned>,
    /// Passes the renderer can plan but this frame does not need, and why.
    pub not_planned: Vec<Reasoned>,
    /// Every pipeline variant compiled when the scene loaded.
    pub pipelines: Vec<PipelineEntry>,
    /// The textures uploaded.
    pub textures: Vec<TextureEntry>,
    /// The frame's transient targets.
    pub transients: Vec<Sized>,
    /// Methods a draw asked for and could not run, the method used instead and why.
    pub fallbacks: Vec<Fallback>,
    /// What `method = "auto"` chose, per auto object.
    pub auto: Vec<serde_json::Value>,
    /// Pipelines compiled at load, and compiles the frame added (0 when precompiling works).
    pub compiles: Compiles,
    /// Textures and transients together, bytes.
    pub gpu_bytes: u64,
}

/// A name with its reason.
#[derive(Debug, Serialize)]
pub struct Reasoned {
    /// What.
    pub name: String,
    /// Why.
    pub reason: String,
}

/// A pipeline variant.
#[derive(Debug, Serialize)]
pub struct PipelineEntry {
    /// Method id.
    pub method: String,
    /// Vertex layout.
    pub layout: String,
    /// Effects compiled in.
    pub effects: Vec<String>,
    /// Whether this frame drew with it.
    pub drawn: bool,
    /// Why it exists.
    pub reason: String,
}

/// An uploaded texture.
#[derive(Debug, Serialize)]
pub struct TextureEntry {
    /// The material's label.
    pub material: String,
    /// Which slot.
    pub slot: String,
    /// Bytes, all mip levels.
    pub bytes: u64,
    /// The methods drawn with this material that sample it.
    pub reason: String,
}

/// A transient target.
#[derive(Debug, Serialize)]
pub struct Sized {
    /// Its graph name.
    pub name: String,
    /// Bytes.
    pub bytes: u64,
}

/// A method that could not run.
#[derive(Debug, Serialize)]
pub struct Fallback {
    /// Asked for.
    pub requested: String,
    /// Drawn instead.
    pub used: String,
    /// Why.
    pub why: String,
}

/// Pipeline compiles.
#[derive(Debug, Serialize)]
pub struct Compiles {
    /// At load.
    pub at_load: usize,
    /// During the frame.
    pub in_frame: usize,
}

fn megabytes(bytes: u64) -> String {
    format!("{:.2} MB", bytes as f64 / (1024.0 * 1024.0))
}

/// Bytes of the frame's transient targets, by graph resource name.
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

fn slot_id(slot: TextureSlot) -> &'static str {
    match slot {
        TextureSlot::Albedo => "albedo",
        TextureSlot::Normal => "normal",
        TextureSlot::Height => "height",
        TextureSlot::Cone => "cone",
    }
}

fn pass_reason(pass: &str, draws: usize, path_reason: &str) -> String {
    use relief_render::compute_path::{BLIT_PASS, GBUFFER_PASS, SHADE_PASS};
    match pass {
        "surface" => format!("draws the {draws} objects' forward variants"),
        "shadow" => {
            "the reference draws a self-shadowed material: its depth as the light sees it".into()
        }
        GBUFFER_PASS => format!("compute path ({path_reason}): the G-buffer of {draws} objects"),
        SHADE_PASS => "compute path: each method per pixel in a compute pass".into(),
        BLIT_PASS => "compute path: the compute pass's result into the frame's format".into(),
        "overlay" => "a window draws the overlay".into(),
        other => other.to_owned(),
    }
}

fn key_effects(key: &VariantKey) -> Vec<String> {
    key.effects
        .ids()
        .iter()
        .map(|id| (*id).to_owned())
        .collect()
}

/// Loads the input, draws one frame and describes what ran.
pub fn plan(args: &PlanArgs) -> anyhow::Result<Plan> {
    let input = args.input.as_ref().or(args.obj.as_ref());
    // Check a scene file before starting the GPU: a typo should not cost an adapter start-up.
    if let Some(path) = input
        && relief_app::FileKind::of(path)? == relief_app::FileKind::Scene
    {
        relief_app::scene_file::load(path)?;
    }
    let gpu = GpuContext::headless()?;
    let adapter = gpu.adapter_description();
    let choice = args.path.resolve(&gpu)?;
    let mut app = relief_app::App::new(gpu, OFFSCREEN_FORMAT, relief_app::load_keymap(None)?)?;
    // Path and effects before loading: loading compiles the pipelines they select.
    app.settings.effects = args.effects;
    app.renderer.set_shading_path(choice.path);
    match input {
        Some(path) => {
            app.open(path)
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
    let scene = relief_app::systems::extract_system(&app.world, &app.settings);

    let passes = report
        .passes
        .iter()
        .map(|pass| Reasoned {
            name: pass.clone(),
            reason: pass_reason(pass, scene.draws.len(), &choice.reason),
        })
        .collect();
    let ran = |name: &str| report.passes.iter().any(|p| p == name);
    let mut not_planned = vec![
        Reasoned {
            name: relief_render::views::REFERENCE_PASS.into(),
            reason: "only the compare views (V in the window) draw the reference's records".into(),
        },
        Reasoned {
            name: "overlay".into(),
            reason: "only a window draws the overlay".into(),
        },
    ];
    if !ran("shadow") {
        not_planned.push(Reasoned {
            name: "shadow".into(),
            reason:
                "no object is drawn as the reference with self-shadowing (the marching methods \
                     shadow from the height map, without a depth pass)"
                    .into(),
        });
    }
    if !ran(relief_render::compute_path::GBUFFER_PASS) {
        not_planned.push(Reasoned {
            name: "gbuffer, shade, blit".into(),
            reason: match choice.path {
                ShadingPath::Forward => choice.reason.clone(),
                ShadingPath::Compute => "no drawn method runs on the compute path".into(),
            },
        });
    }

    // Every variant a method key can switch to was compiled at load (issue 8).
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
    let mut pipelines: Vec<PipelineEntry> = report
        .variants
        .iter()
        .chain(
            switchable
                .iter()
                .filter(|key| !report.variants.contains(key)),
        )
        .map(|key| {
            let drawn = report.variants.contains(key);
            PipelineEntry {
                method: key.method.id().to_owned(),
                layout: format!("{:?}", key.layout),
                effects: key_effects(key),
                drawn,
                reason: if drawn {
                    let count = scene
                        .draws
                        .iter()
                        .filter(|draw| draw.method == key.method)
                        .count();
                    format!("{count} draws use it")
                } else {
                    format!(
                        "key {} switches to it; compiled at load so switching never stalls",
                        spec(key.method).key
                    )
                },
            }
        })
        .collect();
    pipelines
        .dedup_by(|a, b| a.method == b.method && a.layout == b.layout && a.effects == b.effects);

    let mut gpu_bytes = 0u64;
    let mut textures = Vec::new();
    for material in app.renderer.material_ids() {
        let label = app
            .renderer
            .material_textures(material)
            .map_or_else(|| format!("{material:?}"), |t| t.label().to_owned());
        let methods: Vec<ShadingMethod> = scene
            .draws
            .iter()
            .filter(|draw| draw.material == material)
            .map(|draw| draw.method)
            .collect();
        for (slot, bytes) in app.renderer.texture_memory(material) {
            gpu_bytes += bytes;
            let mut users: Vec<&str> = methods
                .iter()
                .filter(|m| spec(**m).textures.contains(&slot))
                .map(|m| m.id())
                .collect();
            users.sort_unstable();
            users.dedup();
            textures.push(TextureEntry {
                material: label.clone(),
                slot: slot_id(slot).to_owned(),
                bytes,
                reason: if users.is_empty() {
                    "uploaded by an earlier frame's method".into()
                } else {
                    format!("sampled by {}", users.join(", "))
                },
            });
        }
    }
    let mut names: Vec<&str> = vec!["depth"];
    if ran(relief_render::compute_path::GBUFFER_PASS) {
        names.extend([
            relief_render::compute_path::GBUFFER_A,
            relief_render::compute_path::GBUFFER_B,
            relief_render::compute_path::SHADED,
        ]);
    }
    if ran("shadow") {
        names.push("shadow map");
    }
    let transients: Vec<Sized> = names
        .into_iter()
        .filter_map(|name| {
            let bytes = transient_bytes(name, args.size)?;
            gpu_bytes += bytes;
            Some(Sized {
                name: name.to_owned(),
                bytes,
            })
        })
        .collect();
    let fallbacks = report
        .degraded
        .iter()
        .map(|(requested, used)| Fallback {
            requested: requested.id().to_owned(),
            used: used.id().to_owned(),
            why: "the mesh has no usable tangent frame".into(),
        })
        .collect();
    Ok(Plan {
        adapter,
        size: args.size,
        path: Reasoned {
            name: choice.path.id().to_owned(),
            reason: choice.reason.clone(),
        },
        passes,
        not_planned,
        pipelines,
        textures,
        transients,
        fallbacks,
        auto: super::render::auto_json(&app),
        compiles: Compiles {
            at_load,
            in_frame: app.renderer.pipeline_compiles() - at_load,
        },
        gpu_bytes,
    })
}

/// The plan as the terminal shows it.
pub fn text(plan: &Plan) -> String {
    let mut text = format!(
        "adapter: {}\npath: {} ({})\npasses:\n",
        plan.adapter, plan.path.name, plan.path.reason
    );
    for pass in &plan.passes {
        text.push_str(&format!("  {} — {}\n", pass.name, pass.reason));
    }
    text.push_str("not planned:\n");
    for pass in &plan.not_planned {
        text.push_str(&format!("  {} — {}\n", pass.name, pass.reason));
    }
    text.push_str(&format!(
        "pipelines ({} compiled at load, {} during the frame):\n",
        plan.compiles.at_load, plan.compiles.in_frame
    ));
    for entry in &plan.pipelines {
        let effects = if entry.effects.is_empty() {
            String::new()
        } else {
            format!(" · {}", entry.effects.join(", "))
        };
        text.push_str(&format!(
            "  {}{} · {}{} — {}\n",
            if entry.drawn { "* " } else { "" },
            entry.method,
            entry.layout,
            effects,
            entry.reason
        ));
    }
    for fallback in &plan.fallbacks {
        text.push_str(&format!(
            "  {} drawn as {}: {}\n",
            fallback.requested, fallback.used, fallback.why
        ));
    }
    for choice in &plan.auto {
        text.push_str(&format!("  auto: {choice}\n"));
    }
    text.push_str("textures uploaded:\n");
    for texture in &plan.textures {
        text.push_str(&format!(
            "  {} {}: {} — {}\n",
            texture.material,
            texture.slot,
            megabytes(texture.bytes),
            texture.reason
        ));
    }
    text.push_str("transient targets:\n");
    for target in &plan.transients {
        text.push_str(&format!("  {}: {}\n", target.name, megabytes(target.bytes)));
    }
    text.push_str(&format!(
        "GPU memory of the plan: {}\n",
        megabytes(plan.gpu_bytes)
    ));
    text
}

/// Runs `relief plan`.
pub fn run(args: &PlanArgs) -> anyhow::Result<()> {
    let plan = plan(args)?;
    let out = if args.json {
        serde_json::to_string_pretty(&plan)? + "\n"
    } else {
        text(&plan)
    };
    super::output::print(&out)
}
