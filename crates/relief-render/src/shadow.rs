//! The shadow map of the reference's self-shadowing: the light's view of the scene, its uniform
//! buffers and the bind group the shaded pass reads it through. The pass itself is
//! [`crate::frame::ShadowPass`], planned only when a draw reads the shadow map.

use glam::Vec3;

use crate::pipeline::BindLayouts;
use crate::scene::{Camera, PointLight};
use crate::uniforms::{FrameUniform, ShadowUniform};

/// The shadow map's size in texels (square). 2048² over the probe face is a texel of 1/2048 of
/// the face: about the height map's own texel.
pub const SHADOW_MAP_SIZE: u32 = 2048;

/// Depth subtracted before the comparison, on top of the shadow pass's slope-scaled bias.
const COMPARE_BIAS: f32 = 1e-5;

/// The light's camera: at the light, looking at the centre of `bounds`, its frustum just
/// enclosing their bounding sphere. A light inside the sphere looks with the widest sensible
/// angle (160°); what falls outside is lit.
pub fn light_camera(light: &PointLight, bounds: (Vec3, Vec3)) -> Camera {
    let centre = (bounds.0 + bounds.1) * 0.5;
    let radius = ((bounds.1 - bounds.0).length() * 0.5).max(1e-3);
    let distance = (light.position - centre).length().max(1e-3);
    let half_angle = (radius / distance).min(0.985).asin();
    Camera {
        eye: light.position,
        target: centre,
        fov_y: (2.0 * half_angle * 1.05).min(160f32.to_radians()),
        near: (distance - radius).max(distance * 1e-3),
        far: distance + radius,
    }
}

/// The shadow map's GPU objects that outlive a frame (the depth texture is a graph transient).
pub(crate) struct ShadowResources {
    frame_uniform: wgpu::Buffer,
    pub(crate) frame_bind_group: wgpu::BindGroup,
    params: wgpu::Buffer,
    sampler: wgpu::Sampler,
}

impl ShadowResources {
    pub(crate) fn new(device: &wgpu::Device, layouts: &BindLayouts) -> Self {
        let frame_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadow frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow frame"),
            layout: &layouts.frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniform.as_entire_binding(),
            }],
        });
        let params = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("shadow params"),
            size: std::mem::size_of::<ShadowUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("shadow comparison sampler"),
            address_mode_u: wgpu::AddressMode::ClampToEdge,
            address_mode_v: wgpu::AddressMode::ClampToEdge,
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            compare: Some(wgpu::CompareFunction::LessEqual),
            ..Default::default()
        });
        Self {
            frame_uniform,
            frame_bind_group,
            params,
            sampler,
        }
    }

    /// Writes the light's view for this frame: the shadow pass's frame uniform and the shaded
    /// pass's comparison parameters.
    pub(crate) fn update(&self, queue: &wgpu::Queue, light: &PointLight, bounds: (Vec3, Vec3)) {
        let camera = light_camera(light, bounds);
        let frame = FrameUniform::new(&camera, light, 1.0);
        queue.write_buffer(&self.frame_uniform, 0, bytemuck::bytes_of(&frame));
        let params = ShadowUniform {
            light_view_proj: camera.view_projection(1.0).to_cols_array_2d(),
            params: [COMPARE_BIAS, 0.0, 0.0, 0.0],
        };
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
    }

    /// Group 3 for this frame's shadow map `view`.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        view: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("shadow map"),
            layout: &layouts.shadow,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(view),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::Sampler(&self.sampler),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.params.as_entire_binding(),
                },
            ],
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_light_frustum_encloses_the_bounds() {
        let light = PointLight {
            position: Vec3::new(2.0, 3.0, 1.0),
            color: Vec3::ONE,
            ambient: 0.1,
        };
        let bounds = (Vec3::new(-0.5, -0.1, -0.5), Vec3::new(0.5, 0.1, 0.5));
        let view_proj = light_camera(&light, bounds).view_projection(1.0);
        for corner in 0..8 {
            let p = Vec3::new(
                if corner & 1 == 0 {
                    bounds.0.x
                } else {
                    bounds.1.x
                },
                if corner & 2 == 0 {
                    bounds.0.y
                } else {
                    bounds.1.y
                },
                if corner & 4 == 0 {
                    bounds.0.z
                } else {
                    bounds.1.z
                },
            );
            let clip = view_proj * p.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            assert!(clip.w > 0.0, "corner {p} behind the light");
            assert!(
                ndc.x.abs() <= 1.0 && ndc.y.abs() <= 1.0,
                "corner {p}: {ndc}"
            );
            assert!((0.0..=1.0).contains(&ndc.z), "corner {p}: depth {}", ndc.z);
        }
    }
}
