//! The passes of one frame, as render-graph nodes.

use std::collections::HashMap;

use relief_graph::{GraphError, PassNode, Resources};

use crate::material::GpuMaterial;
use crate::mesh::{GpuMesh, GridPattern};
use crate::pipeline::PipelineCache;
use crate::timing::PassTimer;
use crate::variant::{DrawPart, VariantKey};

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
    /// Steps per triangle side of the reference grid (only read by displaced variants).
    pub(crate) grid_steps: u32,
    /// The reference grid's triangle instances to draw (hidden faces of closed meshes culled).
    pub(crate) grid_runs: Vec<std::ops::Range<u32>>,
    /// The bits of the object block's values the fragment stages read that vary per transform
    /// (`orientation.x`, `grid.z`): draws batched into one instanced call share the first one's
    /// uniform block, so these must agree (the rest follows from mesh and material).
    pub(crate) batch_tag: [u32; 2],
    /// Whether the compute pass shades it (its frame is on the compute path and the renderer's
    /// [`ComputeScope`](crate::compute_path::ComputeScope) takes its method); else it draws
    /// forward.
    pub(crate) computed: bool,
}

impl PreparedDraw {
    /// The draw's slot in the object buffer: its uniform block's index, and the instance index
    /// the surface vertex stages read its transform at.
    pub(crate) fn slot(&self) -> u32 {
        self.object_offset / crate::uniforms::OBJECT_UNIFORM_STRIDE as u32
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
    /// The compute path's per-frame bindings, when the frame takes that path.
    pub(crate) compute: Option<crate::compute_path::ComputeFrame<'a>>,
}

/// The forward pass. On the compute path it draws only the draws the compute pass does not
/// shade, on top of the blit, against the G-buffer pass's depth.
pub(crate) struct SurfacePass {
    /// Whether the frame already holds the compute path's picture and depth.
    pub(crate) after_compute: bool,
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
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(SURFACE_PASS),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: frame,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: color_load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: depth_load,
                    store: wgpu::StoreOp::Discard,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(SURFACE_PASS),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        for batch in batches(context.draws) {
            let draw = &batch[0];
            if self.after_compute && crate::compute_path::computed(draw) {
                continue;
            }
            if draw.key.uses_shadow_map() {
                let Some(shadow) = context.shadow_bind_group else {
                    continue;
                };
                pass.set_bind_group(3, shadow, &[]);
            }
            record_batch(&mut pass, context, batch, &draw.grid_runs, |key, part| {
                context.pipelines.compiled_pipeline(key, part)
            });
        }
        Ok(())
    }
}

/// The shadow map, a transient the shadow pass creates and the surface pass reads.
pub const SHADOW_MAP: &str = "shadow map";
/// The depth pass from the light, planned only when a draw reads the shadow map.
pub const SHADOW_PASS: &str = "shadow";

pub(crate) struct ShadowPass;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ShadowPass {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let depth = resources.view(SHADOW_MAP)?;
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(SHADOW_PASS),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: wgpu::LoadOp::Clear(1.0),
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(SHADOW_PASS),
            occlusion_query_set: None,
            multiview_mask: None,
        });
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

/// How many draw calls a frame's passes record for `draws`: as [`record_batch`] and the
/// G-buffer pass issue them (one per submesh range of a surface batch; one per visible run, and
/// per range with seams or caps, of a reference grid), plus the shadow pass's for draws that cast
/// shadows.
pub(crate) fn draw_calls(meshes: &[GpuMesh], draws: &[PreparedDraw], compute: bool) -> usize {
    let mut calls = 0;
    for batch in batches(draws) {
        let draw = &batch[0];
        let mesh = &meshes[draw.mesh];
        if compute && crate::compute_path::computed(draw) {
            // The G-buffer pass draws each run as one instanced call per submesh range.
            calls += mesh.index_ranges(draw.submesh).len();
            continue;
        }
        let ranges = mesh.index_ranges(draw.submesh);
        let grid_calls = |runs: usize| {
            let Some(grid) = mesh.grid.as_ref() else {
                return 0;
            };
            let triangles = |range: &std::ops::Range<u32>| range.start / 3..range.end / 3;
            let seams = match &grid.seams {
                Some(_) => ranges
                    .iter()
                    .filter(|range| !grid.data.seams_of(triangles(range)).is_empty())
                    .count(),
                None => 0,
            };
            let caps = match &grid.caps {
                Some(_) => ranges
                    .iter()
                    .filter(|range| !grid.data.caps_of(triangles(range)).is_empty())
                    .count(),
                None => 0,
            };
            runs + seams + caps
        };
        calls += match draw.key.parts() {
            [DrawPart::Surface] => ranges.len(),
            _ => grid_calls(draw.grid_runs.len()),
        };
        if draw.key.uses_shadow_map() {
            calls += match draw.key.parts() {
                [DrawPart::Surface] => ranges.len(),
                _ => grid_calls(ranges.len()),
            };
        }
    }
    calls
}
