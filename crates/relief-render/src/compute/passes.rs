//! The compute shading path's render-graph nodes (declared by
//! [`declare_passes`](crate::compute::path::declare_passes) and the frame's graph): the thin
//! raster pass (G-buffer or visibility buffer), the shading pass (`cs_tiles`, `cs_tile_args`,
//! then one `cs_shade` dispatch per batch), and the pass that brings the result into the frame: a
//! plain copy where the frame has the result's format, a blit otherwise. What the path is and why
//! lives in [`crate::compute::path`]; this file records its commands.

use relief_graph::{GraphError, PassNode, Resources};

use relief_graph::{PassKind, RenderGraph};

use crate::compute::path::{ComputeFrame, declare_passes};
use crate::core::draw::{FrameContext, batches, begin_render_pass};
use crate::core::formats::{Attributes, ShadedFormat, takes_copies, takes_whole_frame};
use crate::core::mesh::index_span;
use crate::names::{
    BLIT_PASS, COPY_PASS, DEPTH, FRAME, GBUFFER_A, GBUFFER_B, SHADE_PASS, SHADED, VISIBILITY_IDS,
};

/// How the compute path's result reaches the frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Delivery {
    /// The shading pass writes the frame itself ([`written_into`]).
    Direct,
    /// A plain copy ([`copies_into`]).
    Copy,
    /// The blit's shader (every other frame format).
    Blit,
    /// Not at all: another pass (a compare view's) reads [`SHADED`].
    Kept,
}

impl Delivery {
    /// How a result stored as `shaded` reaches `target`: a target that takes storage writes of
    /// the result's format is written by the shading pass itself; one of the result's format up
    /// to sRGB takes a copy; others need the blit's shader.
    pub(crate) fn into(target: &wgpu::Texture, shaded: ShadedFormat) -> Self {
        if written_into(target, shaded) {
            Delivery::Direct
        } else if copies_into(target, shaded) {
            Delivery::Copy
        } else {
            Delivery::Blit
        }
    }
}

/// The compute path's passes in one frame graph: the raster pass, the shading pass and what
/// brings the result to the frame. Declares them with their resources and gives their nodes.
pub(crate) struct ComputePasses {
    pub(crate) attributes: Attributes,
    /// Which raster writes the visibility buffer.
    pub(crate) raster: crate::compute::raster::Raster,
    pub(crate) shaded: ShadedFormat,
    pub(crate) delivery: Delivery,
}

impl ComputePasses {
    /// Declares the passes in a `size` frame's graph ([`declare_passes`], then the copy or
    /// blit into the frame).
    pub(crate) fn declare(&self, graph: &mut RenderGraph, size: (u32, u32)) {
        let direct = self.delivery == Delivery::Direct;
        declare_passes(
            graph,
            size,
            (self.attributes, self.raster),
            self.shaded,
            direct,
        );
        let delivery = match self.delivery {
            Delivery::Direct | Delivery::Kept => return,
            Delivery::Copy => graph.add_pass(COPY_PASS, PassKind::Copy),
            Delivery::Blit => graph.add_pass(BLIT_PASS, PassKind::Render),
        };
        delivery.reads(SHADED).writes(FRAME);
    }

    /// The passes' nodes, by pass name, recording with `frame`'s bindings.
    pub(crate) fn nodes<'a, 'o>(
        &self,
        frame: ComputeFrame<'a>,
    ) -> Vec<(String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>)> {
        let blit = frame.groups.blit.as_ref();
        let raster = match (&frame.groups.raster, frame.raster) {
            (Some((setup, tiles)), Some((dispatches, count))) => {
                crate::compute::raster::node(crate::compute::raster::RasterFrame {
                    dispatches,
                    setup,
                    tiles,
                    count,
                    size: frame.size,
                })
            }
            _ => raster_node(self.attributes),
        };
        let mut nodes = vec![
            raster,
            (
                SHADE_PASS.to_owned(),
                Box::new(ShadePass { frame }) as Box<_>,
            ),
        ];
        match self.delivery {
            Delivery::Direct | Delivery::Kept => {}
            Delivery::Copy => nodes.push((COPY_PASS.to_owned(), Box::new(CopyPass))),
            Delivery::Blit => nodes.push((
                BLIT_PASS.to_owned(),
                Box::new(BlitPass {
                    name: BLIT_PASS,
                    source: blit,
                }),
            )),
        }
        nodes
    }
}

/// The raster pass's name and node for `attributes` (the frame's and the steps view's graphs).
pub(crate) fn raster_node<'a, 'o>(
    attributes: Attributes,
) -> (String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>) {
    (
        attributes.raster_pass().to_owned(),
        Box::new(RasterPass { attributes }),
    )
}

/// The thin raster pass: the G-buffer or the visibility buffer, and depth.
pub(crate) struct RasterPass {
    pub(crate) attributes: Attributes,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for RasterPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        // Zero: draw index 0, no geometry.
        let clear = wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT);
        let targets = match self.attributes {
            Attributes::GBuffer => vec![
                (resources.view(GBUFFER_A)?, clear),
                (resources.view(GBUFFER_B)?, clear),
            ],
            Attributes::Visibility => vec![(resources.view(VISIBILITY_IDS)?, clear)],
        };
        let name = self.attributes.raster_pass();
        let mut pass = begin_render_pass(
            encoder,
            name,
            &targets,
            Some((
                resources.view(DEPTH)?,
                wgpu::LoadOp::Clear(1.0),
                wgpu::StoreOp::Store,
            )),
            context.timer.render_pass_writes(name),
        );
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        // One instanced call per run of consecutive draws of one mesh, submesh, material and
        // variant (`frame::batches`): the vertex stage reads each draw's transform at its
        // instance index (its slot), and the fragment stage its index from it (`draw_index`).
        for batch in batches(context.draws) {
            let draw = &batch[0];
            if !draw.computed {
                continue;
            }
            let Some(pipeline) = context
                .pipelines
                .compute
                .raster(draw.key.layout, draw.cull())
            else {
                continue;
            };
            let mesh = &context.meshes[draw.mesh];
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            let instances = draw.slot()..draw.slot() + batch.len() as u32;
            match self.attributes {
                Attributes::GBuffer => {
                    for range in mesh.index_ranges(draw.submesh) {
                        pass.draw_indexed(range, 0, instances.clone());
                    }
                }
                // One call over the draw's span, so the primitive index (which restarts at each
                // instance) counts the triangles from its first (`ComputeDraw::tiles[2]`).
                Attributes::Visibility => {
                    if let Some(span) = index_span(&mesh.index_ranges(draw.submesh)) {
                        pass.draw_indexed(span, 0, instances);
                    }
                }
            }
        }
        Ok(())
    }
}

/// The shading pass: the tile lists, then one dispatch per batch of computed draws, with the
/// frame's compute bindings.
pub(crate) struct ShadePass<'a> {
    pub(crate) frame: ComputeFrame<'a>,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ShadePass<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let frame = &self.frame;
        encoder.clear_buffer(&frame.tiles.counts, 0, None);
        encoder.clear_buffer(&frame.tiles.list, 0, None);
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(SHADE_PASS),
            timestamp_writes: context.timer.compute_pass_writes(SHADE_PASS),
        });
        // The background and each draw's tile list, then each list's dispatch size.
        if let Some((tiles, args)) = context.pipelines.compute.tiles() {
            pass.set_bind_group(3, &frame.groups.tiles, &[]);
            pass.set_pipeline(tiles);
            let tile = crate::compute::tiles::TILE;
            // An invocation per tile row: 8 tile columns × 8 rows a workgroup.
            let columns = frame.size.0.div_ceil(tile);
            pass.dispatch_workgroups(columns.div_ceil(8), frame.size.1.div_ceil(8), 1);
            pass.set_pipeline(args);
            pass.dispatch_workgroups((frame.draws.len() as u32).div_ceil(64).max(1), 1, 1);
        }
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        if let Some(shade) = &frame.groups.shade {
            pass.set_bind_group(3, shade, &[]);
        }
        let visibility = frame.groups.attributes == Attributes::Visibility;
        // One dispatch per batch, at its first draw: its object block is the one the method
        // functions read (what they read of it is the batch's, `frame::batches`), and each pixel
        // finds its own draw in the G-buffer or the visibility buffer.
        for (index, draw) in context.draws.iter().enumerate() {
            let Some(entry) = frame.draws.get(index) else {
                continue;
            };
            if !draw.computed || !entry.leads(index) || entry.is_empty() {
                continue;
            }
            let (Some(pipeline), Some(material)) = (
                context.pipelines.compute.shade(draw.key),
                context.materials[draw.material].bind_group(draw.key.method),
            ) else {
                continue;
            };
            if visibility {
                // The batch's mesh as storage.
                let Some(group) = frame.groups.visibility.get(&draw.mesh) else {
                    continue;
                };
                pass.set_bind_group(3, group, &[]);
            }
            pass.set_pipeline(pipeline);
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_bind_group(2, material, &[]);
            if entry.listed() {
                pass.dispatch_workgroups_indirect(&frame.tiles.args, index as u64 * 12);
            } else {
                let [x0, y0, x1, y1] = entry.rect;
                pass.dispatch_workgroups((x1 - x0).div_ceil(8), (y1 - y0).div_ceil(8), 1);
            }
        }
        Ok(())
    }
}

/// Whether the compute path's result, stored as `shaded`, reaches `target` by a plain copy, with
/// no shader: it has the result's format up to sRGB-ness (the shader then encodes) and takes
/// copies. Probe records copy into their Rgba32Float targets and the lit colour into 8-bit RGBA
/// (and, where the device stores BGRA, BGRA) frames; other formats need the blit.
pub(crate) fn copies_into(target: &wgpu::Texture, shaded: ShadedFormat) -> bool {
    shaded.copies_to(target.format()) && takes_copies(target)
}

/// Whether the shading pass can write `target` itself, so its result needs neither copy nor
/// blit: the target takes storage writes of the result's exact format (a probe's `Rgba32Float`
/// records; an sRGB frame never does, as sRGB formats take no storage writes).
pub(crate) fn written_into(target: &wgpu::Texture, shaded: ShadedFormat) -> bool {
    takes_whole_frame(target, wgpu::TextureUsages::STORAGE_BINDING)
        && target.format() == shaded.texture_format()
}

/// The compute path's result copied into a frame of its own format ([`copies_into`]): a
/// transfer, not a full-screen fragment pass, which matters where fragment work runs on a few
/// of the chip's units. Timed where the device can write timestamps between passes.
pub(crate) struct CopyPass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for CopyPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let source = resources.view(SHADED)?.texture();
        let target = resources.view(FRAME)?.texture();
        let end = context.timer.encoder_start(encoder, COPY_PASS);
        encoder.copy_texture_to_texture(
            source.as_image_copy(),
            target.as_image_copy(),
            wgpu::Extent3d {
                width: source.width().min(target.width()),
                height: source.height().min(target.height()),
                depth_or_array_layers: 1,
            },
        );
        context.timer.encoder_end(encoder, end);
        Ok(())
    }
}

/// A full-frame copy into the frame's format: of the compute path's result or of a compare view's
/// image, through `source` (none: nothing to copy, the pass records nothing).
pub(crate) struct BlitPass<'b> {
    pub(crate) name: &'static str,
    pub(crate) source: Option<&'b wgpu::BindGroup>,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for BlitPass<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let format = context.pipelines.formats().color;
        let Some(source) = self.source else {
            return Ok(());
        };
        let mut pass = begin_render_pass(
            encoder,
            self.name,
            &[(
                resources.view(FRAME)?,
                wgpu::LoadOp::Clear(context.clear_color),
            )],
            None,
            context.timer.render_pass_writes(self.name),
        );
        if let Some((pipeline, _)) = context.pipelines.compute.blit(format) {
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, source, &[]);
            pass.draw(0..3, 0..1);
        }
        Ok(())
    }
}
