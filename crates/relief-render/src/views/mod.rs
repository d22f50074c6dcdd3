//! The compare views: what a frame shows besides the scene as its methods draw it.
//!
//! - [`ViewMode::Split`]: the frame cut into vertical strips, each drawn with one method (the
//!   reference may be one of them), with each strip's median UV error against the reference.
//! - [`ViewMode::Error`]: every object's current method's per-pixel UV error against the
//!   reference, in texels, as a colour ramp with a legend bar.
//! - [`ViewMode::Heat`]: every object's method's loop iterations per pixel as a colour ramp.
//!
//! Why the figures are computed on the GPU: the error of a strip is a median over hundreds of
//! thousands of pixels; reading two float images back each frame would stall a window. A compute
//! pass (`shaders/views.wgsl`) builds a histogram per strip, a second dispatch finds its median
//! and 95th percentile, and only those 16 bytes a strip come back, through a ring of mapped
//! buffers that the window reads without waiting (headless runs wait, for exact figures).
//!
//! What runs only when shown: the reference's records, the method records and the view passes
//! exist only in these views' graphs; [`ViewMode::Single`] plans none of them (a test checks).
//! The shadow pass, the compute path's passes (the heat view on the compute path), the blit and
//! the overlay are the frame's own ([`crate::forward`], [`crate::compute`], `crate::core::draw`).
//! The views take what they need from the core and the paths and must never know the renderer.

mod passes;
mod readback;
mod render;

use relief_material::ShadingMethod;

use crate::core::pipeline::{PipelineCache, TargetFormats};
pub use crate::core::report::ViewStat;
pub use crate::core::scene::ViewMode;
use crate::core::shader::ShaderLibrary;
use crate::core::variant::FragmentOutput;
use crate::names::{DEPTH_FORMAT, PROBE_FORMAT};
use readback::StatsReadback;
pub(crate) use render::ViewFrame;

/// The most strips a split view has (the shader's histogram has room for this many).
pub const MAX_STRIPS: usize = 16;
/// Histogram bins per strip (`BINS` in `shaders/views.wgsl`), plus one slot for pixels covered by
/// only one of the two images.
const SLOTS: u64 = 257;
/// Height of the legend bar in pixels, and its distance from the bottom edge.
pub const LEGEND_HEIGHT: u32 = 12;

const VIEWS_SHADER: &str = include_str!("../../../../shaders/views.wgsl");

/// The probe records of the reference (UV of the true surface per pixel).
pub const REFERENCE_RECORDS: &str = "reference records";
/// The probe or step records of the methods being judged.
pub const METHOD_RECORDS: &str = "method records";
/// The colour-ramp image of the error and heat views.
pub const VIEW_IMAGE: &str = "view image";
const REFERENCE_DEPTH: &str = "reference depth";
const METHOD_DEPTH: &str = "method depth";
/// The pass that draws the reference's records.
pub const REFERENCE_PASS: &str = "reference records";
/// The compute pass of the compare views.
pub const VIEW_PASS: &str = "view";
const VIEW_BLIT_PASS: &str = "view blit";

/// The x where each of `count` equal strips of a `width`-pixel frame starts.
pub fn strip_starts(width: u32, count: usize) -> Vec<u32> {
    let count = count.clamp(1, MAX_STRIPS) as u64;
    (0..count)
        .map(|i| (i * u64::from(width) / count) as u32)
        .collect()
}

/// The legend bar's `[x0, y0, x1, y1)` in a `width × height` frame (`legend_box` in
/// `shaders/views.wgsl`, which draws it).
pub fn legend_box(width: u32, height: u32) -> [u32; 4] {
    let y1 = height - height.min(LEGEND_HEIGHT);
    [width / 4, y1 - y1.min(LEGEND_HEIGHT), width - width / 4, y1]
}

/// The name of strip `index`'s shading pass (its GPU time is reported under it).
pub fn strip_pass(index: usize, method: ShadingMethod) -> String {
    format!("strip {}: {}", index + 1, method.id())
}

fn records_pass(index: usize, method: ShadingMethod) -> String {
    format!("records {}: {}", index + 1, method.id())
}

/// The `ViewParams` block of `shaders/views.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
struct ViewParams {
    control: [u32; 4],
    scale: [f32; 4],
    starts: [u32; MAX_STRIPS],
    flags: [u32; 4],
}

/// The views' pipelines and buffers, made the first time a compare view is shown.
pub(crate) struct ViewResources {
    probe: Option<PipelineCache>,
    steps: Option<PipelineCache>,
    group0: wgpu::BindGroupLayout,
    group1: wgpu::BindGroupLayout,
    stats_pipeline: wgpu::ComputePipeline,
    image_pipeline: wgpu::ComputePipeline,
    reduce_pipeline: wgpu::ComputePipeline,
    histogram: wgpu::Buffer,
    stats: wgpu::Buffer,
    params: wgpu::Buffer,
    readback: StatsReadback,
}

fn storage_entry(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

fn records_entry(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable: false },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
        count: None,
    }
}

impl ViewResources {
    pub(crate) fn new(device: &wgpu::Device) -> Self {
        let group0 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view records"),
            entries: &[
                records_entry(0),
                records_entry(1),
                storage_entry(2, false),
                wgpu::BindGroupLayoutEntry {
                    binding: 3,
                    visibility: wgpu::ShaderStages::COMPUTE,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage_entry(4, false),
            ],
        });
        let group1 = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("view image"),
            entries: &[wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::COMPUTE,
                ty: wgpu::BindingType::StorageTexture {
                    access: wgpu::StorageTextureAccess::WriteOnly,
                    format: PROBE_FORMAT,
                    view_dimension: wgpu::TextureViewDimension::D2,
                },
                count: None,
            }],
        });
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("views"),
            source: wgpu::ShaderSource::Wgsl(VIEWS_SHADER.into()),
        });
        let pipeline = |entry: &str, layouts: &[Option<&wgpu::BindGroupLayout>]| {
            crate::core::pipeline::compute_pipeline(device, &module, entry, layouts)
        };
        let stats_pipeline = pipeline("cs_view_stats", &[Some(&group0)]);
        let image_pipeline = pipeline("cs_view_image", &[Some(&group0), Some(&group1)]);
        let reduce_pipeline = pipeline("cs_view_reduce", &[Some(&group0)]);
        let buffer = |label, size, usage| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage,
                mapped_at_creation: false,
            })
        };
        let stats_bytes = MAX_STRIPS as u64 * 16;
        Self {
            probe: None,
            steps: None,
            group0,
            group1,
            stats_pipeline,
            image_pipeline,
            reduce_pipeline,
            histogram: buffer(
                "view histogram",
                MAX_STRIPS as u64 * SLOTS * 4,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            ),
            stats: buffer(
                "view stats",
                stats_bytes,
                wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            ),
            params: buffer(
                "view params",
                std::mem::size_of::<ViewParams>() as u64,
                wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            ),
            readback: StatsReadback::new(device, stats_bytes),
        }
    }

    /// The record pipelines for `output` (probe or step records), made on first use.
    fn cache_mut(
        &mut self,
        output: FragmentOutput,
        library: &ShaderLibrary,
        early_exit: bool,
    ) -> &mut PipelineCache {
        let slot = match output {
            FragmentOutput::Steps => &mut self.steps,
            FragmentOutput::Probe | FragmentOutput::Shaded => &mut self.probe,
        };
        slot.get_or_insert_with(|| {
            PipelineCache::new(
                library.clone(),
                TargetFormats {
                    color: PROBE_FORMAT,
                    depth: DEPTH_FORMAT,
                },
                output,
                early_exit,
            )
        })
    }

    /// The record pipelines for `output` if [`Self::cache_mut`] made them.
    pub(crate) fn cache_for(&mut self, output: FragmentOutput) -> Option<&mut PipelineCache> {
        match output {
            FragmentOutput::Steps => self.steps.as_mut(),
            FragmentOutput::Probe => self.probe.as_mut(),
            FragmentOutput::Shaded => None,
        }
    }

    fn cache(&self, output: FragmentOutput) -> Option<&PipelineCache> {
        match output {
            FragmentOutput::Steps => self.steps.as_ref(),
            FragmentOutput::Probe | FragmentOutput::Shaded => self.probe.as_ref(),
        }
    }

    /// Drops the record pipelines (after a shader reload they are rebuilt from the new library).
    pub(crate) fn forget_pipelines(&mut self) {
        self.probe = None;
        self.steps = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_cover_the_frame_without_gaps_and_the_legend_sits_inside_it() {
        for (width, count) in [(1024, 9), (7, 3), (160, 16), (100, 40), (1, 1)] {
            let starts = strip_starts(width, count);
            assert_eq!(starts.len(), count.clamp(1, MAX_STRIPS));
            assert_eq!(starts[0], 0);
            assert!(starts.windows(2).all(|w| w[0] <= w[1]), "{starts:?}");
            assert!(starts.iter().all(|&x| x < width.max(1)));
        }
        let [x0, y0, x1, y1] = legend_box(160, 120);
        assert_eq!((x0, x1, y1 - y0), (40, 120, LEGEND_HEIGHT));
        assert_eq!(y1, 120 - LEGEND_HEIGHT);
        // Tiny frames keep the box inside them.
        let [_, y0, _, y1] = legend_box(4, 5);
        assert!(y0 <= y1 && y1 <= 5);
    }

    #[test]
    fn the_views_shader_validates_and_its_parameters_have_rusts_layout() {
        let module = naga::front::wgsl::parse_str(VIEWS_SHADER).expect("views.wgsl parses");
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .expect("views.wgsl validates");
        let params = module
            .types
            .iter()
            .find(|(_, ty)| ty.name.as_deref() == Some("ViewParams"))
            .expect("ViewParams is declared");
        let naga::TypeInner::Struct { members, span } = &params.1.inner else {
            panic!("ViewParams is a struct");
        };
        assert_eq!(*span as usize, std::mem::size_of::<ViewParams>());
        let offsets: Vec<(String, u32)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
            .collect();
        assert_eq!(
            offsets,
            [
                (
                    "control".to_owned(),
                    std::mem::offset_of!(ViewParams, control) as u32
                ),
                (
                    "scale".to_owned(),
                    std::mem::offset_of!(ViewParams, scale) as u32
                ),
                (
                    "starts".to_owned(),
                    std::mem::offset_of!(ViewParams, starts) as u32
                ),
                (
                    "flags".to_owned(),
                    std::mem::offset_of!(ViewParams, flags) as u32
                ),
            ]
        );
        for (name, value) in [
            ("SLOTS", SLOTS as f64),
            ("LEGEND_HEIGHT", f64::from(LEGEND_HEIGHT)),
            ("MAX_STRIPS", MAX_STRIPS as f64),
        ] {
            let declared = VIEWS_SHADER
                .lines()
                .find_map(|line| line.strip_prefix(&format!("const {name}: u32 = ")))
                .and_then(|rest| rest.trim_end_matches("u;").parse::<f64>().ok());
            assert_eq!(
                declared,
                Some(value),
                "{name} differs between views.wgsl and views.rs"
            );
        }
    }
}
