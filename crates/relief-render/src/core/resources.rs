//! The GPU resources every path draws with, in one place: the bind layouts and the pipeline
//! cache, the material sampler, the frame uniform, the object buffer, the meshes and materials,
//! the reference grid's index patterns, the frame graph's transients and the pass timer. Paths
//! take what they need from [`GpuCore`]; it must never know which path a frame takes (the
//! pipelines a draw needs beyond the forward ones are compiled through the caller's hook).

use std::collections::HashMap;

use relief_graph::TransientPool;
use relief_mesh::displace::GridSteps;

use crate::RenderError;
use crate::core::draw::PreparedDraw;
use crate::core::gpu::GpuContext;
use crate::core::material::GpuMaterial;
use crate::core::mesh::{GpuMesh, GridPattern};
use crate::core::method::{Fallback, FallbackReason, VertexStage, runnable, spec};
use crate::core::objects::{ObjectInputs, ObjectSlots};
use crate::core::pipeline::{BindLayouts, PipelineCache};
use crate::core::report::FrameReport;
use crate::core::scene::{DrawItem, FrameScene};
use crate::core::texture::{TextureShare, material_sampler};
use crate::core::timing::{PassTimer, TimingReadback};
use crate::core::uniforms::FrameUniform;
use crate::core::variant::VariantKey;
use crate::names::{MAX_TIMED_PASSES, REFERENCE_TRIANGLE_BUDGET, SCENE_REFERENCE_TRIANGLE_BUDGET};

/// Compiles what a draw of `key` needs beyond the depth-only shadow pipelines, once per run of
/// equal draws, and says whether the compute pass shades it: the caller's path decides which
/// cache (the frame's own, the compute path's, a compare view's record pipelines).
pub(crate) type CompileHook<'h> =
    dyn FnMut(&wgpu::Device, &BindLayouts, &mut PipelineCache, VariantKey) -> bool + 'h;

/// The GPU resources every path draws with (see the module documentation).
pub(crate) struct GpuCore {
    pub(crate) layouts: BindLayouts,
    pub(crate) pipelines: PipelineCache,
    pub(crate) sampler: wgpu::Sampler,
    pub(crate) frame_uniform: wgpu::Buffer,
    pub(crate) frame_bind_group: wgpu::BindGroup,
    pub(crate) objects: ObjectSlots,
    pub(crate) meshes: Vec<GpuMesh>,
    pub(crate) materials: Vec<GpuMaterial>,
    pub(crate) patterns: HashMap<u32, GridPattern>,
    pub(crate) transients: TransientPool,
    pub(crate) timer: PassTimer,
    pub(crate) timing_readback: TimingReadback,
    /// Uploaded images by content: materials with the same maps share their GPU textures.
    pub(crate) texture_share: TextureShare,
}

impl GpuCore {
    /// The resources of a renderer whose pipelines `pipelines` compiles, with no mesh or
    /// material yet.
    pub(crate) fn new(gpu: &GpuContext, layouts: BindLayouts, pipelines: PipelineCache) -> Self {
        let device = &gpu.device;
        let sampler = material_sampler(device);
        let frame_uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("frame uniform"),
            size: std::mem::size_of::<FrameUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let frame_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("frame"),
            layout: &layouts.frame,
            entries: &[wgpu::BindGroupEntry {
                binding: 0,
                resource: frame_uniform.as_entire_binding(),
            }],
        });
        let objects = ObjectSlots::new(device, &layouts.object, 16);
        let timer = PassTimer::new(device, &gpu.queue, gpu.timestamps, MAX_TIMED_PASSES);
        Self {
            layouts,
            pipelines,
            sampler,
            frame_uniform,
            frame_bind_group,
            objects,
            meshes: Vec::new(),
            materials: Vec::new(),
            patterns: HashMap::new(),
            transients: TransientPool::new(),
            timer,
            timing_readback: TimingReadback::default(),
            texture_share: TextureShare::default(),
        }
    }

    /// Grows the object buffer to hold `draws` slots (before any group is prepared: growing
    /// makes a new buffer, which would lose what earlier groups wrote).
    pub(crate) fn reserve_objects(&mut self, gpu: &GpuContext, draws: usize) {
        self.objects
            .reserve(&gpu.device, &self.layouts.object, draws);
    }

    /// Writes the camera and light for a `size` target.
    pub(crate) fn write_frame_uniform(
        &self,
        gpu: &GpuContext,
        scene: &FrameScene,
        size: (u32, u32),
    ) {
        let aspect = size.0 as f32 / size.1.max(1) as f32;
        gpu.queue.write_buffer(
            &self.frame_uniform,
            0,
            bytemuck::bytes_of(&FrameUniform::new(&scene.camera, &scene.light, aspect)),
        );
    }

    /// Resolves `items` to draws whose object blocks start at slot `base`, uploading what their
    /// methods sample, compiling their pipelines through `compile` (which also says whether the
    /// compute pass shades each), and writing the object blocks that changed.
    pub(crate) fn prepare_group(
        &mut self,
        gpu: &GpuContext,
        scene: &FrameScene,
        items: &[DrawItem],
        base: usize,
        report: &mut FrameReport,
        compile: &mut CompileHook<'_>,
    ) -> Result<Vec<PreparedDraw>, RenderError> {
        let mut draws = Vec::with_capacity(items.len());
        let mut writer = self.objects.writer(base + items.len());
        // The group's reference draws share one triangle budget (a frame's draws are one group;
        // each compare view's strip is its own).
        let references = items
            .iter()
            .filter(|draw| spec(draw.method).vertex == VertexStage::DisplacedGrid)
            .count()
            .max(1) as u64;
        let grid_budget =
            REFERENCE_TRIANGLE_BUDGET.min(SCENE_REFERENCE_TRIANGLE_BUDGET / references);
        // What the previous item resolved to: a run of copies of one object (the scene file's
        // instancing) resolves its variant, material binding and pipelines once.
        let mut last: Option<(
            (usize, usize, relief_material::ShadingMethod),
            VariantKey,
            bool,
        )> = None;
        for (index, item) in items.iter().enumerate() {
            let memo = (item.mesh.0, item.material.0, item.method);
            let repeat = last.filter(|(previous, ..)| *previous == memo);
            let (key, computed) = match repeat {
                Some((_, key, computed)) => (key, computed),
                None => {
                    let key = self.resolve_variant(gpu, item, report)?;
                    let computed = compile(&gpu.device, &self.layouts, &mut self.pipelines, key);
                    if key.uses_shadow_map() {
                        self.pipelines
                            .prepare_shadow(&gpu.device, &self.layouts, key);
                    }
                    if !report.variants.contains(&key) {
                        report.variants.push(key);
                    }
                    (key, computed)
                }
            };
            last = Some((memo, key, computed));
            let grid = self.grid_of(gpu, (scene, item, key), grid_budget, report);
            let slot = base + index;
            let mesh = &self.meshes[item.mesh.0];
            let built = ObjectInputs {
                transform: item.transform,
                grid_steps: grid.steps,
                uv_length: grid.uv_length,
                bounds: [
                    mesh.uv.min[0],
                    mesh.uv.min[1],
                    mesh.uv.max[0],
                    mesh.uv.max[1],
                ],
                index: index as u32,
                cull_back: culls_back_faces(mesh, item, key, scene.camera.eye),
                batch_tag: [0; 3],
            };
            let batch_tag = writer.write(slot, built);
            draws.push(PreparedDraw {
                key,
                mesh: item.mesh.0,
                material: item.material.0,
                submesh: item.submesh,
                object_offset: ObjectSlots::offset(slot),
                grid_steps: grid.steps,
                grid_runs: grid.runs,
                batch_tag,
                computed,
            });
        }
        self.objects.finish(&gpu.queue, writer);
        Ok(draws)
    }

    /// The variant `item` draws with (a method needing a map the material lacks runs the best one
    /// it can, and the report says so), with the material's binding for it uploaded.
    fn resolve_variant(
        &mut self,
        gpu: &GpuContext,
        item: &DrawItem,
        report: &mut FrameReport,
    ) -> Result<VariantKey, RenderError> {
        let mesh = self
            .meshes
            .get(item.mesh.0)
            .ok_or(RenderError::UnknownMesh(item.mesh.0))?;
        let material = self
            .materials
            .get_mut(item.material.0)
            .ok_or(RenderError::UnknownMaterial(item.material.0))?;
        let (method, missing_map) = runnable(item.method, |slot| material.textures.has(slot));
        let key = VariantKey::new(method, mesh.has_tangents).with_effects(material.effects);
        if let Some(requested) = key.degraded_from(item.method) {
            // Without tangents no method but flat can run, whatever maps there are.
            let why = match missing_map {
                Some(why) if mesh.has_tangents => why,
                _ => FallbackReason::NoTangents,
            };
            let fallback = Fallback {
                requested,
                used: key.method,
                why,
            };
            if !report.degraded.contains(&fallback) {
                report.degraded.push(fallback);
            }
        }
        material.prepare(
            &gpu.device,
            &gpu.queue,
            &self.layouts,
            &self.sampler,
            key.method,
            &mut self.texture_share,
        );
        Ok(key)
    }

    /// The reference grid a draw of `key` uses: its steps per triangle side (within the
    /// triangle budget), the instances of its triangles the eye can see, and the index pattern
    /// for its steps. Nothing for variants that draw the mesh itself.
    fn grid_of(
        &mut self,
        gpu: &GpuContext,
        (scene, item, key): (&FrameScene, &DrawItem, VariantKey),
        budget: u64,
        report: &mut FrameReport,
    ) -> DrawGrid {
        let mesh = &mut self.meshes[item.mesh.0];
        if spec(key.method).vertex != VertexStage::DisplacedGrid {
            return DrawGrid {
                steps: 0,
                uv_length: mesh.uv.uv_length,
                runs: Vec::new(),
            };
        }
        let material = &self.materials[item.material.0];
        let submeshes = mesh.index_ranges(item.submesh);
        let texels = material.height_texels();
        let density = material.params.grid_density;
        let grid = mesh.grid(&gpu.device);
        let steps: GridSteps = grid.data.steps_for(texels, density, budget);
        if !report.reference_grid.contains(&steps) {
            report.reference_grid.push(steps);
        }
        let uv_length = grid.data.uv_length;
        let eye = item
            .transform
            .inverse()
            .transform_point3(scene.camera.eye)
            .to_array();
        let scale = material.params.scale;
        let bias = spec(key.method).bias(&material.params);
        let margin = bias.abs().max((scale + bias).abs()) * uv_length;
        let mut runs = Vec::new();
        for range in submeshes {
            runs.extend(
                grid.data
                    .visible_runs(range.start / 3..range.end / 3, eye, margin),
            );
        }
        self.patterns
            .entry(steps.used)
            .or_insert_with(|| GridPattern::new(&gpu.device, steps.used));
        DrawGrid {
            steps: steps.used,
            uv_length,
            runs,
        }
    }
}

/// What [`GpuCore::grid_of`] gives a draw.
struct DrawGrid {
    steps: u32,
    uv_length: f32,
    runs: Vec<std::ops::Range<u32>>,
}

/// Whether a draw's back faces can be discarded unshaded: its mesh is closed, the eye is outside
/// the mesh's bounds (so outside the solid: every ray from it that meets the solid meets a front
/// face first), the draw shows the surface itself, and no silhouette can cut a notch that shows
/// the inside.
fn culls_back_faces(mesh: &GpuMesh, item: &DrawItem, key: VariantKey, eye: glam::Vec3) -> bool {
    if !mesh.closed || !key.may_cull() {
        return false;
    }
    let local = item.transform.inverse().transform_point3(eye);
    let (min, max) = mesh.bounds;
    local.is_finite() && (local.cmplt(min).any() || local.cmpgt(max).any())
}
