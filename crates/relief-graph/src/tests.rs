#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use std::collections::HashMap;

use crate::{
    GraphError, PassKind, PassNode, RenderGraph, Resources, TextureInfo, TransientPool, execute,
};

fn info(width: u32) -> TextureInfo {
    TextureInfo::new(
        (width, 64),
        wgpu::TextureFormat::Rgba8Unorm,
        wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
    )
}

#[test]
fn orders_dependencies_before_dependents_regardless_of_declaration_order() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    // Declared consumer-first on purpose: reads see the final version wherever declared.
    graph
        .add_pass("composite", PassKind::Render)
        .reads("lit")
        .reads("gbuffer")
        .writes("frame");
    graph
        .add_pass("lighting", PassKind::Compute)
        .reads("gbuffer")
        .creates("lit", info(64));
    graph
        .add_pass("geometry", PassKind::Render)
        .creates("gbuffer", info(64));
    graph.output("frame");

    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["geometry", "lighting", "composite"]);
    assert!(plan.culled.is_empty());
    assert_eq!(plan.kind("lighting"), Some(PassKind::Compute));
    assert_eq!(plan.kind("composite"), Some(PassKind::Render));
}

#[test]
fn culls_a_pass_whose_output_nothing_uses() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph
        .add_pass("shadow", PassKind::Render)
        .creates("shadow_map", info(64));
    graph
        .add_pass("debug_view", PassKind::Render)
        .reads("shadow_map")
        .creates("debug", info(64));
    graph
        .add_pass("shade", PassKind::Render)
        .reads("shadow_map")
        .writes("frame");
    graph.output("frame");

    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["shadow", "shade"]);
    assert_eq!(plan.culled, ["debug_view"]);
    // A culled pass's transient gets no memory.
    assert!(plan.transients.iter().all(|t| t.resource != "debug"));
}

#[test]
fn keeps_a_required_side_effect_pass_and_its_inputs() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph.import("readback");
    graph.add_pass("shade", PassKind::Render).writes("frame");
    graph
        .add_pass("histogram", PassKind::Compute)
        .creates("lum", info(16));
    graph
        .add_pass("stats_copy", PassKind::Compute)
        .reads("lum")
        .writes("readback")
        .required();
    graph.add_pass("unused", PassKind::Compute).reads("frame");
    graph.output("frame");

    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["shade", "histogram", "stats_copy"]);
    assert_eq!(plan.culled, ["unused"]);
}

#[test]
fn cycle_error_names_the_passes() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph
        .add_pass("a", PassKind::Render)
        .creates("x", info(8))
        .reads("z");
    graph
        .add_pass("b", PassKind::Render)
        .reads("x")
        .creates("y", info(8));
    graph
        .add_pass("c", PassKind::Render)
        .reads("y")
        .creates("z", info(8));
    graph
        .add_pass("present", PassKind::Render)
        .reads("z")
        .writes("frame");
    graph.output("frame");

    let error = graph.compile().unwrap_err();
    let GraphError::Cycle { passes } = &error else {
        panic!("expected a cycle, got {error:?}");
    };
    assert_eq!(passes.first(), passes.last());
    let mut members = passes[..passes.len() - 1].to_vec();
    members.sort();
    assert_eq!(members, ["a", "b", "c"]);
    let message = error.to_string();
    for pass in ["a", "b", "c"] {
        assert!(message.contains(pass), "{message}");
    }
    assert!(!message.contains("present"), "{message}");
}

#[test]
fn unknown_resource_error_names_pass_and_resource() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph
        .add_pass("shade", PassKind::Render)
        .reads("albedo")
        .writes("frame");
    graph.output("frame");
    let error = graph.compile().unwrap_err();
    assert_eq!(
        error,
        GraphError::UnknownResource {
            pass: "shade".into(),
            resource: "albedo".into()
        }
    );
    assert_eq!(
        error.to_string(),
        "pass \"shade\" uses unknown resource \"albedo\""
    );

    let mut graph = RenderGraph::new();
    graph.add_pass("shade", PassKind::Render).writes("frame");
    assert!(matches!(
        graph.compile(),
        Err(GraphError::UnknownResource { pass, resource }) if pass == "shade" && resource == "frame"
    ));

    let mut graph = RenderGraph::new();
    graph.output("nothing");
    assert_eq!(
        graph.compile(),
        Err(GraphError::UnknownOutput {
            resource: "nothing".into()
        })
    );
}

#[test]
fn duplicate_and_misordered_declarations_are_errors() {
    let mut graph = RenderGraph::new();
    graph.add_pass("shade", PassKind::Render);
    graph.add_pass("shade", PassKind::Compute);
    assert_eq!(
        graph.compile(),
        Err(GraphError::DuplicatePass {
            pass: "shade".into()
        })
    );

    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph
        .add_pass("shade", PassKind::Render)
        .creates("frame", info(8));
    let error = graph.compile().unwrap_err();
    assert_eq!(
        error.to_string(),
        "resource \"frame\" is defined twice: by import and by pass \"shade\""
    );

    let mut graph = RenderGraph::new();
    graph.add_pass("blur", PassKind::Compute).writes("hdr");
    graph
        .add_pass("shade", PassKind::Render)
        .creates("hdr", info(8));
    assert_eq!(
        graph.compile(),
        Err(GraphError::ResourceWrittenBeforeCreated {
            pass: "blur".into(),
            resource: "hdr".into(),
            creator: "shade".into()
        })
    );
}

#[test]
fn pass_writing_an_imported_resource_runs_after_the_previous_writer() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph.import("offscreen");
    graph.add_pass("surface", PassKind::Render).writes("frame");
    // The overlay loads what the surface drew, so it must come after it even though it
    // shares no other resource.
    graph.add_pass("overlay", PassKind::Render).writes("frame");
    graph
        .add_pass("thumbnail", PassKind::Render)
        .writes("offscreen");
    graph.output("frame");

    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["surface", "overlay"]);
    assert_eq!(plan.culled, ["thumbnail"]);

    // A reader sees the final version: it follows every writer.
    graph
        .add_pass("screenshot", PassKind::Compute)
        .reads("frame")
        .required();
    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["surface", "overlay", "screenshot"]);
}

#[test]
fn non_overlapping_transients_with_equal_info_share_a_slot() {
    let mut graph = RenderGraph::new();
    graph.import("frame");
    graph
        .add_pass("p0", PassKind::Render)
        .creates("a", info(64));
    graph
        .add_pass("p1", PassKind::Render)
        .reads("a")
        .creates("b", info(64));
    // `c` is created after `a`'s last use, so it may take `a`'s texture; `b` is still live.
    graph
        .add_pass("p2", PassKind::Render)
        .reads("b")
        .creates("c", info(64).with_label("c"));
    graph
        .add_pass("p3", PassKind::Render)
        .reads("c")
        .writes("frame");
    graph.output("frame");

    let plan = graph.compile().unwrap();
    assert_eq!(plan.order, ["p0", "p1", "p2", "p3"]);
    let get = |name: &str| plan.transients.iter().find(|t| t.resource == name).unwrap();
    let (a, b, c) = (get("a"), get("b"), get("c"));
    assert_eq!((a.first_use, a.last_use), (0, 1));
    assert_eq!((b.first_use, b.last_use), (1, 2));
    assert_eq!((c.first_use, c.last_use), (2, 3));
    assert_ne!(a.slot, b.slot, "a and b are both live in p1");
    assert_ne!(b.slot, c.slot, "b and c are both live in p2");
    assert_eq!(
        a.slot, c.slot,
        "a is dead before c is created; a label must not prevent it"
    );
    assert_eq!(plan.slot_count(), 2);
}

#[test]
fn transients_with_different_info_or_output_lifetimes_do_not_share() {
    let mut graph = RenderGraph::new();
    graph
        .add_pass("p0", PassKind::Render)
        .creates("a", info(64));
    graph
        .add_pass("p1", PassKind::Render)
        .reads("a")
        .creates("b", info(64));
    graph
        .add_pass("p2", PassKind::Render)
        .reads("b")
        .creates("c", info(32));
    graph
        .add_pass("p3", PassKind::Render)
        .reads("c")
        .creates("d", info(32));
    graph.output("d").output("a");

    let plan = graph.compile().unwrap();
    let get = |name: &str| plan.transients.iter().find(|t| t.resource == name).unwrap();
    // `a` is an output: the caller reads it after the frame, so nothing may reuse it.
    assert_eq!(get("a").last_use, 3);
    assert_ne!(get("c").slot, get("a").slot);
    // `c` could follow `a` in time, but a 32-wide texture cannot stand in for a 64-wide one;
    // `d` is created while `c` is still being read.
    let slots: std::collections::HashSet<_> = plan.transients.iter().map(|t| t.slot).collect();
    assert_eq!(slots.len(), 4);
}

struct Clear {
    target: &'static str,
}

impl PassNode<Vec<String>> for Clear {
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        log: &mut Vec<String>,
    ) -> Result<(), GraphError> {
        let view = resources.view(self.target)?;
        let _pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some(self.target),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::BLUE),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: None,
            timestamp_writes: None,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        log.push(self.target.to_owned());
        Ok(())
    }
}

fn gpu() -> Option<(wgpu::Device, wgpu::Queue)> {
    // Vulkan only: lavapipe is the software adapter CI installs, and probing GL/EGL without a
    // display session can crash inside the driver.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor {
        backends: wgpu::Backends::VULKAN,
        ..wgpu::InstanceDescriptor::new_without_display_handle()
    });
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        force_fallback_adapter: false,
        ..Default::default()
    }));
    let Ok(adapter) = adapter else {
        if std::env::var("CI").is_ok_and(|v| v == "true") {
            panic!("no GPU adapter found: install mesa-vulkan-drivers (lavapipe)");
        }
        eprintln!("skipping GPU test: no adapter (install mesa-vulkan-drivers for lavapipe)");
        return None;
    };
    Some(pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).unwrap())
}

#[test]
fn pool_reuses_textures_across_frames_and_execute_records_in_order() {
    let Some((device, queue)) = gpu() else {
        return;
    };
    let build = |width: u32| {
        let mut graph = RenderGraph::new();
        graph.import("frame");
        graph
            .add_pass("scratch", PassKind::Render)
            .creates("tmp", info(width));
        graph
            .add_pass("shade", PassKind::Render)
            .reads("tmp")
            .writes("frame");
        graph.add_pass("overlay", PassKind::Render).writes("frame");
        graph
            .add_pass("unused", PassKind::Render)
            .creates("junk", info(width));
        graph.output("frame");
        graph.compile().unwrap()
    };
    let frame = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("frame"),
        size: wgpu::Extent3d {
            width: 32,
            height: 32,
            depth_or_array_layers: 1,
        },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT,
        view_formats: &[],
    });
    let frame_view = frame.create_view(&wgpu::TextureViewDescriptor::default());
    let mut nodes: HashMap<String, Box<dyn PassNode<Vec<String>>>> = HashMap::new();
    nodes.insert("scratch".into(), Box::new(Clear { target: "tmp" }));
    nodes.insert("shade".into(), Box::new(Clear { target: "frame" }));
    nodes.insert("overlay".into(), Box::new(Clear { target: "frame" }));

    let mut pool = TransientPool::new();
    let errors = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let mut log = Vec::new();
    for (frame_index, width) in [64, 64, 64, 128].into_iter().enumerate() {
        let plan = build(width);
        pool.prepare(&device, &plan);
        let expected_allocations = if frame_index < 3 { 1 } else { 2 };
        assert_eq!(
            pool.allocations(),
            expected_allocations,
            "frame {frame_index}"
        );
        let mut resources = pool.resources(&plan);
        resources.insert("frame", &frame_view);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        log.clear();
        execute(&plan, &mut nodes, &mut encoder, &resources, &mut log).unwrap();
        queue.submit([encoder.finish()]);
        assert_eq!(log, ["tmp", "frame", "frame"]);
    }
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
    assert!(pollster::block_on(errors.pop()).is_none());

    // A scheduled pass without a node is refused before anything is recorded.
    nodes.remove("overlay");
    let plan = build(64);
    let resources = pool.resources(&plan);
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    log.clear();
    let error = execute(&plan, &mut nodes, &mut encoder, &resources, &mut log).unwrap_err();
    assert_eq!(
        error,
        GraphError::MissingNode {
            pass: "overlay".into()
        }
    );
    assert!(log.is_empty());
    assert_eq!(
        resources.view("frame").unwrap_err().to_string(),
        "no texture view bound for resource \"frame\""
    );

    // A pass whose resource was never bound makes the frame fail, naming the resource.
    nodes.insert("overlay".into(), Box::new(Clear { target: "frame" }));
    let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
    log.clear();
    let error = execute(&plan, &mut nodes, &mut encoder, &resources, &mut log).unwrap_err();
    assert_eq!(
        error,
        GraphError::MissingView {
            resource: "frame".into()
        }
    );
    assert_eq!(
        log,
        ["tmp"],
        "passes before the failing one recorded; none after"
    );
}
