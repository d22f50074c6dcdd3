//! One frame: the draws prepared once, then the paths' passes declared in one graph, recorded
//! and submitted. The compute path's passes come first where it runs, the forward path's
//! (shadow, surface) after them, the app's overlay last; a compare view hands the frame to
//! [`crate::views`], which reuses the same passes.

use std::collections::HashMap;
use std::time::Instant;

use relief_graph::{PassNode, RenderGraph};

use crate::RenderError;
use crate::compute::passes::{ComputePasses, Delivery};
use crate::compute::path::{ComputeFrame, ComputeShadeUniform};
use crate::compute::raster::Raster;
use crate::core::draw::{
    FrameContext, OverlayNode, OverlayPass, PreparedDraw, batches, declare_overlay,
};
use crate::core::formats::ShadedFormat;
use crate::core::gpu::GpuContext;
use crate::core::mesh::GpuMesh;
use crate::core::method::ShadingPath;
use crate::core::report::{CpuTimes, FrameReport, FrameTarget};
use crate::core::scene::{FrameScene, ViewMode};
use crate::core::variant::{DrawPart, FragmentOutput};
use crate::forward::ForwardPasses;
use crate::forward::shadow::shadow_bounds;
use crate::names::{FRAME, OVERLAY_PASS, SHADED, SHADOW_MAP};
use crate::renderer::Renderer;
use crate::views::{ViewFrame, ViewResources};

/// What one single-view frame runs, decided before its graph is built.
struct FramePlan {
    forward: ForwardPasses,
    /// The compute path's passes, where it runs this frame.
    compute: Option<ComputePasses>,
}

impl Renderer {
    /// Draws `scene` into `target`, with `overlay` on top when given, and reports what ran.
    pub fn render(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<FrameReport, RenderError> {
        let (width, height) = target.size;
        if width == 0 || height == 0 {
            // A minimised window has nothing to show; drawing into it would be a validation error.
            return Ok(FrameReport::default());
        }
        if scene.view != ViewMode::Single {
            let views = self
                .views
                .get_or_insert_with(|| Box::new(ViewResources::new(&gpu.device)));
            return views.render(
                gpu,
                &mut self.core,
                &mut self.shadow,
                &mut self.compute,
                self.path,
                ViewFrame {
                    scene,
                    target,
                    overlay,
                },
            );
        }
        let mut report = FrameReport::default();
        let started = Instant::now();
        let (draws, plan) = self.prepare_frame(gpu, scene, &target, &mut report)?;
        let rects = match &plan.compute {
            Some(compute) => self.prepare_compute(gpu, scene, &target, &draws, compute),
            None => Vec::new(),
        };
        let mut graph = RenderGraph::new();
        graph.import(FRAME);
        if let Some(compute) = &plan.compute {
            compute.declare(&mut graph, target.size);
        }
        plan.forward.declare(&mut graph, target.size);
        if overlay.is_some() {
            declare_overlay(&mut graph);
        }
        graph.output(FRAME);
        let graph_plan = graph.compile()?;
        self.core.transients.prepare(&gpu.device, &graph_plan);
        let prepared = Instant::now();

        let mut encoder = gpu
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("frame"),
            });
        self.core.timer.begin_frame();
        self.record(
            gpu,
            scene,
            (&target, overlay),
            (&draws, &rects, &plan),
            (&graph_plan, &mut encoder),
        )?;
        self.core.timer.resolve(&mut encoder);
        let commands = encoder.finish();
        let recorded = Instant::now();
        gpu.queue.submit([commands]);
        report.timings = self
            .core
            .timer
            .finish_frame(&gpu.device, self.core.timing_readback);
        let ms = |from: Instant, to: Instant| to.duration_since(from).as_secs_f64() * 1000.0;
        report.cpu = CpuTimes {
            prepare_ms: ms(started, prepared),
            record_ms: ms(prepared, recorded),
            submit_ms: ms(recorded, Instant::now()),
        };
        let compute = plan.compute.is_some();
        report.draw_calls = draw_calls(&self.core.meshes, &draws, compute);
        report.compute_tiles = crate::compute::tiles::TileUse::of(&rects);
        report.passes = graph_plan.order;
        report.culled = graph_plan.culled;
        Ok(report)
    }

    /// Resolves the frame's draws (compiling their pipelines on the path each takes), writes the
    /// camera and the light's view, and decides which passes run.
    fn prepare_frame(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        target: &FrameTarget<'_>,
        report: &mut FrameReport,
    ) -> Result<(Vec<PreparedDraw>, FramePlan), RenderError> {
        self.core.reserve_objects(gpu, scene.draws.len());
        let path = self
            .compute
            .frame_path(self.path, &self.core.meshes, &scene.draws);
        // Before the compute pipelines are prepared: they are compiled for the result's format
        // and attributes.
        let shaded = ShadedFormat::for_target(
            self.core.pipelines.output(),
            target.view.texture(),
            gpu.device.features(),
        );
        self.core.pipelines.compute.shaded = shaded;
        if path == ShadingPath::Compute {
            self.core.pipelines.compute.attributes = self
                .compute
                .frame_attributes(&self.core.meshes, &scene.draws);
        }
        let scope = self.compute.scope;
        let draws = self.core.prepare_group(
            gpu,
            scene,
            &scene.draws,
            0,
            report,
            &mut |device, layouts, pipelines, key| {
                let computed = path == ShadingPath::Compute && scope.takes(key.method);
                match computed {
                    true => pipelines.prepare_compute(device, layouts, key),
                    false => pipelines.prepare(device, layouts, key),
                }
                computed
            },
        )?;
        self.core.write_frame_uniform(gpu, scene, target.size);

        // Self-shadowing on real geometry needs a depth pass from the light; nothing else does.
        let shadowed = draws.iter().any(|draw| draw.key.uses_shadow_map());
        if shadowed {
            let bounds = shadow_bounds(&self.core.meshes, &self.core.materials, scene, &draws);
            self.shadow.update(&gpu.queue, &scene.light, bounds);
        }
        // The compute path runs when chosen and some draw's method can take it.
        let compute = path == ShadingPath::Compute && draws.iter().any(|draw| draw.computed);
        let attributes = self.core.pipelines.compute.attributes;
        let raster = match compute {
            true => self
                .compute
                .frame_raster(attributes, &draws, &self.core.meshes),
            false => Raster::Hardware,
        };
        report.raster = compute.then_some(raster);
        if compute {
            // Once per vertex layout and culled face, not per draw: a field of thousands of
            // draws uses one or two.
            let mut needed: Vec<_> = draws
                .iter()
                .filter(|draw| draw.computed)
                .map(|draw| (draw.key.layout, draw.cull()))
                .collect();
            needed.sort_by_key(|&(layout, cull)| (layout as u8, cull.map(|face| face as u8)));
            needed.dedup();
            for layout in needed {
                let (layouts, pipelines) = (&self.core.layouts, &mut self.core.pipelines);
                pipelines.prepare_raster(&gpu.device, layouts, raster, layout);
            }
        }
        let plan = FramePlan {
            forward: ForwardPasses {
                shadowed,
                surface: !compute || draws.iter().any(|draw| !draw.computed),
                after_compute: compute,
            },
            compute: compute.then(|| ComputePasses {
                attributes,
                raster,
                shaded,
                delivery: Delivery::into(target.view.texture(), shaded),
            }),
        };
        Ok((draws, plan))
    }

    /// The compute path's per-frame setup: the blit's pipeline where it is needed, the shading
    /// pass's parameters, and each batch's bounds and tile segment.
    fn prepare_compute(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        target: &FrameTarget<'_>,
        draws: &[PreparedDraw],
        compute: &ComputePasses,
    ) -> Vec<crate::compute::tiles::ComputeDraw> {
        // The format the frame is drawn in: its view's (an offscreen texture may be stored
        // without the sRGB suffix for the compute pass's writes and viewed with it).
        let frame_format = self.core.pipelines.formats().color;
        if compute.delivery == Delivery::Blit {
            self.core
                .pipelines
                .compute
                .prepare_blit(&gpu.device, frame_format);
        }
        let (width, height) = target.size;
        let uniform = ComputeShadeUniform::new(
            scene,
            width as f32 / height as f32,
            self.core.pipelines.output(),
            compute.attributes,
            compute.shaded.encodes_srgb(frame_format),
        );
        gpu.queue
            .write_buffer(&self.compute.uniform, 0, bytemuck::bytes_of(&uniform));
        self.compute.raster_dispatches = match compute.raster {
            Raster::Compute => self.compute.raster.write(
                &gpu.device,
                &gpu.queue,
                (draws, &self.core.meshes),
                target.size,
            ),
            Raster::Hardware => Vec::new(),
        };
        self.compute
            .write_draws(gpu, &self.core.meshes, scene, draws, target.size)
    }

    /// Records the frame's passes into `encoder`: the bind groups over this frame's transients,
    /// each pass's node, and the graph's execution.
    fn record(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        (target, overlay): (&FrameTarget<'_>, Option<&mut dyn OverlayPass>),
        (draws, rects, plan): (
            &[PreparedDraw],
            &[crate::compute::tiles::ComputeDraw],
            &FramePlan,
        ),
        (graph_plan, encoder): (&relief_graph::GraphPlan, &mut wgpu::CommandEncoder),
    ) -> Result<(), RenderError> {
        let core = &mut self.core;
        let mut resources = core.transients.resources(graph_plan);
        resources.insert(FRAME, target.view);
        let shadow_bind_group = match plan.forward.shadowed {
            true => Some(self.shadow.bind_group(
                &gpu.device,
                &core.layouts,
                resources.view(SHADOW_MAP)?,
            )),
            false => None,
        };
        let mut direct_view = None;
        let compute_groups = match &plan.compute {
            Some(compute) => {
                let shaded = if compute.delivery == Delivery::Direct {
                    // The frame's texture in the result's own format (its view may be sRGB).
                    direct_view.insert(target.view.texture().create_view(
                        &wgpu::TextureViewDescriptor {
                            label: Some("frame as the shading pass's storage"),
                            format: Some(compute.shaded.texture_format()),
                            ..Default::default()
                        },
                    ))
                } else {
                    resources.view(SHADED)?
                };
                let blits = compute.delivery == Delivery::Blit;
                Some(self.compute.bind_groups(
                    gpu,
                    core,
                    &resources,
                    shaded,
                    (draws, compute.raster),
                    blits,
                )?)
            }
            None => None,
        };
        let mut nodes: HashMap<String, Box<dyn PassNode<FrameContext<'_, '_>>>> = HashMap::new();
        if let (Some(compute), Some(groups)) = (&plan.compute, &compute_groups) {
            nodes.extend(compute.nodes(ComputeFrame {
                groups,
                draws: rects,
                tiles: &self.compute.tiles,
                size: target.size,
                raster: (compute.raster == Raster::Compute).then_some((
                    &self.compute.raster_dispatches[..],
                    &self.compute.raster.count,
                )),
            }));
        }
        nodes.extend(plan.forward.nodes());
        nodes.insert(OVERLAY_PASS.to_owned(), Box::new(OverlayNode));
        let [r, g, b] = scene.clear_color;
        // A probe's background is "no coverage": every channel 0.
        let clear_color = match core.pipelines.output() {
            FragmentOutput::Shaded => wgpu::Color { r, g, b, a: 1.0 },
            FragmentOutput::Probe | FragmentOutput::Steps => wgpu::Color::TRANSPARENT,
        };
        let mut context = FrameContext {
            shadow_frame_bind_group: &self.shadow.frame_bind_group,
            shadow_bind_group: shadow_bind_group.as_ref(),
            pipelines: &core.pipelines,
            meshes: &core.meshes,
            materials: &core.materials,
            draws,
            patterns: &core.patterns,
            frame_bind_group: &core.frame_bind_group,
            object_bind_group: &core.objects.bind_group,
            timer: &mut core.timer,
            overlay,
            clear_color,
        };
        relief_graph::execute(graph_plan, &mut nodes, encoder, &resources, &mut context)?;
        Ok(())
    }
}

/// How many draw calls a frame's passes record for `draws`: as the surface pass and the
/// G-buffer pass issue them (one per submesh range of a surface batch; one per visible run, and
/// per range with seams or caps, of a reference grid), plus the shadow pass's for draws that cast
/// shadows.
fn draw_calls(meshes: &[GpuMesh], draws: &[PreparedDraw], compute: bool) -> usize {
    let mut calls = 0;
    for batch in batches(draws) {
        let draw = &batch[0];
        let mesh = &meshes[draw.mesh];
        if compute && draw.computed {
            // The G-buffer pass draws each run as one instanced call per submesh range.
            calls += mesh.index_ranges(draw.submesh).len();
            continue;
        }
        let ranges = mesh.index_ranges(draw.submesh);
        let grid_calls = |runs: usize| {
            let Some(grid) = mesh.grid.as_ref() else {
                return 0;
            };
            let triangles = |range: &std::ops::Range<u32>| range.start / 3..range.end / 3;
            let seams = match &grid.seams {
                Some(_) => ranges
                    .iter()
                    .filter(|range| !grid.data.seams_of(triangles(range)).is_empty())
                    .count(),
                None => 0,
            };
            let caps = match &grid.caps {
                Some(_) => ranges
                    .iter()
                    .filter(|range| !grid.data.caps_of(triangles(range)).is_empty())
                    .count(),
                None => 0,
            };
            runs + seams + caps
        };
        calls += match draw.key.parts() {
            [DrawPart::Surface] => ranges.len(),
            _ => grid_calls(draw.grid_runs.len()),
        };
        if draw.key.uses_shadow_map() {
            calls += match draw.key.parts() {
                [DrawPart::Surface] => ranges.len(),
                _ => grid_calls(ranges.len()),
            };
        }
    }
    calls
}
