//! GPU materials: a material's textures (uploaded per slot on first use), its parameter blocks
//! and one bind group per method that samples it; the clamps every parameter goes through.

use std::collections::HashMap;

use relief_material::{Effects, MaterialTextures, ParallaxParams, ShadingMethod};

use crate::core::method::spec;
use crate::core::pipeline::BindLayouts;
use crate::core::texture::GpuTextures;
use crate::core::uniforms::{MaterialUniform, MethodUniform};
use crate::core::variant::{METHOD_PARAMS_BINDING, texture_binding};
use crate::names::{
    MAX_CONE_STEPS, MAX_INTENSITY, MAX_LAYERS, MAX_REFINE_STEPS, MAX_SCALE, MAX_SHADOW_STEPS,
    MAX_SPECULAR_EXPONENT, MIN_VIEW_COS, clamp_finite,
};

/// Specular look of a surface; an OBJ material's `Ns` exponent feeds `exponent`. Uploads clamp
/// the exponent to `[1, 1e4]` and the strength to `[0, 1e3]` (`uniforms::MAX_SPECULAR_EXPONENT`,
/// `uniforms::MAX_INTENSITY`).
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

/// A method's bind group and its parameter block.
struct MethodBinding {
    uniform: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
}

/// A material's GPU side: its textures (uploaded per slot on first use), its colour uniform, and
/// per shading method used so far a parameter block and a bind group.
pub(crate) struct GpuMaterial {
    pub(crate) textures: MaterialTextures,
    pub(crate) gpu_textures: GpuTextures,
    pub(crate) params: ParallaxParams,
    pub(crate) effects: Effects,
    uniform: wgpu::Buffer,
    methods: HashMap<ShadingMethod, MethodBinding>,
}

/// The material parameters every GPU block and CPU decision (grid density, shadow bounds) uses.
///
/// Non-finite values come from broken sliders, files or divisions upstream, not from anyone
/// asking for an infinitely deep relief, so they are replaced by the neutral value (`s = 0`,
/// `b = 0`: a flat face, as [`crate::Renderer::set_parallax`] documents); finite values out of
/// range are requests, clamped to the nearest allowed value:
///
/// - `scale`, `bias`: NaN or ±∞ → 0 (an unset bias stays unset: the method's default follows
///   from the sanitised scale), subnormal → 0, clamped to ±[`MAX_SCALE`].
/// - `min_layers`, `max_layers`: clamped to `[1, MAX_LAYERS]`.
/// - `refine_steps`: at most [`MAX_REFINE_STEPS`].
/// - `cone_steps`: `[1, MAX_CONE_STEPS]`; `shadow_steps`: `[1, MAX_SHADOW_STEPS]`.
/// - `grid_density`: NaN, ±∞, ≤ 0 or subnormal → 1 (one quad per texel), above 4 → 4.
pub(crate) fn sanitize(params: ParallaxParams) -> ParallaxParams {
    let depth = |value: f32| {
        if value.is_finite() {
            clamp_finite(value, 0.0, -MAX_SCALE, MAX_SCALE)
        } else {
            0.0
        }
    };
    ParallaxParams {
        scale: depth(params.scale),
        bias: params.bias.map(depth),
        min_layers: params.min_layers.clamp(1, MAX_LAYERS),
        max_layers: params.max_layers.clamp(1, MAX_LAYERS),
        refine_steps: params.refine_steps.min(MAX_REFINE_STEPS),
        cone_steps: params.cone_steps.clamp(1, MAX_CONE_STEPS),
        shadow_steps: params.shadow_steps.clamp(1, MAX_SHADOW_STEPS),
        grid_density: if params.grid_density.is_normal() && params.grid_density > 0.0 {
            params.grid_density.min(4.0)
        } else {
            1.0
        },
    }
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
        let colour = MaterialUniform::new([1.0; 4], specular);
        queue.write_buffer(&uniform, 0, bytemuck::bytes_of(&colour));
        Self {
            textures,
            gpu_textures: GpuTextures::default(),
            params: sanitize(params),
            effects: Effects::NONE,
            uniform,
            methods: HashMap::new(),
        }
    }

    pub(crate) fn set_params(&mut self, queue: &wgpu::Queue, params: ParallaxParams) {
        self.params = sanitize(params);
        for (&method, binding) in &self.methods {
            let block = MethodUniform::new(method, &self.params);
            queue.write_buffer(&binding.uniform, 0, bytemuck::bytes_of(&block));
        }
    }

    /// Uploads the textures `method` samples (only those) and builds its bind group once.
    pub(crate) fn prepare(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        layouts: &BindLayouts,
        sampler: &wgpu::Sampler,
        method: ShadingMethod,
        share: &mut crate::core::texture::TextureShare,
    ) {
        if self.methods.contains_key(&method) {
            return;
        }
        let views: Vec<_> = spec(method)
            .textures
            .iter()
            .map(|&slot| {
                let view = self
                    .gpu_textures
                    .get(&self.textures, slot, (device, queue), share)
                    .view
                    .clone();
                (slot, view)
            })
            .collect();
        let uniform = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("method params ({})", method.id())),
            size: std::mem::size_of::<MethodUniform>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        queue.write_buffer(
            &uniform,
            0,
            bytemuck::bytes_of(&MethodUniform::new(method, &self.params)),
        );
        let mut entries = vec![
            wgpu::BindGroupEntry {
                binding: 0,
                resource: self.uniform.as_entire_binding(),
            },
            wgpu::BindGroupEntry {
                binding: 1,
                resource: wgpu::BindingResource::Sampler(sampler),
            },
            wgpu::BindGroupEntry {
                binding: METHOD_PARAMS_BINDING,
                resource: uniform.as_entire_binding(),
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
        self.methods.insert(
            method,
            MethodBinding {
                uniform,
                bind_group,
            },
        );
    }

    pub(crate) fn bind_group(&self, method: ShadingMethod) -> Option<&wgpu::BindGroup> {
        self.methods.get(&method).map(|binding| &binding.bind_group)
    }

    /// The height map's size in texels (1 × 1 without one): the compare views' error unit.
    pub(crate) fn height_size(&self) -> (u32, u32) {
        self.textures
            .image(relief_material::TextureSlot::Height)
            .map_or((1, 1), |image| (image.width, image.height))
    }

    /// The widest side of the height map, for the reference grid's density (1 without one).
    pub(crate) fn height_texels(&self) -> u32 {
        self.textures
            .image(relief_material::TextureSlot::Height)
            .map_or(1, |image| image.width.max(image.height))
    }
}
impl MaterialUniform {
    /// The per-material colour block, every value finite.
    ///
    /// - `base_color` rgb: NaN → 1 (the albedo texture's own colour), subnormal → 0, clamped to
    ///   `[0, MAX_INTENSITY]`; alpha: NaN → 1, clamped to `[0, 1]`.
    /// - `specular.x` (exponent): NaN → 32 ([`Specular::default`]), clamped to
    ///   `[1, MAX_SPECULAR_EXPONENT]` (the shader takes `max(x, 1)` too, so OBJ's `Ns 0` is 1).
    /// - `specular.y` (strength): NaN → 0 (no highlight), subnormal → 0, clamped to
    ///   `[0, MAX_INTENSITY]`.
    pub fn new(base_color: [f32; 4], specular: Specular) -> Self {
        let [r, g, b, a] = base_color;
        let channel = |x: f32| clamp_finite(x, 1.0, 0.0, MAX_INTENSITY);
        Self {
            base_color: [
                channel(r),
                channel(g),
                channel(b),
                clamp_finite(a, 1.0, 0.0, 1.0),
            ],
            specular: [
                clamp_finite(
                    specular.exponent,
                    Specular::default().exponent,
                    1.0,
                    MAX_SPECULAR_EXPONENT,
                ),
                clamp_finite(specular.strength, 0.0, 0.0, MAX_INTENSITY),
                0.0,
                0.0,
            ],
        }
    }
}

impl MethodUniform {
    /// The parameter block of `method`, from `params` through [`sanitize`], so every value is
    /// finite and every count within its loop bound (`sanitize` lists the clamps: `s` and `b`
    /// non-finite → 0 and clamped to ±[`MAX_SCALE`], layers to `[1, MAX_LAYERS]`, refinement to
    /// `[0, MAX_REFINE_STEPS]`, cone and shadow steps to `[1, MAX_CONE_STEPS]` and
    /// `[1, MAX_SHADOW_STEPS]`). An unset bias takes the method's default from the sanitised
    /// scale; the grazing guard is always [`MIN_VIEW_COS`].
    pub fn new(method: ShadingMethod, params: &ParallaxParams) -> Self {
        let params = sanitize(*params);
        Self {
            scale: params.scale,
            bias: spec(method).bias(&params),
            min_layers: params.min_layers,
            max_layers: params.max_layers,
            refine_steps: params.refine_steps,
            min_view_cos: MIN_VIEW_COS,
            cone_steps: params.cone_steps,
            shadow_steps: params.shadow_steps,
        }
    }
}
