//! The stability harness: the renderer's own shading functions, run from a compute entry point
//! over a storage buffer of input records, so tests can feed them inputs chosen to break them and
//! compare every output with an independent reference.
//!
//! The module it runs is [`ShaderLibrary::compose_functions_with`] — the very text the fragment
//! shaders are built from — followed by [`HARNESS_ENTRY`], which builds each record's `Surface`
//! with the prelude's `surface_from` and calls the variant's glue: `method_hit`, `method_keep`,
//! `method_light`, `method_normal`, then `shade`. Parameters are written to the uniform block as
//! given, *without* the renderer's CPU-side sanitising, so the shader's own guards are what is
//! tested.
//!
//! Conventions of a harness run: the camera sits at the world origin (a record's view vector is
//! `−world_position`), UV derivatives are zero (every fetch reads mip 0), the albedo is white, the
//! normal map is the material's (or flat), and the light is a point light at
//! [`HarnessParams::light_position`] with colour 1 and ambient 0.1.

use bytemuck::{Pod, Zeroable};
use relief_material::{Effects, MaterialTextures, ParallaxParams, ShadingMethod, TextureSlot};

use relief_render::GpuContext;
use relief_render::method::spec;
use relief_render::shader::{ShaderFile, ShaderLibrary};
use relief_render::texture::GpuTextures;
use relief_render::uniforms::{FrameUniform, MaterialUniform, MethodUniform, ObjectUniform};
use relief_render::{RenderError, variant::texture_binding};

/// One input record: an interpolated surface point as the fragment stage would see it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct HarnessRecord {
    /// Texture-space UV.
    pub uv: [f32; 2],
    /// Padding.
    pub pad: [f32; 2],
    /// xyz: world position; the camera is at the origin, so the view vector is `−xyz`.
    pub world_position: [f32; 4],
    /// xyz: the interpolated world normal (not necessarily unit, finite or non-zero).
    pub normal: [f32; 4],
    /// xyz: the interpolated world tangent; w: handedness.
    pub tangent: [f32; 4],
    /// x: 1 when the point is on a front face.
    pub flags: [u32; 4],
}

/// What the shader computed for one record.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Pod, Zeroable)]
pub struct HarnessOutput {
    /// The re-orthogonalised tangent (xyz).
    pub tangent: [f32; 4],
    /// The bitangent (xyz).
    pub bitangent: [f32; 4],
    /// The shading frame's normal (xyz).
    pub normal: [f32; 4],
    /// The unit view vector in tangent space (xyz).
    pub view_ts: [f32; 4],
    /// The method's hit: UV (xy), height z, loop iterations (w).
    pub hit: [f32; 4],
    /// x: light visibility (`method_light`), y: 1 when `method_keep` keeps the pixel,
    /// z: `safe_normalize(world_position, (0, 0, 1))`'s x, w: its z.
    pub light: [f32; 4],
    /// The lit colour (`shade`), RGBA.
    pub color: [f32; 4],
    /// The shading normal (`method_normal` at the hit).
    pub shading_normal: [f32; 4],
}

/// The uniform values of one batch of records.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HarnessParams {
    /// The method whose function runs.
    pub method: ShadingMethod,
    /// The effects its glue calls (masked by the method's row).
    pub effects: Effects,
    /// Written to the method's uniform block as they are (no sanitising); a `None` bias takes the
    /// method's default.
    pub params: ParallaxParams,
    /// The grazing guard written to the block.
    pub min_view_cos: f32,
    /// Whether the object's transform mirrors (handedness −1).
    pub mirrored: bool,
    /// The light's world position.
    pub light_position: [f32; 3],
    /// The mesh's UV bounds for silhouettes: min u, min v, max u, max v.
    pub uv_bounds: [f32; 4],
}

impl HarnessParams {
    /// The effects the harness runs: the material's, masked by the method's row, without the
    /// reference's shadow-map lookup (a depth pass the harness does not draw; the reference's
    /// hit is its geometry, and its light is 1 here).
    pub fn effects_run(&self) -> Effects {
        let mut effects = self.effects.masked(spec(self.method).effects);
        if spec(self.method).vertex == relief_render::method::VertexStage::DisplacedGrid {
            effects.self_shadow = false;
        }
        effects
    }

    /// `method` with default parameters, no effects, a light above the face, UV bounds [0, 1]².
    pub fn new(method: ShadingMethod) -> Self {
        Self {
            method,
            effects: Effects::NONE,
            params: ParallaxParams::default(),
            min_view_cos: relief_render::uniforms::MIN_VIEW_COS,
            mirrored: false,
            light_position: [1.0, 2.0, 3.0],
            uv_bounds: [0.0, 0.0, 1.0, 1.0],
        }
    }

    fn method_uniform(&self) -> MethodUniform {
        MethodUniform {
            scale: self.params.scale,
            bias: spec(self.method).bias(&self.params),
            min_layers: self.params.min_layers,
            max_layers: self.params.max_layers,
            refine_steps: self.params.refine_steps,
            min_view_cos: self.min_view_cos,
            cone_steps: self.params.cone_steps,
            shadow_steps: self.params.shadow_steps,
        }
    }
}

/// The compute entry point appended to the composed functions.
pub const HARNESS_ENTRY: &str = "
struct HarnessRecord {
    uv: vec2<f32>,
    pad: vec2<f32>,
    world_position: vec4<f32>,
    normal: vec4<f32>,
    tangent: vec4<f32>,
    flags: vec4<u32>,
};

struct HarnessOutput {
    tangent: vec4<f32>,
    bitangent: vec4<f32>,
    normal: vec4<f32>,
    view_ts: vec4<f32>,
    hit: vec4<f32>,
    light: vec4<f32>,
    color: vec4<f32>,
    shading_normal: vec4<f32>,
};

@group(3) @binding(7) var<storage, read> harness_records: array<HarnessRecord>;
@group(3) @binding(8) var<storage, read_write> harness_outputs: array<HarnessOutput>;

@compute @workgroup_size(64)
fn cs_harness(@builtin(global_invocation_id) id: vec3<u32>) {
    let i = id.x;
    if i >= arrayLength(&harness_records) {
        return;
    }
    let r = harness_records[i];
    var input: VertexOutput;
    input.clip_position = vec4<f32>(0.0);
    input.world_position = r.world_position.xyz;
    input.world_normal = r.normal.xyz;
    input.uv = r.uv;
    input.world_tangent = r.tangent;
    input.displaced_z = 0.0;
    let s = surface_from(input, r.flags.x != 0u, vec2<f32>(0.0), vec2<f32>(0.0));
    let hit = method_hit(s);
    let keep = method_keep(s, hit);
    let light = method_light(s, hit);
    let n = method_normal(s, hit.uv);
    let color = shade(albedo_at(hit.uv, s.ddx, s.ddy), n, s.world_position, light);
    let unit = safe_normalize(r.world_position.xyz, vec3<f32>(0.0, 0.0, 1.0));
    var out: HarnessOutput;
    out.tangent = vec4<f32>(s.tbn.tangent, 0.0);
    out.bitangent = vec4<f32>(s.tbn.bitangent, 0.0);
    out.normal = vec4<f32>(s.tbn.normal, 0.0);
    out.view_ts = vec4<f32>(s.view_ts, 0.0);
    out.hit = vec4<f32>(hit.uv, hit.z, f32(hit.steps));
    out.light = vec4<f32>(light, select(0.0, 1.0, keep), unit.x, unit.z);
    out.color = color;
    out.shading_normal = vec4<f32>(n, 0.0);
    harness_outputs[i] = out;
}
";

/// Runs batches of records through one material's textures on `gpu`.
pub struct Harness<'g> {
    gpu: &'g GpuContext,
    library: ShaderLibrary,
    textures: MaterialTextures,
    gpu_textures: GpuTextures,
    sampler: wgpu::Sampler,
    early_exit: bool,
    layouts: [wgpu::BindGroupLayout; 4],
    pipelines: std::collections::HashMap<(ShadingMethod, Effects), wgpu::ComputePipeline>,
}

fn entry(binding: u32, ty: wgpu::BindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty,
        count: None,
    }
}

fn uniform(binding: u32) -> wgpu::BindGroupLayoutEntry {
    entry(
        binding,
        wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: None,
        },
    )
}

fn storage(binding: u32, read_only: bool) -> wgpu::BindGroupLayoutEntry {
    entry(
        binding,
        wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
    )
}

fn texture(binding: u32, filterable: bool) -> wgpu::BindGroupLayoutEntry {
    entry(
        binding,
        wgpu::BindingType::Texture {
            sample_type: wgpu::TextureSampleType::Float { filterable },
            view_dimension: wgpu::TextureViewDimension::D2,
            multisampled: false,
        },
    )
}

impl<'g> Harness<'g> {
    /// A harness over `textures` (a material without a slot gets the renderer's neutral
    /// texture for it) with the bundled shader library.
    pub fn new(gpu: &'g GpuContext, textures: MaterialTextures) -> Self {
        Self::with_library(gpu, textures, ShaderLibrary::bundled())
    }

    /// [`new`](Self::new) with another shader library (tests of the harness itself).
    pub fn with_library(
        gpu: &'g GpuContext,
        textures: MaterialTextures,
        library: ShaderLibrary,
    ) -> Self {
        // The renderer's own sampler, so the harness filters as the frame does.
        let sampler = relief_render::texture::material_sampler(&gpu.device);
        let device = &gpu.device;
        let layout = |label: &str, entries: &[wgpu::BindGroupLayoutEntry]| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
        };
        let layouts = [
            layout("harness frame", &[uniform(0)]),
            layout("harness object", &[uniform(0)]),
            layout(
                "harness material",
                &[
                    uniform(0),
                    entry(
                        1,
                        wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    ),
                    texture(texture_binding(TextureSlot::Albedo), true),
                    texture(texture_binding(TextureSlot::Normal), true),
                    texture(texture_binding(TextureSlot::Height), true),
                    uniform(relief_render::variant::METHOD_PARAMS_BINDING),
                    texture(texture_binding(TextureSlot::Cone), false),
                    texture(texture_binding(TextureSlot::Pyramid), false),
                ],
            ),
            layout("harness records", &[storage(7, true), storage(8, false)]),
        ];
        Self {
            gpu,
            library,
            textures,
            gpu_textures: GpuTextures::default(),
            sampler,
            early_exit: relief_render::pipeline::early_exit_supported(&gpu.adapter.get_info()),
            layouts,
            pipelines: std::collections::HashMap::new(),
        }
    }

    /// The compute pipeline of `params`' method and effects, compiled on first use.
    fn pipeline(&mut self, params: &HarnessParams) -> Result<&wgpu::ComputePipeline, RenderError> {
        let key = (params.method, params.effects_run());
        if !self.pipelines.contains_key(&key) {
            let composed = self.source(params);
            composed.validate()?;
            let device = &self.gpu.device;
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("stability harness"),
                source: wgpu::ShaderSource::Wgsl(composed.text.into()),
            });
            let layouts: Vec<Option<&wgpu::BindGroupLayout>> =
                self.layouts.iter().map(Some).collect();
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("stability harness"),
                bind_group_layouts: &layouts,
                immediate_size: 0,
            });
            let constants = [("early_exit", if self.early_exit { 1.0 } else { 0.0 })];
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("stability harness"),
                layout: Some(&layout),
                module: &module,
                entry_point: Some("cs_harness"),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &constants,
                    ..Default::default()
                },
                cache: None,
            });
            self.pipelines.insert(key, pipeline);
        }
        self.pipelines
            .get(&key)
            .ok_or_else(|| RenderError::Readback("harness pipeline missing".into()))
    }

    /// The WGSL the harness compiles for `params`: the renderer's composed functions and
    /// [`HARNESS_ENTRY`].
    pub fn source(&self, params: &HarnessParams) -> relief_render::shader::Composed {
        let mut composed = self
            .library
            .compose_functions_with(params.method, params.effects_run());
        ShaderLibrary::append(
            &mut composed,
            std::path::Path::new("crates/relief-lab/src/stability/harness.rs (HARNESS_ENTRY)"),
            HARNESS_ENTRY,
        );
        composed
    }

    /// Runs `records` with `params`, returning one output per record.
    pub fn run(
        &mut self,
        params: &HarnessParams,
        records: &[HarnessRecord],
    ) -> Result<Vec<HarnessOutput>, RenderError> {
        if records.is_empty() {
            return Ok(Vec::new());
        }
        // Compile first: the pipeline borrows self mutably.
        self.pipeline(params)?;
        let device = &self.gpu.device;
        let buffer = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            wgpu::util::DeviceExt::create_buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                },
            )
        };
        let inputs = buffer(
            "harness records",
            bytemuck::cast_slice(records),
            wgpu::BufferUsages::STORAGE,
        );
        let size = std::mem::size_of_val(records) as u64
            / std::mem::size_of::<HarnessRecord>() as u64
            * std::mem::size_of::<HarnessOutput>() as u64;
        let outputs = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("harness outputs"),
            size,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("harness readback"),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let groups = self.bind_groups(params, &inputs, &outputs);
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
            label: Some("stability harness"),
        });
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("stability harness"),
                timestamp_writes: None,
            });
            let pipeline = self
                .pipelines
                .get(&(params.method, params.effects_run()))
                .ok_or_else(|| RenderError::Readback("harness pipeline missing".into()))?;
            pass.set_pipeline(pipeline);
            for (index, bind_group) in groups.iter().enumerate() {
                pass.set_bind_group(index as u32, bind_group, &[]);
            }
            pass.dispatch_workgroups((records.len() as u32).div_ceil(64), 1, 1);
        }
        encoder.copy_buffer_to_buffer(&outputs, 0, &readback, 0, size);
        self.gpu.queue.submit([encoder.finish()]);
        self.read_back(&readback)
    }

    /// The four bind groups of a run: the harness's frame, its object block (identity transform,
    /// the record's handedness and UV bounds), the material with every texture slot bound, and
    /// the records in and out.
    fn bind_groups(
        &mut self,
        params: &HarnessParams,
        inputs: &wgpu::Buffer,
        outputs: &wgpu::Buffer,
    ) -> [wgpu::BindGroup; 4] {
        let device = &self.gpu.device;
        let [frame_layout, object_layout, material_layout, io_layout] = &self.layouts;
        let buffer = |label: &str, contents: &[u8], usage: wgpu::BufferUsages| {
            wgpu::util::DeviceExt::create_buffer_init(
                device,
                &wgpu::util::BufferInitDescriptor {
                    label: Some(label),
                    contents,
                    usage,
                },
            )
        };
        let frame = FrameUniform::harness(params.light_position);
        let frame = buffer(
            "harness frame",
            bytemuck::bytes_of(&frame),
            wgpu::BufferUsages::UNIFORM,
        );
        let mut object = ObjectUniform::new(glam::Mat4::IDENTITY, 0, 1.0, params.uv_bounds);
        object.handedness = if params.mirrored { -1.0 } else { 1.0 };
        let object = buffer(
            "harness object",
            bytemuck::bytes_of(&object),
            wgpu::BufferUsages::UNIFORM,
        );
        let colour = MaterialUniform {
            base_color: [1.0; 4],
            specular: [32.0, 0.25, 0.0, 0.0],
        };
        let colour = buffer(
            "harness colour",
            bytemuck::bytes_of(&colour),
            wgpu::BufferUsages::UNIFORM,
        );
        let method = buffer(
            "harness method",
            bytemuck::bytes_of(&params.method_uniform()),
            wgpu::BufferUsages::UNIFORM,
        );
        let views: Vec<(TextureSlot, wgpu::TextureView)> = TextureSlot::ALL
            .into_iter()
            .map(|slot| {
                let view = self
                    .gpu_textures
                    .get(
                        &self.textures,
                        slot,
                        (device, &self.gpu.queue),
                        &mut relief_render::texture::TextureShare::default(),
                    )
                    .view
                    .clone();
                (slot, view)
            })
            .collect();
        let mut material_entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: colour.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(&self.sampler),
            },
            wgpu::BindGroupEntry {
                binding: relief_render::variant::METHOD_PARAMS_BINDING,
                resource: method.as_entire_binding(),
            },
        ];
        material_entries.extend(views.iter().map(|(slot, view)| wgpu::BindGroupEntry {
            binding: texture_binding(*slot),
            resource: wgpu::BindingResource::TextureView(view),
        }));
        let group = |layout: &wgpu::BindGroupLayout, entries: &[wgpu::BindGroupEntry<'_>]| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("harness"),
                layout,
                entries,
            })
        };
        [
            group(
                frame_layout,
                &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: frame.as_entire_binding(),
                }],
            ),
            group(
                object_layout,
                &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: object.as_entire_binding(),
                }],
            ),
            group(material_layout, &material_entries),
            group(
                io_layout,
                &[
                    wgpu::BindGroupEntry {
                        binding: 7,
                        resource: inputs.as_entire_binding(),
                    },
                    wgpu::BindGroupEntry {
                        binding: 8,
                        resource: outputs.as_entire_binding(),
                    },
                ],
            ),
        ]
    }

    /// The outputs of the last submitted run, mapped and copied out.
    fn read_back(&self, readback: &wgpu::Buffer) -> Result<Vec<HarnessOutput>, RenderError> {
        relief_render::core::readback::read_mapped(&self.gpu.device, readback, |data| {
            bytemuck::cast_slice::<u8, HarnessOutput>(data).to_vec()
        })
    }

    /// The library the harness composes from.
    pub fn files(&self) -> &[ShaderFile] {
        &self.library.files
    }
}
