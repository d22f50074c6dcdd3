//! The compute path's state on the renderer and its per-frame setup: which methods it shades
//! and with which raster attributes, each batch's bounds and tile segment (`compute_draws`), and
//! the bind groups over the frame's transients. What the passes record is
//! [`crate::compute::passes`]; what the path is and which formats it uses,
//! [`crate::compute::path`].

use std::collections::HashMap;

use crate::RenderError;
use crate::compute::path::{ComputeBindGroups, ComputeScope, ComputeShadeUniform};
use crate::compute::raster::{Raster, RasterBuffers, RasterChoice, RasterDispatch};
use crate::compute::tiles::{ComputeDraw, TileBuffers};
use crate::core::draw::{PreparedDraw, batch_ranges};
use crate::core::formats::Attributes;
use crate::core::gpu::GpuContext;
use crate::core::mesh::GpuMesh;
use crate::core::method::ShadingPath;
use crate::core::resources::GpuCore;
use crate::core::scene::{DrawItem, FrameScene};
use crate::names::{DEPTH, GBUFFER_A, GBUFFER_B, GBUFFER_MAX_DRAWS, VISIBILITY_IDS};

/// The compute path's settings and per-frame buffers: what the renderer keeps for it between
/// frames.
pub(crate) struct ComputePath {
    /// Which methods the compute path shades (`Renderer::set_compute_scope`).
    pub(crate) scope: ComputeScope,
    /// The raster attributes as asked for (`Renderer::set_compute_attributes`).
    pub(crate) attributes: Attributes,
    /// Why this device cannot run the visibility buffer, if it cannot.
    pub(crate) visibility_unavailable: Option<String>,
    /// Whether the warning that a frame had too many draws for the G-buffer was given.
    warned_gbuffer_draws: bool,
    /// The largest storage buffer binding, which a mesh must fit for the visibility buffer.
    max_storage_binding: u64,
    /// The shading pass's parameters (`ComputeShade` in `compute.wgsl`).
    pub(crate) uniform: wgpu::Buffer,
    /// The per-draw bounds and tile lists (`compute_draws` and the tile buffers in
    /// `compute.wgsl`), grown on demand.
    pub(crate) tiles: TileBuffers,
    /// Which raster writes the visibility buffer, as asked for (`Renderer::set_compute_raster`).
    pub(crate) raster_choice: RasterChoice,
    /// The compute raster's buffers, grown on demand.
    pub(crate) raster: RasterBuffers,
    /// This frame's compute raster dispatches (empty on the hardware pass).
    pub(crate) raster_dispatches: Vec<RasterDispatch>,
}

impl ComputePath {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        Self {
            scope: ComputeScope::default(),
            attributes: Attributes::default(),
            visibility_unavailable: crate::compute::path::visibility_unavailable(device),
            warned_gbuffer_draws: false,
            max_storage_binding: device.limits().max_storage_buffer_binding_size,
            uniform: device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("compute shading params"),
                size: std::mem::size_of::<ComputeShadeUniform>() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            }),
            tiles: TileBuffers::new(device),
            raster_choice: RasterChoice::default(),
            raster: RasterBuffers::new(device),
            raster_dispatches: Vec::new(),
        }
    }

    /// Takes `attributes` as asked for, warning once per change where the device cannot run the
    /// visibility buffer.
    pub(crate) fn set_attributes(&mut self, attributes: Attributes) {
        // Once per change, not per frame: probes and benches set it before every frame.
        if attributes == Attributes::Visibility
            && attributes != self.attributes
            && let Some(why) = &self.visibility_unavailable
        {
            log::warn!("compute path: the G-buffer instead of the visibility buffer: {why}");
        }
        self.attributes = attributes;
    }

    /// The attributes this device runs of those asked for.
    pub(crate) fn runnable_attributes(&self) -> Attributes {
        match self.visibility_unavailable {
            Some(_) => Attributes::GBuffer,
            None => self.attributes,
        }
    }

    /// The path a frame of `items` takes when `path` is chosen: forward where the raster pass
    /// cannot tell its draws apart (more than [`GBUFFER_MAX_DRAWS`] on the G-buffer), with a
    /// warning the first time.
    pub(crate) fn frame_path(
        &mut self,
        path: ShadingPath,
        meshes: &[GpuMesh],
        items: &[DrawItem],
    ) -> ShadingPath {
        let too_many = items.len() > GBUFFER_MAX_DRAWS
            && self.frame_attributes(meshes, items) == Attributes::GBuffer;
        if path != ShadingPath::Compute || !too_many {
            return path;
        }
        if !self.warned_gbuffer_draws {
            self.warned_gbuffer_draws = true;
            log::warn!(
                "compute path: {} draws are more than the G-buffer's draw field holds ({}): these \
                 frames take the forward path (the visibility buffer holds them: --attributes \
                 visibility)",
                items.len(),
                GBUFFER_MAX_DRAWS
            );
        }
        ShadingPath::Forward
    }

    /// The attributes a frame of `items` uses: the visibility buffer when asked for, the device
    /// can run it and every mesh's buffers fit a storage binding; the G-buffer otherwise.
    pub(crate) fn frame_attributes(&self, meshes: &[GpuMesh], items: &[DrawItem]) -> Attributes {
        if self.runnable_attributes() == Attributes::GBuffer {
            return Attributes::GBuffer;
        }
        let fits = items.iter().all(|item| {
            meshes.get(item.mesh.0).is_none_or(|mesh| {
                mesh.vertices.size() <= self.max_storage_binding
                    && mesh.indices.size() <= self.max_storage_binding
            })
        });
        if !fits {
            log::debug!(
                "compute path: a mesh is larger than a storage binding ({} bytes): the G-buffer this frame",
                self.max_storage_binding
            );
            return Attributes::GBuffer;
        }
        Attributes::Visibility
    }

    /// The raster a compute frame of `draws` on `attributes` takes: the compute raster where it
    /// is asked for or `auto` finds the frame small enough ([`COMPUTE_RASTER_MAX_TRIANGLES`]
    /// triangle instances), on the visibility buffer, with every draw computed (it writes no
    /// depth for forward draws to test against) and its records within one storage binding.
    ///
    /// [`COMPUTE_RASTER_MAX_TRIANGLES`]: crate::names::COMPUTE_RASTER_MAX_TRIANGLES
    pub(crate) fn frame_raster(
        &self,
        attributes: Attributes,
        draws: &[PreparedDraw],
        meshes: &[GpuMesh],
    ) -> Raster {
        if attributes != Attributes::Visibility
            || self.raster_choice == RasterChoice::Hardware
            || !draws.iter().all(|draw| draw.computed)
        {
            return Raster::Hardware;
        }
        let triangles = crate::compute::raster::frame_triangles(draws, meshes);
        let records = triangles.saturating_mul(crate::compute::raster::RECORD_BYTES);
        let fits = records <= self.max_storage_binding;
        let small = triangles <= crate::names::COMPUTE_RASTER_MAX_TRIANGLES;
        match (self.raster_choice, fits) {
            (RasterChoice::Compute, true) => Raster::Compute,
            (RasterChoice::Auto, true) if small => Raster::Compute,
            _ => Raster::Hardware,
        }
    }

    /// Each draw's batch's bounds and tile segment for the compute pass
    /// ([`ComputeFrame::draws`](crate::compute::path::ComputeFrame::draws)), uploaded to `compute_draws`: from the projected bounds of the
    /// batch's meshes, nothing for draws the compute pass does not shade.
    pub(crate) fn write_draws(
        &mut self,
        gpu: &GpuContext,
        meshes: &[GpuMesh],
        scene: &FrameScene,
        draws: &[PreparedDraw],
        size: (u32, u32),
    ) -> Vec<ComputeDraw> {
        let view_proj = scene
            .camera
            .view_projection(size.0 as f32 / size.1.max(1) as f32);
        // A batch's draws share mesh, submesh and variant (`frame::batches`), and its dispatch
        // covers the union of its draws' pixels: the batch's world bounds (each draw's mesh box
        // transformed as centre and extents, a few operations a draw) are projected once. That
        // rectangle holds every draw's own, a little wider where instances are rotated.
        let batches: Vec<std::ops::Range<usize>> = batch_ranges(draws).collect();
        let mut rects: Vec<Option<[u32; 4]>> = vec![None; draws.len()];
        let mut first_triangles = vec![0; draws.len()];
        for batch in &batches {
            let lead = &draws[batch.start];
            if !lead.computed {
                continue;
            }
            let mesh = &meshes[lead.mesh];
            let transforms = scene.draws[batch.clone()].iter().map(|item| item.transform);
            let rect = match crate::compute::path::world_bounds(mesh.bounds, transforms) {
                Some(world) => crate::compute::path::pixel_rect(
                    view_proj,
                    crate::compute::path::box_corners(world),
                    size,
                ),
                // A transform that is not finite: its pixels could be anywhere.
                None => [0, 0, size.0, size.1],
            };
            // The first triangle of the draws' index span: the visibility buffer's triangle
            // index counts from it (`crate::core::mesh::index_span`).
            let first = crate::core::mesh::index_span(&mesh.index_ranges(lead.submesh))
                .map_or(0, |span| span.start / 3);
            rects[batch.clone()].fill(Some(rect));
            first_triangles[batch.clone()].fill(first);
        }
        let mut planned = crate::compute::tiles::plan(&rects, batches, size);
        for (entry, first) in planned.iter_mut().zip(first_triangles) {
            entry.tiles[2] = first;
        }
        self.tiles.write(&gpu.device, &gpu.queue, &planned);
        planned
    }

    /// The compute path's bind groups for this frame's transients (the blit's source only where
    /// the frame `blits` its result).
    pub(crate) fn bind_groups(
        &self,
        gpu: &GpuContext,
        core: &GpuCore,
        resources: &relief_graph::Resources<'_>,
        shaded: &wgpu::TextureView,
        (draws, raster): (&[PreparedDraw], Raster),
        blits: bool,
    ) -> Result<ComputeBindGroups, RenderError> {
        let attributes = core.pipelines.compute.attributes;
        let shaded_format = core.pipelines.compute.shaded;
        let group3 = core.layouts.compute(shaded_format).ok_or_else(|| {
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
        let tiles = &self.tiles;
        // What every group-3 layout binds: the result, the uniform, the draws and the tile list.
        let common = [
            view(6, shaded),
            buffer(9, &self.uniform),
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
                for draw in draws.iter().filter(|draw| draw.computed) {
                    let mesh = &core.meshes[draw.mesh];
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
                    buffer(12, &tiles.counts),
                    buffer(13, &tiles.args),
                ],
            ]
            .concat(),
        });
        // The pipeline was prepared by the frame that blits.
        let blit = match blits {
            true => core.pipelines.compute.blit(core.pipelines.formats().color),
            false => None,
        }
        .map(|(_, layout)| {
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("blit source"),
                layout,
                entries: &[view(0, shaded)],
            })
        });
        let raster = match core.pipelines.compute.compute_raster_layouts() {
            Some((setup, tiles)) if raster == Raster::Compute => {
                let mut groups = HashMap::new();
                for draw in draws {
                    let mesh = &core.meshes[draw.mesh];
                    if groups.contains_key(&draw.mesh)
                        || mesh.vertices.size() == 0
                        || mesh.indices.size() == 0
                    {
                        continue;
                    }
                    groups.insert(draw.mesh, self.raster.setup_group(&gpu.device, setup, mesh));
                }
                let ids = resources.view(VISIBILITY_IDS)?;
                Some((groups, self.raster.tile_group(&gpu.device, tiles, ids)))
            }
            _ => None,
        };
        Ok(ComputeBindGroups {
            attributes,
            shade,
            visibility,
            tiles: tile_group,
            blit,
            raster,
        })
    }
}
