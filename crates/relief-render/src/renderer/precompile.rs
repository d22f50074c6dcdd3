//! Compiling a scene's pipelines when it loads: every variant its draws use and every
//! variant a method key can switch them to, so that switching never compiles or stalls.
//!
//! wgpu compiles a pipeline synchronously inside `create_render_pipeline` /
//! `create_compute_pipeline`, the driver's compiler included. The render pipelines are created on
//! several threads at once (`PipelineCache::prepare_parallel`);
//! `docs/benchmarks.md` has what that saves on lavapipe.

use relief_material::{Effects, ShadingMethod};

use crate::compute::raster::{Raster, RasterChoice};
use crate::core::formats::{Attributes, ShadedFormat};
use crate::core::gpu::GpuContext;
use crate::core::method::ShadingPath;
use crate::core::scene::{MaterialId, MeshId};
use crate::core::variant::VariantKey;
use crate::renderer::Renderer;

/// Which effect sets [`Renderer::switchable_variants`] covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EffectVariants {
    /// Each material's current effects only (what a method key can reach).
    Current,
    /// Each material's current effects and these (effects the app is about to give the
    /// materials that follow its settings).
    CurrentAnd(Effects),
    /// Every combination of effects too (what the overlay's effect toggles can reach): eight
    /// times the variants of the methods that take effects.
    All,
}

impl Renderer {
    /// Pipelines (render and compute) this renderer has created since it was made, shader
    /// reloads included. A frame that compiles nothing leaves it unchanged.
    pub fn pipeline_compiles(&self) -> usize {
        self.core.pipelines.compiles()
    }

    /// Whether marching loops leave as soon as a pixel has its hit on this adapter (not on
    /// lavapipe, where every pixel runs them to their bound).
    pub fn early_exit(&self) -> bool {
        self.core.pipelines.early_exit()
    }

    /// The variants the draws `(mesh, material)` use or can be switched to by a method key:
    /// every method of the table on each mesh's vertex layout, with each material's effects
    /// (masked by the method's row), or with every combination of effects, in key order.
    /// Unknown ids are skipped.
    pub fn switchable_variants(
        &self,
        draws: impl IntoIterator<Item = (MeshId, MaterialId)>,
        effects: EffectVariants,
    ) -> Vec<VariantKey> {
        let mut keys = Vec::new();
        for (mesh, material) in draws {
            let (Some(mesh), Some(material)) = (
                self.core.meshes.get(mesh.0),
                self.core.materials.get(material.0),
            ) else {
                continue;
            };
            let sets: Vec<Effects> = match effects {
                EffectVariants::Current => vec![material.effects],
                EffectVariants::CurrentAnd(extra) => vec![material.effects, extra],
                EffectVariants::All => every_effect_set(),
            };
            for &method in ShadingMethod::ALL {
                // A key for a method the material lacks maps for draws its fallback.
                let (method, _) =
                    crate::core::method::runnable(method, |slot| material.textures.has(slot));
                for &set in &sets {
                    keys.push(VariantKey::new(method, mesh.has_tangents).with_effects(set));
                }
            }
        }
        keys.sort();
        keys.dedup();
        keys
    }

    /// Compiles every pipeline `keys` draw with on the current shading path, as the first frame
    /// that drew them would: the surface pipelines (or, on the compute path, the G-buffer raster
    /// and the shading dispatch, and the blit into this renderer's format), and the shadow-map
    /// pipelines of keys that read one. Render pipelines are created on as many threads as the
    /// machine has cores. Returns how many pipelines were compiled (0 when all were).
    pub fn precompile(
        &mut self,
        gpu: &GpuContext,
        keys: impl IntoIterator<Item = VariantKey>,
    ) -> usize {
        let threads = std::thread::available_parallelism().map_or(1, usize::from);
        self.precompile_on(gpu, keys, threads)
    }

    /// [`precompile`](Self::precompile) with the render pipelines on at most `threads` threads
    /// (1: on this thread only).
    pub fn precompile_on(
        &mut self,
        gpu: &GpuContext,
        keys: impl IntoIterator<Item = VariantKey>,
        threads: usize,
    ) -> usize {
        let before = self.core.pipelines.compiles();
        let keys: Vec<VariantKey> = keys.into_iter().collect();
        let compute = |key: &VariantKey| self.path_of(key.method) == ShadingPath::Compute;
        let (computed, forward): (Vec<VariantKey>, Vec<VariantKey>) =
            keys.iter().partition(|key| compute(key));
        self.core
            .pipelines
            .prepare_parallel(&gpu.device, &self.core.layouts, &forward, threads);
        if !computed.is_empty() {
            // For the attributes the frames will use (a frame with a mesh past a storage
            // binding falls back to the G-buffer and compiles it then).
            self.core.pipelines.compute.attributes = self.runnable_attributes();
        }
        // For the result's format the frames will store (the lit colour of an 8-bit RGBA or BGRA
        // frame in its 8 bits, else floats), which copies into frames of its format
        // (`crate::compute::passes::copies_into`; offscreen targets take copies): only other formats need
        // the blit.
        let format = self.core.pipelines.formats().color;
        let shaded =
            ShadedFormat::for_frame(self.core.pipelines.output(), format, gpu.device.features());
        self.core.pipelines.compute.shaded = shaded;
        for &key in &computed {
            self.core
                .pipelines
                .prepare_compute(&gpu.device, &self.core.layouts, key);
        }
        // Both rasters where the compute raster may run: a frame takes the hardware pass when a
        // key switches a draw to a method drawn forward (the reference) or the frame outgrows
        // the compute raster (`crate::compute::raster`), and either switch must not compile.
        let rasters: &[Raster] = match self.compute.raster_choice {
            _ if self.core.pipelines.compute.attributes == Attributes::GBuffer => {
                &[Raster::Hardware]
            }
            RasterChoice::Hardware => &[Raster::Hardware],
            RasterChoice::Auto | RasterChoice::Compute => &[Raster::Hardware, Raster::Compute],
        };
        // Each way the hardware pass may cull: the eye moving into or out of a closed mesh's
        // bounds changes it without a key.
        let culls = [None, Some(wgpu::Face::Back), Some(wgpu::Face::Front)];
        for &key in &computed {
            for &raster in rasters {
                for cull in culls {
                    let (layouts, pipelines) = (&self.core.layouts, &mut self.core.pipelines);
                    pipelines.prepare_raster(&gpu.device, layouts, raster, (key.layout, cull));
                }
            }
        }
        if !computed.is_empty() && !shaded.copies_to(format) {
            self.core
                .pipelines
                .compute
                .prepare_blit(&gpu.device, format);
        }
        for key in keys.iter().filter(|key| key.uses_shadow_map()) {
            self.core
                .pipelines
                .prepare_shadow(&gpu.device, &self.core.layouts, *key);
        }
        self.core.pipelines.compiles() - before
    }
}

/// The eight combinations of the three effects.
fn every_effect_set() -> Vec<Effects> {
    (0..8u8)
        .map(|bits| Effects {
            self_shadow: bits & 1 != 0,
            silhouette: bits & 2 != 0,
            depth_offset: bits & 4 != 0,
        })
        .collect()
}
