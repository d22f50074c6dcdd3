//! A frame's draws as the passes record them: each [`PreparedDraw`] resolved to GPU objects
//! before recording, runs of them batched into instanced calls, the [`FrameContext`] every pass
//! of a frame graph shares, and the recording of one draw's parts with whichever pipelines a pass
//! uses. Every path records through here; this module must never know which passes a frame has.

use std::collections::HashMap;

use relief_graph::{GraphError, PassKind, PassNode, RenderGraph, Resources};

use crate::core::material::GpuMaterial;
use crate::core::mesh::{GpuMesh, GridPattern};
use crate::core::pipeline::PipelineCache;
use crate::core::timing::PassTimer;
use crate::core::variant::{DrawPart, VariantKey};
use crate::names::{FRAME, OBJECT_UNIFORM_STRIDE, OVERLAY_PASS};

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
    /// Steps per triangle side of the reference grid (only read by displaced variants).
    pub(crate) grid_steps: u32,
    /// The reference grid's triangle instances to draw (hidden faces of closed meshes culled).
    pub(crate) grid_runs: Vec<std::ops::Range<u32>>,
    /// The bits of the object block's values the fragment stages read that vary per transform
    /// (`handedness`, `world_uv_length`): draws batched into one instanced call share the first one's
    /// uniform block, so these must agree (the rest follows from mesh and material).
    pub(crate) batch_tag: [u32; 3],
    /// Whether the compute pass shades it (its frame is on the compute path and the renderer's
    /// `ComputeScope` takes its method); else it draws
    /// forward.
    pub(crate) computed: bool,
}

impl PreparedDraw {
    /// The draw's slot in the object buffer: its uniform block's index, and the instance index
    /// the surface vertex stages read its transform at.
    pub(crate) fn slot(&self) -> u32 {
        self.object_offset / OBJECT_UNIFORM_STRIDE as u32
    }

    /// The faces a raster pass may drop for it: the back faces where its object block says so
    /// (`cull_back`: a closed mesh seen from outside its bounds), by winding the front ones
    /// under a mirroring transform, which flips every triangle's winding.
    pub(crate) fn cull(&self) -> Option<wgpu::Face> {
        let [handedness, _, cull_back] = self.batch_tag;
        (cull_back != 0).then(|| match f32::from_bits(handedness) < 0.0 {
            true => wgpu::Face::Front,
            false => wgpu::Face::Back,
        })
    }

    /// Whether `next` can join this draw's instanced call: the same surface variant, mesh,
    /// submesh and material, the very next slot, and the same per-transform fragment values.
    fn batches_with(&self, next: &PreparedDraw) -> bool {
        matches!(self.key.parts(), [DrawPart::Surface])
            && next.key == self.key
            && next.mesh == self.mesh
            && next.submesh == self.submesh
            && next.material == self.material
            && next.slot() == self.slot() + 1
            && next.batch_tag == self.batch_tag
    }
}

/// Splits `draws` into runs drawn as one instanced call each: consecutive draws that
/// [`PreparedDraw::batches_with`] their predecessor. The scene file's instancing spawns an
/// object's copies one after another, so a grid of cubes is one run.
pub(crate) fn batches(draws: &[PreparedDraw]) -> impl Iterator<Item = &[PreparedDraw]> {
    draws.chunk_by(|a, b| a.batches_with(b))
}

/// [`batches`] as ranges of `draws`' indices.
pub(crate) fn batch_ranges(draws: &[PreparedDraw]) -> impl Iterator<Item = std::ops::Range<usize>> {
    batches(draws).scan(0, |start, batch| {
        let range = *start..*start + batch.len();
        *start = range.end;
        Some(range)
    })
}

/// What the frame's passes share while recording.
pub(crate) struct FrameContext<'a, 'o> {
    pub(crate) pipelines: &'a PipelineCache,
    pub(crate) meshes: &'a [GpuMesh],
    pub(crate) materials: &'a [GpuMaterial],
    pub(crate) draws: &'a [PreparedDraw],
    pub(crate) patterns: &'a HashMap<u32, GridPattern>,
    pub(crate) frame_bind_group: &'a wgpu::BindGroup,
    /// The light's view, bound as group 0 in the shadow pass.
    pub(crate) shadow_frame_bind_group: &'a wgpu::BindGroup,
    /// Group 3 of variants that read the shadow map (present when the shadow pass runs).
    pub(crate) shadow_bind_group: Option<&'a wgpu::BindGroup>,
    pub(crate) object_bind_group: &'a wgpu::BindGroup,
    pub(crate) timer: &'a mut PassTimer,
    pub(crate) overlay: Option<&'a mut (dyn OverlayPass + 'o)>,
    pub(crate) clear_color: wgpu::Color,
}

/// Records one draw's parts with the pipelines `pipeline_of` gives (the surface pass's or the
/// shadow pass's), the reference grid restricted to `grid_runs`.
pub(crate) fn record_draw<'p>(
    pass: &mut wgpu::RenderPass<'_>,
    context: &FrameContext<'p, '_>,
    draw: &PreparedDraw,
    grid_runs: &[std::ops::Range<u32>],
    pipeline_of: impl Fn(VariantKey, DrawPart) -> Option<&'p wgpu::RenderPipeline>,
) {
    record_batch(
        pass,
        context,
        std::slice::from_ref(draw),
        grid_runs,
        pipeline_of,
    );
}

/// [`record_draw`] for a run of [`batches`]: the first draw's state is set once and its surface
/// drawn with one instance per draw of the run (instances = the run's slots). A reference grid
/// run is always one draw (its instances are triangles).
pub(crate) fn record_batch<'p>(
    pass: &mut wgpu::RenderPass<'_>,
    context: &FrameContext<'p, '_>,
    batch: &[PreparedDraw],
    grid_runs: &[std::ops::Range<u32>],
    pipeline_of: impl Fn(VariantKey, DrawPart) -> Option<&'p wgpu::RenderPipeline>,
) {
    let Some(draw) = batch.first() else {
        return;
    };
    let Some(material) = context.materials[draw.material].bind_group(draw.key.method) else {
        return;
    };
    let mesh = &context.meshes[draw.mesh];
    let ranges = mesh.index_ranges(draw.submesh);
    let instances = draw.slot()..draw.slot() + batch.len() as u32;
    pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
    pass.set_bind_group(2, material, &[]);
    for &part in draw.key.parts() {
        let Some(pipeline) = pipeline_of(draw.key, part) else {
            continue;
        };
        pass.set_pipeline(pipeline);
        match part {
            DrawPart::Surface => {
                pass.set_vertex_buffer(0, mesh.vertices.slice(..));
                pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
                for range in &ranges {
                    pass.draw_indexed(range.clone(), 0, instances.clone());
                }
            }
            DrawPart::Cap => {
                let Some(caps) = mesh
                    .grid
                    .as_ref()
                    .and_then(|grid| grid.caps.as_ref().map(|c| (grid, c)))
                else {
                    continue;
                };
                pass.set_vertex_buffer(0, caps.1.slice(..));
                for range in &ranges {
                    let owned = caps.0.data.caps_of(range.start / 3..range.end / 3);
                    if !owned.is_empty() {
                        pass.draw(0..3, owned);
                    }
                }
            }
            DrawPart::Grid | DrawPart::Seam => {
                let (Some(grid), Some(pattern)) =
                    (mesh.grid.as_ref(), context.patterns.get(&draw.grid_steps))
                else {
                    continue;
                };
                if part == DrawPart::Grid {
                    pass.set_vertex_buffer(0, grid.triangles.slice(..));
                    pass.set_index_buffer(pattern.grid.slice(..), wgpu::IndexFormat::Uint32);
                    for run in grid_runs {
                        pass.draw_indexed(0..pattern.grid_len, 0, run.clone());
                    }
                } else if let Some(seams) = &grid.seams {
                    pass.set_vertex_buffer(0, seams.slice(..));
                    pass.set_index_buffer(pattern.seam.slice(..), wgpu::IndexFormat::Uint32);
                    for range in &ranges {
                        let owned = grid.data.seams_of(range.start / 3..range.end / 3);
                        if !owned.is_empty() {
                            pass.draw_indexed(0..pattern.seam_len, 0, owned);
                        }
                    }
                }
            }
        }
    }
}

/// Declares the overlay pass on top of the frame (where the app hands one in).
pub(crate) fn declare_overlay(graph: &mut RenderGraph) {
    graph
        .add_pass(OVERLAY_PASS, PassKind::Render)
        .reads(FRAME)
        .writes(FRAME);
}

/// The app's overlay (an [`OverlayPass`]) as a graph node, recorded on top of the frame.
pub(crate) struct OverlayNode;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for OverlayNode {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let frame = resources.view(FRAME)?;
        if let Some(overlay) = context.overlay.as_deref_mut() {
            overlay.record(
                encoder,
                frame,
                context.timer.render_pass_writes(OVERLAY_PASS),
            );
        }
        Ok(())
    }
}

/// Begins the render pass `label` into `colors` (each loaded as given and stored) and, where
/// given, `depth` (loaded and stored as given): the one attachment setup every pass shares.
pub(crate) fn begin_render_pass<'e>(
    encoder: &'e mut wgpu::CommandEncoder,
    label: &str,
    colors: &[(&wgpu::TextureView, wgpu::LoadOp<wgpu::Color>)],
    depth: Option<(&wgpu::TextureView, wgpu::LoadOp<f32>, wgpu::StoreOp)>,
    timestamp_writes: Option<wgpu::RenderPassTimestampWrites<'_>>,
) -> wgpu::RenderPass<'e> {
    let color_attachments: Vec<Option<wgpu::RenderPassColorAttachment<'_>>> = colors
        .iter()
        .map(|&(view, load)| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load,
                    store: wgpu::StoreOp::Store,
                },
            })
        })
        .collect();
    encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &color_attachments,
        depth_stencil_attachment: depth.map(|(view, load, store)| {
            wgpu::RenderPassDepthStencilAttachment {
                view,
                depth_ops: Some(wgpu::Operations { load, store }),
                stencil_ops: None,
            }
        }),
        timestamp_writes,
        occlusion_query_set: None,
        multiview_mask: None,
    })
}
