//! Measuring `--path auto` (the decision itself is [`crate::compute::choice`]): a probe is drawn
//! at the frame's own size with a renderer of its own on both paths, and the faster wins. The
//! size matters: a path's fixed costs (the compute path's raster pass, its dispatches) weigh
//! differently against per-pixel work at 256² and at 4K, so the decision is made where the
//! frames are drawn. It renders whole frames, so it sits above the renderer rather than inside
//! the compute path.

use relief_material::{MaterialTextures, ParallaxParams, ShadingMethod, TextureImage};

use crate::RenderError;
use crate::compute::choice::{PathChoice, PathRequest, decide, scope_by};
use crate::compute::path::{Attributes, ComputeScope};
use crate::core::gpu::GpuContext;
use crate::core::material::Specular;
use crate::core::method::ShadingPath;
use crate::core::offscreen::OffscreenTarget;
use crate::core::report::FrameTarget;
use crate::core::scene::{Camera, DrawItem, FrameScene, PointLight};
use crate::names::OFFSCREEN_FORMAT;
use crate::renderer::Renderer;

impl PathRequest {
    /// The path to take on `gpu` for frames of `size` pixels and why (`auto` measures at that
    /// size, at most [`MAX_PROBE_SIDE`] on a side with the aspect kept; a fixed path says it was
    /// asked for).
    pub fn resolve(self, gpu: &GpuContext, size: (u32, u32)) -> Result<PathChoice, RenderError> {
        match self {
            Self::Auto => choose_path(gpu, size),
            Self::Fixed(path) => Ok(PathChoice {
                path,
                scope: ComputeScope::Every,
                attributes: None,
                forward_ms: None,
                compute_ms: None,
                reason: format!("{}: asked for with --path", path.id()),
            }),
        }
    }
}

/// Frames measured per path, after one warm-up frame (which also compiles the pipelines).
const FRAMES: usize = 5;

/// The largest probe side: a frame above 4K is measured at 4K (the paths' balance no longer
/// moves there, and a larger probe only costs start-up time).
pub const MAX_PROBE_SIDE: u32 = 3840;

/// The probe's size for frames of `size`: the frame's, shrunk to [`MAX_PROBE_SIDE`] with its
/// aspect kept, at least 16² (a zero-sized frame measures a small one).
fn probe_size(size: (u32, u32)) -> (u32, u32) {
    let (w, h) = (size.0.max(16), size.1.max(16));
    let longest = w.max(h);
    if longest <= MAX_PROBE_SIDE {
        return (w, h);
    }
    let shrink = |side: u32| {
        ((u64::from(side) * u64::from(MAX_PROBE_SIDE)) / u64::from(longest)).max(16) as u32
    };
    (shrink(w), shrink(h))
}

/// Measures the probe on both paths on `gpu` at (up to) `size` and picks the faster.
pub(crate) fn choose_path(gpu: &GpuContext, size: (u32, u32)) -> Result<PathChoice, RenderError> {
    if !gpu.timestamps {
        return Ok(PathChoice {
            path: ShadingPath::Forward,
            scope: ComputeScope::Every,
            attributes: None,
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
    let (width, height) = probe_size(size);
    let target = OffscreenTarget::new(gpu, width, height)?;
    let eye = glam::Vec3::new(0.0, 1.4, 1.4);
    let mut scene = FrameScene {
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
            kind: crate::core::scene::LightKind::Point,
        },
        draws: vec![DrawItem {
            mesh,
            material,
            submesh: None,
            transform: glam::Mat4::IDENTITY,
            method: ShadingMethod::Occlusion,
        }],
        clear_color: [0.0; 3],
        view: crate::core::scene::ViewMode::Single,
    };
    // Read before the closure borrows the renderer.
    let unmeasured = renderer
        .visibility_unavailable()
        .map(|why| format!("; the visibility buffer cannot run here: {why}"));
    // Which raster wrote the probe's visibility buffer (the compute raster for its one face,
    // where `--raster` allows): the reason says so, since a scene past the compute raster's bound
    // pays the raster pipeline's pass instead.
    let probe_raster = std::cell::Cell::new(None);
    let mut median = |path, attributes, method| -> Result<Option<f64>, RenderError> {
        renderer.set_shading_path(path);
        renderer.set_compute_attributes(attributes);
        scene.draws[0].method = method;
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
            if attributes == Attributes::Visibility && report.raster.is_some() {
                probe_raster.set(report.raster);
            }
        }
        times.sort_by(f64::total_cmp);
        Ok(times.get(times.len() / 2).copied())
    };
    let marching = ShadingMethod::Occlusion;
    let forward = median(ShadingPath::Forward, Attributes::GBuffer, marching)?;
    // Each raster pass the device can run; the visibility buffer needs primitive_index.
    let mut computes = Vec::new();
    for attributes in Attributes::ALL {
        if attributes == Attributes::Visibility && unmeasured.is_some() {
            continue;
        }
        if let Some(ms) = median(ShadingPath::Compute, attributes, marching)? {
            computes.push((attributes, ms));
        }
    }
    let mut choice = decide(forward, &computes, &unmeasured.unwrap_or_default());
    let raster = match probe_raster.get() {
        Some(crate::core::formats::Raster::Compute) => {
            "; the probe's visibility buffer was written by the compute raster (frames past \
             its bound or with forward draws use the raster pipeline)"
        }
        _ => "",
    };
    choice.reason = format!("{} (measured at {width}×{height}){raster}", choice.reason);
    if let Some(attributes) = choice.attributes {
        // The compute path won the marching probe: does a method that does not march gain too?
        let cheap = ShadingMethod::ParallaxOffset;
        let forward = median(ShadingPath::Forward, attributes, cheap)?;
        let compute = median(ShadingPath::Compute, attributes, cheap)?;
        if let (Some(forward), Some(compute)) = (forward, compute) {
            scope_by(&mut choice, forward, compute);
        }
    }
    Ok(choice)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_probe_takes_the_frames_size_up_to_4k_with_its_aspect() {
        assert_eq!(probe_size((640, 480)), (640, 480));
        assert_eq!(probe_size((3840, 2160)), (3840, 2160));
        assert_eq!(probe_size((7680, 4320)), (3840, 2160));
        assert_eq!(probe_size((0, 0)), (16, 16));
        assert_eq!(probe_size((100_000, 10)), (3840, 16));
    }
}
