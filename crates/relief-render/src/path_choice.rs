//! `auto`: which shading path this adapter should take, decided by measuring both once.
//!
//! A fixed probe — one face of a procedural rock height map filling a 256² frame at 45°, drawn
//! with parallax occlusion mapping at 32 layers, the work the compute path exists for — is drawn
//! on both paths for a few frames — the compute path through each raster pass the device can run
//! (the G-buffer, and the visibility buffer where it has `PRIMITIVE_INDEX`) — and the one whose
//! GPU time (all its passes) is lowest wins, with its raster pass: which pass is faster depends on
//! how the adapter runs fragment work (on a CPU rasteriser bytes written cost little; on GPUs
//! whose pixel shaders run on a few SMs the smaller fragment stage matters), so it is measured
//! where it runs rather than fixed. Without timestamp queries nothing can be measured and the
//! forward path is kept, which says so.

use relief_material::{MaterialTextures, ParallaxParams, ShadingMethod, TextureImage};

use crate::compute_path::Attributes;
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
                attributes: None,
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
    /// The compute path's raster pass measured faster (`auto` only; `None`: a fixed path, whose
    /// `--attributes` stands).
    pub attributes: Option<Attributes>,
    /// The probe's median GPU time on the forward path (ms), when measured.
    pub forward_ms: Option<f64>,
    /// The probe's median GPU time on the compute path through the faster raster pass (ms), when
    /// measured.
    pub compute_ms: Option<f64>,
    /// Why, in a sentence for the overlay and `relief plan`.
    pub reason: String,
}

impl PathChoice {
    /// The raster attributes to run: those `auto` measured faster, else `asked`.
    pub fn attributes_or(&self, asked: Attributes) -> Attributes {
        self.attributes.unwrap_or(asked)
    }
}

/// How a reason names a raster pass.
fn pass_name(attributes: Attributes) -> &'static str {
    match attributes {
        Attributes::GBuffer => "the G-buffer",
        Attributes::Visibility => "the visibility buffer",
    }
}

/// Frames measured per path, after one warm-up frame (which also compiles the pipelines).
const FRAMES: usize = 5;

/// Measures the probe on both paths on `gpu` and picks the faster.
pub fn choose_path(gpu: &GpuContext) -> Result<PathChoice, RenderError> {
    if !gpu.timestamps {
        return Ok(PathChoice {
            path: ShadingPath::Forward,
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
    // Read before the closure borrows the renderer.
    let unmeasured = renderer
        .visibility_unavailable()
        .map(|why| format!("; the visibility buffer cannot run here: {why}"));
    let mut median = |path, attributes| -> Result<Option<f64>, RenderError> {
        renderer.set_shading_path(path);
        renderer.set_compute_attributes(attributes);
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
    let forward = median(ShadingPath::Forward, Attributes::GBuffer)?;
    // Each raster pass the device can run; the visibility buffer needs primitive_index.
    let mut computes = Vec::new();
    for attributes in Attributes::ALL {
        if attributes == Attributes::Visibility && unmeasured.is_some() {
            continue;
        }
        if let Some(ms) = median(ShadingPath::Compute, attributes)? {
            computes.push((attributes, ms));
        }
    }
    Ok(decide(forward, &computes, &unmeasured.unwrap_or_default()))
}

/// The choice from the probe's median times: `forward` ms, and ms on the compute path per raster
/// pass measured; `note` ends the reason (what was not measured).
fn decide(forward: Option<f64>, computes: &[(Attributes, f64)], note: &str) -> PathChoice {
    // Fastest first: the first is the choice, and the reason lists them in that order ("0.512 ms
    // through the visibility buffer and 0.731 ms through the G-buffer").
    let mut sorted = computes.to_vec();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
    let best = sorted.first().copied();
    let listed = sorted
        .iter()
        .map(|(attributes, ms)| format!("{ms:.3} ms through {}", pass_name(*attributes)))
        .collect::<Vec<_>>()
        .join(" and ");
    match (forward, best) {
        (Some(f), Some((attributes, c))) if c < f => PathChoice {
            path: ShadingPath::Compute,
            attributes: Some(attributes),
            forward_ms: forward,
            compute_ms: Some(c),
            reason: format!(
                "compute ({attributes}): the occlusion probe took {listed} in compute against \
                 {f:.3} ms forward ({:.1}× faster){note}",
                f / c
            ),
        },
        (Some(f), Some((_, c))) => PathChoice {
            path: ShadingPath::Forward,
            attributes: None,
            forward_ms: forward,
            compute_ms: Some(c),
            reason: format!(
                "forward: the occlusion probe took {f:.3} ms forward against {listed} in compute{note}"
            ),
        },
        _ => PathChoice {
            path: ShadingPath::Forward,
            attributes: None,
            forward_ms: forward,
            compute_ms: best.map(|(_, c)| c),
            reason: "forward: the probe's timestamps did not come back".to_owned(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fastest_path_and_raster_pass_win_and_the_reason_lists_each_time() {
        let both = [(Attributes::GBuffer, 3.0), (Attributes::Visibility, 2.0)];
        let choice = decide(Some(8.0), &both, "");
        assert_eq!(choice.path, ShadingPath::Compute);
        assert_eq!(choice.attributes, Some(Attributes::Visibility));
        assert_eq!(choice.compute_ms, Some(2.0));
        assert_eq!(
            choice.reason,
            "compute (visibility): the occlusion probe took 2.000 ms through the visibility \
             buffer and 3.000 ms through the G-buffer in compute against 8.000 ms forward (4.0× \
             faster)"
        );
        assert_eq!(
            choice.attributes_or(Attributes::GBuffer),
            Attributes::Visibility
        );

        let slower = decide(Some(1.5), &both, "");
        assert_eq!(
            (slower.path, slower.attributes),
            (ShadingPath::Forward, None)
        );
        assert_eq!(
            slower.attributes_or(Attributes::GBuffer),
            Attributes::GBuffer
        );
        assert!(
            slower.reason.starts_with("forward: the occlusion probe took 1.500 ms forward against 2.000 ms through the visibility buffer and 3.000 ms through the G-buffer"),
            "{}",
            slower.reason
        );

        let gbuffer_only = decide(
            Some(8.0),
            &both[..1],
            "; the visibility buffer cannot run here: no primitive_index",
        );
        assert_eq!(gbuffer_only.attributes, Some(Attributes::GBuffer));
        assert!(
            gbuffer_only
                .reason
                .ends_with("cannot run here: no primitive_index"),
            "{}",
            gbuffer_only.reason
        );

        let unmeasured = decide(None, &both, "");
        assert_eq!(
            (unmeasured.path, unmeasured.attributes),
            (ShadingPath::Forward, None)
        );
        assert!(unmeasured.reason.contains("did not come back"));
    }
}
