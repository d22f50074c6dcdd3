//! The passes of one frame, as render-graph nodes.

use relief_graph::{PassNode, Resources};
use relief_material::VariantKey;

use crate::material::GpuMaterial;
use crate::mesh::GpuMesh;
use crate::pipeline::PipelineCache;
use crate::timing::PassTimer;

/// The graph resource every frame renders into (imported: a swapchain or offscreen view).
pub const FRAME: &str = "frame";
/// The depth buffer, a transient the surface pass creates.
pub const DEPTH: &str = "depth";
/// The pass that draws every mesh with its variant's pipeline.
pub const SURFACE_PASS: &str = "surface";
/// The pass that draws the user interface on top of the frame.
pub const OVERLAY_PASS: &str = "overlay";

/// Something drawn on top of the finished frame, such as the egui overlay.
pub trait OverlayPass {
    /// Records a render pass that loads and stores `target`.
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
    );
}

/// One draw call, resolved to GPU objects before recording starts.
pub(crate) struct PreparedDraw {
    pub(crate) key: VariantKey,
    pub(crate) mesh: usize,
    pub(crate) material: usize,
    pub(crate) submesh: Option<usize>,
    pub(crate) object_offset: u32,
}

/// What the frame's passes share while recording.
pub(crate) struct FrameContext<'a, 'o> {
    pub(crate) pipelines: &'a PipelineCache,
    pub(crate) meshes: &'a [GpuMesh],
    pub(crate) materials: &'a [GpuMaterial],
    pub(crate) draws: &'a [PreparedDraw],
    pub(crate) frame_bind_group: &'a wgpu::BindGroup,
    pub(crate) object_bind_group: &'a wgpu::BindGroup,
    pub(crate) timer: &'a mut PassTimer,
    pub(crate) overlay: Option<&'a mut (dyn OverlayPass + 'o)>,
    pub(crate) clear_color: wgpu::Color,
}

pub(crate) struct SurfacePass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for SurfacePass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) {
        let (Ok(frame), Ok(depth)) = (resources.view(FRAME), resources.view(DEPTH)) else {
            log::error!("surface pass: frame or depth view missing");
            return;
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(SURFACE_PASS),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: frame,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(context.clear_color),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(SURFACE_PASS),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        for draw in context.draws {
            let (Some(pipeline), Some(material)) = (
                context.pipelines.compiled_pipeline(draw.key),
                context.materials[draw.material].bind_group(draw.key.method),
            ) else {
                continue;
            };
            let mesh = &context.meshes[draw.mesh];
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_bind_group(2, material, &[]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            match draw.submesh {
                Some(index) => {
                    if let Some(range) = mesh.submeshes.get(index) {
                        pass.draw_indexed(range.clone(), 0, 0..1);
                    }
                }
                None => {
                    for range in &mesh.submeshes {
                        pass.draw_indexed(range.clone(), 0, 0..1);
                    }
                }
            }
        }
    }
}

pub(crate) struct OverlayNode;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for OverlayNode {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) {
        let Ok(frame) = resources.view(FRAME) else {
            return;
        };
        if let Some(overlay) = context.overlay.as_deref_mut() {
            overlay.record(
                encoder,
                frame,
                context.timer.render_pass_writes(OVERLAY_PASS),
            );
        }
    }
}
