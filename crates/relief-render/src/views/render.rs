//! Drawing a compare view: the groups of draws it needs (shaded strips, the methods' records, the
//! reference's records), one graph of their passes with the frame's own shadow, compute, blit and
//! overlay passes, and the figures read back.

use std::collections::HashMap;

use relief_graph::{GraphPlan, PassKind, PassNode, RenderGraph, TextureInfo};
use relief_material::ShadingMethod;

use super::passes::{DrawNode, DrawPass, ViewNode};
use super::{
    MAX_STRIPS, METHOD_DEPTH, METHOD_RECORDS, REFERENCE_DEPTH, REFERENCE_PASS, REFERENCE_RECORDS,
    VIEW_BLIT_PASS, VIEW_IMAGE, VIEW_PASS, ViewParams, ViewResources, records_pass, strip_pass,
    strip_starts,
};
use crate::RenderError;
use crate::compute::frame::ComputePath;
use crate::compute::passes::{BlitPass, ComputePasses, Delivery};
use crate::compute::path::{ComputeFrame, ComputeScope, ComputeShadeUniform};
use crate::compute::tiles::ComputeDraw;
use crate::core::draw::{FrameContext, OverlayNode, OverlayPass, PreparedDraw, declare_overlay};
use crate::core::formats::ShadedFormat;
use crate::core::gpu::GpuContext;
use crate::core::method::ShadingPath;
use crate::core::report::{FrameReport, FrameTarget};
use crate::core::resources::GpuCore;
use crate::core::scene::{DrawItem, FrameScene, ViewMode};
use crate::core::variant::FragmentOutput;
use crate::forward::ForwardPasses;
use crate::forward::shadow::{ShadowResources, shadow_bounds};
use crate::names::{DEPTH, DEPTH_FORMAT, FRAME, OVERLAY_PASS, PROBE_FORMAT, SHADED, SHADOW_MAP};

/// What a compare view is drawn from and into.
pub(crate) struct ViewFrame<'a, 'o> {
    pub(crate) scene: &'a FrameScene,
    pub(crate) target: FrameTarget<'a>,
    pub(crate) overlay: Option<&'a mut (dyn OverlayPass + 'o)>,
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

    /// What the method records hold: step records in the heat view, probe records otherwise.
    fn records(&self) -> FragmentOutput {
        match self.steps {
            true => FragmentOutput::Steps,
            false => FragmentOutput::Probe,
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

/// Which groups of draws a view needs, and what judges what.
struct GroupPlan {
    /// The groups, each once: `(method, output)`.
    wanted: Vec<(Option<ShadingMethod>, FragmentOutput)>,
    /// What the method records hold: probe records, or step records in the heat view.
    records: FragmentOutput,
    /// On the compute path the steps view counts the compute pass's own loops: the raster pass
    /// and `cs_shade` writing step records, the same passes the frame runs.
    compute_steps: bool,
    /// Every object is already drawn as the reference: the method records are the reference's.
    all_reference: bool,
}

impl GroupPlan {
    /// The groups of draws: shaded strips (split view), the methods' records, and the
    /// reference's records (not in the heat view). Each group has its own object blocks, since a
    /// method's vertex stage decides what they hold (the reference's grid density).
    fn of(layout: &Layout, scene: &FrameScene, path: ShadingPath) -> Self {
        let mut wanted: Vec<(Option<ShadingMethod>, FragmentOutput)> = Vec::new();
        if !layout.image {
            wanted.extend(
                layout
                    .strips
                    .iter()
                    .map(|(m, _)| (*m, FragmentOutput::Shaded)),
            );
        }
        let records = layout.records();
        let compute_steps = layout.steps && path == ShadingPath::Compute;
        if compute_steps {
            wanted.push((None, FragmentOutput::Shaded));
        } else {
            wanted.extend(layout.strips.iter().map(|(m, _)| (*m, records)));
        }
        let all_reference = scene
            .draws
            .iter()
            .all(|item| item.method == ShadingMethod::Reference);
        let mut plan = Self {
            wanted: Vec::new(),
            records,
            compute_steps,
            all_reference,
        };
        if !layout.steps {
            // Records that would repeat the reference's are not drawn (see the passes below).
            wanted.retain(|(m, output)| *output != records || !plan.own_is_reference(*m));
            wanted.push((Some(ShadingMethod::Reference), FragmentOutput::Probe));
        }
        for group in wanted {
            if !plan.wanted.contains(&group) {
                plan.wanted.push(group);
            }
        }
        plan
    }

    /// Whether the records of a strip drawn with `method` are the reference's own.
    fn own_is_reference(&self, method: Option<ShadingMethod>) -> bool {
        method == Some(ShadingMethod::Reference) || (method.is_none() && self.all_reference)
    }
}

/// The graph's passes of a view, as declared.
struct Declared<'a> {
    draw_passes: Vec<DrawPass<'a>>,
    /// The view pass's two inputs.
    inputs: (&'static str, &'static str),
    /// The compute path's passes (the steps view on that path).
    compute: Option<ComputePasses>,
}

impl ViewResources {
    /// Draws a compare view ([`ViewMode`] other than single): see the module documentation of
    /// [`crate::views`].
    pub(crate) fn render(
        &mut self,
        gpu: &GpuContext,
        core: &mut GpuCore,
        shadow: &mut ShadowResources,
        compute: &mut ComputePath,
        path: ShadingPath,
        frame: ViewFrame<'_, '_>,
    ) -> Result<FrameReport, RenderError> {
        let ViewFrame {
            scene,
            target,
            overlay,
        } = frame;
        let (width, height) = target.size;
        let layout = Layout::of(&scene.view, width);
        let mut report = FrameReport::default();
        let library = core.pipelines.library().clone();
        self.cache_mut(layout.records(), &library, core.pipelines.early_exit());
        let plan = GroupPlan::of(&layout, scene, path);
        if plan.compute_steps {
            // The view pass reads the step records as floats.
            core.pipelines.compute.shaded = ShadedFormat::Float;
            core.pipelines.compute.attributes =
                compute.frame_attributes(&core.meshes, &scene.draws);
        }
        let mut groups = self.prepare_groups(gpu, core, scene, &plan, &mut report)?;
        core.write_frame_uniform(gpu, scene, target.size);

        // The light's depth pass, when some group reads the shadow map (the reference's).
        let shadow_group = groups
            .iter()
            .position(|g| g.draws.iter().any(|d| d.key.uses_shadow_map()));
        if let Some(group) = shadow_group {
            let bounds = shadow_bounds(&core.meshes, &core.materials, scene, &groups[group].draws);
            shadow.update(&gpu.queue, &scene.light, bounds);
        }
        let forward = ForwardPasses {
            shadowed: shadow_group.is_some(),
            surface: false,
            after_compute: false,
        };
        let mut graph = RenderGraph::new();
        graph.import(FRAME);
        forward.declare(&mut graph, target.size);
        let declared = declare(&mut graph, &layout, &plan, &forward, core, target.size);
        if overlay.is_some() {
            declare_overlay(&mut graph);
        }
        graph.output(FRAME);
        let graph_plan = graph.compile()?;
        core.transients.prepare(&gpu.device, &graph_plan);
        if layout.image {
            let format = core.pipelines.formats().color;
            core.pipelines.compute.prepare_blit(&gpu.device, format);
        }

        // The steps view's compute group keeps every object's own method, in the scene's order.
        let compute_rects = match (plan.compute_steps, groups.is_empty()) {
            (true, false) => {
                let uniform = ComputeShadeUniform::new(
                    scene,
                    width as f32 / height.max(1) as f32,
                    FragmentOutput::Steps,
                    core.pipelines.compute.attributes,
                    false,
                );
                gpu.queue
                    .write_buffer(&compute.uniform, 0, bytemuck::bytes_of(&uniform));
                let draws = std::mem::take(&mut groups[0].draws);
                let rects = compute.write_draws(gpu, &core.meshes, scene, &draws, target.size);
                groups[0].draws = draws;
                rects
            }
            _ => Vec::new(),
        };
        self.write_params(gpu, core, scene, &layout, &plan, target.size);
        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("compare view"),
            });
        encoder.clear_buffer(&self.histogram, 0, None);
        core.timer.begin_frame();
        let frame = RecordedFrame {
            scene,
            target: &target,
            overlay,
            layout: &layout,
            groups: &groups,
            shadow_group,
            compute_rects: &compute_rects,
        };
        self.record(
            gpu,
            (core, shadow, compute),
            frame,
            (declared, &forward),
            (&graph_plan, &mut encoder),
        )?;
        let strips: Vec<(Option<ShadingMethod>, (u32, u32))> = (0..layout.strips.len())
            .map(|i| (layout.strips[i].0, layout.columns(i, width)))
            .collect();
        self.readback
            .copy(&mut encoder, &self.stats, strips.clone());
        core.timer.resolve(&mut encoder);
        gpu.queue.submit([encoder.finish()]);
        report.timings = core.timer.finish_frame(&gpu.device, core.timing_readback);
        self.readback.start();
        let mut stats = self.readback.latest(&gpu.device, core.timing_readback);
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
        report.passes = graph_plan.order;
        report.culled = graph_plan.culled;
        Ok(report)
    }

    /// Resolves each group's draws into its own object slots, compiling the pipelines its output
    /// draws with (the frame's for shaded strips, the record caches for records, the compute
    /// path's for the steps view on that path).
    fn prepare_groups(
        &mut self,
        gpu: &GpuContext,
        core: &mut GpuCore,
        scene: &FrameScene,
        plan: &GroupPlan,
        report: &mut FrameReport,
    ) -> Result<Vec<DrawGroup>, RenderError> {
        core.reserve_objects(gpu, scene.draws.len() * plan.wanted.len());
        let path = match plan.compute_steps {
            true => ShadingPath::Compute,
            false => ShadingPath::Forward,
        };
        // The heat map is the compute pass's step records: every method it can shade.
        let scope = ComputeScope::Every;
        let mut groups = Vec::with_capacity(plan.wanted.len());
        for (index, &(method, output)) in plan.wanted.iter().enumerate() {
            let items = with_method(&scene.draws, method);
            let mut records = self.cache_for(output);
            let draws = core.prepare_group(
                gpu,
                scene,
                &items,
                index * scene.draws.len(),
                report,
                &mut |device, layouts, pipelines, key| {
                    let computed = path == ShadingPath::Compute && scope.takes(key.method);
                    match output {
                        FragmentOutput::Shaded if computed => {
                            pipelines.prepare_compute(device, layouts, key);
                            let raster = crate::compute::raster::Raster::Hardware;
                            pipelines.prepare_raster(device, layouts, raster, (key.layout, None));
                        }
                        FragmentOutput::Shaded => pipelines.prepare(device, layouts, key),
                        FragmentOutput::Probe | FragmentOutput::Steps => {
                            if let Some(cache) = records.as_deref_mut() {
                                cache.prepare(device, layouts, key);
                            }
                        }
                    }
                    computed
                },
            )?;
            groups.push(DrawGroup {
                method,
                output,
                draws,
            });
        }
        Ok(groups)
    }

    /// Writes the view pass's parameters: the frame, the strips and which of them are the
    /// reference's own, the height map's texels and the ramp's full scale.
    fn write_params(
        &self,
        gpu: &GpuContext,
        core: &GpuCore,
        scene: &FrameScene,
        layout: &Layout,
        plan: &GroupPlan,
        (width, height): (u32, u32),
    ) {
        let mut params = ViewParams {
            control: [
                width,
                height,
                layout.strips.len() as u32,
                u32::from(layout.steps),
            ],
            scale: [1.0, 1.0, 1.0, 1.0],
            starts: [0; MAX_STRIPS],
            flags: [0; 4],
        };
        for (index, (method, start)) in layout.strips.iter().enumerate() {
            params.starts[index] = *start;
            if !layout.steps && plan.own_is_reference(*method) {
                params.flags[0] |= 1 << index;
            }
        }
        let texels = scene
            .draws
            .first()
            .and_then(|item| core.materials.get(item.material.0))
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
            .write_buffer(&self.params, 0, bytemuck::bytes_of(&params));
    }

    /// Records the view's passes: the bind groups over this frame's transients, each pass's
    /// node, and the graph's execution.
    fn record(
        &self,
        gpu: &GpuContext,
        (core, shadow, compute): (&mut GpuCore, &ShadowResources, &ComputePath),
        frame: RecordedFrame<'_, '_>,
        (declared, forward): (Declared<'_>, &ForwardPasses),
        (graph_plan, encoder): (&GraphPlan, &mut wgpu::CommandEncoder),
    ) -> Result<(), RenderError> {
        let mut resources = core.transients.resources(graph_plan);
        resources.insert(FRAME, frame.target.view);
        let shadow_bind_group = match frame.shadow_group {
            Some(_) => {
                Some(shadow.bind_group(&gpu.device, &core.layouts, resources.view(SHADOW_MAP)?))
            }
            None => None,
        };
        let compute_groups = match &declared.compute {
            Some(_) => {
                let shaded = resources.view(SHADED)?;
                let draws = frame.groups.first().map_or(&[][..], |g| &g.draws[..]);
                // The view pass reads the records itself: no blit.
                let raster = crate::compute::raster::Raster::Hardware;
                Some(compute.bind_groups(gpu, core, &resources, shaded, (draws, raster), false)?)
            }
            None => None,
        };
        let (first_input, second_input) = declared.inputs;
        let view_group0 = self.records_group(
            gpu,
            resources.view(first_input)?,
            resources.view(second_input)?,
        );
        let (image_group, blit_group) = match frame.layout.image {
            true => {
                let format = core.pipelines.formats().color;
                let (_, blit_layout) = core
                    .pipelines
                    .compute
                    .blit(format)
                    .ok_or_else(|| RenderError::Readback("the blit was not prepared".into()))?;
                let (image, blit) =
                    self.image_groups(gpu, resources.view(VIEW_IMAGE)?, blit_layout);
                (Some(image), Some(blit))
            }
            false => (None, None),
        };
        let group_of = |(method, output): (Option<ShadingMethod>, FragmentOutput)| {
            frame
                .groups
                .iter()
                .find(|g| g.method == method && g.output == output)
        };
        let mut nodes: HashMap<String, Box<dyn PassNode<FrameContext<'_, '_>> + '_>> =
            HashMap::new();
        for pass in declared.draw_passes {
            let (Some(group), Some(pipelines)) = (
                group_of(pass.group),
                match pass.group.1 {
                    FragmentOutput::Shaded => Some(&core.pipelines),
                    other => self.cache(other),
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
        nodes.extend(forward.nodes());
        nodes.insert(
            VIEW_PASS.to_owned(),
            Box::new(ViewNode {
                views: self,
                group0: &view_group0,
                image: image_group.as_ref(),
                size: frame.target.size,
                strips: frame.layout.strips.len() as u32,
            }),
        );
        if let Some(blit) = &blit_group {
            nodes.insert(
                VIEW_BLIT_PASS.to_owned(),
                Box::new(BlitPass {
                    name: VIEW_BLIT_PASS,
                    source: Some(blit),
                }),
            );
        }
        nodes.insert(OVERLAY_PASS.to_owned(), Box::new(OverlayNode));
        if let (Some(passes), Some(groups)) = (&declared.compute, &compute_groups) {
            nodes.extend(passes.nodes(ComputeFrame {
                groups,
                draws: frame.compute_rects,
                tiles: &compute.tiles,
                size: frame.target.size,
                raster: None,
            }));
        }
        let [r, g, b] = frame.scene.clear_color;
        // The passes that read `context.draws`: the shadow pass, and on the compute path's
        // steps view the raster and shading passes (one group of draws in either case).
        let shadow_draws = match frame.shadow_group {
            Some(g) => &frame.groups[g].draws[..],
            None if declared.compute.is_some() => {
                frame.groups.first().map_or(&[][..], |g| &g.draws[..])
            }
            None => &[][..],
        };
        let mut context = FrameContext {
            shadow_frame_bind_group: &shadow.frame_bind_group,
            shadow_bind_group: shadow_bind_group.as_ref(),
            pipelines: &core.pipelines,
            meshes: &core.meshes,
            materials: &core.materials,
            draws: shadow_draws,
            patterns: &core.patterns,
            frame_bind_group: &core.frame_bind_group,
            object_bind_group: &core.objects.bind_group,
            timer: &mut core.timer,
            overlay: frame.overlay,
            clear_color: wgpu::Color { r, g, b, a: 1.0 },
        };
        relief_graph::execute(graph_plan, &mut nodes, encoder, &resources, &mut context)?;
        Ok(())
    }

    /// Group 0 of the view pass: its two inputs, the histogram, the parameters and the figures.
    fn records_group(
        &self,
        gpu: &GpuContext,
        first: &wgpu::TextureView,
        second: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("view records"),
            layout: &self.group0,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::TextureView(first),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: wgpu::BindingResource::TextureView(second),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: self.histogram.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: self.params.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: self.stats.as_entire_binding(),
                },
            ],
        })
    }

    /// The ramp image as the view pass's output and as the blit's source.
    fn image_groups(
        &self,
        gpu: &GpuContext,
        image: &wgpu::TextureView,
        blit_layout: &wgpu::BindGroupLayout,
    ) -> (wgpu::BindGroup, wgpu::BindGroup) {
        let entry = |binding| wgpu::BindGroupEntry {
            binding,
            resource: wgpu::BindingResource::TextureView(image),
        };
        (
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("view image"),
                layout: &self.group1,
                entries: &[entry(0)],
            }),
            gpu.device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("view blit source"),
                layout: blit_layout,
                entries: &[entry(0)],
            }),
        )
    }
}

/// What [`ViewResources::record`] draws.
struct RecordedFrame<'a, 'o> {
    scene: &'a FrameScene,
    target: &'a FrameTarget<'a>,
    overlay: Option<&'a mut (dyn OverlayPass + 'o)>,
    layout: &'a Layout,
    groups: &'a [DrawGroup],
    shadow_group: Option<usize>,
    compute_rects: &'a [ComputeDraw],
}

/// Declares a view's own passes (after the forward path's shadow pass): per strip its shaded
/// picture (split view) and its records or, for the steps view on the compute path, the compute
/// path's passes; the reference's records; the view pass; and the ramp image's blit.
fn declare<'a>(
    graph: &mut RenderGraph,
    layout: &Layout,
    plan: &GroupPlan,
    forward: &ForwardPasses,
    core: &GpuCore,
    size: (u32, u32),
) -> Declared<'a> {
    let record_info = |label: &str| {
        TextureInfo::new(
            size,
            PROBE_FORMAT,
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
        )
        .with_label(label)
    };
    let depth_info = |label: &str| {
        TextureInfo::new(size, DEPTH_FORMAT, wgpu::TextureUsages::RENDER_ATTACHMENT)
            .with_label(label)
    };
    let (width, height) = size;
    let mut declared = Declared {
        draw_passes: Vec::new(),
        inputs: (REFERENCE_RECORDS, REFERENCE_RECORDS),
        compute: None,
    };
    let draw_passes = &mut declared.draw_passes;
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
            if forward.shadowed {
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
        if !layout.steps && plan.own_is_reference(*method) {
            // This strip's records are the reference's own.
            continue;
        }
        if plan.compute_steps {
            let passes = ComputePasses {
                attributes: core.pipelines.compute.attributes,
                raster: crate::compute::raster::Raster::Hardware,
                shaded: core.pipelines.compute.shaded,
                delivery: Delivery::Kept,
            };
            passes.declare(graph, size);
            declared.compute = Some(passes);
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
        if forward.shadowed {
            let _ = pass.reads(SHADOW_MAP);
        }
        draw_passes.push(DrawPass {
            name,
            color: METHOD_RECORDS,
            depth: METHOD_DEPTH,
            clear: first,
            scissor,
            group: (*method, plan.records),
        });
    }
    if !layout.steps {
        let pass = graph
            .add_pass(REFERENCE_PASS, PassKind::Render)
            .creates(REFERENCE_RECORDS, record_info(REFERENCE_RECORDS))
            .creates(REFERENCE_DEPTH, depth_info(REFERENCE_DEPTH));
        if forward.shadowed {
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
    declared.inputs = match (layout.steps, has_method_records) {
        _ if plan.compute_steps => (SHADED, SHADED),
        (true, _) => (METHOD_RECORDS, METHOD_RECORDS),
        (false, true) => (REFERENCE_RECORDS, METHOD_RECORDS),
        (false, false) => (REFERENCE_RECORDS, REFERENCE_RECORDS),
    };
    let mut pass = graph
        .add_pass(VIEW_PASS, PassKind::Compute)
        .reads(declared.inputs.0)
        .reads(declared.inputs.1);
    if layout.image {
        pass = pass.creates(
            VIEW_IMAGE,
            TextureInfo::new(
                size,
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
    if layout.image {
        graph
            .add_pass(VIEW_BLIT_PASS, PassKind::Render)
            .reads(VIEW_IMAGE)
            .writes(FRAME);
    }
    declared
}
