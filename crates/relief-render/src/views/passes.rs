//! The compare views' own passes: a group's draws into a colour and depth target cut to a
//! strip ([`DrawNode`]), and the compute pass that builds the figures and the ramp image
//! ([`ViewNode`]).

use relief_graph::{GraphError, PassNode, Resources};
use relief_material::ShadingMethod;

use crate::core::draw::{FrameContext, PreparedDraw, begin_render_pass, record_draw};
use crate::core::pipeline::PipelineCache;
use crate::core::variant::FragmentOutput;
use crate::views::{VIEW_PASS, ViewResources};

/// One draw pass of a compare view: a group's draws into a colour and depth target, cut to a
/// strip's columns.
pub(super) struct DrawPass<'a> {
    pub(super) name: String,
    pub(super) color: &'a str,
    pub(super) depth: &'a str,
    /// The first pass into its targets clears them; later strips load.
    pub(super) clear: bool,
    /// The strip's columns `x0..x1` and the frame's height.
    pub(super) scissor: Option<(u32, u32, u32)>,
    pub(super) group: (Option<ShadingMethod>, FragmentOutput),
}

pub(super) struct DrawNode<'a> {
    pub(super) pass: DrawPass<'a>,
    pub(super) pipelines: &'a PipelineCache,
    pub(super) draws: &'a [PreparedDraw],
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for DrawNode<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let color = resources.view(self.pass.color)?;
        let depth = resources.view(self.pass.depth)?;
        let clear_color = match self.pass.group.1 {
            FragmentOutput::Shaded => context.clear_color,
            // Records' background is "not covered": every channel 0.
            FragmentOutput::Probe | FragmentOutput::Steps => wgpu::Color::TRANSPARENT,
        };
        let (color_load, depth_load) = if self.pass.clear {
            (wgpu::LoadOp::Clear(clear_color), wgpu::LoadOp::Clear(1.0))
        } else {
            (wgpu::LoadOp::Load, wgpu::LoadOp::Load)
        };
        let mut pass = begin_render_pass(
            encoder,
            &self.pass.name,
            &[(color, color_load)],
            Some((depth, depth_load, wgpu::StoreOp::Store)),
            context.timer.render_pass_writes(&self.pass.name),
        );
        if let Some((x0, x1, height)) = self.pass.scissor {
            if x1 <= x0 || height == 0 {
                return Ok(());
            }
            pass.set_scissor_rect(x0, 0, x1 - x0, height);
        }
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        let pipelines = self.pipelines;
        for draw in self.draws {
            if draw.key.uses_shadow_map() {
                let Some(shadow) = context.shadow_bind_group else {
                    continue;
                };
                pass.set_bind_group(3, shadow, &[]);
            }
            record_draw(&mut pass, context, draw, &draw.grid_runs, |key, part| {
                pipelines.compiled_pipeline(key, part)
            });
        }
        Ok(())
    }
}

pub(super) struct ViewNode<'a> {
    pub(super) views: &'a ViewResources,
    pub(super) group0: &'a wgpu::BindGroup,
    pub(super) image: Option<&'a wgpu::BindGroup>,
    pub(super) size: (u32, u32),
    pub(super) strips: u32,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ViewNode<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(VIEW_PASS),
            timestamp_writes: context.timer.compute_pass_writes(VIEW_PASS),
        });
        let (width, height) = self.size;
        pass.set_bind_group(0, self.group0, &[]);
        match self.image {
            Some(image) => {
                pass.set_pipeline(&self.views.image_pipeline);
                pass.set_bind_group(1, image, &[]);
            }
            None => pass.set_pipeline(&self.views.stats_pipeline),
        }
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
        // wgpu orders the two dispatches: the histogram is complete before the reduction reads it.
        pass.set_pipeline(&self.views.reduce_pipeline);
        pass.dispatch_workgroups(self.strips.div_ceil(16), 1, 1);
        Ok(())
    }
}
