//! The app's side of the lab's texel-fetch floor ([`relief_lab::bench::floor`], re-exported
//! here): counting an app scene's loop iterations needs a second [`App`], which the lab must not
//! know, so the count and the floors of an app's frame are taken here.

pub use relief_lab::bench::floor::*;

use relief_app::App;
use relief_lab::calibrate::Calibration;
use relief_material::ShadingMethod;
use relief_render::method::ShadingPath;
use relief_render::shader::ShaderLibrary;
use relief_render::variant::FragmentOutput;
use relief_render::{FrameTarget, GpuContext, OffscreenTarget, PROBE_FORMAT, Renderer};

/// The per-pixel loop iterations of `app`'s current scene with `method`, on the compute path, at
/// `size`: a second app on the same device with a `Steps` renderer, loaded by `load` as `app`
/// was and given its settings, so the view and the parameters are the same.
pub fn step_counts(
    app: &App,
    load: &dyn Fn(&mut App) -> anyhow::Result<()>,
    methods: &[ShadingMethod],
    size: (u32, u32),
) -> anyhow::Result<Vec<Vec<Option<u32>>>> {
    let gpu = GpuContext {
        instance: app.gpu.instance.clone(),
        adapter: app.gpu.adapter.clone(),
        device: app.gpu.device.clone(),
        queue: app.gpu.queue.clone(),
        timestamps: app.gpu.timestamps,
    };
    let mut counter = App::new(gpu, PROBE_FORMAT, relief_app::load_keymap(None)?)?;
    counter.renderer = Renderer::with_library(
        &counter.gpu,
        PROBE_FORMAT,
        ShaderLibrary::bundled(),
        FragmentOutput::Steps,
    )?;
    counter.renderer.set_shading_path(ShadingPath::Compute);
    // The settings first: loading gives the materials their parameters.
    counter.settings = app.settings.clone();
    load(&mut counter)?;
    let target = OffscreenTarget::with_format(&counter.gpu, size.0, size.1, PROBE_FORMAT)?;
    let mut counts = Vec::with_capacity(methods.len());
    for &method in methods {
        counter.set_method(method);
        counter.update(0.0);
        counter.render(
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        counts.push(relief_lab::probe::step_counts(
            target.read_rgba32f(&counter.gpu)?,
        ));
    }
    Ok(counts)
}

/// What `app`'s frame runs with, as the floor takes it.
pub fn frame_settings(app: &App) -> FrameSettings {
    FrameSettings {
        params: app.settings.parallax,
        effects: app.settings.effects,
        early_exit: app.renderer.early_exit(),
    }
}

/// Each method's shade pass against the floor at `calibration`'s rate, for `app`'s frame
/// ([`relief_lab::bench::floor::method_floors`] with [`frame_settings`]).
pub fn method_floors(
    app: &App,
    calibration: &Calibration,
    size: (u32, u32),
    shots: &[(ShadingMethod, Option<f64>)],
    steps: &[Vec<Option<u32>>],
) -> Vec<MethodFloor> {
    relief_lab::bench::floor::method_floors(&frame_settings(app), calibration, size, shots, steps)
}
