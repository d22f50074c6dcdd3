//! Rendering without a window: each shading method to a PNG, with its GPU pass times.

use std::path::{Path, PathBuf};

use relief_material::ShadingMethod;
use relief_render::{FrameTarget, OffscreenTarget, PassTiming, Pixels};

use crate::{App, AppError};

/// One method's headless render.
#[derive(Clone, Debug, PartialEq)]
pub struct MethodShot {
    /// The method drawn.
    pub method: ShadingMethod,
    /// Where the PNG was written.
    pub path: PathBuf,
    /// The pixels of the last frame.
    pub pixels: Pixels,
    /// GPU time of each pass, per timed frame.
    pub timings: Vec<Vec<PassTiming>>,
    /// On the compute path, which raster wrote the last frame's visibility buffer.
    pub raster: Option<relief_render::compute_path::Raster>,
}

impl MethodShot {
    /// The median GPU time of `pass` over the timed frames, if it was timed.
    pub fn median_ms(&self, pass: &str) -> Option<f64> {
        let mut times: Vec<f64> = self
            .timings
            .iter()
            .filter_map(|frame| {
                frame
                    .iter()
                    .find(|timing| timing.pass == pass)
                    .map(|timing| timing.milliseconds)
            })
            .collect();
        if times.is_empty() {
            return None;
        }
        times.sort_by(f64::total_cmp);
        Some(times[times.len() / 2])
    }
}

/// Draws the current scene into an offscreen target and reads it back.
pub fn render_to_pixels(
    app: &mut App,
    target: &OffscreenTarget,
) -> Result<(Pixels, Vec<PassTiming>), AppError> {
    let report = app.render(
        FrameTarget {
            view: &target.view,
            size: target.size,
        },
        None,
    )?;
    let timings = report.timings.clone();
    Ok((target.read(&app.gpu)?, timings))
}

/// Writes pixels as an sRGB PNG.
pub fn save_png(pixels: &Pixels, path: &Path) -> Result<(), AppError> {
    let image = image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba.clone())
        .ok_or_else(|| AppError::Write {
            path: path.to_owned(),
            source: size_mismatch(),
        })?;
    image.save(path).map_err(|source| AppError::Write {
        path: path.to_owned(),
        source,
    })
}

fn size_mismatch() -> image::ImageError {
    image::ImageError::Parameter(image::error::ParameterError::from_kind(
        image::error::ParameterErrorKind::DimensionMismatch,
    ))
}

/// The most frames [`render_methods`] renders per method (a command line's `--frames` is
/// checked against it before anything is allocated).
pub const MAX_FRAMES: u32 = 100_000;

/// Renders every method in `methods` at `size`, `frames` times each (the last frame is saved as
/// `<out>/<prefix>_<method>.png`), without advancing animation, so the images differ only by method.
pub fn render_methods(
    app: &mut App,
    methods: &[ShadingMethod],
    size: (u32, u32),
    frames: usize,
    out: &Path,
    prefix: &str,
) -> Result<Vec<MethodShot>, AppError> {
    if out.exists() && !out.is_dir() {
        return Err(AppError::Io {
            path: out.to_owned(),
            source: std::io::Error::other("it is a file; --out takes a folder for the images"),
        });
    }
    std::fs::create_dir_all(out).map_err(|source| AppError::Io {
        path: out.to_owned(),
        source,
    })?;
    let target = OffscreenTarget::new(&app.gpu, size.0, size.1)?;
    let mut shots = Vec::with_capacity(methods.len());
    for &method in methods {
        app.set_method(method);
        app.update(0.0);
        let frames = frames.clamp(1, MAX_FRAMES as usize);
        let mut timings = Vec::with_capacity(frames.min(1024));
        let mut last = None;
        for _ in 0..frames {
            let (pixels, frame_timings) = render_to_pixels(app, &target)?;
            timings.push(frame_timings);
            last = Some(pixels);
        }
        let pixels = last.unwrap_or_else(|| Pixels {
            width: 0,
            height: 0,
            rgba: Vec::new(),
        });
        let path = out.join(format!("{prefix}_{}.png", method.id()));
        save_png(&pixels, &path)?;
        shots.push(MethodShot {
            method,
            path,
            pixels,
            timings,
            raster: app.last_report().raster,
        });
    }
    Ok(shots)
}
