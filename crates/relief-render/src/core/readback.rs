//! A ring of mapped readback buffers: each frame copies its figures into one slot and starts
//! mapping it after the submit, and the newest slot the GPU has finished is read, so a window
//! never waits for its figures (a headless run polls until they are there). Pass timings and
//! the compare views' figures come back through it; it must never know what the bytes mean.

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use crate::RenderError;

/// Maps all of `buffer` for reading, waits for the device to finish it and hands its bytes to
/// `read`, then unmaps it. For one-off reads (offscreen pixels, the stability harness's
/// outputs), where the ring's not waiting would buy nothing.
pub fn read_mapped<T>(
    device: &wgpu::Device,
    buffer: &wgpu::Buffer,
    read: impl FnOnce(&[u8]) -> T,
) -> Result<T, RenderError> {
    let failed = |error: &dyn std::fmt::Display| RenderError::Readback(error.to_string());
    let slice = buffer.slice(..);
    let (sender, receiver) = std::sync::mpsc::channel();
    slice.map_async(wgpu::MapMode::Read, move |result| {
        let _ = sender.send(result);
    });
    device
        .poll(wgpu::PollType::wait_indefinitely())
        .map_err(|e| failed(&e))?;
    receiver
        .recv()
        .map_err(|e| failed(&e))?
        .map_err(|e| failed(&e))?;
    let out = read(&slice.get_mapped_range().map_err(|e| failed(&e))?);
    buffer.unmap();
    Ok(out)
}

/// Level `level` of `texture` (`bytes_per_texel` a texel) read back, tight rows, top row
/// first, waiting for the GPU: the one copy-and-map of offscreen frames and of tools' textures.
pub fn read_texture_level(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    texture: &wgpu::Texture,
    (level, bytes_per_texel): (u32, u32),
) -> Result<Vec<u8>, RenderError> {
    let (width, height) = (
        (texture.width() >> level).max(1),
        (texture.height() >> level).max(1),
    );
    let unpadded = width * bytes_per_texel;
    let padded =
        unpadded.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("texture readback"),
        size: u64::from(padded) * u64::from(height),
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("texture readback"),
    });
    encoder.copy_texture_to_buffer(
        wgpu::TexelCopyTextureInfo {
            texture,
            mip_level: level,
            origin: wgpu::Origin3d::ZERO,
            aspect: wgpu::TextureAspect::All,
        },
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(height),
            },
        },
        wgpu::Extent3d {
            width,
            height,
            depth_or_array_layers: 1,
        },
    );
    queue.submit([encoder.finish()]);
    read_mapped(device, &buffer, |data| {
        let mut bytes = Vec::with_capacity((unpadded * height) as usize);
        for row in data.chunks(padded as usize) {
            bytes.extend_from_slice(&row[..unpadded as usize]);
        }
        bytes
    })
}

/// When figures read back through the ring (pass timings, the compare views' figures) are
/// taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum TimingReadback {
    /// Wait for each frame's timestamps: exact per-frame numbers, but the CPU waits for the GPU
    /// (headless measurement).
    #[default]
    Blocking,
    /// Return the newest timings the GPU has finished, usually from a frame or two ago, without
    /// waiting (an interactive window).
    Latest,
}

const IDLE: u8 = 0;
const PENDING: u8 = 1;
const MAPPED: u8 = 2;
const FAILED: u8 = 3;

/// One buffer of the ring, with what its bytes describe (`tag`).
pub(crate) struct RingSlot<T> {
    pub(crate) buffer: wgpu::Buffer,
    pub(crate) tag: T,
    /// The bytes the last [`ReadbackRing::start`] mapped.
    mapped: u64,
    state: Arc<AtomicU8>,
}

/// `count` readback buffers of `bytes` each, used in turn.
pub(crate) struct ReadbackRing<T> {
    slots: Vec<RingSlot<T>>,
    current: usize,
}

impl<T: Default> ReadbackRing<T> {
    pub(crate) fn new(device: &wgpu::Device, label: &str, bytes: u64, count: usize) -> Self {
        let slots = (0..count)
            .map(|_| RingSlot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some(label),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                tag: T::default(),
                mapped: 0,
                state: Arc::new(AtomicU8::new(IDLE)),
            })
            .collect();
        Self { slots, current: 0 }
    }

    /// The slot this frame writes.
    pub(crate) fn current(&mut self) -> &mut RingSlot<T> {
        &mut self.slots[self.current]
    }

    /// Whether this frame's slot is neither in flight nor mapped (free to take a copy).
    pub(crate) fn current_is_idle(&self) -> bool {
        self.slots[self.current].state.load(Ordering::Acquire) == IDLE
    }

    /// After the submit: starts mapping the first `bytes` of this frame's slot and moves on to
    /// the next slot.
    pub(crate) fn start(&mut self, bytes: u64) {
        let slot = &mut self.slots[self.current];
        slot.mapped = bytes;
        slot.state.store(PENDING, Ordering::Release);
        let state = slot.state.clone();
        slot.buffer
            .slice(..bytes)
            .map_async(wgpu::MapMode::Read, move |result| {
                state.store(
                    if result.is_ok() { MAPPED } else { FAILED },
                    Ordering::Release,
                );
            });
        self.current = (self.current + 1) % self.slots.len();
    }

    /// Polls the device (waiting where `readback` blocks) and hands every slot the GPU has
    /// finished to `read`, oldest first, so the last call is the newest; `None` where its range
    /// could not be read. `waiting` and `unmapped` name the figures in warnings.
    pub(crate) fn finished(
        &mut self,
        device: &wgpu::Device,
        readback: TimingReadback,
        (waiting, unmapped): (&str, &str),
        mut read: impl FnMut(&T, Option<&[u8]>),
    ) {
        let poll = match readback {
            TimingReadback::Blocking => wgpu::PollType::wait_indefinitely(),
            TimingReadback::Latest => wgpu::PollType::Poll,
        };
        if let Err(error) = device.poll(poll) {
            log::warn!("waiting for {waiting} failed: {error}");
        }
        // Slots finish in submission order, so the last mapped one in that order is the newest.
        let count = self.slots.len();
        for offset in 0..count {
            let slot = &self.slots[(self.current + offset) % count];
            match slot.state.load(Ordering::Acquire) {
                MAPPED => {
                    match slot.buffer.slice(..slot.mapped).get_mapped_range() {
                        Ok(data) => read(&slot.tag, Some(&data)),
                        Err(_) => read(&slot.tag, None),
                    }
                    slot.buffer.unmap();
                    slot.state.store(IDLE, Ordering::Release);
                }
                FAILED => {
                    log::warn!("{unmapped}");
                    slot.state.store(IDLE, Ordering::Release);
                }
                _ => {}
            }
        }
    }
}
