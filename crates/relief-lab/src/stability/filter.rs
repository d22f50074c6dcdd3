//! What this adapter's linear filter does to a height, measured: the bound the f64 reference
//! puts on a filtered height's error comes from here, not from an assumption about the hardware.
//!
//! A bilinear fetch is `Σ wᵢ·hᵢ` with weights the texture unit computes from the sample
//! position. Vulkan only promises `subTexelPrecisionBits` of those weights (8 on lavapipe and
//! NVIDIA), and says nothing of how they round (nearest or towards zero) or of the precision
//! the sum is returned in for a 16-bit float texture. Both are read off the device here:
//!
//! - **weight error**: a texture alternating 0 and 1 along x returns the x weight of the texel at
//!   1 itself, one alternating along y the y weight; swept over a lattice of positions between
//!   four texel centres ([`SAMPLES`] along x, [`ROWS`] along y, at UVs near 0 and near ±4, the
//!   range of the harness's records), the largest difference from the exact weight, plus the
//!   sweep's spacing (a sweep cannot land on the worst position exactly);
//! - **result error**: the same positions on a texture whose four texels hold values a few
//!   ulps apart in [0.5, 1) (where an `R16Float` ulp is largest for heights in [0, 1]): the
//!   largest difference from the bilinear sum with the weights the first two textures returned
//!   at the same position, i.e. what rounding the sum (and any intermediate lerp) adds beyond
//!   the weights, plus one f32 ulp of the values.
//!
//! A filtered height whose four taps span `spread` is then off by at most
//! `2·weight_error·spread + result_error` ([`FilterModel::height_error`]): each of the two
//! weights moves the value by its error times the taps' spread.

use relief_material::{HeightField, TextureImage};
use relief_render::{GpuContext, RenderError};

/// Positions per sweep between two texel centres along x…
pub const SAMPLES: u32 = 2048;
/// …and along y.
pub const ROWS: u32 = 8;
/// The sweeps' whole-UV offsets: the weights must not depend on where the repeat lands.
const OFFSETS: [f32; 3] = [0.0, 3.0, -4.0];
/// The swept textures' width and height (two rows, so the y weight is swept too).
const WIDTH: u32 = 1024;
const HEIGHT: u32 = 2;
/// The result sweep's values: `LOW` plus 0, 4, 8 and 12 `R16Float` ulps in a 2×2 pattern.
const LOW: f32 = 0.5;
const ULP: f32 = 1.0 / 2048.0;

/// The result texture's value at texel `(x, y)`.
fn value_at(x: u32, y: u32) -> f32 {
    LOW + ULP * (4 * (x % 2) + 8 * (y % 2)) as f32
}

const SHADER: &str = include_str!("../../../../shaders/filter_probe.wgsl");

/// How far this adapter's bilinear fetch of an `R16Float` height may lie from the exact one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilterModel {
    /// The largest error of one filter weight (1/512 for 8 bits rounded to nearest, 1/256
    /// truncated).
    pub weight_error: f64,
    /// The largest error the returned sum adds beyond its weights, for heights in [0, 1].
    pub result_error: f64,
}

impl FilterModel {
    /// What 8 fractional bits rounded to nearest and an exact sum give: the model before a
    /// device is measured, and the reference's default.
    pub const EIGHT_BITS_ROUNDED: FilterModel = FilterModel {
        weight_error: 1.0 / 512.0,
        result_error: 0.0,
    };

    /// The largest error of a filtered value whose four taps span `spread`.
    pub fn height_error(&self, spread: f64) -> f64 {
        2.0 * self.weight_error * spread + self.result_error
    }

    /// The same bound for a value the filter returns in 8-bit or f32 channels (normals): the
    /// weights alone, the sum's rounding being below the channel's own step.
    pub fn weight_only_error(&self, spread: f64) -> f64 {
        2.0 * self.weight_error * spread
    }
}

impl Default for FilterModel {
    fn default() -> Self {
        Self::EIGHT_BITS_ROUNDED
    }
}

/// The sweep's UVs (as f32, what the GPU reads) and, for each, the exact weights of the texels
/// at `x = 511` and `y = 0` (computed in f64 from that f32 UV).
fn sweep() -> (Vec<[f32; 2]>, Vec<[f64; 2]>) {
    let (width, height) = (f64::from(WIDTH), f64::from(HEIGHT));
    let mut positions = Vec::new();
    let mut exact = Vec::new();
    for offset in OFFSETS {
        for row in 0..=ROWS {
            for i in 0..=SAMPLES {
                // Between the centres of rows 0 and 1, a golden-ratio sequence: as dense along y
                // as the regular sweep is along x.
                let n = f64::from(row * (SAMPLES + 1) + i);
                let q = (n * 0.618_033_988_749_894_8).fract();
                let v = (f64::from(offset) + (0.5 + q) / height) as f32;
                let y = (f64::from(v) - f64::from(offset)) * height - 0.5;
                // Between the centres of texels 511 and 512.
                let p = f64::from(i) / f64::from(SAMPLES);
                let u = (f64::from(offset) + (511.5 + p) / width) as f32;
                let x = (f64::from(u) - f64::from(offset)) * width - 511.5;
                positions.push([u, v]);
                // Texel 511 (odd) and row 1 (odd) hold 1: their weights.
                exact.push([1.0 - x, y]);
            }
        }
    }
    (positions, exact)
}

/// Measures this adapter's filter (see the module documentation).
pub fn measure(gpu: &GpuContext) -> Result<FilterModel, RenderError> {
    let device = &gpu.device;
    let upload = |label: &str, f: &dyn Fn(u32, u32) -> f32| {
        let field = HeightField::from_fn(WIDTH, HEIGHT, f);
        relief_render::upload_texture(
            &TextureImage::from_height_field(&field),
            device,
            &gpu.queue,
            label,
        )
    };
    let weights_x = upload("filter x weights", &|x, _| (x % 2) as f32);
    let weights_y = upload("filter y weights", &|_, y| (y % 2) as f32);
    let values = upload("filter values", &value_at);
    let sampler = relief_render::texture::material_sampler(device);
    let (positions, exact) = sweep();
    let positions_buffer = wgpu::util::DeviceExt::create_buffer_init(
        device,
        &wgpu::util::BufferInitDescriptor {
            label: Some("filter positions"),
            contents: bytemuck::cast_slice(&positions),
            usage: wgpu::BufferUsages::STORAGE,
        },
    );
    let size = (positions.len() * 16) as u64;
    let fetched = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("filter fetched"),
        size,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    let readback = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("filter readback"),
        size,
        usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("filter probe"),
        source: wgpu::ShaderSource::Wgsl(SHADER.into()),
    });
    let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
        label: Some("filter probe"),
        layout: None,
        module: &module,
        entry_point: Some("cs_filter"),
        compilation_options: wgpu::PipelineCompilationOptions::default(),
        cache: None,
    });
    let entry = |binding, resource| wgpu::BindGroupEntry { binding, resource };
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("filter probe"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[
            entry(0, wgpu::BindingResource::TextureView(&weights_x.view)),
            entry(1, wgpu::BindingResource::TextureView(&weights_y.view)),
            entry(2, wgpu::BindingResource::TextureView(&values.view)),
            entry(3, wgpu::BindingResource::Sampler(&sampler)),
            entry(4, positions_buffer.as_entire_binding()),
            entry(5, fetched.as_entire_binding()),
        ],
    });
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
        label: Some("filter probe"),
    });
    {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("filter probe"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.dispatch_workgroups((positions.len() as u32).div_ceil(64), 1, 1);
    }
    encoder.copy_buffer_to_buffer(&fetched, 0, &readback, 0, size);
    gpu.queue.submit([encoder.finish()]);
    let fetched: Vec<[f32; 4]> =
        relief_render::core::readback::read_mapped(device, &readback, |data| {
            bytemuck::cast_slice::<u8, [f32; 4]>(data).to_vec()
        })?;
    Ok(model_from(&fetched, &exact))
}

/// The model from the sweep's fetches and exact weights.
fn model_from(fetched: &[[f32; 4]], exact: &[[f64; 2]]) -> FilterModel {
    // Values as uploaded: R16Float holds them exactly.
    let value = |x: u32, y: u32| f64::from(value_at(x, y));
    let mut weight_error: f64 = 0.0;
    let mut result_error: f64 = 0.0;
    for (&[wx, wy, v, _], &[ex, ey]) in fetched.iter().zip(exact) {
        let (wx, wy) = (f64::from(wx), f64::from(wy));
        weight_error = weight_error.max((wx - ex).abs()).max((wy - ey).abs());
        // Texel 511 carries weight wx, 512 the rest; row 1 carries wy.
        let bilinear = (1.0 - wy) * (wx * value(511, 0) + (1.0 - wx) * value(512, 0))
            + wy * (wx * value(511, 1) + (1.0 - wx) * value(512, 1));
        result_error = result_error.max((f64::from(v) - bilinear).abs());
    }
    FilterModel {
        // The sweeps' spacing: 1/SAMPLES along x, under 2/SAMPLES for the sequence along y.
        weight_error: weight_error + 2.0 / f64::from(SAMPLES),
        result_error: result_error + f64::from(f32::EPSILON),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What a filter with weights `round(w·256)/256` (or truncated) and a sum rounded to
    /// `result_step` (0: exact) returns over the sweep.
    fn simulated(round: fn(f64) -> f64, result_step: f64) -> (Vec<[f32; 4]>, Vec<[f64; 2]>) {
        let (_, exact) = sweep();
        let fetched = exact
            .iter()
            .map(|&[ex, ey]| {
                let (wx, wy) = (round(ex * 256.0) / 256.0, round(ey * 256.0) / 256.0);
                let v = |x, y| f64::from(value_at(x, y));
                let mut sum = (1.0 - wy) * (wx * v(511, 0) + (1.0 - wx) * v(512, 0))
                    + wy * (wx * v(511, 1) + (1.0 - wx) * v(512, 1));
                if result_step > 0.0 {
                    sum = (sum / result_step).round() * result_step;
                }
                [wx as f32, wy as f32, sum as f32, 0.0]
            })
            .collect();
        (fetched, exact)
    }

    #[test]
    fn the_sweep_spans_four_texel_centres_at_every_offset() {
        let (positions, exact) = sweep();
        let per_offset = (ROWS as usize + 1) * (SAMPLES as usize + 1);
        assert_eq!(positions.len(), OFFSETS.len() * per_offset);
        for run in exact.chunks(per_offset) {
            let (x, y): (Vec<f64>, Vec<f64>) = run.iter().map(|w| (w[0], w[1])).unzip();
            for axis in [x, y] {
                let (lo, hi) = axis
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &w| {
                        (a.min(w), b.max(w))
                    });
                assert!(lo < 1e-3 && hi > 1.0 - 1e-3, "{lo}..{hi}");
                // No gap wider than two sweep steps.
                let mut sorted = axis.clone();
                sorted.sort_by(f64::total_cmp);
                let gap = sorted.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
                assert!(gap < 2.0 / f64::from(SAMPLES), "{gap}");
            }
        }
    }

    #[test]
    fn a_truncating_filter_measures_twice_a_rounding_one_and_a_rounded_sum_shows() {
        let (fetched, exact) = simulated(f64::round, 0.0);
        let rounded = model_from(&fetched, &exact);
        let (fetched, exact) = simulated(f64::floor, 0.0);
        let truncated = model_from(&fetched, &exact);
        let slack = 2.0 / f64::from(SAMPLES);
        assert!(
            (rounded.weight_error - 1.0 / 512.0 - slack).abs() < slack,
            "{rounded:?}"
        );
        assert!(
            (truncated.weight_error - 1.0 / 256.0 - slack).abs() < slack,
            "{truncated:?}"
        );
        assert!(rounded.result_error < 1e-6, "{rounded:?}");
        // A sum returned as f16 (ulp 2⁻¹¹ in [0.5, 1)) shows as up to half an ulp.
        let (fetched, exact) = simulated(f64::round, 1.0 / 2048.0);
        let model = model_from(&fetched, &exact);
        assert!(model.result_error > 1.0 / 4096.0 * 0.9, "{model:?}");
    }
}
