//! The shadow map of the reference's self-shadowing: the light's view of the scene, its uniform
//! buffers, the bind group the shaded pass reads it through, and the depth pass from the light
//! ([`ShadowPass`]), planned only when a draw reads the shadow map.

use glam::{Mat4, Vec3};
use relief_graph::{GraphError, PassNode, Resources};

use crate::core::draw::{FrameContext, PreparedDraw, begin_render_pass, record_draw};
use crate::core::material::GpuMaterial;
use crate::core::mesh::GpuMesh;
use crate::core::method::spec;
use crate::core::pipeline::BindLayouts;
use crate::core::scene::{Camera, FrameScene, PointLight};
use crate::core::uniforms::{FrameUniform, ShadowUniform};
use crate::names::{DEPTH_FORMAT, SHADOW_MAP, SHADOW_PASS};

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

/// The light's view of `bounds` as a world → clip matrix and the eye it looks from. A point
/// light looks through [`light_camera`]'s perspective; a directional light through an
/// orthographic box along its direction, just enclosing the bounds' sphere (the eye sits one
/// radius back from the sphere, towards the light).
pub fn light_view(light: &PointLight, bounds: (Vec3, Vec3)) -> (Mat4, Vec3) {
    let Some(towards) = light.towards_directional() else {
        let camera = light_camera(light, bounds);
        return (camera.view_projection(1.0), camera.eye);
    };
    let centre = (bounds.0 + bounds.1) * 0.5;
    let radius = ((bounds.1 - bounds.0).length() * 0.5).max(1e-3);
    let eye = centre + towards * (2.0 * radius);
    let forward = -towards;
    // Straight up or down makes Y a degenerate up vector, as in `Camera::view_projection`.
    let up = if forward.cross(Vec3::Y).length_squared() < 1e-8 {
        Vec3::Z
    } else {
        Vec3::Y
    };
    let r = radius * 1.05;
    let view = Mat4::look_to_rh(eye, forward, up);
    let projection = Mat4::orthographic_rh(-r, r, -r, r, radius * 0.5, radius * 3.5);
    (projection * view, eye)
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
        let (view_proj, eye) = light_view(light, bounds);
        let frame = FrameUniform::with_view_proj(view_proj, eye, light);
        queue.write_buffer(&self.frame_uniform, 0, bytemuck::bytes_of(&frame));
        let params = ShadowUniform {
            light_view_proj: view_proj.to_cols_array_2d(),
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

/// Declares the shadow pass, creating the shadow map the passes that read it name.
pub(crate) fn declare_pass(graph: &mut relief_graph::RenderGraph) {
    graph
        .add_pass(SHADOW_PASS, relief_graph::PassKind::Render)
        .creates(
            SHADOW_MAP,
            relief_graph::TextureInfo::new(
                (SHADOW_MAP_SIZE, SHADOW_MAP_SIZE),
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            )
            .with_label("shadow map"),
        );
}

/// The depth pass from the light: every draw that reads the shadow map, into it.
pub(crate) struct ShadowPass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ShadowPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let depth = resources.view(SHADOW_MAP)?;
        let mut pass = begin_render_pass(
            encoder,
            SHADOW_PASS,
            &[],
            Some((depth, wgpu::LoadOp::Clear(1.0), wgpu::StoreOp::Store)),
            context.timer.render_pass_writes(SHADOW_PASS),
        );
        pass.set_bind_group(0, context.shadow_frame_bind_group, &[]);
        for draw in context
            .draws
            .iter()
            .filter(|draw| draw.key.uses_shadow_map())
        {
            // Faces hidden from the eye can still cast shadows: every grid instance of the
            // draw's triangles is drawn (one instance per triangle).
            let mesh = &context.meshes[draw.mesh];
            let runs: Vec<std::ops::Range<u32>> = mesh
                .index_ranges(draw.submesh)
                .into_iter()
                .map(|range| range.start / 3..range.end / 3)
                .collect();
            record_draw(&mut pass, context, draw, &runs, |key, part| {
                context.pipelines.shadow_pipeline(key, part)
            });
        }
        Ok(())
    }
}

/// World bounds of the draws that cast into the shadow map, grown by their relief's depth.
pub(crate) fn shadow_bounds(
    meshes: &[GpuMesh],
    materials: &[GpuMaterial],
    scene: &FrameScene,
    draws: &[PreparedDraw],
) -> (Vec3, Vec3) {
    let mut min = Vec3::splat(f32::INFINITY);
    let mut max = Vec3::splat(f32::NEG_INFINITY);
    for (draw, item) in draws.iter().zip(&scene.draws) {
        if !draw.key.uses_shadow_map() {
            continue;
        }
        let mesh = &meshes[draw.mesh];
        let material = &materials[draw.material];
        let params = &material.params;
        let bias = spec(draw.key.method).bias(params);
        let depth = bias.abs().max((params.scale + bias).abs()) * mesh.uv.uv_length;
        let (lo, hi) = (mesh.bounds.0 - depth, mesh.bounds.1 + depth);
        for corner in 0..8 {
            let p = Vec3::new(
                if corner & 1 == 0 { lo.x } else { hi.x },
                if corner & 2 == 0 { lo.y } else { hi.y },
                if corner & 4 == 0 { lo.z } else { hi.z },
            );
            let world = item.transform.transform_point3(p);
            if world.is_finite() {
                min = min.min(world);
                max = max.max(world);
            }
        }
    }
    if min.cmple(max).all() {
        (min, max)
    } else {
        (Vec3::ZERO, Vec3::ZERO)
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
            kind: crate::core::scene::LightKind::Point,
        };
        let bounds = (Vec3::new(-0.5, -0.1, -0.5), Vec3::new(0.5, 0.1, 0.5));
        let directional = PointLight {
            kind: crate::core::scene::LightKind::Directional {
                direction: Vec3::new(-0.3, -1.0, 0.2),
            },
            ..light
        };
        let straight_down = PointLight {
            kind: crate::core::scene::LightKind::Directional {
                direction: Vec3::NEG_Y,
            },
            ..light
        };
        assert_eq!(
            light_view(&light, bounds).0,
            light_camera(&light, bounds).view_projection(1.0)
        );
        for view_proj in [
            light_view(&light, bounds).0,
            light_view(&directional, bounds).0,
            light_view(&straight_down, bounds).0,
        ] {
            assert_encloses(view_proj, bounds);
        }
        // Orthographic along the direction: two points one behind the other along it land on
        // the same shadow-map texel, the nearer one (towards the light) at a smaller depth.
        let (view_proj, _) = light_view(&directional, bounds);
        let d = Vec3::new(-0.3, -1.0, 0.2).normalize();
        let a = view_proj.project_point3(Vec3::new(0.1, 0.05, -0.1));
        let b = view_proj.project_point3(Vec3::new(0.1, 0.05, -0.1) + d * 0.1);
        assert!((a.truncate() - b.truncate()).length() < 1e-5, "{a} {b}");
        assert!(a.z < b.z, "{a} {b}");
    }

    fn assert_encloses(view_proj: Mat4, bounds: (Vec3, Vec3)) {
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
