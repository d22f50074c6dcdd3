//! The egui overlay: what is drawn on top of the frame, and the controls it offers.

use relief_material::{Effects, ShadingMethod};
use relief_render::method::{Param, all_specs, spec};
use relief_render::views::{ViewStat, legend_box};
use relief_render::{OverlayPass, PassTiming};

use crate::settings::{Settings, ViewChoice};

/// Numbers the overlay shows, copied from the last frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OverlayStats {
    /// CPU time between the last two frames.
    pub frame_ms: f32,
    /// GPU time of each render pass of the last frame.
    pub pass_timings: Vec<PassTiming>,
    /// The adapter in use.
    pub adapter: String,
    /// Methods that a mesh could not use, with the one used instead.
    pub degraded: Vec<relief_render::method::Fallback>,
    /// The shading path and why it was chosen.
    pub path: String,
    /// The compare view's figures per strip (empty in the single view).
    pub view_stats: Vec<ViewStat>,
    /// The frame's size in pixels (where the strips and the legend are).
    pub frame_size: (u32, u32),
    /// What the renderer planned for the scene and why (refreshed every few frames).
    pub plan: Option<crate::plan::Plan>,
}

/// Builds the overlay's widgets, editing `settings` in place.
pub fn overlay_ui(ctx: &egui::Context, settings: &mut Settings, stats: &OverlayStats) {
    view_labels(ctx, settings, stats);
    egui::Window::new("relief")
        .default_pos([12.0, 12.0])
        .resizable(false)
        .show(ctx, |ui| {
            // A small window still reaches every control.
            egui::ScrollArea::vertical().show(ui, |ui| main_panel(ui, settings, stats));
        });
}

/// The overlay window's contents.
fn main_panel(ui: &mut egui::Ui, settings: &mut Settings, stats: &OverlayStats) {
    let current = spec(settings.method);
    ui.label(egui::RichText::new(current.label).strong());
    for row in all_specs() {
        let mut chosen = settings.method;
        if ui
            .radio_value(
                &mut chosen,
                row.method,
                format!("{}  {}", row.key, row.label),
            )
            .changed()
        {
            settings.requested_method = Some(chosen);
        }
    }
    for fallback in &stats.degraded {
        ui.colored_label(
            egui::Color32::YELLOW,
            format!(
                "{} drawn as {}: {}",
                fallback.requested.id(),
                fallback.used.id(),
                fallback.why
            ),
        );
    }
    if let Some(error) = &settings.shader_error {
        ui.colored_label(
            egui::Color32::LIGHT_RED,
            format!("not loaded; still showing the last good version:\n{error}"),
        );
    }
    ui.separator();
    ui.label(format!("frame: {:.2} ms", stats.frame_ms));
    if stats.pass_timings.is_empty() {
        ui.label("GPU pass times: not available on this adapter");
    }
    let total: f64 = stats.pass_timings.iter().map(|t| t.milliseconds).sum();
    // A split view times two passes a strip: the list folds so the panel still fits.
    egui::CollapsingHeader::new(format!(
        "GPU {total:.3} ms in {} passes",
        stats.pass_timings.len()
    ))
    .default_open(stats.pass_timings.len() <= 4)
    .show(ui, |ui| {
        for timing in &stats.pass_timings {
            ui.label(format!("{}: {:.3} ms", timing.pass, timing.milliseconds));
        }
    });
    ui.small(&stats.adapter);
    ui.small(&stats.path);
    ui.separator();
    view_panel(ui, settings, stats);
    if let Some(plan) = &stats.plan {
        plan_panel(ui, plan);
    }
    ui.separator();
    parameter_sliders(ui, settings, current.params);
    effect_toggles(ui, settings, current.effects);
    ui.separator();
    ui.add(
        egui::Slider::new(
            &mut settings.light_angle,
            -std::f32::consts::PI..=std::f32::consts::PI,
        )
        .text("light angle"),
    );
    ui.add(egui::Slider::new(&mut settings.light_height, -4.0..=6.0).text("light height"));
    ui.checkbox(&mut settings.paused, "paused (Space)");
    let keys: Vec<&str> = all_specs().map(|row| row.key).collect();
    ui.small(format!(
        "{} or click: method · right click: select (keys then apply to it) · V: views · drag: orbit · wheel: zoom · R: reload shaders · F1: hide · Esc: quit",
        keys.join("/")
    ));
}

/// The compare view's controls and figures: which view, the strips' methods, the error scale,
/// and per strip its GPU time and its median and 95th-percentile error.
fn view_panel(ui: &mut egui::Ui, settings: &mut Settings, stats: &OverlayStats) {
    ui.horizontal(|ui| {
        ui.label("view (V):");
        for (choice, name) in [
            (ViewChoice::Single, "single"),
            (ViewChoice::Split, "split"),
            (ViewChoice::Error, "error"),
            (ViewChoice::Heat, "steps"),
        ] {
            ui.radio_value(&mut settings.view, choice, name);
        }
    });
    match settings.view {
        ViewChoice::Single => {}
        ViewChoice::Split => {
            ui.collapsing("strips", |ui| {
                for row in all_specs() {
                    let mut on = settings.split_methods.contains(&row.method);
                    if ui.checkbox(&mut on, row.method.id()).changed() {
                        settings.split_methods.retain(|m| *m != row.method);
                        if on {
                            settings.split_methods.push(row.method);
                            // Strips keep the table's order, whatever order they were ticked in.
                            settings
                                .split_methods
                                .sort_by_key(|m| ShadingMethod::ALL.iter().position(|x| x == m));
                        }
                    }
                }
            });
        }
        ViewChoice::Error => {
            ui.add(
                egui::Slider::new(&mut settings.error_scale_texels, 0.05..=64.0)
                    .logarithmic(true)
                    .text("red at (texels)"),
            );
        }
        ViewChoice::Heat => {}
    }
    let unit = if settings.view == ViewChoice::Heat {
        "steps"
    } else {
        "texels"
    };
    for stat in &stats.view_stats {
        let name = stat.method.map_or("current", |m| m.id());
        let ms = stat
            .gpu_ms
            .map_or(String::new(), |ms| format!("{ms:.3} ms · "));
        ui.label(format!(
            "{name}: {ms}median {:.3} · p95 {:.3} {unit}{}",
            stat.median,
            stat.p95,
            if stat.mismatched > 0 {
                format!(" · {} px silhouette off", stat.mismatched)
            } else {
                String::new()
            }
        ));
    }
}

/// The render plan, folded: what runs and why, what was left out and why, and the memory.
fn plan_panel(ui: &mut egui::Ui, plan: &crate::plan::Plan) {
    let drawn = plan.pipelines.iter().filter(|p| p.drawn).count();
    egui::CollapsingHeader::new(format!(
        "plan: {} passes · {drawn} of {} pipelines drawn · {}",
        plan.passes.len(),
        plan.pipelines.len(),
        crate::plan::megabytes(plan.gpu_bytes)
    ))
    .default_open(false)
    .show(ui, |ui| {
        for pass in &plan.passes {
            ui.small(format!("{} — {}", pass.name, pass.reason));
        }
        ui.small("not planned:");
        for pass in &plan.not_planned {
            ui.small(format!("  {} — {}", pass.name, pass.reason));
        }
        for entry in plan.pipelines.iter().filter(|p| p.drawn) {
            ui.small(format!(
                "pipeline {} {} ({}) — {}",
                entry.method,
                entry.effects.join("+"),
                entry.path,
                entry.reason
            ));
        }
        ui.small(format!(
            "{} more compiled at load for the method keys; {} compiled since",
            plan.pipelines.len() - drawn,
            plan.compiles.in_frame
        ));
        for texture in &plan.textures {
            ui.small(format!(
                "{} {}: {} — {}",
                texture.material,
                texture.slot,
                crate::plan::megabytes(texture.bytes),
                texture.reason
            ));
        }
        for target in &plan.transients {
            ui.small(format!(
                "{}: {}",
                target.name,
                crate::plan::megabytes(target.bytes)
            ));
        }
        for fallback in &plan.fallbacks {
            ui.colored_label(
                egui::Color32::YELLOW,
                format!(
                    "{} drawn as {}: {}",
                    fallback.requested, fallback.used, fallback.why
                ),
            );
        }
    });
}

/// Labels on the frame itself: each strip's method and border (split view), the ramp's scale
/// under its legend bar (error and steps views).
fn view_labels(ctx: &egui::Context, settings: &Settings, stats: &OverlayStats) {
    if settings.view == ViewChoice::Single || stats.frame_size.0 == 0 {
        return;
    }
    // In front of the overlay's window, so every strip border shows.
    let painter = ctx.layer_painter(egui::LayerId::new(
        egui::Order::Foreground,
        egui::Id::unique("view labels"),
    ));
    let to_points = 1.0 / ctx.pixels_per_point();
    let (width, height) = stats.frame_size;
    let text = egui::Color32::WHITE;
    let font = egui::FontId::proportional(14.0);
    match settings.view {
        ViewChoice::Split => {
            for stat in &stats.view_stats {
                let (x0, x1) = stat.columns;
                let left = x0 as f32 * to_points;
                if x0 > 0 {
                    painter.line_segment(
                        [
                            egui::pos2(left, 0.0),
                            egui::pos2(left, height as f32 * to_points),
                        ],
                        egui::Stroke::new(1.0, egui::Color32::WHITE),
                    );
                }
                let centre = (x0 + x1) as f32 * 0.5 * to_points;
                let label = stat.method.map_or("current", |m| m.id());
                // Narrow strips: the id, its time and its median error on lines of their own.
                let error = if stat.covered == 0 {
                    "no surface".to_owned()
                } else {
                    format!("{:.2} tx", stat.median)
                };
                let figures = match stat.gpu_ms {
                    Some(ms) => format!("{}\n{ms:.2} ms\n{error}", label.replace('_', " ")),
                    None => format!("{}\n{error}", label.replace('_', " ")),
                };
                let galley = painter.layout(
                    figures,
                    egui::FontId::proportional(11.0),
                    text,
                    ((x1 - x0) as f32 * to_points - 4.0).max(8.0),
                );
                let at = egui::pos2(
                    centre - galley.size().x * 0.5,
                    height as f32 * to_points - 8.0 - galley.size().y,
                );
                painter.rect_filled(
                    egui::Rect::from_min_size(at, galley.size()).expand(2.0),
                    2.0,
                    egui::Color32::from_black_alpha(160),
                );
                painter.galley(at, galley, text);
            }
        }
        ViewChoice::Error | ViewChoice::Heat => {
            let [x0, y0, x1, _] = legend_box(width, height);
            let (full, unit) = match settings.view {
                ViewChoice::Heat => (ViewChoice::Heat.mode(settings).legend(), "steps"),
                _ => (ViewChoice::Error.mode(settings).legend(), "texels"),
            };
            let full = full.map_or(1.0, |(scale, _)| scale);
            for (fraction, align) in [
                (0.0, egui::Align2::LEFT_BOTTOM),
                (0.5, egui::Align2::CENTER_BOTTOM),
                (1.0, egui::Align2::RIGHT_BOTTOM),
            ] {
                let x = x0 as f32 + fraction * (x1 - x0) as f32;
                let value = fraction * full;
                let label = if fraction == 1.0 {
                    format!("≥ {value:.2} {unit}")
                } else {
                    format!("{value:.2}")
                };
                painter.text(
                    egui::pos2(x * to_points, y0 as f32 * to_points - 2.0),
                    align,
                    label,
                    font.clone(),
                    text,
                );
            }
        }
        ViewChoice::Single => {}
    }
}

/// Sliders for the parameters the current method's row lists (and only those).
fn parameter_sliders(ui: &mut egui::Ui, settings: &mut crate::Settings, params: &[Param]) {
    let current = spec(settings.method);
    let p = &mut settings.parallax;
    for &param in params {
        match param {
            Param::Scale => {
                ui.add(egui::Slider::new(&mut p.scale, 0.0..=0.1).text(param.name()));
            }
            Param::Bias => {
                let mut bias = current.bias(p);
                if ui
                    .add(egui::Slider::new(&mut bias, -0.1..=0.1).text(param.name()))
                    .changed()
                {
                    p.bias = Some(bias);
                }
                if ui.button("method's default b").clicked() {
                    p.bias = None;
                }
            }
            Param::MinLayers => {
                ui.add(egui::Slider::new(&mut p.min_layers, 1..=64).text(param.name()));
            }
            Param::MaxLayers => {
                ui.add(egui::Slider::new(&mut p.max_layers, 1..=256).text(param.name()));
            }
            Param::ConeSteps => {
                ui.add(egui::Slider::new(&mut p.cone_steps, 1..=64).text(param.name()));
            }
            Param::RefineSteps => {
                ui.add(egui::Slider::new(&mut p.refine_steps, 0..=16).text(param.name()));
            }
            Param::GridDensity => {
                ui.add(
                    egui::Slider::new(&mut p.grid_density, 0.125..=2.0)
                        .logarithmic(true)
                        .text(param.name()),
                );
            }
        }
    }
}

/// Toggles for the effects the current method supports (only those), and the shadow's samples.
fn effect_toggles(ui: &mut egui::Ui, settings: &mut crate::Settings, allowed: Effects) {
    let effects = &mut settings.effects;
    if allowed.self_shadow {
        ui.checkbox(&mut effects.self_shadow, "self-shadowing");
        if effects.self_shadow {
            ui.add(
                egui::Slider::new(&mut settings.parallax.shadow_steps, 1..=64)
                    .text("shadow samples"),
            );
        }
    }
    if allowed.silhouette {
        ui.checkbox(&mut effects.silhouette, "silhouettes");
    }
    if allowed.depth_offset {
        ui.checkbox(&mut effects.depth_offset, "pixel depth offset");
    }
}

/// Draws egui's tessellated output into the frame as the graph's overlay pass.
pub struct EguiOverlay {
    renderer: egui_wgpu::Renderer,
    device: wgpu::Device,
    queue: wgpu::Queue,
    paint_jobs: Vec<egui::ClippedPrimitive>,
    screen: egui_wgpu::ScreenDescriptor,
}

impl EguiOverlay {
    /// Creates the egui renderer for targets of `format`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, format: wgpu::TextureFormat) -> Self {
        Self {
            renderer: egui_wgpu::Renderer::new(
                device,
                format,
                egui_wgpu::RendererOptions::default(),
            ),
            device: device.clone(),
            queue: queue.clone(),
            paint_jobs: Vec::new(),
            screen: egui_wgpu::ScreenDescriptor {
                size_in_pixels: [1, 1],
                pixels_per_point: 1.0,
            },
        }
    }

    /// Takes a finished egui pass: applies its texture changes (every frame, or egui panics in
    /// debug builds) and keeps its tessellated shapes for [`OverlayPass::record`].
    pub fn prepare(&mut self, ctx: &egui::Context, mut output: egui::FullOutput, size: (u32, u32)) {
        for (id, deltas) in &output.textures_delta.set {
            for delta in deltas {
                self.renderer
                    .update_texture(&self.device, &self.queue, *id, delta);
            }
        }
        for id in &output.textures_delta.free {
            self.renderer.free_texture(id);
        }
        output.textures_delta.clear();
        self.paint_jobs =
            ctx.tessellate(std::mem::take(&mut output.shapes), output.pixels_per_point);
        self.screen = egui_wgpu::ScreenDescriptor {
            size_in_pixels: [size.0, size.1],
            pixels_per_point: output.pixels_per_point,
        };
    }
}

impl OverlayPass for EguiOverlay {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let callbacks = self.renderer.update_buffers(
            &self.device,
            &self.queue,
            encoder,
            &self.paint_jobs,
            &self.screen,
        );
        if !callbacks.is_empty() {
            self.queue.submit(callbacks);
        }
        let pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("egui overlay"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: target,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        self.renderer
            .render(&mut pass.forget_lifetime(), &self.paint_jobs, &self.screen);
    }
}

/// The methods `method = "auto"` chose in the last frame (`crate::systems::auto_choices`): a
/// small window of its own, one line per auto draw, shown only when the scene has any.
pub fn auto_method_panel(
    ctx: &egui::Context,
    choices: &[(hecs::Entity, crate::auto_method::AutoChoice)],
) {
    if choices.is_empty() {
        return;
    }
    egui::Window::new("auto methods")
        .default_pos([12.0, 520.0])
        .resizable(false)
        .show(ctx, |ui| {
            // A scene of thousands of auto copies would fill the screen: the first few, then a count.
            const SHOWN: usize = 12;
            for (entity, choice) in choices.iter().take(SHOWN) {
                let steps = choice.steps.map(|n| format!(" {n}")).unwrap_or_default();
                let text = format!(
                    "#{} {}{steps}: {:.2} px at {:.0}°, {:.2} px/texel",
                    entity.id(),
                    choice.method.id(),
                    choice.error_px,
                    choice.elevation,
                    choice.pixels_per_texel
                );
                if choice.within_budget {
                    ui.label(text);
                } else {
                    ui.colored_label(egui::Color32::YELLOW, format!("{text} (over budget)"));
                }
            }
            if choices.len() > SHOWN {
                ui.small(format!("… and {} more", choices.len() - SHOWN));
            }
        });
}
