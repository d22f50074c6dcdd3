//! The render plan of a frame, in words: which passes ran and why, which the renderer left out
//! and why, the pipelines compiled (those drawn, and those a method key can switch to), the
//! textures uploaded with the methods that sample them, the transient targets, fallbacks and
//! `method = "auto"` choices, with GPU memory. `relief plan` prints it (text or `--json`); the
//! window's overlay shows it.

use relief_material::{ShadingMethod, TextureSlot};
use relief_render::compute_path::ShadedFormat;
use relief_render::method::{ShadingPath, spec};
use relief_render::{FrameReport, FrameScene, VariantKey};
use serde::Serialize;

use crate::App;

/// The plan of one frame, as `--json` prints it.
#[derive(Clone, Debug, PartialEq, Serialize)]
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
    /// The GPU buffers: the meshes, the object blocks, and on the compute path its tile lists.
    pub buffers: Vec<Sized>,
    /// Methods a draw asked for and could not run, the method used instead and why.
    pub fallbacks: Vec<Fallback>,
    /// The reference's grids: steps per triangle side wanted and used (fewer where a mesh's or
    /// the frame's triangle budget coarsened them).
    pub reference_grids: Vec<(u32, u32)>,
    /// What `method = "auto"` chose, per auto object.
    pub auto: Vec<serde_json::Value>,
    /// Pipelines compiled at load, and compiles the frame added (0 when precompiling works).
    pub compiles: Compiles,
    /// Textures, transients and buffers together, bytes.
    pub gpu_bytes: u64,
}

/// A name with its reason.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Reasoned {
    /// What.
    pub name: String,
    /// Why.
    pub reason: String,
}

/// A pipeline variant.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PipelineEntry {
    /// Method id.
    pub method: String,
    /// Vertex layout.
    pub layout: String,
    /// Effects compiled in.
    pub effects: Vec<String>,
    /// Whether this frame drew with it.
    pub drawn: bool,
    /// The path its draws take (`forward` or `compute`): on the compute path `auto` may leave
    /// methods that do not march forward ([`relief_render::compute_path::ComputeScope`]).
    pub path: String,
    /// Why it exists.
    pub reason: String,
}

/// An uploaded texture.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextureEntry {
    /// The material's label.
    pub material: String,
    /// Which slot.
    pub slot: String,
    /// Bytes, all mip levels.
    pub bytes: u64,
    /// The methods drawn with this material that sample it.
    pub reason: String,
    /// The material that uploaded the same image first, when this one shares its GPU texture
    /// (its bytes are then counted once, there).
    pub shared_with: Option<String>,
}

/// A transient target.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Sized {
    /// Its graph name.
    pub name: String,
    /// Bytes.
    pub bytes: u64,
}

/// A method that could not run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Fallback {
    /// Asked for.
    pub requested: String,
    /// Drawn instead.
    pub used: String,
    /// Why.
    pub why: String,
}

/// Pipeline compiles.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Compiles {
    /// At load.
    pub at_load: usize,
    /// During the frame.
    pub in_frame: usize,
}

/// `bytes` as megabytes for people.
pub fn megabytes(bytes: u64) -> String {
    format!("{:.2} MB", bytes as f64 / (1024.0 * 1024.0))
}

/// Bytes of the frame's transient targets, by graph resource name (the shading pass's result
/// stored as `shaded`).
fn transient_bytes(name: &str, size: (u32, u32), shaded: ShadedFormat) -> Option<u64> {
    let pixels = u64::from(size.0) * u64::from(size.1);
    let shadow = u64::from(relief_render::shadow::SHADOW_MAP_SIZE).pow(2);
    Some(match name {
        "depth" => pixels * 4,
        relief_render::compute_path::GBUFFER_A | relief_render::compute_path::GBUFFER_B => {
            pixels * 16
        }
        relief_render::compute_path::SHADED => pixels * shaded.bytes(),
        relief_render::compute_path::VISIBILITY_IDS => pixels * 8,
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
        TextureSlot::Pyramid => "pyramid",
    }
}

/// Why `pass` ran; `draws` is the frame's draws as (drawn forward, computed).
fn pass_reason(
    pass: &str,
    report: &FrameReport,
    draws: (usize, usize),
    path_reason: &str,
) -> String {
    let (forward, computed) = draws;
    use relief_render::compute_path::{
        BLIT_PASS, COPY_PASS, GBUFFER_PASS, SHADE_PASS, VISIBILITY_PASS,
    };
    match pass {
        "surface" if computed > 0 => format!(
            "draws the {forward} objects whose methods the compute path leaves forward, after \
             its passes and against their depth"
        ),
        "surface" => format!("draws the {forward} objects' forward variants"),
        "shadow" => {
            "the reference draws a self-shadowed material: its depth as the light sees it".into()
        }
        GBUFFER_PASS => format!("compute path ({path_reason}): the G-buffer of {computed} objects"),
        VISIBILITY_PASS => {
            let raster = match report.raster {
                Some(relief_render::compute_path::Raster::Compute) => {
                    "; written by the compute raster (every draw computed, few enough triangles: \
                     no raster pipeline, no depth buffer)"
                }
                _ => "; written by the raster pipeline with a depth buffer",
            };
            format!(
                "compute path ({path_reason}): the visibility buffer (draw and triangle) of \
                 {computed} objects{raster}"
            )
        }
        SHADE_PASS => {
            let tiles = report.compute_tiles;
            let dispatches = tiles.listed + tiles.by_bounds;
            format!(
                "compute path: each method per pixel in a compute pass, {dispatches} dispatch{} \
                 for {} draw{} (one per batch of instanced draws; {} over listed tiles, {} over \
                 their bounds){}",
                if dispatches == 1 { "" } else { "es" },
                tiles.draws,
                if tiles.draws == 1 { "" } else { "s" },
                tiles.listed,
                tiles.by_bounds,
                if report
                    .passes
                    .iter()
                    .any(|p| p == COPY_PASS || p == BLIT_PASS)
                {
                    ""
                } else {
                    "; it writes the frame itself, whose texture takes storage writes of its format"
                }
            )
        }
        BLIT_PASS => "compute path: the compute pass's result converted into the frame's format \
                      by a full-screen shader (the device cannot store that format, or the frame \
                      takes no copies)"
            .into(),
        COPY_PASS => "compute path: the compute pass's result copied into the frame (the same \
                      format up to sRGB: the shader encoded it)"
            .into(),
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

/// The plan of the frame `report` describes, drawn by `app` at `size` on the shading path
/// `path` (with the reason it was chosen); `at_load` is the pipeline count after loading.
pub fn build(
    app: &App,
    report: &FrameReport,
    path: (ShadingPath, &str),
    size: (u32, u32),
    at_load: usize,
) -> Plan {
    let scene = crate::systems::extract_system(&app.world, &app.settings);
    let (textures, texture_bytes) = texture_entries(app, &scene);
    let transients = transient_entries(app, report, size);
    let buffers = buffer_entries(app, report);
    let gpu_bytes = texture_bytes
        + transients.iter().map(|t| t.bytes).sum::<u64>()
        + buffers.iter().map(|b| b.bytes).sum::<u64>();
    let fallbacks = report
        .degraded
        .iter()
        .map(|fallback| Fallback {
            requested: fallback.requested.id().to_owned(),
            used: fallback.used.id().to_owned(),
            why: fallback.why.to_string(),
        })
        .collect();
    Plan {
        adapter: app.gpu.adapter_description(),
        size,
        path: Reasoned {
            name: path.0.id().to_owned(),
            reason: path.1.to_owned(),
        },
        passes: pass_entries(app, report, &scene, path.1),
        not_planned: not_planned(app, report, path),
        pipelines: pipeline_entries(app, report, &scene),
        textures,
        transients,
        buffers,
        fallbacks,
        reference_grids: report
            .reference_grid
            .iter()
            .map(|steps| (steps.wanted, steps.used))
            .collect(),
        auto: auto_json(app),
        compiles: Compiles {
            at_load,
            in_frame: app.renderer.pipeline_compiles().saturating_sub(at_load),
        },
        gpu_bytes,
    }
}

/// Whether the frame ran the pass `name`.
fn ran(report: &FrameReport, name: &str) -> bool {
    report.passes.iter().any(|p| p == name)
}

/// Whether the frame ran the compute path's raster pass (G-buffer or visibility buffer).
fn ran_compute(report: &FrameReport) -> bool {
    ran(report, relief_render::compute_path::GBUFFER_PASS)
        || ran(report, relief_render::compute_path::VISIBILITY_PASS)
}

/// The passes the frame ran, each with why.
fn pass_entries(
    app: &App,
    report: &FrameReport,
    scene: &FrameScene,
    path_reason: &str,
) -> Vec<Reasoned> {
    // The draws the compute passes shaded: none where they did not run (a frame past the
    // G-buffer's draw field draws forward whatever the path).
    let computed = if ran(report, relief_render::compute_path::SHADE_PASS) {
        scene
            .draws
            .iter()
            .filter(|draw| app.renderer.path_of(draw.method) == ShadingPath::Compute)
            .count()
    } else {
        0
    };
    let counts = (scene.draws.len() - computed, computed);
    report
        .passes
        .iter()
        .map(|pass| Reasoned {
            name: pass.clone(),
            reason: pass_reason(pass, report, counts, path_reason),
        })
        .collect()
}

/// The passes the renderer can plan but this frame left out, each with why.
fn not_planned(app: &App, report: &FrameReport, path: (ShadingPath, &str)) -> Vec<Reasoned> {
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
    if !ran(report, "shadow") {
        not_planned.push(Reasoned {
            name: "shadow".into(),
            reason:
                "no object is drawn as the reference with self-shadowing (the marching methods \
                     shadow from the height map, without a depth pass)"
                    .into(),
        });
    }
    if !ran_compute(report) {
        // The raster pass the compute path would run on this device.
        let raster = app.renderer.runnable_attributes();
        not_planned.push(Reasoned {
            name: format!("{}, shade", raster.raster_pass()),
            reason: match path.0 {
                ShadingPath::Forward => path.1.to_owned(),
                ShadingPath::Compute
                    if app.renderer.compute_scope()
                        == relief_render::compute_path::ComputeScope::Marching =>
                {
                    format!(
                        "no drawn method marches, and methods that do not march draw forward \
                         ({})",
                        path.1
                    )
                }
                ShadingPath::Compute => "no drawn method runs on the compute path".into(),
            },
        });
    }
    not_planned
}

/// The pipelines the frame drew with, then those a method key can switch to.
fn pipeline_entries(app: &App, report: &FrameReport, scene: &FrameScene) -> Vec<PipelineEntry> {
    // Every variant a method key can switch to was compiled at load.
    let draws: Vec<_> = app
        .world
        .query::<&crate::Renderable>()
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
                path: app.renderer.path_of(key.method).id().to_owned(),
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
    pipelines
}

/// Every uploaded texture with the drawn methods that sample it, and the bytes of those not
/// shared with an earlier material.
fn texture_entries(app: &App, scene: &FrameScene) -> (Vec<TextureEntry>, u64) {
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
            let shared_with = app
                .renderer
                .texture_shared_with(material, slot)
                .map(|first| {
                    app.renderer
                        .material_textures(first)
                        .map_or_else(|| format!("{first:?}"), |t| t.label().to_owned())
                });
            if shared_with.is_none() {
                gpu_bytes += bytes;
            }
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
                shared_with,
            });
        }
    }
    (textures, gpu_bytes)
}

/// The frame's transient targets.
fn transient_entries(app: &App, report: &FrameReport, size: (u32, u32)) -> Vec<Sized> {
    let mut names: Vec<&str> = vec!["depth"];
    if ran(report, relief_render::compute_path::GBUFFER_PASS) {
        names.extend([
            relief_render::compute_path::GBUFFER_A,
            relief_render::compute_path::GBUFFER_B,
        ]);
    }
    if ran(report, relief_render::compute_path::VISIBILITY_PASS) {
        names.push(relief_render::compute_path::VISIBILITY_IDS);
    }
    // The result has a target of its own only where a copy or the blit brings it to the frame
    // (a frame that takes storage writes is written by the shading pass itself).
    if ran(report, relief_render::compute_path::COPY_PASS)
        || ran(report, relief_render::compute_path::BLIT_PASS)
    {
        names.push(relief_render::compute_path::SHADED);
    }
    if ran(report, "shadow") {
        names.push("shadow map");
    }
    names
        .into_iter()
        .filter_map(|name| {
            let bytes = transient_bytes(name, size, app.renderer.shaded_format())?;
            Some(Sized {
                name: name.to_owned(),
                bytes,
            })
        })
        .collect()
}

/// The GPU buffers: the meshes, the object blocks, and on the compute path its tile lists.
fn buffer_entries(app: &App, report: &FrameReport) -> Vec<Sized> {
    let mut buffers = app.renderer.scene_buffers();
    if ran_compute(report) {
        buffers.extend(app.renderer.compute_buffers());
    }
    buffers
        .into_iter()
        .map(|(name, bytes)| Sized { name, bytes })
        .collect()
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
            "  {}{} · {}{} · {} — {}\n",
            if entry.drawn { "* " } else { "" },
            entry.method,
            entry.layout,
            effects,
            entry.path,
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
    for &(wanted, used) in &plan.reference_grids {
        if used < wanted {
            text.push_str(&format!(
                "  reference grid coarsened from {wanted} to {used} steps per triangle side: the \
                 triangle budget ({} per mesh, {} per frame shared by its reference draws)\n",
                relief_render::REFERENCE_TRIANGLE_BUDGET,
                relief_render::names::SCENE_REFERENCE_TRIANGLE_BUDGET
            ));
        }
    }
    text.push_str("textures uploaded:\n");
    for texture in &plan.textures {
        let shared = texture.shared_with.as_ref().map_or(String::new(), |first| {
            format!(" (the GPU texture of {first}'s, counted there)")
        });
        text.push_str(&format!(
            "  {} {}: {} — {}{shared}\n",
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
    text.push_str("buffers:\n");
    for buffer in &plan.buffers {
        text.push_str(&format!("  {}: {}\n", buffer.name, megabytes(buffer.bytes)));
    }
    text.push_str(&format!(
        "GPU memory of the plan: {}\n",
        megabytes(plan.gpu_bytes)
    ));
    text
}

/// What `method = "auto"` chose for each auto draw in the last frame (empty without any).
pub fn auto_json(app: &crate::App) -> Vec<serde_json::Value> {
    crate::systems::auto_choices(&app.world)
        .iter()
        .map(|(entity, choice)| {
            serde_json::json!({
                "entity": entity.id(),
                "method": choice.method.id(),
                "steps": choice.steps,
                "error_px": choice.error_px,
                "within_budget": choice.within_budget,
                "table_gpu_ms": choice.gpu_ms,
                "elevation_deg": choice.elevation,
                "pixels_per_texel": choice.pixels_per_texel,
                "extrapolated": choice.extrapolated,
            })
        })
        .collect()
}
