//! The egui overlay: what is drawn on top of the frame, and the controls it offers.

use relief_material::{ParallaxParams, ShadingMethod};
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
}

/// Builds the overlay's widgets, editing `settings` in place.
pub fn overlay_ui(ctx: &egui::Context, settings: &mut Settings, stats: &OverlayStats) {
    egui::Window::new("relief")
        .default_pos([12.0, 12.0])
        .resizable(false)
        .show(ctx, |ui| {
            ui.label(egui::RichText::new(settings.method.label()).strong());
            for &method in ShadingMethod::ALL {
                ui.radio_value(&mut settings.method, method, method.label());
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
            ui.separator();
            let ParallaxParams {
                mut scale,
                mut bias,
            } = settings.parallax;
            ui.add(egui::Slider::new(&mut scale, 0.0..=0.1).text("scale s"));
            ui.add(egui::Slider::new(&mut bias, -0.1..=0.1).text("bias b"));
            if ui.button("b = −s/2").clicked() {
                bias = -scale / 2.0;
            }
            settings.parallax = ParallaxParams { scale, bias };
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
            ui.small("1/2/3 or click: mode · drag: orbit · wheel: zoom · R: reload shader · F1: hide · Esc: quit");
        });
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
