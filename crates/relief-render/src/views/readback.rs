//! The compare views' figures coming back from the GPU through a [`ReadbackRing`], so a window
//! never waits for them (headless runs wait, for exact figures).

use relief_material::ShadingMethod;

use crate::core::readback::ReadbackRing;
use crate::core::report::ViewStat;
use crate::core::timing::TimingReadback;

/// The strips a slot's figures belong to: each one's method and columns.
type Strips = Vec<(Option<ShadingMethod>, (u32, u32))>;

/// A few mapped buffers the per-strip figures come back through (16 bytes a strip).
pub(crate) struct StatsReadback {
    ring: ReadbackRing<Strips>,
    copied: bool,
    latest: Vec<ViewStat>,
}

impl StatsReadback {
    pub(crate) fn new(device: &wgpu::Device, bytes: u64) -> Self {
        Self {
            ring: ReadbackRing::new(device, "view stats readback", bytes, 3),
            copied: false,
            latest: Vec::new(),
        }
    }

    /// Records the copy of this frame's figures, unless every slot is still in flight (then this
    /// frame's figures are skipped, not waited for).
    pub(crate) fn copy(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        stats: &wgpu::Buffer,
        strips: Strips,
    ) {
        self.copied = self.ring.current_is_idle();
        if self.copied {
            let bytes = strips.len() as u64 * 16;
            let slot = self.ring.current();
            encoder.copy_buffer_to_buffer(stats, 0, &slot.buffer, 0, bytes);
            slot.tag = strips;
        }
    }

    /// After the submit: starts mapping this frame's slot.
    pub(crate) fn start(&mut self) {
        if !self.copied {
            return;
        }
        let bytes = self.ring.current().tag.len() as u64 * 16;
        self.ring.start(bytes);
    }

    /// The newest figures the GPU has finished (this frame's when `readback` blocks).
    pub(crate) fn latest(
        &mut self,
        device: &wgpu::Device,
        readback: TimingReadback,
    ) -> Vec<ViewStat> {
        let latest = &mut self.latest;
        self.ring.finished(
            device,
            readback,
            (
                "the view's figures",
                "the view's figures could not be mapped",
            ),
            |strips, data| {
                let Some(data) = data else {
                    return;
                };
                let values: &[[f32; 4]] = bytemuck::cast_slice(data);
                *latest = strips
                    .iter()
                    .zip(values)
                    .map(|((method, columns), v)| ViewStat {
                        method: *method,
                        columns: *columns,
                        median: v[0],
                        p95: v[1],
                        covered: v[2] as u32,
                        mismatched: v[3] as u32,
                        gpu_ms: None,
                    })
                    .collect();
            },
        );
        self.latest.clone()
    }
}
