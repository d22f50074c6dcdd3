//! The window: winit event loop, wgpu surface, egui overlay, and the frame loop
//! input → update → extract → render.

use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;

use relief_input::InputEvent;
use relief_render::{FrameTarget, GpuContext};
use winit::application::ApplicationHandler;
use winit::event::WindowEvent;
use winit::event_loop::{ActiveEventLoop, EventLoop};
use winit::window::{Window, WindowId};

use crate::overlay::{EguiOverlay, OverlayStats, overlay_ui};
use crate::scenes::DemoAssets;
use crate::{App, AppError, load_keymap};

/// What the window shows.
#[derive(Clone, Debug, Default)]
pub struct WindowOptions {
    /// Initial inner size in physical pixels.
    pub size: (u32, u32),
    /// An OBJ file, or a scene file (`.toml`, `docs/scenes.md`), to show instead of the demo
    /// cube.
    pub obj: Option<PathBuf>,
    /// A key map overriding the defaults.
    pub keymap: Option<PathBuf>,
    /// Where the demo cube's files are; `None` for the repository's `assets/`.
    pub assets: Option<PathBuf>,
    /// The shading path: forward, compute, or auto (measured once at start-up).
    pub path: relief_render::path_choice::PathRequest,
}

/// Why the window could not run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WindowError {
    /// There is no display to open a window on (no X server or Wayland compositor).
    #[error("no display: {0}")]
    NoDisplay(String),
    /// The event loop or window failed.
    #[error("window system error: {0}")]
    Window(String),
    /// The surface could not be created or configured.
    #[error("surface error: {0}")]
    Surface(String),
    /// The app failed to start or draw.
    #[error(transparent)]
    App(#[from] AppError),
}

/// winit's OS errors start with the source file and line of the winit build ("os error at
/// /root/.cargo/registry/…/mod.rs:788: …"): a path of the build machine, meaningless to a user.
fn without_source_location(message: &str) -> String {
    let Some(rest) = message.strip_prefix("os error at ") else {
        return message.to_owned();
    };
    // Skip "FILE:LINE: " (the file may itself contain ':' only before ".rs").
    rest.find(".rs:")
        .and_then(|at| rest[at + 4..].find(": ").map(|colon| at + 4 + colon + 2))
        .map_or_else(|| message.to_owned(), |start| rest[start..].to_owned())
}

/// Opens the window and runs until the user quits.
pub fn run(options: WindowOptions) -> Result<(), WindowError> {
    let event_loop = EventLoop::new().map_err(|error| {
        let message = without_source_location(&error.to_string());
        // winit says which variables it looked for when there is no display at all, and that it
        // could not connect when DISPLAY names a server that is not there: both mean "no display".
        let no_display = ["DISPLAY", "WAYLAND", "display", "X server", "connect"]
            .iter()
            .any(|needle| message.contains(needle));
        if no_display {
            WindowError::NoDisplay(message)
        } else {
            WindowError::Window(message)
        }
    })?;
    let mut handler = Handler {
        options,
        running: None,
        error: None,
    };
    event_loop
        .run_app(&mut handler)
        .map_err(|error| WindowError::Window(error.to_string()))?;
    handler.error.map_or(Ok(()), Err)
}

struct Handler {
    options: WindowOptions,
    running: Option<Running>,
    error: Option<WindowError>,
}

/// Frames between two refreshes of the overlay's render plan.
const PLAN_REFRESH_FRAMES: u32 = 30;

struct Running {
    window: Arc<Window>,
    surface: wgpu::Surface<'static>,
    config: wgpu::SurfaceConfiguration,
    app: App,
    egui_state: egui_winit::State,
    overlay: EguiOverlay,
    last_frame: Instant,
    frame_ms: f32,
    /// The shading path in use and why, for the overlay.
    path: String,
    /// Hot reload of the shown files and the shaders; `None` when the platform's watcher failed.
    watcher: Option<crate::watch::SceneWatcher>,
    /// The overlay's render plan, and frames since it was made.
    plan: Option<crate::plan::Plan>,
    plan_age: u32,
    /// Pipelines compiled when the first scene had loaded (later compiles are the plan's news).
    compiles_at_load: usize,
    /// The load running on a worker thread (start-up, reload or drop), polled once a frame; a
    /// newer request replaces it, which cancels it.
    loading: Option<crate::load::Loading>,
    /// Whether `loading` is the start-up file's: its failure ends the window, as there is
    /// nothing to keep showing.
    loading_first: bool,
}

impl Running {
    fn start(event_loop: &ActiveEventLoop, options: &WindowOptions) -> Result<Self, WindowError> {
        let (width, height) = options.size;
        let attributes = Window::default_attributes()
            .with_title("relief — bump, normal and parallax mapping")
            .with_inner_size(winit::dpi::PhysicalSize::new(width.max(1), height.max(1)));
        let window = Arc::new(
            event_loop
                .create_window(attributes)
                .map_err(|error| WindowError::Window(error.to_string()))?,
        );
        let mut descriptor = wgpu::InstanceDescriptor::new_with_display_handle_from_env(Box::new(
            event_loop.owned_display_handle(),
        ));
        descriptor.backends =
            wgpu::Backends::from_env().unwrap_or(wgpu::Backends::PRIMARY | wgpu::Backends::GL);
        let instance = wgpu::Instance::new(descriptor);
        let surface = instance
            .create_surface(window.clone())
            .map_err(|error| WindowError::Surface(error.to_string()))?;
        let gpu = GpuContext::with_instance(instance, Some(&surface)).map_err(AppError::from)?;
        let capabilities = surface.get_capabilities(&gpu.adapter);
        let format = capabilities
            .formats
            .iter()
            .copied()
            .find(wgpu::TextureFormat::is_srgb)
            .or_else(|| capabilities.formats.first().copied())
            .ok_or_else(|| WindowError::Surface("the surface offers no formats".to_owned()))?;
        let size = window.inner_size();
        // Where the surface allows, the compute path copies its 8-bit result into it instead of a
        // full-screen blit (`compute_path::ShadedFormat`).
        let copies = capabilities.usages & wgpu::TextureUsages::COPY_DST;
        let config = wgpu::SurfaceConfiguration {
            usage: wgpu::TextureUsages::RENDER_ATTACHMENT | copies,
            format,
            width: size.width.max(1),
            height: size.height.max(1),
            // Fifo is the one mode every backend offers (llvmpipe's GL offers nothing else).
            present_mode: wgpu::PresentMode::Fifo,
            desired_maximum_frame_latency: 2,
            alpha_mode: capabilities
                .alpha_modes
                .first()
                .copied()
                .unwrap_or(wgpu::CompositeAlphaMode::Auto),
            view_formats: Vec::new(),
            color_space: wgpu::SurfaceColorSpace::Auto,
        };
        surface.configure(&gpu.device, &config);
        let overlay = EguiOverlay::new(&gpu.device, &gpu.queue, format);
        let mut app = App::new(gpu, format, load_keymap(options.keymap.as_deref())?)?;
        // The overlay shows the newest finished GPU times; waiting for each frame's would stall it.
        app.renderer
            .set_timing_readback(relief_render::TimingReadback::Latest);
        // `auto` draws a small probe on both paths once, before the first frame.
        let path = options
            .path
            .resolve(&app.gpu, (config.width, config.height))
            .map_err(AppError::from)?;
        log::info!("shading path: {}", path.reason);
        app.renderer.set_path_choice(&path, Default::default());
        let mut loading = None;
        match &options.obj {
            // A scene or OBJ loads on a worker thread, as reloads and drops do, and is committed
            // by the frame loop; until then the (empty) world is drawn.
            Some(path) => loading = Some(app.start_loading(path, start_kind(path))),
            None => {
                let assets = match options.assets.clone() {
                    Some(dir) => DemoAssets { dir },
                    None => DemoAssets::locate()?,
                };
                app.load_demo_cube(&assets)?;
            }
        }
        let watcher = start_watcher(&app);
        let egui_ctx = egui::Context::default();
        let egui_state = egui_winit::State::new(
            egui_ctx,
            egui::ViewportId::ROOT,
            &window,
            Some(window.scale_factor() as f32),
            None,
            Some(app.gpu.device.limits().max_texture_dimension_2d as usize),
        );
        let app_compiles = app.renderer.pipeline_compiles();
        Ok(Self {
            window,
            surface,
            config,
            app,
            egui_state,
            overlay,
            last_frame: Instant::now(),
            frame_ms: 0.0,
            path: format!("path {}", path.reason),
            watcher,
            plan: None,
            plan_age: 0,
            compiles_at_load: app_compiles,
            loading_first: loading.is_some(),
            loading,
        })
    }

    /// Starts loading a file dropped onto the window in the background; a file of another kind
    /// is refused at once, and a failure keeps what is shown (see [`crate::watch::follow`]).
    fn open_dropped(&mut self, path: &std::path::Path) {
        match crate::FileKind::of(path) {
            Ok(kind) => self.start_loading(path, kind),
            Err(error) => {
                let _ =
                    crate::watch::follow(&mut self.app, self.watcher.as_mut(), path, Err(error));
            }
        }
    }

    /// Starts the CPU half of opening `path` on a worker thread, superseding (cancelling) a load
    /// still running.
    fn start_loading(&mut self, path: &std::path::Path, kind: crate::FileKind) {
        if let Some(old) = &self.loading {
            log::info!(
                "loading {} instead of {}",
                path.display(),
                old.path().display()
            );
        }
        self.loading = Some(self.app.start_loading(path, kind));
        self.loading_first = false;
    }

    /// Takes a finished background load's result, without waiting: commits it (uploads, spawns,
    /// compiles: one frame's work) and reports the outcome as an open does.
    fn poll_loading(&mut self) -> Result<(), WindowError> {
        let Some(loading) = self.loading.as_mut() else {
            return Ok(());
        };
        let crate::load::LoadPoll::Ready(result) = loading.poll() else {
            return Ok(());
        };
        let path = loading.path().to_owned();
        self.loading = None;
        let first = std::mem::take(&mut self.loading_first);
        let result = result.and_then(|prepared| {
            let start = Instant::now();
            let opened = self.app.commit(prepared);
            log::info!(
                "committed {} in {:.0} ms (upload, entities, pipelines)",
                path.display(),
                start.elapsed().as_secs_f64() * 1e3
            );
            opened
        });
        match result {
            // Nothing was shown before the start-up file: its error ends the window, as before.
            Err(error) if first => return Err(WindowError::App(error)),
            Ok(crate::Opened::Scene(ref report)) if first => log::info!("{report:?}"),
            Ok(crate::Opened::Obj(ref report)) if first => log::info!("{report}"),
            _ => {}
        }
        let _ = crate::watch::follow(&mut self.app, self.watcher.as_mut(), &path, result);
        if first {
            self.compiles_at_load = self.app.renderer.pipeline_compiles();
        }
        // The plan describes the new scene from the next frame on.
        self.plan = None;
        Ok(())
    }

    fn resize(&mut self, width: u32, height: u32) {
        // A minimised window reports 0×0: keep the old configuration and draw nothing.
        if width == 0 || height == 0 {
            return;
        }
        // A window dragged larger than the device's textures can be is drawn at the largest size.
        let max = self.app.gpu.device.limits().max_texture_dimension_2d;
        self.config.width = width.min(max);
        self.config.height = height.min(max);
        self.surface.configure(&self.app.gpu.device, &self.config);
    }

    fn redraw(&mut self) -> Result<(), WindowError> {
        let now = Instant::now();
        let dt = now.duration_since(self.last_frame).as_secs_f32();
        self.last_frame = now;
        self.frame_ms = dt * 1000.0;
        if let Some(watcher) = self.watcher.as_mut() {
            let changes = watcher.poll();
            // A changed file reloads the shown scene in the background (what
            // `watch::apply_changes` does in one go); a load of another file already running
            // replaces the shown scene anyway, so it is left to finish.
            let reload = match (self.app.source(), self.app.source_kind()) {
                (Some(source), Some(kind)) if !changes.scene.is_empty() => self
                    .loading
                    .as_ref()
                    .is_none_or(|loading| loading.path() == source)
                    .then(|| (source.to_owned(), kind)),
                _ => None,
            };
            if !changes.shaders.is_empty() {
                self.app.reload_shader();
            }
            if let Some((source, kind)) = reload {
                log::info!(
                    "changed: {:?}; reloading {}",
                    changes.scene,
                    source.display()
                );
                self.start_loading(&source, kind);
            }
        }
        self.poll_loading()?;
        self.app.update(dt);
        let size = self.window.inner_size();
        if size.width == 0 || size.height == 0 {
            return Ok(());
        }
        let frame = match self.surface.get_current_texture() {
            wgpu::CurrentSurfaceTexture::Success(frame)
            | wgpu::CurrentSurfaceTexture::Suboptimal(frame) => frame,
            wgpu::CurrentSurfaceTexture::Outdated | wgpu::CurrentSurfaceTexture::Lost => {
                self.surface.configure(&self.app.gpu.device, &self.config);
                return Ok(());
            }
            other => {
                log::warn!("skipping a frame: {other:?}");
                return Ok(());
            }
        };
        let view = frame
            .texture
            .create_view(&wgpu::TextureViewDescriptor::default());
        let stats = OverlayStats {
            frame_ms: self.frame_ms,
            pass_timings: self.app.last_report().timings.clone(),
            adapter: self.app.gpu.adapter_description(),
            degraded: self.app.last_report().degraded.clone(),
            path: self.path.clone(),
            view_stats: self.app.last_report().view_stats.clone(),
            frame_size: (self.config.width, self.config.height),
            plan: self.plan.clone(),
        };
        let raw_input = self.egui_state.take_egui_input(&self.window);
        let ctx = self.egui_state.egui_ctx().clone();
        let auto = crate::systems::auto_choices(&self.app.world);
        let loading_line = self.loading.as_ref().map(crate::load::Loading::status_line);
        let settings = &mut self.app.settings;
        let output = ctx.run_pass(raw_input, |ctx| {
            overlay_ui(ctx, settings, &stats);
            crate::overlay::auto_method_panel(ctx, &auto);
            if let Some(line) = &loading_line {
                egui::Area::new(egui::Id::unique("relief-loading"))
                    .anchor(egui::Align2::LEFT_BOTTOM, [8.0, -8.0])
                    .show(ctx, |ui| {
                        egui::Frame::popup(ui.style()).show(ui, |ui| {
                            ui.add(egui::Label::new(line).wrap_mode(egui::TextWrapMode::Extend))
                        });
                    });
            }
        });
        // Platform output carries cursor and clipboard changes; the repaint request it may carry
        // is ignored because the loop redraws continuously anyway.
        self.egui_state
            .handle_platform_output(&self.window, output.platform_output.clone());
        self.overlay
            .prepare(&ctx, output, (self.config.width, self.config.height));
        let target = FrameTarget {
            view: &view,
            size: (self.config.width, self.config.height),
        };
        let overlay: Option<&mut dyn relief_render::OverlayPass> =
            if self.app.settings.overlay_visible {
                Some(&mut self.overlay)
            } else {
                None
            };
        self.app.render(target, overlay)?;
        // The plan changes with the scene and the user's switches, not every frame.
        if self.plan.is_none() || self.plan_age >= PLAN_REFRESH_FRAMES {
            self.plan = Some(crate::plan::build(
                &self.app,
                self.app.last_report(),
                (self.app.renderer.shading_path(), &self.path),
                (self.config.width, self.config.height),
                self.compiles_at_load,
            ));
            self.plan_age = 0;
        }
        self.plan_age += 1;
        self.window.pre_present_notify();
        self.app.gpu.queue.present(frame);
        Ok(())
    }
}

/// How `relief view FILE` reads its file: a scene when it ends in `.toml`, otherwise an OBJ
/// whatever its extension (dropped files are stricter: see [`crate::FileKind::of`]).
fn start_kind(path: &std::path::Path) -> crate::FileKind {
    crate::FileKind::of(path).unwrap_or(crate::FileKind::Obj)
}

/// A watcher following the app's shown files and its shader folder, or `None` (logged) where the
/// platform's watcher cannot start: the window still runs, without hot reload.
fn start_watcher(app: &App) -> Option<crate::watch::SceneWatcher> {
    let mut watcher = match crate::watch::SceneWatcher::new() {
        Ok(watcher) => watcher,
        Err(error) => {
            log::warn!("{error}; hot reload is off");
            return None;
        }
    };
    if let Err(error) = watcher.follow(app.source_files()) {
        log::warn!("{error}; hot reload may miss changes there");
    }
    // The shaders are compiled in; a folder of them is watched only where one exists on disk.
    if app.shader_path().join("prelude.wgsl").is_file()
        && let Err(error) = watcher.watch_shaders(app.shader_path())
    {
        log::warn!("{error}; shader files are not watched (R still reloads them)");
    }
    Some(watcher)
}

impl ApplicationHandler for Handler {
    fn resumed(&mut self, event_loop: &ActiveEventLoop) {
        if self.running.is_some() {
            return;
        }
        match Running::start(event_loop, &self.options) {
            Ok(running) => self.running = Some(running),
            Err(error) => {
                self.error = Some(error);
                event_loop.exit();
            }
        }
    }

    fn window_event(&mut self, event_loop: &ActiveEventLoop, _id: WindowId, event: WindowEvent) {
        let Some(running) = self.running.as_mut() else {
            return;
        };
        let egui_response = running.egui_state.on_window_event(&running.window, &event);
        match &event {
            WindowEvent::CloseRequested => event_loop.exit(),
            WindowEvent::Resized(size) => running.resize(size.width, size.height),
            WindowEvent::DroppedFile(path) => running.open_dropped(path),
            WindowEvent::RedrawRequested => {
                if let Err(error) = running.redraw() {
                    self.error = Some(error);
                    event_loop.exit();
                    return;
                }
                if running.app.settings.quit_requested {
                    event_loop.exit();
                }
            }
            _ => {}
        }
        // A click on a slider belongs to egui, not to the mode cycler behind it.
        if !egui_response.consumed
            && let Some(input) = InputEvent::from_window_event(&event)
        {
            running.app.handle_input(&input);
        }
    }

    fn about_to_wait(&mut self, _event_loop: &ActiveEventLoop) {
        if let Some(running) = &self.running {
            running.window.request_redraw();
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn winit_source_paths_are_cut_from_messages() {
        let raw = "os error at /root/.cargo/registry/src/index.crates.io-x/winit-0.30.13/src/platform_impl/linux/mod.rs:788: Failed to open connection to X server";
        assert_eq!(
            super::without_source_location(raw),
            "Failed to open connection to X server"
        );
        assert_eq!(super::without_source_location("plain"), "plain");
    }
}
