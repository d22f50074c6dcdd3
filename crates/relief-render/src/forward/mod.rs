//! The forward path: the surface pass draws every draw the compute path does not shade with its
//! variant's render pipeline, after the light's shadow pass where a draw reads the shadow map
//! ([`shadow`]). [`ForwardPasses`] declares the passes and their resources in a frame's graph and
//! gives their nodes; what they draw is the frame's
//! [`PreparedDraw`](crate::core::draw::PreparedDraw) list. It must never know
//! which other path shares the frame beyond "the frame already holds a picture and depth".

pub mod shadow;

use relief_graph::{GraphError, PassKind, PassNode, RenderGraph, Resources, TextureInfo};

use crate::core::draw::{FrameContext, batches, begin_render_pass, record_batch};
use crate::names::{DEPTH, DEPTH_FORMAT, FRAME, SHADOW_MAP, SHADOW_PASS, SURFACE_PASS};

/// The forward pass. On the compute path it draws only the draws the compute pass does not
/// shade, on top of the blit, against the G-buffer pass's depth.
struct SurfacePass {
    /// Whether the frame already holds the compute path's picture and depth.
    after_compute: bool,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for SurfacePass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let frame = resources.view(FRAME)?;
        let depth = resources.view(DEPTH)?;
        let (color_load, depth_load) = if self.after_compute {
            (wgpu::LoadOp::Load, wgpu::LoadOp::Load)
        } else {
            (
                wgpu::LoadOp::Clear(context.clear_color),
                wgpu::LoadOp::Clear(1.0),
            )
        };
        let mut pass = begin_render_pass(
            encoder,
            SURFACE_PASS,
            &[(frame, color_load)],
            Some((depth, depth_load, wgpu::StoreOp::Discard)),
            context.timer.render_pass_writes(SURFACE_PASS),
        );
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        for batch in batches(context.draws) {
            let draw = &batch[0];
            if self.after_compute && draw.computed {
                continue;
            }
            if draw.key.uses_shadow_map() {
                let Some(shadow) = context.shadow_bind_group else {
                    continue;
                };
                pass.set_bind_group(3, shadow, &[]);
            }
            let cull = draw.cull();
            record_batch(&mut pass, context, batch, &draw.grid_runs, |key, part| {
                context.pipelines.forward_pipeline(key, part, cull)
            });
        }
        Ok(())
    }
}

/// The forward path's passes in one frame: the surface pass, after the light's shadow pass where
/// a draw reads the shadow map. Declares them with their resources and gives their nodes.
pub(crate) struct ForwardPasses {
    /// Whether a draw reads the shadow map (the shadow pass runs).
    pub(crate) shadowed: bool,
    /// Whether the surface pass draws at all (on the compute path: some draw is not computed).
    pub(crate) surface: bool,
    /// Whether the frame already holds the compute path's picture and depth.
    pub(crate) after_compute: bool,
}

impl ForwardPasses {
    /// Declares the passes in a `size` frame's graph: the shadow pass creating the shadow map,
    /// and the surface pass creating the depth buffer (or, after the compute path, loading its
    /// picture and depth) and writing the frame.
    pub(crate) fn declare(&self, graph: &mut RenderGraph, size: (u32, u32)) {
        if self.shadowed {
            shadow::declare_pass(graph);
        }
        if !self.surface {
            return;
        }
        let mut surface = graph.add_pass(SURFACE_PASS, PassKind::Render);
        if self.shadowed {
            surface = surface.reads(SHADOW_MAP);
        }
        surface = if self.after_compute {
            // On top of the compute path's picture, against its raster pass's depth.
            surface.reads(DEPTH).reads(FRAME)
        } else {
            let depth =
                TextureInfo::new(size, DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT)
                    .with_label("depth");
            surface.creates(DEPTH, depth)
        };
        surface.writes(FRAME);
    }

    /// The passes' nodes, by pass name.
    pub(crate) fn nodes<'a, 'o>(
        &self,
    ) -> Vec<(String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>)> {
        let mut nodes: Vec<(String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>)> = Vec::new();
        if self.surface {
            let surface = SurfacePass {
                after_compute: self.after_compute,
            };
            nodes.push((SURFACE_PASS.to_owned(), Box::new(surface)));
        }
        if self.shadowed {
            nodes.push((SHADOW_PASS.to_owned(), Box::new(shadow::ShadowPass)));
        }
        nodes
    }
}
