//! The texel-fetch calibration pass, and the fetch floor the compute shading pass is held to.
//!
//! The compute shading pass is reported against the texel-fetch floor:
//! `floor_ms = pixels × fetches per pixel / texel rate`, with the rate measured on the same
//! adapter in the same run. [`calibrate`] measures that rate: a compute pass
//! (`shaders/calibrate.wgsl`) that issues a known number of bilinear `textureSampleLevel`
//! fetches from an `R16Float` texture the size of a height map, each invocation walking a
//! parallax-march-like path (nearby, data-dependent coordinates, every step waiting for the
//! fetch before it), timed with timestamp queries, several times, the median kept.
//! [`FetchFloor`] turns a pass's time and its fetch count into the floor and the ratio.
//!
//! What the rate is and is not: it is the rate of dependent bilinear fetches of one 16-bit
//! channel with a cache-friendly footprint, the marching loops' own kind of fetch. The shading
//! pass also reads the G-buffer (16-byte texels), RGBA8 albedo and normal maps and, between mip
//! levels, trilinear samples (two levels); those may cost more than one calibration fetch each,
//! so a ratio a little above 1 can be the floor itself. A ratio far above it is time spent on
//! something else: arithmetic, occupancy, the dispatch per draw.

use std::time::Instant;

use relief_material::{HeightField, TextureImage};

use relief_render::{GpuContext, PassTimer, RenderError, TimingReadback};

/// The calibration pass's name in timings.
pub const CALIBRATION_PASS: &str = "calibrate";

const SHADER: &str = include_str!("../../../shaders/calibrate.wgsl");

/// How the calibration is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CalibrationSettings {
    /// Side of the square `R16Float` texture fetched from, in texels (a height map's size).
    pub texture_size: u32,
    /// Fetches each invocation issues (a march's layer count).
    pub fetches_per_invocation: u32,
    /// The invocation grid's side the search for a long enough run starts at.
    pub start_side: u32,
    /// The grid's side is doubled until a run takes at least this long (timer resolution and
    /// launch overhead must not dominate)…
    pub min_run_ms: f64,
    /// …or the side reaches this.
    pub max_side: u32,
    /// Timed runs at the chosen grid; the median is reported.
    pub runs: u32,
}

impl Default for CalibrationSettings {
    fn default() -> Self {
        Self {
            texture_size: 1024,
            fetches_per_invocation: 64,
            start_side: 256,
            min_run_ms: 10.0,
            max_side: 8192,
            runs: 5,
        }
    }
}

/// How the calibration's time was measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CalibrationClock {
    /// Timestamp queries at the compute pass's start and end (GPU time of the pass alone).
    Timestamps,
    /// The adapter has no `TIMESTAMP_QUERY`: wall-clock time from submission to the end of a
    /// blocking device poll, which includes submission and wake-up overhead (an upper bound on
    /// the pass's time, so the rate is a lower bound).
    WallClock,
    /// The timestamps said the pass took less than [`TRUSTED_SHARE`] of the wall-clock time of a
    /// run long enough that submission overhead cannot explain the gap, so they are not the
    /// pass's time and the wall clock is used. lavapipe (Mesa 22.3) does this in a process that
    /// has rendered before: its compute timestamps then stop covering the dispatch.
    WallClockTimestampsDisagreed,
}

/// The least share of a run's wall-clock time its timestamps may cover and still be believed.
pub const TRUSTED_SHARE: f64 = 0.5;

impl CalibrationClock {
    /// Stable id for reports.
    pub fn id(self) -> &'static str {
        match self {
            Self::Timestamps => "timestamps",
            Self::WallClock => "wall clock (no timestamp queries)",
            Self::WallClockTimestampsDisagreed => {
                "wall clock (the timestamps covered less than half of it)"
            }
        }
    }
}

/// What [`calibrate`] measured.
#[derive(Clone, Debug, PartialEq)]
pub struct Calibration {
    /// The settings it ran with.
    pub settings: CalibrationSettings,
    /// The invocation grid's side it chose.
    pub grid_side: u32,
    /// Fetches one run issues (`grid_side² × fetches_per_invocation`).
    pub fetches: u64,
    /// Every timed run's milliseconds, in order.
    pub runs_ms: Vec<f64>,
    /// The median of [`runs_ms`](Self::runs_ms).
    pub gpu_ms: f64,
    /// The median timestamp-measured milliseconds, where the adapter has timestamps (believed or
    /// not: see [`clock`](Self::clock)).
    pub timestamp_ms: Option<f64>,
    /// The median wall-clock milliseconds from submission to the end of the wait.
    pub wall_ms: f64,
    /// Fetches per second at the median: the texel rate.
    pub texel_rate: f64,
    /// How the time was measured.
    pub clock: CalibrationClock,
}

/// The floor of a pass that issues `pixels × fetches_per_pixel` fetches at `texel_rate` fetches
/// per second, in milliseconds (infinite when the rate is not positive).
pub fn floor_ms(pixels: u64, fetches_per_pixel: f64, texel_rate: f64) -> f64 {
    if texel_rate.is_nan() || texel_rate <= 0.0 {
        return f64::INFINITY;
    }
    pixels as f64 * fetches_per_pixel / texel_rate * 1.0e3
}

/// A pass's time against its texel-fetch floor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FetchFloor {
    /// Pixels the pass covers (its dispatch grid).
    pub pixels: u64,
    /// Mean fetches per pixel over those pixels.
    pub fetches_per_pixel: f64,
    /// The texel rate it is measured against (fetches per second).
    pub texel_rate: f64,
    /// `pixels × fetches_per_pixel / texel_rate`, milliseconds.
    pub floor_ms: f64,
    /// The pass's measured time, milliseconds.
    pub pass_ms: f64,
    /// `pass_ms / floor_ms`: 1 is the floor, larger is slower.
    pub ratio: f64,
}

impl FetchFloor {
    /// The floor of a pass that took `pass_ms`.
    pub fn new(pixels: u64, fetches_per_pixel: f64, texel_rate: f64, pass_ms: f64) -> Self {
        let floor = floor_ms(pixels, fetches_per_pixel, texel_rate);
        Self {
            pixels,
            fetches_per_pixel,
            texel_rate,
            floor_ms: floor,
            pass_ms,
            ratio: pass_ms / floor,
        }
    }
}

/// Measures this adapter's texel rate with the calibration pass (see the module docs).
pub fn calibrate(
    gpu: &GpuContext,
    settings: CalibrationSettings,
) -> Result<Calibration, RenderError> {
    let device = &gpu.device;
    let size = settings.texture_size.max(1);
    let heights = HeightField::from_fn(size, size, calibration_height);
    let texture = relief_render::upload_texture(
        &TextureImage::from_height_field(&heights),
        device,
        &gpu.queue,
        "calibration heights",
    );
    let sampler = relief_render::texture::material_sampler(device);
    let uniform = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("calibration grid"),
        size: 16,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let sink = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("calibration sink"),
        size: 16,
        usage: wgpu::BufferUsages::STORAGE,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("calibration"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("calibration"),
        layout: None,
        module: &module,
        entry_point: Some("cs_calibrate"),
        compilation_options: wgpu::PipelineCompilationOptions::default(),
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("calibration"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            wgpu::BindGroupEntry {
                binding: 0,
                resource: wgpu::BindingResource::TextureView(&texture.view),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&sampler),
            },
            wgpu::BindGroupEntry {
                binding: 2,
                resource: uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 3,
                resource: sink.as_entire_binding(),
            },
        ],
    });
    let mut run = Runner {
        gpu,
        pipeline: &pipeline,
        bind_group: &bind_group,
        uniform: &uniform,
        timer: PassTimer::new(device, &gpu.queue, gpu.timestamps, 1),
        fetches_per_invocation: settings.fetches_per_invocation.max(1),
    };
    // Untimed: the first submission pays for shader compilation and first touches.
    run.once(settings.start_side.max(8))?;
    let max_side = settings.max_side.max(settings.start_side).max(8);
    let mut side = settings.start_side.max(8);
    // The wall clock decides when a run is long enough: it is never shorter than the pass.
    while side < max_side && run.once(side)?.wall_ms < settings.min_run_ms {
        side = (side * 2).min(max_side);
    }
    let timed = (0..settings.runs.max(1))
        .map(|_| run.once(side))
        .collect::<Result<Vec<_>, _>>()?;
    let wall: Vec<f64> = timed.iter().map(|t| t.wall_ms).collect();
    let stamps: Option<Vec<f64>> = timed.iter().map(|t| t.timestamp_ms).collect();
    let wall_ms = median(&wall);
    let timestamp_ms = stamps.as_deref().map(median);
    // Submission and wake-up take well under a millisecond; a longer run whose timestamps
    // cover less than half of it was not measured by them.
    let (clock, runs_ms) = match &stamps {
        Some(stamps) if timestamp_ms.unwrap_or(0.0) >= TRUSTED_SHARE * wall_ms || wall_ms < 2.0 => {
            (CalibrationClock::Timestamps, stamps.clone())
        }
        Some(_) => (CalibrationClock::WallClockTimestampsDisagreed, wall),
        None => (CalibrationClock::WallClock, wall),
    };
    let gpu_ms = median(&runs_ms);
    let fetches = u64::from(side) * u64::from(side) * u64::from(run.fetches_per_invocation);
    Ok(Calibration {
        settings,
        grid_side: side,
        fetches,
        runs_ms,
        gpu_ms,
        timestamp_ms,
        wall_ms,
        texel_rate: if gpu_ms > 0.0 {
            fetches as f64 / (gpu_ms / 1.0e3)
        } else {
            0.0
        },
        clock,
    })
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN)
}

/// One run's times.
struct RunTime {
    timestamp_ms: Option<f64>,
    wall_ms: f64,
}

/// Heights in `0..1` with detail at every scale a march crosses: a few octaves of smooth waves
/// plus a per-texel hash, so the data-dependent steps vary from pixel to pixel.
fn calibration_height(x: u32, y: u32) -> f32 {
    let (fx, fy) = (x as f32, y as f32);
    let waves =
        (fx * 0.031).sin() * (fy * 0.027).cos() * 0.5 + (fx * 0.17 + fy * 0.11).sin() * 0.25;
    let hash = (x.wrapping_mul(73_856_093) ^ y.wrapping_mul(19_349_663)) % 1024;
    (0.5 + 0.35 * waves + 0.15 * (hash as f32 / 1024.0 - 0.5)).clamp(0.0, 1.0)
}

struct Runner<'a> {
    gpu: &'a GpuContext,
    pipeline: &'a wgpu::ComputePipeline,
    bind_group: &'a wgpu::BindGroup,
    uniform: &'a wgpu::Buffer,
    timer: PassTimer,
    fetches_per_invocation: u32,
}

impl Runner<'_> {
    /// One dispatch over a `side × side` grid; its times.
    fn once(&mut self, side: u32) -> Result<RunTime, RenderError> {
        let device = &self.gpu.device;
        let grid = [side, side, self.fetches_per_invocation, 0];
        self.gpu
            .queue
            .write_buffer(self.uniform, 0, bytemuck::cast_slice(&grid));
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("calibration"),
        });
        self.timer.begin_frame();
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some(CALIBRATION_PASS),
                timestamp_writes: self.timer.compute_pass_writes(CALIBRATION_PASS),
            });
            pass.set_pipeline(self.pipeline);
            pass.set_bind_group(0, self.bind_group, &[]);
            pass.dispatch_workgroups(side.div_ceil(8), side.div_ceil(8), 1);
        }
        self.timer.resolve(&mut encoder);
        let wait = |device: &wgpu::Device| {
            device
                .poll(wgpu::PollType::wait_indefinitely())
                .map(|_| ())
                .map_err(|error| RenderError::Readback(error.to_string()))
        };
        // Nothing else may share the wall clock: wait for earlier work first.
        wait(device)?;
        let start = Instant::now();
        self.gpu.queue.submit([encoder.finish()]);
        // Blocking: waits for the pass and maps its timestamps (no-op without them).
        let timings = self.timer.finish_frame(device, TimingReadback::Blocking);
        wait(device)?;
        let wall_ms = start.elapsed().as_secs_f64() * 1.0e3;
        let timestamp_ms = timings
            .iter()
            .find(|timing| timing.pass == CALIBRATION_PASS)
            .map(|timing| timing.milliseconds);
        log::debug!(
            "calibration run over {side}²: {timestamp_ms:?} ms by timestamps, {wall_ms:.3} ms wall clock"
        );
        if self.timer.is_enabled() && timestamp_ms.is_none() {
            return Err(RenderError::Readback(format!(
                "the calibration pass's timestamps did not come back (the run took {wall_ms:.2} ms)"
            )));
        }
        Ok(RunTime {
            timestamp_ms,
            wall_ms,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_floor_is_pixels_times_fetches_over_the_rate() {
        // 1920×1080 pixels, 33 fetches each, at 1e9 fetches/s: 68.4288 ms.
        let floor = floor_ms(1920 * 1080, 33.0, 1.0e9);
        assert!((floor - 68.4288).abs() < 1e-9, "{floor}");
        let measured = FetchFloor::new(1920 * 1080, 33.0, 1.0e9, 136.8576);
        assert!((measured.ratio - 2.0).abs() < 1e-12, "{measured:?}");
        assert_eq!(floor_ms(10, 1.0, 0.0), f64::INFINITY);
        assert_eq!(floor_ms(10, 1.0, f64::NAN), f64::INFINITY);
    }

    #[test]
    fn calibration_heights_stay_in_the_unit_range_and_vary() {
        let values: Vec<f32> = (0..64)
            .flat_map(|y| (0..64).map(move |x| calibration_height(x, y)))
            .collect();
        assert!(values.iter().all(|h| (0.0..=1.0).contains(h)));
        let (min, max) = values
            .iter()
            .fold((1.0f32, 0.0f32), |(lo, hi), &h| (lo.min(h), hi.max(h)));
        assert!(max - min > 0.3, "{min}..{max}");
    }
}
