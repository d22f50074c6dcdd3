//! What this adapter's linear filter does to a height, measured: the bound the f64 reference
//! puts on a filtered height's error comes from here, not from an assumption about the hardware.
//!
//! A bilinear fetch is `Σ wᵢ·hᵢ` with weights the texture unit computes from the sample
//! position. Vulkan only promises `subTexelPrecisionBits` of those weights (8 on lavapipe and
//! NVIDIA), and says nothing of how they round (nearest or towards zero) or of the precision
//! the sum is returned in for a 16-bit float texture. Both are read off the device here:
//!
//! - **weight error**: a texture alternating 0 and 1 along x returns the weight of the texel at
//!   1 itself; swept at [`SAMPLES`] positions between two texel centres (at UVs near 0 and near
//!   ±4, the range of the harness's records), the largest difference from the exact weight,
//!   plus the sweep's spacing (a sweep cannot land on the worst position exactly);
//! - **result error**: the same positions on a texture alternating two values 4 ulps apart in
//!   [0.5, 1) (where an `R16Float` ulp is largest for heights in [0, 1]): the largest
//!   difference from `a + w·(b − a)` with `w` the first texture's answer at the same position,
//!   i.e. what rounding the sum adds beyond the weights, plus one f32 ulp of the values.
//!
//! A filtered height whose four taps span `spread` is then off by at most
//! `2·weight_error·spread + result_error` ([`FilterModel::height_error`]): each of the two
//! weights moves the value by its error times the taps' spread.

use relief_material::{HeightField, TextureImage};
use relief_render::{GpuContext, RenderError};

/// Positions per sweep between two texel centres.
pub const SAMPLES: u32 = 8192;
/// The sweeps' whole-UV offsets: the weights must not depend on where the repeat lands.
const OFFSETS: [f32; 3] = [0.0, 3.0, -4.0];
/// The swept textures' width (the row is 1 texel high, so only the x weight matters).
const WIDTH: u32 = 1024;
/// The two values of the result sweep: 4 `R16Float` ulps apart just above 0.5.
const LOW: f32 = 0.5;
const HIGH: f32 = 0.5 + 4.0 / 2048.0;

const SHADER: &str = r#"
@group(0) @binding(0) var weights: texture_2d<f32>;
@group(0) @binding(1) var values: texture_2d<f32>;
@group(0) @binding(2) var linear: sampler;
@group(0) @binding(3) var<storage, read> positions: array<vec2<f32>>;
@group(0) @binding(4) var<storage, read_write> fetched: array<vec2<f32>>;

@compute @workgroup_size(64)
fn cs_filter(@builtin(global_invocation_id) id: vec3<u32>) {
    if id.x >= arrayLength(&positions) {
        return;
    }
    let uv = positions[id.x];
    fetched[id.x] = vec2<f32>(
        textureSampleLevel(weights, linear, uv, 0.0).r,
        textureSampleLevel(values, linear, uv, 0.0).r,
    );
}
"#;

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

/// The sweep's UVs (as f32, what the GPU reads) and, for each, the exact weight of the texel
/// at 1 (computed in f64 from that f32 UV).
fn sweep() -> (Vec<[f32; 2]>, Vec<f64>) {
    let width = f64::from(WIDTH);
    // Between the centres of texels 511 (value 1) and 512 (value 0).
    let left = 511.5 / width;
    let mut positions = Vec::new();
    let mut exact = Vec::new();
    for offset in OFFSETS {
        for i in 0..=SAMPLES {
            let p = f64::from(i) / f64::from(SAMPLES);
            let uv = (f64::from(offset) + left + p / width) as f32;
            let coordinate = (f64::from(uv) - f64::from(offset)) * width - 511.5;
            positions.push([uv, 0.5]);
            // Texel 511 holds 1: its weight is 1 − the fraction past its centre.
            exact.push(1.0 - coordinate);
        }
    }
    (positions, exact)
}

/// Measures this adapter's filter (see the module documentation).
pub fn measure(gpu: &GpuContext) -> Result<FilterModel, RenderError> {
    let device = &gpu.device;
    let upload = |label: &str, f: &dyn Fn(u32) -> f32| {
        let field = HeightField::from_fn(WIDTH, 1, |x, _| f(x));
        relief_render::upload_texture(
            &TextureImage::from_height_field(&field),
            device,
            &gpu.queue,
            label,
        )
    };
    let weights = upload("filter weights", &|x| (x % 2) as f32);
    let values = upload("filter values", &|x| if x % 2 == 1 { HIGH } else { LOW });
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
    let size = (positions.len() * 8) as u64;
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
            entry(0, wgpu::BindingResource::TextureView(&weights.view)),
            entry(1, wgpu::BindingResource::TextureView(&values.view)),
            entry(2, wgpu::BindingResource::Sampler(&sampler)),
            entry(3, positions_buffer.as_entire_binding()),
            entry(4, fetched.as_entire_binding()),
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
    let fetched: Vec<[f32; 2]> =
        relief_render::core::readback::read_mapped(device, &readback, |data| {
            bytemuck::cast_slice::<u8, [f32; 2]>(data).to_vec()
        })?;
    Ok(model_from(&fetched, &exact))
}

/// The model from the sweep's fetches and exact weights.
fn model_from(fetched: &[[f32; 2]], exact: &[f64]) -> FilterModel {
    // Values as uploaded: R16Float holds both exactly.
    let (low, high) = (f64::from(LOW), f64::from(HIGH));
    let mut weight_error: f64 = 0.0;
    let mut result_error: f64 = 0.0;
    for (&[w, v], &want) in fetched.iter().zip(exact) {
        let w = f64::from(w);
        weight_error = weight_error.max((w - want).abs());
        result_error = result_error.max((f64::from(v) - (low + w * (high - low))).abs());
    }
    FilterModel {
        weight_error: weight_error + 1.0 / f64::from(SAMPLES),
        result_error: result_error + f64::from(f32::EPSILON),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sweep_spans_two_texel_centres_at_every_offset() {
        let (positions, exact) = sweep();
        assert_eq!(positions.len(), OFFSETS.len() * (SAMPLES as usize + 1));
        for run in exact.chunks(SAMPLES as usize + 1) {
            assert!((run[0] - 1.0).abs() < 1e-4, "{}", run[0]);
            assert!(
                run[SAMPLES as usize].abs() < 1e-4,
                "{}",
                run[SAMPLES as usize]
            );
        }
    }

    #[test]
    fn a_truncating_filter_measures_twice_a_rounding_one() {
        let (_, exact) = sweep();
        let quantised = |round: fn(f64) -> f64| -> Vec<[f32; 2]> {
            exact
                .iter()
                .map(|&w| {
                    let w = round(w * 256.0) / 256.0;
                    [
                        w as f32,
                        (f64::from(LOW) + w * f64::from(HIGH - LOW)) as f32,
                    ]
                })
                .collect()
        };
        let rounded = model_from(&quantised(f64::round), &exact);
        let truncated = model_from(&quantised(f64::floor), &exact);
        assert!((rounded.weight_error - 1.0 / 512.0).abs() < 2.0 / f64::from(SAMPLES));
        assert!((truncated.weight_error - 1.0 / 256.0).abs() < 2.0 / f64::from(SAMPLES));
        assert!(rounded.result_error < 1e-6, "{rounded:?}");
        // A sum returned as f16 (ulp 2⁻¹¹ in [0.5, 1)) shows as up to half an ulp.
        let f16: Vec<[f32; 2]> = quantised(f64::round)
            .into_iter()
            .map(|[w, v]| [w, ((f64::from(v) * 2048.0).round() / 2048.0) as f32])
            .collect();
        let model = model_from(&f16, &exact);
        assert!(model.result_error > 1.0 / 4096.0 * 0.9, "{model:?}");
    }
}
