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

use std::sync::Arc;
use std::sync::atomic::{AtomicU8, Ordering};

use relief_graph::{GraphError, PassKind, PassNode, RenderGraph, Resources, TextureInfo};
use relief_material::ShadingMethod;

use crate::RenderError;
use crate::frame::{DEPTH, FRAME, FrameContext, OVERLAY_PASS, OverlayNode, OverlayPass};
use crate::frame::{PreparedDraw, SHADOW_MAP, SHADOW_PASS, ShadowPass, record_draw};
use crate::gpu::GpuContext;
use crate::pipeline::{PipelineCache, TargetFormats};
use crate::renderer::{DEPTH_FORMAT, FrameReport, FrameTarget, PROBE_FORMAT, Renderer};
use crate::scene::{DrawItem, FrameScene};
use crate::timing::TimingReadback;
use crate::variant::FragmentOutput;

/// The most strips a split view has (the shader's histogram has room for this many).
pub const MAX_STRIPS: usize = 16;
/// Histogram bins per strip (`BINS` in `shaders/views.wgsl`), plus one slot for pixels covered by
/// only one of the two images.
const SLOTS: u64 = 257;
/// Height of the legend bar in pixels, and its distance from the bottom edge.
pub const LEGEND_HEIGHT: u32 = 12;

const VIEWS_SHADER: &str = include_str!("../../../shaders/views.wgsl");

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

/// What a frame shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ViewMode {
    /// The scene, each object with its own method.
    #[default]
    Single,
    /// Vertical strips of equal width, strip `i` drawn with `methods[i]` on every object (at most
    /// [`MAX_STRIPS`]; more are dropped).
    Split {
        /// One method per strip, left to right.
        methods: Vec<ShadingMethod>,
    },
    /// Each object's method's UV error against the reference, `0..=scale_texels` on the ramp.
    Error {
        /// The error in texels at the ramp's red end (larger errors saturate).
        scale_texels: f32,
    },
    /// Each object's method's loop iterations per pixel, `0..=scale_steps` on the ramp.
    Heat {
        /// The iteration count at the ramp's red end.
        scale_steps: f32,
    },
}

impl ViewMode {
    /// A short name for overlays and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Single => "single",
            Self::Split { .. } => "split",
            Self::Error { .. } => "error",
            Self::Heat { .. } => "heat",
        }
    }

    /// The ramp's full scale and its unit, for views that show one.
    pub fn legend(&self) -> Option<(f32, &'static str)> {
        match self {
            Self::Error { scale_texels } => Some((*scale_texels, "texels")),
            Self::Heat { scale_steps } => Some((*scale_steps, "steps")),
            Self::Single | Self::Split { .. } => None,
        }
    }
}

/// The figures of one strip (split view) or of the whole frame (error and heat views).
#[derive(Clone, Debug, PartialEq)]
pub struct ViewStat {
    /// The strip's method; `None` for the error and heat views (every object's own method).
    pub method: Option<ShadingMethod>,
    /// The strip's columns, `x0..x1`.
    pub columns: (u32, u32),
    /// Median over covered pixels: UV error in texels (split and error views) or loop
    /// iterations (heat view). Error bins are 5.9 % wide, so it is exact to that.
    pub median: f32,
    /// 95th percentile, as `median`.
    pub p95: f32,
    /// Pixels covered by both the method and the reference (or by the method, in the heat view).
    pub covered: u32,
    /// Pixels covered by one of the two only: silhouettes the method draws wrongly.
    pub mismatched: u32,
    /// GPU milliseconds of the strip's own shading pass, when timestamps are available.
    pub gpu_ms: Option<f64>,
}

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
    fn new(device: &wgpu::Device) -> Self {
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
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some(entry),
                bind_group_layouts: layouts,
                immediate_size: 0,
            });
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions::default(),
                cache: None,
            })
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
        library: &crate::shader::ShaderLibrary,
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

/// One group of draws: the scene's objects with one method (or their own), in one output.
struct DrawGroup {
    method: Option<ShadingMethod>,
    output: FragmentOutput,
    draws: Vec<PreparedDraw>,
}

/// How the frame's columns are split and what each strip is judged by.
struct Layout {
    /// Per strip: its method (`None`: every object's own), first column.
    strips: Vec<(Option<ShadingMethod>, u32)>,
    /// Heat view (step records, no reference).
    steps: bool,
    /// Error and heat views draw a ramp image; the split view draws the scene.
    image: bool,
}

impl Layout {
    fn of(view: &ViewMode, width: u32) -> Self {
        match view {
            ViewMode::Split { methods } => {
                let methods = &methods[..methods.len().min(MAX_STRIPS)];
                let starts = strip_starts(width, methods.len());
                Self {
                    strips: methods.iter().map(|m| Some(*m)).zip(starts).collect(),
                    steps: false,
                    image: false,
                }
            }
            ViewMode::Heat { .. } => Self {
                strips: vec![(None, 0)],
                steps: true,
                image: true,
            },
            ViewMode::Error { .. } | ViewMode::Single => Self {
                strips: vec![(None, 0)],
                steps: false,
                image: true,
            },
        }
    }

    fn columns(&self, index: usize, width: u32) -> (u32, u32) {
        let end = self.strips.get(index + 1).map_or(width, |(_, x)| *x);
        (self.strips[index].1, end)
    }
}

/// The scene's draws with every object's method replaced by `method` (or kept).
fn with_method(items: &[DrawItem], method: Option<ShadingMethod>) -> Vec<DrawItem> {
    items
        .iter()
        .map(|item| DrawItem {
            method: method.unwrap_or(item.method),
            ..*item
        })
        .collect()
}

impl Renderer {
    /// Draws a compare view ([`ViewMode`] other than single): see the module documentation.
    pub(crate) fn render_view(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<FrameReport, RenderError> {
        let (width, height) = target.size;
        let layout = Layout::of(&scene.view, width);
        let mut report = FrameReport::default();
        if self.views.is_none() {
            self.views = Some(Box::new(ViewResources::new(&gpu.device)));
        }
        let library = self.pipelines.library().clone();
        let early_exit = self.pipelines.early_exit();
        if let Some(views) = self.views.as_mut() {
            let output = if layout.steps {
                FragmentOutput::Steps
            } else {
                FragmentOutput::Probe
            };
            views.cache_mut(output, &library, early_exit);
        }

        // The groups of draws: shaded strips (split view), the methods' records, and the
        // reference's records (not in the heat view). Each group has its own object uniforms,
        // since a method's vertex stage decides what they hold (the reference's grid density).
        let mut wanted: Vec<(Option<ShadingMethod>, FragmentOutput)> = Vec::new();
        if !layout.image {
            wanted.extend(
                layout
                    .strips
                    .iter()
                    .map(|(m, _)| (*m, FragmentOutput::Shaded)),
            );
        }
        let records = if layout.steps {
            FragmentOutput::Steps
        } else {
            FragmentOutput::Probe
        };
        // On the compute path the steps view counts the compute pass's own loops: the G-buffer
        // raster and `cs_shade` writing step records, the same passes the frame runs.
        let compute_steps = layout.steps && self.path == crate::method::ShadingPath::Compute;
        if compute_steps {
            wanted.push((None, FragmentOutput::Shaded));
        } else {
            wanted.extend(layout.strips.iter().map(|(m, _)| (*m, records)));
        }
        // Every object already drawn as the reference: the method records are the reference's.
        let all_reference = scene
            .draws
            .iter()
            .all(|item| item.method == ShadingMethod::Reference);
        let own_is_reference = |m: Option<ShadingMethod>| {
            m == Some(ShadingMethod::Reference) || (m.is_none() && all_reference)
        };
        if !layout.steps {
            // Records that would repeat the reference's are not drawn (see the passes below).
            wanted.retain(|(m, output)| *output != records || !own_is_reference(*m));
            wanted.push((Some(ShadingMethod::Reference), FragmentOutput::Probe));
        }
        let mut unique = Vec::with_capacity(wanted.len());
        for group in wanted {
            if !unique.contains(&group) {
                unique.push(group);
            }
        }
        let wanted = unique;
        self.reserve_objects(gpu, scene.draws.len() * wanted.len());
        if compute_steps {
            // The view pass reads the step records as floats.
            self.pipelines.compute.shaded = crate::compute_path::ShadedFormat::Float;
        }
        let mut groups = Vec::with_capacity(wanted.len());
        for (index, (method, output)) in wanted.into_iter().enumerate() {
            let items = with_method(&scene.draws, method);
            let draws = self.prepare_group(
                gpu,
                scene,
                &items,
                index * scene.draws.len(),
                output,
                if compute_steps {
                    crate::method::ShadingPath::Compute
                } else {
                    crate::method::ShadingPath::Forward
                },
                // The heat map is the compute pass's step records: every method it can shade.
                crate::compute_path::ComputeScope::Every,
                &mut report,
            )?;
            groups.push(DrawGroup {
                method,
                output,
                draws,
            });
        }
        self.write_frame_uniform(gpu, scene, target.size);

        // The light's depth pass, when some group reads the shadow map (the reference's).
        let shadow_group = groups
            .iter()
            .position(|g| g.draws.iter().any(|d| d.key.uses_shadow_map()));
        if let Some(group) = shadow_group {
            let bounds = self.shadow_bounds(scene, &groups[group].draws);
            self.shadow.update(&gpu.queue, &scene.light, bounds);
        }

        let record_info = |label: &str| {
            TextureInfo::new(
                target.size,
                PROBE_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            )
            .with_label(label)
        };
        let depth_info = |label: &str| {
            TextureInfo::new(
                target.size,
                DEPTH_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            )
            .with_label(label)
        };
        let mut graph = RenderGraph::new();
        graph.import(FRAME);
        if shadow_group.is_some() {
            crate::shadow::declare_pass(&mut graph);
        }
        let mut draw_passes: Vec<DrawPass<'_>> = Vec::new();
        let strip_count = layout.strips.len();
        for (index, (method, _)) in layout.strips.iter().enumerate() {
            let columns = layout.columns(index, width);
            let scissor = (strip_count > 1).then_some((columns.0, columns.1, height));
            if !layout.image {
                let name = strip_pass(index, method.unwrap_or(ShadingMethod::Flat));
                let mut pass = graph.add_pass(&name, PassKind::Render);
                pass = if index == 0 {
                    pass.creates(DEPTH, depth_info("depth"))
                } else {
                    pass.writes(DEPTH)
                };
                if shadow_group.is_some() {
                    pass = pass.reads(SHADOW_MAP);
                }
                pass.writes(FRAME);
                draw_passes.push(DrawPass {
                    name,
                    color: FRAME,
                    depth: DEPTH,
                    clear: index == 0,
                    scissor,
                    group: (*method, FragmentOutput::Shaded),
                });
            }
            if !layout.steps && own_is_reference(*method) {
                // This strip's records are the reference's own.
                continue;
            }
            if compute_steps {
                crate::compute_path::declare_passes(
                    &mut graph,
                    target.size,
                    self.pipelines.compute.attributes,
                    self.pipelines.compute.shaded,
                    false,
                );
                continue;
            }
            let name = match method {
                Some(m) => records_pass(index, *m),
                None => METHOD_RECORDS.to_owned(),
            };
            let first = draw_passes.iter().all(|p| p.color != METHOD_RECORDS);
            let mut pass = graph.add_pass(&name, PassKind::Render);
            pass = if first {
                pass.creates(METHOD_RECORDS, record_info(METHOD_RECORDS))
                    .creates(METHOD_DEPTH, depth_info(METHOD_DEPTH))
            } else {
                pass.writes(METHOD_RECORDS).writes(METHOD_DEPTH)
            };
            if shadow_group.is_some() {
                let _ = pass.reads(SHADOW_MAP);
            }
            draw_passes.push(DrawPass {
                name,
                color: METHOD_RECORDS,
                depth: METHOD_DEPTH,
                clear: first,
                scissor,
                group: (*method, records),
            });
        }
        if !layout.steps {
            let pass = graph
                .add_pass(REFERENCE_PASS, PassKind::Render)
                .creates(REFERENCE_RECORDS, record_info(REFERENCE_RECORDS))
                .creates(REFERENCE_DEPTH, depth_info(REFERENCE_DEPTH));
            if shadow_group.is_some() {
                let _ = pass.reads(SHADOW_MAP);
            }
            draw_passes.push(DrawPass {
                name: REFERENCE_PASS.to_owned(),
                color: REFERENCE_RECORDS,
                depth: REFERENCE_DEPTH,
                clear: true,
                scissor: None,
                group: (Some(ShadingMethod::Reference), FragmentOutput::Probe),
            });
        }
        let has_method_records = draw_passes.iter().any(|p| p.color == METHOD_RECORDS);
        let (first_input, second_input) = match (layout.steps, has_method_records) {
            _ if compute_steps => (crate::compute_path::SHADED, crate::compute_path::SHADED),
            (true, _) => (METHOD_RECORDS, METHOD_RECORDS),
            (false, true) => (REFERENCE_RECORDS, METHOD_RECORDS),
            (false, false) => (REFERENCE_RECORDS, REFERENCE_RECORDS),
        };
        {
            let mut pass = graph
                .add_pass(VIEW_PASS, PassKind::Compute)
                .reads(first_input)
                .reads(second_input);
            if layout.image {
                pass = pass.creates(
                    VIEW_IMAGE,
                    TextureInfo::new(
                        target.size,
                        PROBE_FORMAT,
                        wgpu::TextureUsages::STORAGE_BINDING | wgpu::TextureUsages::TEXTURE_BINDING,
                    )
                    .with_label(VIEW_IMAGE),
                );
            } else {
                // Its product is the statistics buffer, which the graph does not track.
                pass = pass.required();
            }
            let _ = pass;
        }
        if layout.image {
            graph
                .add_pass(VIEW_BLIT_PASS, PassKind::Render)
                .reads(VIEW_IMAGE)
                .writes(FRAME);
        }
        if overlay.is_some() {
            graph
                .add_pass(OVERLAY_PASS, PassKind::Render)
                .reads(FRAME)
                .writes(FRAME);
        }
        graph.output(FRAME);
        let plan = graph.compile()?;
        self.transients.prepare(&gpu.device, &plan);
        if layout.image {
            self.pipelines
                .compute
                .prepare_blit(&gpu.device, self.pipelines.formats().color);
        }

        // The steps view's compute group keeps every object's own method, in the scene's order.
        let compute_rects = match (compute_steps, groups.is_empty()) {
            (true, false) => {
                let draws = std::mem::take(&mut groups[0].draws);
                let rects = self.write_compute_draws(gpu, scene, &draws, target.size);
                groups[0].draws = draws;
                rects
            }
            _ => Vec::new(),
        };
        let Some(views) = self.views.as_deref() else {
            return Err(RenderError::Readback("view resources missing".into()));
        };
        let mut params = ViewParams {
            control: [width, height, strip_count as u32, u32::from(layout.steps)],
            scale: [1.0, 1.0, 1.0, 1.0],
            starts: [0; MAX_STRIPS],
            flags: [0; 4],
        };
        for (index, (method, start)) in layout.strips.iter().enumerate() {
            params.starts[index] = *start;
            if !layout.steps && own_is_reference(*method) {
                params.flags[0] |= 1 << index;
            }
        }
        let texels = scene
            .draws
            .first()
            .and_then(|item| self.materials.get(item.material.0))
            .map_or((1, 1), |material| material.height_size());
        let full_scale = scene.view.legend().map_or(1.0, |(scale, _)| scale);
        params.scale = [
            texels.0 as f32,
            texels.1 as f32,
            if full_scale.is_finite() && full_scale > 0.0 {
                full_scale
            } else {
                1.0
            },
            1.0,
        ];
        gpu.queue
            .write_buffer(&views.params, 0, bytemuck::bytes_of(&params));

        if compute_steps {
            let aspect = width as f32 / height.max(1) as f32;
            let uniform = crate::compute_path::ComputeShadeUniform::new(
                scene,
                aspect,
                FragmentOutput::Steps,
                self.pipelines.compute.attributes,
                false,
            );
            gpu.queue
                .write_buffer(&self.compute_uniform, 0, bytemuck::bytes_of(&uniform));
        }
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("compare view"),
            });
        encoder.clear_buffer(&views.histogram, 0, None);
        self.timer.begin_frame();
        {
            let mut resources = self.transients.resources(&plan);
            resources.insert(FRAME, target.view);
            let shadow_bind_group = match shadow_group {
                Some(_) => Some(self.shadow.bind_group(
                    &gpu.device,
                    &self.layouts,
                    resources.view(SHADOW_MAP)?,
                )),
                None => None,
            };
            let compute_groups = if compute_steps {
                let shaded = resources.view(crate::compute_path::SHADED)?;
                let draws = groups.first().map_or(&[][..], |g| &g.draws[..]);
                // The view pass reads the records itself: no blit.
                Some(self.compute_bind_groups(gpu, &resources, shaded, draws, false)?)
            } else {
                None
            };
            let view_group0 = gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("view records"),
                layout: &views.group0,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(resources.view(first_input)?),
                    },
                    wgpu::BindGroupEntry {
                        binding: 1,
                        resource: wgpu::BindingResource::TextureView(resources.view(second_input)?),
                    },
                    wgpu::BindGroupEntry {
                        binding: 2,
                        resource: views.histogram.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: views.params.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 4,
                        resource: views.stats.as_entire_binding(),
                    },
                ],
            });
            let (image_group, blit_group) = if layout.image {
                let image = resources.view(VIEW_IMAGE)?;
                let (_, blit_layout) = self
                    .pipelines
                    .compute
                    .blit(self.pipelines.formats().color)
                    .ok_or_else(|| RenderError::Readback("the blit was not prepared".into()))?;
                let entry = |binding| wgpu::BindGroupEntry {
                    binding,
                    resource: wgpu::BindingResource::TextureView(image),
                };
                (
                    Some(gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("view image"),
                        layout: &views.group1,
                        entries: &[entry(0)],
                    })),
                    Some(gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("view blit source"),
                        layout: blit_layout,
                        entries: &[entry(0)],
                    })),
                )
            } else {
                (None, None)
            };

            let group_of = |(method, output): (Option<ShadingMethod>, FragmentOutput)| {
                groups
                    .iter()
                    .find(|g| g.method == method && g.output == output)
            };
            let mut nodes: std::collections::HashMap<
                String,
                Box<dyn PassNode<FrameContext<'_, '_>> + '_>,
            > = std::collections::HashMap::new();
            for pass in draw_passes {
                let (Some(group), Some(pipelines)) = (
                    group_of(pass.group),
                    match pass.group.1 {
                        FragmentOutput::Shaded => Some(&self.pipelines),
                        other => views.cache(other),
                    },
                ) else {
                    continue;
                };
                nodes.insert(
                    pass.name.clone(),
                    Box::new(DrawNode {
                        pass,
                        pipelines,
                        draws: &group.draws,
                    }),
                );
            }
            if shadow_group.is_some() {
                nodes.insert(SHADOW_PASS.to_owned(), Box::new(ShadowPass));
            }
            nodes.insert(
                VIEW_PASS.to_owned(),
                Box::new(ViewNode {
                    views,
                    group0: &view_group0,
                    image: image_group.as_ref(),
                    size: target.size,
                    strips: strip_count as u32,
                }),
            );
            if let Some(blit) = &blit_group {
                nodes.insert(
                    VIEW_BLIT_PASS.to_owned(),
                    Box::new(crate::compute_passes::BlitPass {
                        name: VIEW_BLIT_PASS,
                        source: Some(blit),
                    }),
                );
            }
            nodes.insert(OVERLAY_PASS.to_owned(), Box::new(OverlayNode));
            if compute_steps {
                let (name, node) =
                    crate::compute_passes::raster_node(self.pipelines.compute.attributes);
                nodes.insert(name, node);
                nodes.insert(
                    crate::compute_path::SHADE_PASS.to_owned(),
                    Box::new(crate::compute_passes::ShadePass),
                );
            }
            let [r, g, b] = scene.clear_color;
            // The passes that read `context.draws`: the shadow pass, and on the compute path's
            // steps view the G-buffer and shading passes (one group of draws in either case).
            let shadow_draws = match shadow_group {
                Some(g) => &groups[g].draws[..],
                None if compute_steps => groups.first().map_or(&[][..], |g| &g.draws[..]),
                None => &[][..],
            };
            let mut context = FrameContext {
                shadow_frame_bind_group: &self.shadow.frame_bind_group,
                shadow_bind_group: shadow_bind_group.as_ref(),
                pipelines: &self.pipelines,
                meshes: &self.meshes,
                materials: &self.materials,
                draws: shadow_draws,
                patterns: &self.patterns,
                frame_bind_group: &self.frame_bind_group,
                object_bind_group: &self.objects.bind_group,
                timer: &mut self.timer,
                overlay,
                clear_color: wgpu::Color { r, g, b, a: 1.0 },
                compute: compute_groups
                    .as_ref()
                    .map(|groups| crate::compute_path::ComputeFrame {
                        groups,
                        draws: &compute_rects,
                        tiles: &self.compute_tiles,
                        size: target.size,
                    }),
            };
            relief_graph::execute(&plan, &mut nodes, &mut encoder, &resources, &mut context)?;
        }
        let strips: Vec<(Option<ShadingMethod>, (u32, u32))> = (0..strip_count)
            .map(|i| (layout.strips[i].0, layout.columns(i, width)))
            .collect();
        let Some(views) = self.views.as_deref_mut() else {
            return Err(RenderError::Readback("view resources missing".into()));
        };
        views
            .readback
            .copy(&mut encoder, &views.stats, strips.clone());
        self.timer.resolve(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        report.timings = self.timer.finish_frame(&gpu.device, self.timing_readback);
        views.readback.start();
        let mut stats = views.readback.latest(&gpu.device, self.timing_readback);
        for stat in &mut stats {
            if let Some(method) = stat.method {
                let index = strips
                    .iter()
                    .position(|(m, columns)| *m == Some(method) && *columns == stat.columns);
                stat.gpu_ms = index.and_then(|i| {
                    let name = strip_pass(i, method);
                    report
                        .timings
                        .iter()
                        .find(|t| t.pass == name)
                        .map(|t| t.milliseconds)
                });
            }
        }
        report.view_stats = stats;
        report.passes = plan.order;
        report.culled = plan.culled;
        Ok(report)
    }
}

/// One draw pass of a compare view: a group's draws into a colour and depth target, cut to a
/// strip's columns.
struct DrawPass<'a> {
    name: String,
    color: &'a str,
    depth: &'a str,
    /// The first pass into its targets clears them; later strips load.
    clear: bool,
    /// The strip's columns `x0..x1` and the frame's height.
    scissor: Option<(u32, u32, u32)>,
    group: (Option<ShadingMethod>, FragmentOutput),
}

struct DrawNode<'a> {
    pass: DrawPass<'a>,
    pipelines: &'a PipelineCache,
    draws: &'a [PreparedDraw],
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for DrawNode<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let color = resources.view(self.pass.color)?;
        let depth = resources.view(self.pass.depth)?;
        let clear_color = match self.pass.group.1 {
            FragmentOutput::Shaded => context.clear_color,
            // Records' background is "not covered": every channel 0.
            FragmentOutput::Probe | FragmentOutput::Steps => wgpu::Color::TRANSPARENT,
        };
        let (color_load, depth_load) = if self.pass.clear {
            (wgpu::LoadOp::Clear(clear_color), wgpu::LoadOp::Clear(1.0))
        } else {
            (wgpu::LoadOp::Load, wgpu::LoadOp::Load)
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(&self.pass.name),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: color,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: color_load,
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: depth,
                depth_ops: Some(wgpu::Operations {
                    load: depth_load,
                    store: wgpu::StoreOp::Store,
                }),
                stencil_ops: None,
            }),
            timestamp_writes: context.timer.render_pass_writes(&self.pass.name),
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if let Some((x0, x1, height)) = self.pass.scissor {
            if x1 <= x0 || height == 0 {
                return Ok(());
            }
            pass.set_scissor_rect(x0, 0, x1 - x0, height);
        }
        pass.set_bind_group(0, context.frame_bind_group, &[]);
        let pipelines = self.pipelines;
        for draw in self.draws {
            if draw.key.uses_shadow_map() {
                let Some(shadow) = context.shadow_bind_group else {
                    continue;
                };
                pass.set_bind_group(3, shadow, &[]);
            }
            record_draw(&mut pass, context, draw, &draw.grid_runs, |key, part| {
                pipelines.compiled_pipeline(key, part)
            });
        }
        Ok(())
    }
}

struct ViewNode<'a> {
    views: &'a ViewResources,
    group0: &'a wgpu::BindGroup,
    image: Option<&'a wgpu::BindGroup>,
    size: (u32, u32),
    strips: u32,
}

impl<'a, 'o> PassNode<FrameContext<'a, 'o>> for ViewNode<'a> {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        _resources: &Resources<'_>,
        context: &mut FrameContext<'a, 'o>,
    ) -> Result<(), GraphError> {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some(VIEW_PASS),
            timestamp_writes: context.timer.compute_pass_writes(VIEW_PASS),
        });
        let (width, height) = self.size;
        pass.set_bind_group(0, self.group0, &[]);
        match self.image {
            Some(image) => {
                pass.set_pipeline(&self.views.image_pipeline);
                pass.set_bind_group(1, image, &[]);
            }
            None => pass.set_pipeline(&self.views.stats_pipeline),
        }
        pass.dispatch_workgroups(width.div_ceil(8), height.div_ceil(8), 1);
        // wgpu orders the two dispatches: the histogram is complete before the reduction reads it.
        pass.set_pipeline(&self.views.reduce_pipeline);
        pass.dispatch_workgroups(self.strips.div_ceil(16), 1, 1);
        Ok(())
    }
}

const IDLE: u8 = 0;
const PENDING: u8 = 1;
const MAPPED: u8 = 2;
const FAILED: u8 = 3;

/// A few mapped buffers the per-strip figures come back through, so a window never waits for
/// them (the timing ring's scheme, for 16 bytes a strip).
struct StatsReadback {
    slots: Vec<StatsSlot>,
    current: usize,
    copied: bool,
    latest: Vec<ViewStat>,
}

struct StatsSlot {
    buffer: wgpu::Buffer,
    strips: Vec<(Option<ShadingMethod>, (u32, u32))>,
    state: Arc<AtomicU8>,
}

impl StatsReadback {
    fn new(device: &wgpu::Device, bytes: u64) -> Self {
        let slots = (0..3)
            .map(|_| StatsSlot {
                buffer: device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("view stats readback"),
                    size: bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                }),
                strips: Vec::new(),
                state: Arc::new(AtomicU8::new(IDLE)),
            })
            .collect();
        Self {
            slots,
            current: 0,
            copied: false,
            latest: Vec::new(),
        }
    }

    /// Records the copy of this frame's figures, unless every slot is still in flight (then this
    /// frame's figures are skipped, not waited for).
    fn copy(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        stats: &wgpu::Buffer,
        strips: Vec<(Option<ShadingMethod>, (u32, u32))>,
    ) {
        let slot = &mut self.slots[self.current];
        self.copied = slot.state.load(Ordering::Acquire) == IDLE;
        if self.copied {
            let bytes = strips.len() as u64 * 16;
            encoder.copy_buffer_to_buffer(stats, 0, &slot.buffer, 0, bytes);
            slot.strips = strips;
        }
    }

    /// After the submit: starts mapping this frame's slot.
    fn start(&mut self) {
        if !self.copied {
            return;
        }
        let slot = &self.slots[self.current];
        let bytes = slot.strips.len() as u64 * 16;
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

    /// The newest figures the GPU has finished (this frame's when `readback` blocks).
    fn latest(&mut self, device: &wgpu::Device, readback: TimingReadback) -> Vec<ViewStat> {
        let poll = match readback {
            TimingReadback::Blocking => wgpu::PollType::wait_indefinitely(),
            TimingReadback::Latest => wgpu::PollType::Poll,
        };
        if let Err(error) = device.poll(poll) {
            log::warn!("waiting for the view's figures failed: {error}");
        }
        let count = self.slots.len();
        for offset in 0..count {
            let slot = &self.slots[(self.current + offset) % count];
            match slot.state.load(Ordering::Acquire) {
                MAPPED => {
                    let bytes = slot.strips.len() as u64 * 16;
                    if let Ok(data) = slot.buffer.slice(..bytes).get_mapped_range() {
                        let values: &[[f32; 4]] = bytemuck::cast_slice(&data);
                        self.latest = slot
                            .strips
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
                    }
                    slot.buffer.unmap();
                    slot.state.store(IDLE, Ordering::Release);
                }
                FAILED => {
                    log::warn!("the view's figures could not be mapped");
                    slot.state.store(IDLE, Ordering::Release);
                }
                _ => {}
            }
        }
        self.latest.clone()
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
