//! The compute raster: the visibility buffer written by two compute dispatches
//! (`shaders/raster_compute.wgsl`) instead of the raster pipeline — per batch a setup dispatch
//! turning each triangle into edge functions, a depth plane and pixel bounds, then one dispatch
//! over 16×16 tiles testing each pixel against the triangles whose bounds meet its tile. The
//! ids are the hardware pass's (`fs_visibility`), so the shading pass cannot tell the two apart.
//!
//! Why: on GPUs whose fragment work runs on a few of the chip's units (`docs/gpu-timings.md`,
//! "The compute raster"), the hardware pass over a few large triangles costs more than the
//! whole compute shading after it, while per-pixel edge tests in compute run on every unit. Every
//! tile reads every triangle's bounds, so the work grows with triangles × tiles: `auto` takes the
//! compute raster up to [`COMPUTE_RASTER_MAX_TRIANGLES`] and the hardware pass beyond.
//!
//! It writes no depth buffer, so it runs only where every draw of the frame is shaded by compute
//! (a forward draw after the compute pass tests against the raster pass's depth).

use relief_graph::{GraphError, PassNode, Resources};

use crate::core::draw::{FrameContext, PreparedDraw, batches};
pub use crate::core::formats::{Raster, RasterChoice, UnknownRaster};
use crate::core::mesh::{GpuMesh, index_span};
pub use crate::names::COMPUTE_RASTER_MAX_TRIANGLES;
use crate::names::VISIBILITY_PASS;

/// The uniform block of one batch's setup dispatch (`RasterBatch` in `raster_compute.wgsl`), at
/// its own [`BATCH_STRIDE`] offset.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct RasterBatchUniform {
    span: [u32; 4],
    size: [u32; 4],
}

/// The dynamic-offset alignment every device takes (WebGPU's default limit).
const BATCH_STRIDE: u64 = 256;
/// Four `vec4<f32>` a triangle record.
pub(crate) const RECORD_BYTES: u64 = 64;
/// Invocations a setup workgroup (`@workgroup_size(64)`).
const SETUP_GROUP: u64 = 64;

/// One batch's setup dispatch: its first draw, its uniform block and its workgroups.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct RasterDispatch {
    pub(crate) draw: usize,
    pub(crate) offset: u32,
    pub(crate) groups: [u32; 2],
}

/// The triangles (times instances) the frame's computed batches draw, and each batch's first
/// triangle, count and lead draw.
fn frame_batches<'d>(
    draws: &'d [PreparedDraw],
    meshes: &'d [GpuMesh],
) -> impl Iterator<Item = (usize, u32, u32, u32)> + 'd {
    let mut start = 0;
    batches(draws).filter_map(move |batch| {
        let lead = start;
        start += batch.len();
        let draw = &batch[0];
        if !draw.computed {
            return None;
        }
        let span = index_span(&meshes[draw.mesh].index_ranges(draw.submesh))?;
        let triangles = (span.end - span.start) / 3;
        (triangles > 0).then_some((lead, span.start / 3, triangles, batch.len() as u32))
    })
}

/// The triangle instances a frame of `draws` hands the compute raster.
pub(crate) fn frame_triangles(draws: &[PreparedDraw], meshes: &[GpuMesh]) -> u64 {
    frame_batches(draws, meshes)
        .map(|(_, _, triangles, instances)| u64::from(triangles) * u64::from(instances))
        .sum()
}

/// The compute raster's buffers, grown on demand: the triangle records, their count and the
/// batches' uniform blocks.
pub(crate) struct RasterBuffers {
    pub(crate) triangles: wgpu::Buffer,
    pub(crate) count: wgpu::Buffer,
    pub(crate) batches: wgpu::Buffer,
}

impl RasterBuffers {
    fn buffer(
        device: &wgpu::Device,
        label: &str,
        size: u64,
        usage: wgpu::BufferUsages,
    ) -> wgpu::Buffer {
        device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(label),
            size,
            usage: usage | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        })
    }

    pub(crate) fn new(device: &wgpu::Device) -> Self {
        Self {
            triangles: Self::buffer(
                device,
                "raster triangles",
                RECORD_BYTES * 64,
                wgpu::BufferUsages::STORAGE,
            ),
            count: Self::buffer(device, "raster count", 16, wgpu::BufferUsages::STORAGE),
            batches: Self::buffer(
                device,
                "raster batches",
                BATCH_STRIDE,
                wgpu::BufferUsages::UNIFORM,
            ),
        }
    }

    /// Sizes the buffers for `draws` in a `size` frame and writes each batch's block; the
    /// dispatches to record.
    pub(crate) fn write(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        (draws, meshes): (&[PreparedDraw], &[GpuMesh]),
        size: (u32, u32),
    ) -> Vec<RasterDispatch> {
        let batches: Vec<_> = frame_batches(draws, meshes).collect();
        let triangles = batches
            .iter()
            .map(|&(_, _, triangles, instances)| u64::from(triangles) * u64::from(instances))
            .sum::<u64>()
            .max(1);
        let max = device.limits().max_storage_buffer_binding_size / RECORD_BYTES;
        let records = triangles.min(max);
        if self.triangles.size() < records * RECORD_BYTES {
            let grown = (records.next_power_of_two().min(max)) * RECORD_BYTES;
            self.triangles = Self::buffer(
                device,
                "raster triangles",
                grown,
                wgpu::BufferUsages::STORAGE,
            );
        }
        let blocks = batches.len().max(1) as u64 * BATCH_STRIDE;
        if self.batches.size() < blocks {
            self.batches = Self::buffer(
                device,
                "raster batches",
                blocks.next_power_of_two(),
                wgpu::BufferUsages::UNIFORM,
            );
        }
        let capacity = (self.triangles.size() / RECORD_BYTES) as u32;
        let mut bytes = vec![0u8; blocks as usize];
        let limit = u64::from(device.limits().max_compute_workgroups_per_dimension);
        let mut dispatches = Vec::with_capacity(batches.len());
        for (k, &(draw, first, triangles, instances)) in batches.iter().enumerate() {
            let block = RasterBatchUniform {
                span: [first, triangles, instances, capacity],
                size: [size.0, size.1, 0, 0],
            };
            let at = k * BATCH_STRIDE as usize;
            bytes[at..at + std::mem::size_of::<RasterBatchUniform>()]
                .copy_from_slice(bytemuck::bytes_of(&block));
            let groups = (u64::from(triangles) * u64::from(instances)).div_ceil(SETUP_GROUP);
            let x = groups.min(limit);
            dispatches.push(RasterDispatch {
                draw,
                offset: at as u32,
                groups: [x as u32, groups.div_ceil(x).min(limit) as u32],
            });
        }
        queue.write_buffer(&self.batches, 0, &bytes);
        dispatches
    }

    /// The setup dispatch's group 3 for `mesh`.
    pub(crate) fn setup_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        mesh: &GpuMesh,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raster setup"),
            layout,
            entries: &[
                entry(20, mesh.vertices.as_entire_binding()),
                entry(21, mesh.indices.as_entire_binding()),
                entry(22, self.triangles.as_entire_binding()),
                entry(23, self.count.as_entire_binding()),
                entry(
                    25,
                    wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &self.batches,
                        offset: 0,
                        size: wgpu::BufferSize::new(
                            std::mem::size_of::<RasterBatchUniform>() as u64
                        ),
                    }),
                ),
            ],
        })
    }

    /// The tile dispatch's group 3, writing `ids`.
    pub(crate) fn tile_group(
        &self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        ids: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raster tiles"),
            layout,
            entries: &[
                entry(22, self.triangles.as_entire_binding()),
                entry(23, self.count.as_entire_binding()),
                entry(24, wgpu::BindingResource::TextureView(ids)),
            ],
        })
    }
}

fn entry(binding: u32, resource: wgpu::BindingResource<'_>) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource }
}

/// What the compute raster's node records with: each batch's dispatch and setup group (by
/// mesh), and the tile dispatch's group.
pub(crate) struct RasterFrame<'a> {
    pub(crate) dispatches: &'a [RasterDispatch],
    pub(crate) setup: &'a std::collections::HashMap<usize, wgpu::BindGroup>,
    pub(crate) tiles: &'a wgpu::BindGroup,
    pub(crate) count: &'a wgpu::Buffer,
    pub(crate) size: (u32, u32),
}

/// The compute raster's pass: the count cleared, each batch's setup, then the tiles.
pub(crate) struct ComputeRasterPass<'a> {
    pub(crate) frame: RasterFrame<'a>,
}

/// Pixels a side of `cs_raster`'s tile.
const RASTER_TILE: u32 = 16;

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ComputeRasterPass<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let frame = &self.frame;
        encoder.clear_buffer(frame.count, 0, None);
        let Some((setup, tiles)) = context.pipelines.compute.compute_raster() else {
            return Ok(());
        };
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(VISIBILITY_PASS),
            timestamp_writes: context.timer.compute_pass_writes(VISIBILITY_PASS),
        });
        pass.set_pipeline(setup);
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        for dispatch in frame.dispatches {
            let draw = &context.draws[dispatch.draw];
            let Some(group) = frame.setup.get(&draw.mesh) else {
                continue;
            };
            pass.set_bind_group(1, context.object_bind_group, &[draw.object_offset]);
            pass.set_bind_group(3, group, &[dispatch.offset]);
            pass.dispatch_workgroups(dispatch.groups[0], dispatch.groups[1], 1);
        }
        pass.set_pipeline(tiles);
        pass.set_bind_group(3, frame.tiles, &[]);
        pass.dispatch_workgroups(
            frame.size.0.div_ceil(RASTER_TILE),
            frame.size.1.div_ceil(RASTER_TILE),
            1,
        );
        Ok(())
    }
}

/// The compute raster's node under the raster pass's name (it writes the visibility ids).
pub(crate) fn node<'a, 'o>(
    frame: RasterFrame<'a>,
) -> (String, Box<dyn PassNode<FrameContext<'a, 'o>> + 'a>) {
    (
        VISIBILITY_PASS.to_owned(),
        Box::new(ComputeRasterPass { frame }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    const SHADER: &str = include_str!("../../../../shaders/raster_compute.wgsl");

    /// The sizes both sides assume: the tile the dispatch is sized by, the setup's workgroup,
    /// the record (four vec4 a triangle) and the batch block's two vec4.
    #[test]
    fn the_shader_and_the_recorder_agree_on_tile_workgroup_record_and_block() {
        assert!(SHADER.contains(&format!("const RASTER_TILE: u32 = {RASTER_TILE}u;")));
        assert!(SHADER.contains(&format!(
            "@workgroup_size({RASTER_TILE}, {RASTER_TILE})\nfn cs_raster("
        )));
        assert!(SHADER.contains(&format!(
            "@workgroup_size({SETUP_GROUP})\nfn cs_raster_setup("
        )));
        assert!(SHADER.contains("raster_triangles[4u * at + 3u]"));
        assert_eq!(RECORD_BYTES, 4 * 16);
        assert!(SHADER.contains("struct RasterBatch {\n    span: vec4<u32>,"));
        assert_eq!(std::mem::size_of::<RasterBatchUniform>(), 32);
    }

    #[test]
    fn choices_parse_from_their_ids_and_refuse_others() {
        for choice in RasterChoice::ALL {
            assert_eq!(choice.id().parse::<RasterChoice>(), Ok(choice));
        }
        let error = "software"
            .parse::<RasterChoice>()
            .expect_err("no such raster");
        assert!(error.to_string().contains("`software`"), "{error}");
    }
}
