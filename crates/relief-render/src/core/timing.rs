//! GPU pass timing with timestamp queries, read back through a ring of mapped buffers so that
//! a window never waits for them ([`TimingReadback`] says whether a frame does).

use crate::core::readback::ReadbackRing;
pub use crate::core::readback::TimingReadback;

/// GPU time spent in one pass of one frame.
#[derive(Clone, Debug, PartialEq)]
pub struct PassTiming {
    /// The render-graph pass name.
    pub pass: String,
    /// Milliseconds between the pass's first and last GPU timestamp.
    pub milliseconds: f64,
}

/// Measures each pass of a frame with timestamp queries written at the pass's start and end.
///
/// Timestamps are resolved into one of a few readback buffers per frame, so a window can keep
/// drawing while earlier frames' numbers are mapped. When the device lacks `TIMESTAMP_QUERY`
/// every method is a no-op and [`PassTimer::finish_frame`] returns nothing, so callers never
/// branch on support themselves.
pub struct PassTimer {
    queries: Option<TimerQueries>,
    /// Whether timestamps may be written between passes (`TIMESTAMP_QUERY_INSIDE_ENCODERS`).
    inside_encoders: bool,
    passes: Vec<String>,
    latest: Vec<PassTiming>,
}

struct TimerQueries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    /// The readback buffers, each tagged with the passes whose timestamps it holds.
    ring: ReadbackRing<Vec<String>>,
    period_ns: f64,
    capacity: u32,
}

/// Frames that may be in flight before timing skips one rather than wait.
const SLOTS: usize = 3;

impl PassTimer {
    /// Creates a timer for up to `max_passes` passes per frame; `enabled` is false without support.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, enabled: bool, max_passes: u32) -> Self {
        let queries = enabled.then(|| {
            let capacity = max_passes * 2;
            let bytes = u64::from(capacity) * std::mem::size_of::<u64>() as u64;
            TimerQueries {
                set: device.create_query_set(&wgpu::QuerySetDescriptor {
                    label: Some("pass timestamps"),
                    ty: wgpu::QueryType::Timestamp,
                    count: capacity,
                }),
                resolve: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamp resolve"),
                    size: bytes,
                    usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
                    mapped_at_creation: false,
                }),
                ring: ReadbackRing::new(device, "timestamp readback", bytes, SLOTS),
                period_ns: f64::from(queue.get_timestamp_period()),
                capacity,
            }
        });
        Self {
            inside_encoders: queries.is_some()
                && device
                    .features()
                    .contains(wgpu::Features::TIMESTAMP_QUERY_INSIDE_ENCODERS),
            queries,
            passes: Vec::new(),
            latest: Vec::new(),
        }
    }

    /// Whether timings will be measured.
    pub fn is_enabled(&self) -> bool {
        self.queries.is_some()
    }

    /// Forgets the previous frame's passes.
    pub fn begin_frame(&mut self) {
        self.passes.clear();
    }

    /// Reserves the start/end queries for `pass`, to be put in its pass descriptor.
    pub fn render_pass_writes(
        &mut self,
        pass: &str,
    ) -> Option<wgpu::RenderPassTimestampWrites<'_>> {
        let (set, start) = self.reserve(pass)?;
        Some(wgpu::RenderPassTimestampWrites {
            query_set: set,
            beginning_of_pass_write_index: Some(start),
            end_of_pass_write_index: Some(start + 1),
        })
    }

    /// Writes the start timestamp of `pass`, work recorded on `encoder` outside any pass (a
    /// copy), where the device has `TIMESTAMP_QUERY_INSIDE_ENCODERS`; returns the index of the
    /// end one for [`encoder_end`](Self::encoder_end), or `None` (untimed).
    pub fn encoder_start(&mut self, encoder: &mut wgpu::CommandEncoder, pass: &str) -> Option<u32> {
        if !self.inside_encoders {
            return None;
        }
        let (set, start) = self.reserve(pass)?;
        encoder.write_timestamp(set, start);
        Some(start + 1)
    }

    /// Writes the end timestamp that [`encoder_start`](Self::encoder_start) reserved.
    pub fn encoder_end(&self, encoder: &mut wgpu::CommandEncoder, end: Option<u32>) {
        if let (Some(queries), Some(end)) = (&self.queries, end) {
            encoder.write_timestamp(&queries.set, end);
        }
    }

    /// Reserves the start/end queries for a compute pass named `pass`.
    pub fn compute_pass_writes(
        &mut self,
        pass: &str,
    ) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let (set, start) = self.reserve(pass)?;
        Some(wgpu::ComputePassTimestampWrites {
            query_set: set,
            beginning_of_pass_write_index: Some(start),
            end_of_pass_write_index: Some(start + 1),
        })
    }

    fn reserve(&mut self, pass: &str) -> Option<(&wgpu::QuerySet, u32)> {
        let queries = self.queries.as_ref()?;
        // While every readback buffer is still in flight this frame goes untimed.
        if !queries.ring.current_is_idle() {
            return None;
        }
        let start = u32::try_from(self.passes.len()).ok()? * 2;
        if start + 2 > queries.capacity {
            log::warn!("pass timer is full; '{pass}' is not timed");
            return None;
        }
        self.passes.push(pass.to_owned());
        Some((&queries.set, start))
    }

    /// Records the copy of this frame's timestamps into the current readback buffer.
    pub fn resolve(&mut self, encoder: &mut wgpu::CommandEncoder) {
        let Some(queries) = &mut self.queries else {
            return;
        };
        let used = self.passes.len() as u32 * 2;
        if used == 0 {
            return;
        }
        encoder.resolve_query_set(&queries.set, 0..used, &queries.resolve, 0);
        let bytes = u64::from(used) * std::mem::size_of::<u64>() as u64;
        let slot = queries.ring.current();
        encoder.copy_buffer_to_buffer(&queries.resolve, 0, &slot.buffer, 0, bytes);
        slot.tag = self.passes.clone();
    }

    /// After the frame was submitted: starts reading its timestamps back and returns the newest
    /// timings available — this frame's when `readback` is [`TimingReadback::Blocking`].
    pub fn finish_frame(
        &mut self,
        device: &wgpu::Device,
        readback: TimingReadback,
    ) -> Vec<PassTiming> {
        let Some(queries) = &mut self.queries else {
            return Vec::new();
        };
        if !self.passes.is_empty() {
            let bytes =
                queries.ring.current().tag.len() as u64 * 2 * std::mem::size_of::<u64>() as u64;
            queries.ring.start(bytes);
        }
        let period_ns = queries.period_ns;
        let latest = &mut self.latest;
        queries.ring.finished(
            device,
            readback,
            ("timestamps", "timestamp readback could not be mapped"),
            |passes, data| *latest = read_slot(passes, data, period_ns),
        );
        self.latest.clone()
    }
}

fn read_slot(passes: &[String], data: Option<&[u8]>, period_ns: f64) -> Vec<PassTiming> {
    let Some(data) = data else {
        log::warn!("timestamp readback range could not be read");
        return Vec::new();
    };
    let ticks: &[u64] = bytemuck::cast_slice(data);
    passes
        .iter()
        .enumerate()
        .map(|(index, pass)| {
            let elapsed = ticks[index * 2 + 1].saturating_sub(ticks[index * 2]);
            PassTiming {
                pass: pass.clone(),
                milliseconds: elapsed as f64 * period_ns / 1.0e6,
            }
        })
        .collect()
}
