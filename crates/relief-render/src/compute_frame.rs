//! The compute path's per-frame setup on the renderer: each batch's bounds and tile segment
//! (`compute_draws`), and the bind groups over the frame's transients. What the passes record is
//! `compute_passes`; what the path is and which formats it uses, `compute_path`. Kept apart from
//! `renderer.rs` so that the forward frame reads without the compute path's bookkeeping.

use std::collections::HashMap;

use crate::RenderError;
use crate::compute_path::{
    Attributes, ComputeBindGroups, GBUFFER_A, GBUFFER_B, VISIBILITY_IDS, computed,
};
use crate::frame::{DEPTH, PreparedDraw};
use crate::gpu::GpuContext;
use crate::renderer::Renderer;
use crate::scene::FrameScene;

impl Renderer {
    /// Each draw's batch's bounds and tile segment for the compute pass
    /// ([`ComputeFrame::draws`]), uploaded to `compute_draws`: from the projected bounds of the
    /// batch's meshes, nothing for draws the compute pass does not shade.
    pub(crate) fn write_compute_draws(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        draws: &[PreparedDraw],
        size: (u32, u32),
    ) -> Vec<crate::compute_tiles::ComputeDraw> {
        let view_proj = scene
            .camera
            .view_projection(size.0 as f32 / size.1.max(1) as f32);
        // A batch's draws share mesh, submesh and variant (`frame::batches`), and its dispatch
        // covers the union of its draws' pixels: the batch's world bounds (each draw's mesh box
        // transformed as centre and extents, a few operations a draw) are projected once. That
        // rectangle holds every draw's own, a little wider where instances are rotated.
        let batches: Vec<std::ops::Range<usize>> = crate::frame::batch_ranges(draws).collect();
        let mut rects: Vec<Option<[u32; 4]>> = vec![None; draws.len()];
        let mut first_triangles = vec![0; draws.len()];
        for batch in &batches {
            let lead = &draws[batch.start];
            if !computed(lead) {
                continue;
            }
            let mesh = &self.meshes[lead.mesh];
            let transforms = scene.draws[batch.clone()].iter().map(|item| item.transform);
            let rect = match crate::compute_path::world_bounds(mesh.bounds, transforms) {
                Some(world) => crate::compute_path::pixel_rect(
                    view_proj,
                    crate::compute_path::box_corners(world),
                    size,
                ),
                // A transform that is not finite: its pixels could be anywhere.
                None => [0, 0, size.0, size.1],
            };
            // The first triangle of the draws' index span: the visibility buffer's triangle
            // index counts from it (`compute_passes::index_span`).
            let first = crate::compute_passes::index_span(&mesh.index_ranges(lead.submesh))
                .map_or(0, |span| span.start / 3);
            rects[batch.clone()].fill(Some(rect));
            first_triangles[batch.clone()].fill(first);
        }
        let mut planned = crate::compute_tiles::plan(&rects, batches, size);
        for (entry, first) in planned.iter_mut().zip(first_triangles) {
            entry.tiles[2] = first;
        }
        self.compute_tiles.write(&gpu.device, &gpu.queue, &planned);
        planned
    }

    /// The compute path's bind groups for this frame's transients (the blit's source only where
    /// the frame `blits` its result).
    pub(crate) fn compute_bind_groups(
        &self,
        gpu: &GpuContext,
        resources: &relief_graph::Resources<'_>,
        shaded: &wgpu::TextureView,
        draws: &[PreparedDraw],
        blits: bool,
    ) -> Result<ComputeBindGroups, RenderError> {
        let attributes = self.pipelines.compute.attributes;
        let shaded_format = self.pipelines.compute.shaded;
        let group3 = self.layouts.compute(shaded_format).ok_or_else(|| {
            RenderError::Unsupported(format!(
                "store the compute path's result as {shaded_format:?}"
            ))
        })?;
        let view = |binding, view| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(view),
        };
        fn buffer(binding: u32, buffer: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
            wgpu::BindGroupEntry {
                binding,
                resource: buffer.as_entire_binding(),
            }
        }
        let tiles = &self.compute_tiles;
        // What every group-3 layout binds: the result, the uniform, the draws and the tile list.
        let common = [
            view(6, shaded),
            buffer(9, &self.compute_uniform),
            buffer(10, &tiles.draws),
            buffer(11, &tiles.list),
        ];
        let (mut shade, mut visibility) = (None, HashMap::new());
        // The target cs_tiles reads the draw from: the G-buffer's second, or the visibility buffer.
        let draw_target = match attributes {
            Attributes::GBuffer => {
                shade = Some(
                    gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("compute shading"),
                        layout: &group3.shade,
                        entries: &[
                            &common[..],
                            &[
                                view(3, resources.view(GBUFFER_A)?),
                                view(4, resources.view(GBUFFER_B)?),
                                view(5, resources.view(DEPTH)?),
                                buffer(12, &tiles.counts),
                            ],
                        ]
                        .concat(),
                    }),
                );
                resources.view(GBUFFER_B)?
            }
            Attributes::Visibility => {
                let ids = resources.view(VISIBILITY_IDS)?;
                for draw in draws.iter().filter(|draw| computed(draw)) {
                    let mesh = &self.meshes[draw.mesh];
                    // An empty buffer cannot be bound; such a mesh draws no pixel anyway.
                    if visibility.contains_key(&draw.mesh)
                        || mesh.vertices.size() == 0
                        || mesh.indices.size() == 0
                    {
                        continue;
                    }
                    let group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("visibility shading"),
                        layout: &group3.visibility,
                        entries: &[
                            &common[..],
                            &[
                                view(4, ids),
                                buffer(14, &mesh.vertices),
                                buffer(15, &mesh.indices),
                            ],
                        ]
                        .concat(),
                    });
                    visibility.insert(draw.mesh, group);
                }
                ids
            }
        };
        let tile_group = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("compute tiles"),
            layout: &group3.tiles,
            entries: &[
                &common[..],
                &[
                    view(4, draw_target),
                    view(5, resources.view(DEPTH)?),
                    buffer(12, &tiles.counts),
                    buffer(13, &tiles.args),
                ],
            ]
            .concat(),
        });
        // The pipeline was prepared by the frame that blits.
        let blit = match blits {
            true => self.pipelines.compute.blit(self.pipelines.formats().color),
            false => None,
        }
        .map(|(_, layout)| {
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("blit source"),
                layout,
                entries: &[view(0, shaded)],
            })
        });
        Ok(ComputeBindGroups {
            attributes,
            shade,
            visibility,
            tiles: tile_group,
            blit,
        })
    }
}
