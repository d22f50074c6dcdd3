use std::collections::{BTreeMap, HashMap};

use relief_material::{ShadingMethod, VariantKey};

use crate::shader::ShaderSource;
use crate::variant::{texture_binding, variant_shader, vertex_buffer_layout};

/// Colour and depth formats every surface pipeline renders into.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TargetFormats {
    /// The colour attachment's format (an sRGB format, so shading happens in linear space).
    pub color: wgpu::TextureFormat,
    /// The depth attachment's format.
    pub depth: wgpu::TextureFormat,
}

/// Bind group layouts shared by all variants, plus one material layout per shading method that
/// holds only the textures that method samples.
pub struct BindLayouts {
    /// Group 0: per-frame camera and light.
    pub frame: wgpu::BindGroupLayout,
    /// Group 1: per-object transform, addressed with a dynamic offset.
    pub object: wgpu::BindGroupLayout,
    materials: HashMap<ShadingMethod, wgpu::BindGroupLayout>,
}

fn uniform_entry(binding: u32, dynamic: bool) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: dynamic,
            min_binding_size: None,
        },
        count: None,
    }
}

impl BindLayouts {
    /// Creates the layouts for every known method.
    pub fn new(device: &wgpu::Device) -> Self {
        let frame = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("frame layout"),
            entries: &[uniform_entry(0, false)],
        });
        let object = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("object layout"),
            entries: &[uniform_entry(0, true)],
        });
        let materials = ShadingMethod::ALL
            .iter()
            .map(|&method| {
                let mut entries = vec![
                    uniform_entry(0, false),
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                        count: None,
                    },
                ];
                entries.extend(method.texture_slots().iter().map(|&slot| {
                    wgpu::BindGroupLayoutEntry {
                        binding: texture_binding(slot),
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: true },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    }
                }));
                let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                    label: Some(&format!("material layout ({})", method.id())),
                    entries: &entries,
                });
                (method, layout)
            })
            .collect();
        Self {
            frame,
            object,
            materials,
        }
    }

    /// The material layout for `method`.
    pub fn material(&self, method: ShadingMethod) -> &wgpu::BindGroupLayout {
        // Every method was inserted in `new`, so the lookup cannot miss.
        &self.materials[&method]
    }
}

/// Render pipelines compiled on first use and cached by [`VariantKey`].
pub struct PipelineCache {
    module: wgpu::ShaderModule,
    formats: TargetFormats,
    pipelines: BTreeMap<VariantKey, wgpu::RenderPipeline>,
}

impl PipelineCache {
    /// Creates the shader module; `source` must already have passed [`crate::shader::validate`].
    pub fn new(device: &wgpu::Device, source: &ShaderSource, formats: TargetFormats) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some(&source.path.display().to_string()),
            source: wgpu::ShaderSource::Wgsl(source.text.as_str().into()),
        });
        Self {
            module,
            formats,
            pipelines: BTreeMap::new(),
        }
    }

    /// The formats the pipelines render into.
    pub fn formats(&self) -> TargetFormats {
        self.formats
    }

    /// Returns the pipeline for `key`, compiling it the first time it is asked for.
    pub fn get(
        &mut self,
        device: &wgpu::Device,
        layouts: &BindLayouts,
        key: VariantKey,
    ) -> &wgpu::RenderPipeline {
        let module = &self.module;
        let formats = self.formats;
        self.pipelines.entry(key).or_insert_with(|| {
            log::debug!("compiling pipeline variant {key:?}");
            create_pipeline(device, module, layouts, formats, key)
        })
    }

    /// The pipeline for `key` if [`get`](Self::get) compiled it already.
    pub fn compiled_pipeline(&self, key: VariantKey) -> Option<&wgpu::RenderPipeline> {
        self.pipelines.get(&key)
    }

    /// The variants compiled so far, in key order.
    pub fn compiled(&self) -> Vec<VariantKey> {
        self.pipelines.keys().copied().collect()
    }
}

fn create_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layouts: &BindLayouts,
    formats: TargetFormats,
    key: VariantKey,
) -> wgpu::RenderPipeline {
    let shader = variant_shader(key);
    let label = format!("surface {} / {:?}", key.method.id(), key.layout);
    let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(&label),
        bind_group_layouts: &[
            Some(&layouts.frame),
            Some(&layouts.object),
            Some(layouts.material(key.method)),
        ],
        immediate_size: 0,
    });
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&label),
        layout: Some(&layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(shader.vertex_entry),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            buffers: &[Some(vertex_buffer_layout(key.layout))],
        },
        primitive: wgpu::PrimitiveState {
            // Two-sided: OBJ scenes are often open (walls seen from behind); the shader turns
            // back-face normals towards the viewer.
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: formats.depth,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: wgpu::StencilState::default(),
            bias: wgpu::DepthBiasState::default(),
        }),
        multisample: wgpu::MultisampleState::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(shader.fragment_entry),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            targets: &[Some(wgpu::ColorTargetState {
                format: formats.color,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            })],
        }),
        multiview_mask: None,
        cache: None,
    })
}
