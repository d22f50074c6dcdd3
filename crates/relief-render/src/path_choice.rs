//! `auto`: which shading path this adapter should take, decided by measuring both once.
//!
//! A fixed probe — one face of a procedural rock height map filling a 256² frame at 45°, drawn
//! with parallax occlusion mapping at 32 layers, the work the compute path exists for — is drawn
//! on both paths for a few frames; the path whose GPU time (all its passes) is lower wins. Without
//! timestamp queries nothing can be measured and the forward path is kept, which says so.

use relief_material::{MaterialTextures, ParallaxParams, ShadingMethod, TextureImage};

use crate::method::ShadingPath;
use crate::scene::{Camera, DrawItem, FrameScene, PointLight};
use crate::{
    FrameTarget, GpuContext, OFFSCREEN_FORMAT, OffscreenTarget, RenderError, Renderer, Specular,
};

/// What a user asks for with `--path`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathRequest {
    /// This path, whatever the adapter.
    Fixed(ShadingPath),
    /// Whichever [`choose_path`] measures faster here.
    Auto,
}

impl Default for PathRequest {
    /// The forward path: nothing to measure, the same picture everywhere.
    fn default() -> Self {
        Self::Fixed(ShadingPath::Forward)
    }
}

impl PathRequest {
    /// The path to take on `gpu` and why (`auto` measures; a fixed path says it was asked for).
    pub fn resolve(self, gpu: &GpuContext) -> Result<PathChoice, RenderError> {
        match self {
            Self::Auto => choose_path(gpu),
            Self::Fixed(path) => Ok(PathChoice {
                path,
                forward_ms: None,
                compute_ms: None,
                reason: format!("{}: asked for with --path", path.id()),
            }),
        }
    }
}

/// The outcome of [`choose_path`].
#[derive(Clone, Debug, PartialEq)]
pub struct PathChoice {
    /// The path to take.
    pub path: ShadingPath,
    /// The probe's median GPU time on the forward path (ms), when measured.
    pub forward_ms: Option<f64>,
    /// The probe's median GPU time on the compute path (ms), when measured.
    pub compute_ms: Option<f64>,
    /// Why, in a sentence for the overlay and `relief plan`.
    pub reason: String,
}

/// Frames measured per path, after one warm-up frame (which also compiles the pipelines).
const FRAMES: usize = 5;

/// Measures the probe on both paths on `gpu` and picks the faster.
pub fn choose_path(gpu: &GpuContext) -> Result<PathChoice, RenderError> {
    if !gpu.timestamps {
        return Ok(PathChoice {
            path: ShadingPath::Forward,
            forward_ms: None,
            compute_ms: None,
            reason:
                "forward: this adapter has no timestamp queries, so the paths cannot be compared"
                    .to_owned(),
        });
    }
    let mut renderer = Renderer::new(gpu, OFFSCREEN_FORMAT)?;
    let mesh = renderer.add_mesh(gpu, &relief_mesh::shapes::plane(1.0));
    let field = relief_material::procedural::rock_height(256, 7);
    let textures = MaterialTextures::from_images(
        "path probe",
        [None, None, Some(TextureImage::from_height_field(&field))],
    );
    let params = ParallaxParams::with_scale_bias(0.04, -0.04).with_steps(32);
    let material = renderer.add_material_textures(gpu, textures, params, Specular::default());
    let target = OffscreenTarget::new(gpu, 256, 256)?;
    let eye = glam::Vec3::new(0.0, 1.4, 1.4);
    let scene = FrameScene {
        camera: Camera {
            eye,
            target: glam::Vec3::ZERO,
            fov_y: 0.7,
            near: 0.05,
            far: 10.0,
        },
        light: PointLight {
            position: glam::Vec3::new(1.0, 3.0, 2.0),
            color: glam::Vec3::ONE,
            ambient: 0.1,
            kind: crate::scene::LightKind::Point,
        },
        draws: vec![DrawItem {
            mesh,
            material,
            submesh: None,
            transform: glam::Mat4::IDENTITY,
            method: ShadingMethod::Occlusion,
        }],
        clear_color: [0.0; 3],
        view: crate::views::ViewMode::Single,
    };
    let mut median = |path| -> Result<Option<f64>, RenderError> {
        renderer.set_shading_path(path);
        let mut times = Vec::with_capacity(FRAMES);
        for frame in 0..=FRAMES {
            let report = renderer.render(
                gpu,
                &scene,
                FrameTarget {
                    view: &target.view,
                    size: target.size,
                },
                None,
            )?;
            if frame > 0 && !report.timings.is_empty() {
                times.push(report.timings.iter().map(|t| t.milliseconds).sum::<f64>());
            }
        }
        times.sort_by(f64::total_cmp);
        Ok(times.get(times.len() / 2).copied())
    };
    let forward = median(ShadingPath::Forward)?;
    let compute = median(ShadingPath::Compute)?;
    Ok(match (forward, compute) {
        (Some(f), Some(c)) if c < f => PathChoice {
            path: ShadingPath::Compute,
            forward_ms: forward,
            compute_ms: compute,
            reason: format!(
                "compute: the occlusion probe took {c:.3} ms in compute against {f:.3} ms forward ({:.1}× faster)",
                f / c
            ),
        },
        (Some(f), Some(c)) => PathChoice {
            path: ShadingPath::Forward,
            forward_ms: forward,
            compute_ms: compute,
            reason: format!(
                "forward: the occlusion probe took {f:.3} ms forward against {c:.3} ms in compute"
            ),
        },
        _ => PathChoice {
            path: ShadingPath::Forward,
            forward_ms: forward,
            compute_ms: compute,
            reason: "forward: the probe's timestamps did not come back".to_owned(),
        },
    })
}
