use std::collections::HashMap;

use relief_material::{MaterialTextures, ParallaxParams, ShadingMethod};

use crate::pipeline::BindLayouts;
use crate::uniforms::MaterialUniform;
use crate::variant::texture_binding;

/// Specular look of a surface; an OBJ material's `Ns` exponent feeds `exponent`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Specular {
    /// Blinn-Phong exponent.
    pub exponent: f32,
    /// Multiplier of the light colour in the highlight.
    pub strength: f32,
}

impl Default for Specular {
    fn default() -> Self {
        Self {
            exponent: 32.0,
            strength: 0.25,
        }
    }
}

/// A material's GPU side: its parameter buffer and one bind group per shading method used so far.
pub(crate) struct GpuMaterial {
    pub(crate) textures: MaterialTextures,
    pub(crate) params: ParallaxParams,
    specular: Specular,
    uniform: wgpu::Buffer,
    bind_groups: HashMap<ShadingMethod, wgpu::BindGroup>,
}

impl GpuMaterial {
    pub(crate) fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        textures: MaterialTextures,
        params: ParallaxParams,
        specular: Specular,
    ) -> Self {
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("material params"),
            size: std::mem::size_of::<MaterialUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let material = Self {
            textures,
            params,
            specular,
            uniform,
            bind_groups: HashMap::new(),
        };
        material.write_params(queue);
        material
    }

    pub(crate) fn set_params(&mut self, queue: &wgpu::Queue, params: ParallaxParams) {
        // Non-finite sliders or files must not reach the shader, where they would blank the surface.
        let sanitize = |value: f32| if value.is_finite() { value } else { 0.0 };
        self.params = ParallaxParams {
            scale: sanitize(params.scale),
            bias: sanitize(params.bias),
        };
        self.write_params(queue);
    }

    fn write_params(&self, queue: &wgpu::Queue) {
        let uniform = MaterialUniform {
            base_color: [1.0, 1.0, 1.0, 1.0],
            parallax_and_specular: [
                self.params.scale,
                self.params.bias,
                self.specular.exponent,
                self.specular.strength,
            ],
        };
        queue.write_buffer(&self.uniform, 0, bytemuck::bytes_of(&uniform));
    }

    /// Uploads the textures `method` samples (only those) and builds its bind group once.
    pub(crate) fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &BindLayouts,
        sampler: &wgpu::Sampler,
        method: ShadingMethod,
    ) {
        if self.bind_groups.contains_key(&method) {
            return;
        }
        let slots = method.texture_slots();
        let views: Vec<_> = slots
            .iter()
            .map(|&slot| {
                (
                    slot,
                    self.textures
                        .gpu_or_default(slot, device, queue)
                        .view
                        .clone(),
                )
            })
            .collect();
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
        ];
        entries.extend(views.iter().map(|(slot, view)| wgpu::BindGroupEntry {
            binding: texture_binding(*slot),
            resource: wgpu::BindingResource::TextureView(view),
        }));
        let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(&format!("material ({})", method.id())),
            layout: layouts.material(method),
            entries: &entries,
        });
        self.bind_groups.insert(method, bind_group);
    }

    pub(crate) fn bind_group(&self, method: ShadingMethod) -> Option<&wgpu::BindGroup> {
        self.bind_groups.get(&method)
    }
}
