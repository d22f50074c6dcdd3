//! The object buffer: one [`ObjectUniform`] block per draw slot, bound as a uniform at a dynamic
//! offset and as storage (the surface vertex stages' instanced reads and the visibility buffer's
//! per-pixel ones), grown on demand. A slot whose inputs did not change since it was last
//! written (a static object) is neither rebuilt nor uploaded again. It must never know what a
//! path does with the slots.

use crate::core::uniforms::ObjectUniform;
use crate::names::OBJECT_UNIFORM_STRIDE;

// `slot_matrix` (`visibility.wgsl`) reads the model and normal matrices of draw slot `i` as vec4s
// 16·i … 16·i + 7 of the same buffer bound as storage: the slot stride and the two matrices
// leading the block are part of that contract.
const _: () =
    assert!(OBJECT_UNIFORM_STRIDE == 16 * 16 && std::mem::size_of::<ObjectUniform>() <= 256);

/// What one object block is built from, and the batch tag it gave.
#[derive(Clone, Copy, PartialEq)]
pub(crate) struct ObjectInputs {
    pub(crate) transform: glam::Mat4,
    pub(crate) grid_steps: u32,
    pub(crate) uv_length: f32,
    pub(crate) bounds: [f32; 4],
    pub(crate) index: u32,
    /// Whether the fragment stage discards back faces (`ObjectUniform::cull_back`).
    pub(crate) cull_back: bool,
    pub(crate) batch_tag: [u32; 3],
}

/// The object buffer and its bind group, with a CPU copy of its blocks slot by slot and what
/// each slot was built from. The copy is cleared when the buffer is replaced.
pub(crate) struct ObjectSlots {
    pub(crate) buffer: wgpu::Buffer,
    pub(crate) bind_group: wgpu::BindGroup,
    capacity: u64,
    /// Kept across frames: a fresh multi-megabyte buffer a frame costs page faults.
    scratch: Vec<u8>,
    inputs: Vec<Option<ObjectInputs>>,
}

/// The slots one group of draws writes, between [`ObjectSlots::writer`] and
/// [`ObjectSlots::finish`].
pub(crate) struct SlotWriter {
    scratch: Vec<u8>,
    inputs: Vec<Option<ObjectInputs>>,
    /// The slots written (to upload), as a range.
    dirty: Option<std::ops::Range<usize>>,
}

impl ObjectSlots {
    pub(crate) fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        capacity: u64,
    ) -> Self {
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("object transforms"),
            size: capacity * OBJECT_UNIFORM_STRIDE,
            usage: wgpu::BufferUsages::UNIFORM
                | wgpu::BufferUsages::STORAGE
                | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("object transforms"),
            layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<ObjectUniform>() as u64),
                    }),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: buffer.as_entire_binding(),
                },
            ],
        });
        Self {
            buffer,
            bind_group,
            capacity,
            scratch: Vec::new(),
            inputs: Vec::new(),
        }
    }

    /// Grows the buffer to hold `draws` slots; the new buffer holds nothing yet, so every slot
    /// is written again.
    pub(crate) fn reserve(
        &mut self,
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        draws: usize,
    ) {
        let needed = draws.max(1) as u64;
        if needed > self.capacity {
            let scratch = std::mem::take(&mut self.scratch);
            *self = Self::new(device, layout, needed.next_power_of_two());
            self.scratch = scratch;
        }
    }

    /// The dynamic offset of `slot`'s block.
    pub(crate) fn offset(slot: usize) -> u32 {
        (slot as u64 * OBJECT_UNIFORM_STRIDE) as u32
    }

    /// Starts writing slots below `slots`.
    pub(crate) fn writer(&mut self, slots: usize) -> SlotWriter {
        let mut scratch = std::mem::take(&mut self.scratch);
        let mut inputs = std::mem::take(&mut self.inputs);
        if scratch.len() < slots * OBJECT_UNIFORM_STRIDE as usize {
            scratch.resize(slots * OBJECT_UNIFORM_STRIDE as usize, 0);
        }
        if inputs.len() < slots {
            inputs.resize(slots, None);
        }
        SlotWriter {
            scratch,
            inputs,
            dirty: None,
        }
    }

    /// Uploads the slots `writer` changed and keeps its copy for the next frame.
    pub(crate) fn finish(&mut self, queue: &wgpu::Queue, writer: SlotWriter) {
        if let Some(range) = writer.dirty {
            let stride = OBJECT_UNIFORM_STRIDE as usize;
            queue.write_buffer(
                &self.buffer,
                (range.start * stride) as u64,
                &writer.scratch[range.start * stride..range.end * stride],
            );
        }
        self.scratch = writer.scratch;
        self.inputs = writer.inputs;
    }
}

impl SlotWriter {
    /// Writes `slot`'s block from `built` unless it already holds it, and gives the slot's batch
    /// tag (`PreparedDraw::batch_tag`).
    pub(crate) fn write(&mut self, slot: usize, mut built: ObjectInputs) -> [u32; 3] {
        // NaN inputs never compare equal, so such a slot is always rebuilt.
        let known = self.inputs[slot].filter(|known| {
            let same = ObjectInputs {
                batch_tag: known.batch_tag,
                ..built
            };
            same == *known
        });
        if let Some(known) = known {
            return known.batch_tag;
        }
        let mut uniform = ObjectUniform::new(
            built.transform,
            built.grid_steps,
            built.uv_length,
            built.bounds,
        );
        uniform.place(built.index, slot);
        uniform.cull_back_faces(built.cull_back);
        let bytes = bytemuck::bytes_of(&uniform);
        let at = slot * OBJECT_UNIFORM_STRIDE as usize;
        self.scratch[at..at + bytes.len()].copy_from_slice(bytes);
        built.batch_tag = uniform.batch_tag();
        self.inputs[slot] = Some(built);
        self.dirty = Some(match self.dirty.take() {
            Some(range) => range.start.min(slot)..range.end.max(slot + 1),
            None => slot..slot + 1,
        });
        built.batch_tag
    }
}
