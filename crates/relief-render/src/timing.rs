use std::sync::mpsc;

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
/// Timestamps are resolved into one buffer per frame and read back after submission. When the
/// device lacks `TIMESTAMP_QUERY` every method is a no-op and [`PassTimer::read`] returns nothing,
/// so callers never branch on support themselves.
pub struct PassTimer {
    queries: Option<TimerQueries>,
    passes: Vec<String>,
}

struct TimerQueries {
    set: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    readback: wgpu::Buffer,
    period_ns: f64,
    capacity: u32,
}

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
                readback: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("timestamp readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                period_ns: f64::from(queue.get_timestamp_period()),
                capacity,
            }
        });
        Self {
            queries,
            passes: Vec::new(),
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
        let start = u32::try_from(self.passes.len()).ok()? * 2;
        if start + 2 > queries.capacity {
            log::warn!("pass timer is full; '{pass}' is not timed");
            return None;
        }
        self.passes.push(pass.to_owned());
        Some((&queries.set, start))
    }

    /// Records the copy of this frame's timestamps into the readback buffer.
    pub fn resolve(&self, encoder: &mut wgpu::CommandEncoder) {
        let Some(queries) = &self.queries else { return };
        let used = self.passes.len() as u32 * 2;
        if used == 0 {
            return;
        }
        encoder.resolve_query_set(&queries.set, 0..used, &queries.resolve, 0);
        let bytes = u64::from(used) * std::mem::size_of::<u64>() as u64;
        encoder.copy_buffer_to_buffer(&queries.resolve, 0, &queries.readback, 0, bytes);
    }

    /// Waits for the submitted frame and returns each timed pass's duration.
    pub fn read(&self, device: &wgpu::Device) -> Vec<PassTiming> {
        let Some(queries) = &self.queries else {
            return Vec::new();
        };
        if self.passes.is_empty() {
            return Vec::new();
        }
        let bytes = self.passes.len() as u64 * 2 * std::mem::size_of::<u64>() as u64;
        let slice = queries.readback.slice(..bytes);
        let (sender, receiver) = mpsc::channel();
        slice.map_async(wgpu::MapMode::Read, move |result| {
            let _ = sender.send(result);
        });
        if let Err(error) = device.poll(wgpu::PollType::wait_indefinitely()) {
            log::warn!("waiting for timestamps failed: {error}");
        }
        let mapped = matches!(receiver.recv(), Ok(Ok(())));
        if !mapped {
            log::warn!("timestamp readback could not be mapped");
            return Vec::new();
        }
        let timings = {
            let Ok(data) = slice.get_mapped_range() else {
                log::warn!("timestamp readback range could not be read");
                return Vec::new();
            };
            let ticks: &[u64] = bytemuck::cast_slice(&data);
            self.passes
                .iter()
                .enumerate()
                .map(|(index, pass)| {
                    let elapsed = ticks[index * 2 + 1].saturating_sub(ticks[index * 2]);
                    PassTiming {
                        pass: pass.clone(),
                        milliseconds: elapsed as f64 * queries.period_ns / 1.0e6,
                    }
                })
                .collect()
        };
        queries.readback.unmap();
        timings
    }
}
