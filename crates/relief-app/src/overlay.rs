//! The egui overlay: what is drawn on top of the frame, and the controls it offers.

use relief_material::{Effects, ShadingMethod};
use relief_render::method::{Param, all_specs, spec};
use relief_render::{OverlayPass, PassTiming};

use crate::settings::Settings;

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
    pub degraded: Vec<(ShadingMethod, ShadingMethod)>,
    /// The shading path and why it was chosen.
    pub path: String,
}

/// Builds the overlay's widgets, editing `settings` in place.
pub fn overlay_ui(ctx: &egui::Context, settings: &mut Settings, stats: &OverlayStats) {
    egui::Window::new("relief")
        .default_pos([12.0, 12.0])
        .resizable(false)
        .show(ctx, |ui| {
            let current = spec(settings.method);
            ui.label(egui::RichText::new(current.label).strong());
            for row in all_specs() {
                let mut chosen = settings.method;
                if ui
                    .radio_value(&mut chosen, row.method, format!("{}  {}", row.key, row.label))
                    .changed()
                {
                    settings.requested_method = Some(chosen);
                }
            }
            for (requested, used) in &stats.degraded {
                ui.colored_label(
                    egui::Color32::YELLOW,
                    format!("{} needs tangents; drawn {}", requested.id(), used.id()),
                );
            }
            if let Some(error) = &settings.shader_error {
                ui.colored_label(egui::Color32::LIGHT_RED, format!("shader kept; reload failed:\n{error}"));
            }
            ui.separator();
            ui.label(format!("frame: {:.2} ms", stats.frame_ms));
            if stats.pass_timings.is_empty() {
                ui.label("GPU pass times: not available on this adapter");
            }
            for timing in &stats.pass_timings {
                ui.label(format!(
                    "GPU {}: {:.3} ms",
                    timing.pass, timing.milliseconds
                ));
            }
            ui.small(&stats.adapter);
            ui.small(&stats.path);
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
                "{} or click: method · drag: orbit · wheel: zoom · R: reload shaders · F1: hide · Esc: quit",
                keys.join("/")
            ));
        });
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
