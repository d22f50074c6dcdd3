//! The renderer's public API for what a scene is made of: meshes and materials (their upload,
//! parameters, effects and textures), what the GPU holds for them, and dropping a replaced
//! scene's resources.

use relief_material::{Material, MaterialTextures, ParallaxParams};
use relief_mesh::Mesh;

use crate::RenderError;
use crate::core::gpu::GpuContext;
use crate::core::material::{GpuMaterial, Specular};
use crate::core::mesh::GpuMesh;
use crate::core::scene::{MaterialId, MeshId};
use crate::core::texture::TextureShare;
use crate::core::variant::VariantKey;
use crate::renderer::{Renderer, ResourceRemap};

impl Renderer {
    /// Uploads a mesh's vertex and index buffers.
    pub fn add_mesh(&mut self, gpu: &GpuContext, mesh: &Mesh) -> MeshId {
        self.core.meshes.push(GpuMesh::upload(&gpu.device, mesh));
        MeshId(self.core.meshes.len() - 1)
    }

    /// Registers a material; its textures are decoded now and uploaded when a method first needs them.
    pub fn add_material(
        &mut self,
        gpu: &GpuContext,
        material: &Material,
        label: &str,
    ) -> Result<MaterialId, RenderError> {
        let textures = MaterialTextures::load(material, label)?;
        let id = self.add_material_textures(gpu, textures, material.params, Specular::default());
        self.set_effects(id, material.effects)?;
        Ok(id)
    }

    /// Registers already decoded textures with their parameters.
    pub fn add_material_textures(
        &mut self,
        gpu: &GpuContext,
        textures: MaterialTextures,
        params: ParallaxParams,
        specular: Specular,
    ) -> MaterialId {
        self.core.materials.push(GpuMaterial::new(
            &gpu.device,
            &gpu.queue,
            textures,
            params,
            specular,
        ));
        MaterialId(self.core.materials.len() - 1)
    }

    /// Changes a material's method parameters (non-finite values become 0, counts are clamped
    /// to the shader's loop bounds).
    pub fn set_parallax(
        &mut self,
        gpu: &GpuContext,
        material: MaterialId,
        params: ParallaxParams,
    ) -> Result<(), RenderError> {
        let entry = self
            .core
            .materials
            .get_mut(material.0)
            .ok_or(RenderError::UnknownMaterial(material.0))?;
        entry.set_params(&gpu.queue, params);
        Ok(())
    }

    /// Turns a material's effects on or off (self-shadowing, silhouettes, depth offset). Methods
    /// ignore the effects their row does not support; the variant key says which ran.
    pub fn set_effects(
        &mut self,
        material: MaterialId,
        effects: relief_material::Effects,
    ) -> Result<(), RenderError> {
        let entry = self
            .core
            .materials
            .get_mut(material.0)
            .ok_or(RenderError::UnknownMaterial(material.0))?;
        entry.effects = effects;
        Ok(())
    }

    /// A material's effects.
    pub fn effects(&self, material: MaterialId) -> Option<relief_material::Effects> {
        self.core
            .materials
            .get(material.0)
            .map(|entry| entry.effects)
    }

    /// A material's current parallax parameters.
    pub fn parallax(&self, material: MaterialId) -> Option<ParallaxParams> {
        self.core
            .materials
            .get(material.0)
            .map(|entry| entry.params)
    }

    /// A material's CPU textures as registered: which slots it has and their sizes (what
    /// `method = "auto"` needs to know which methods it can run and how fine its texels are).
    pub fn material_textures(
        &self,
        material: MaterialId,
    ) -> Option<&relief_material::MaterialTextures> {
        self.core
            .materials
            .get(material.0)
            .map(|entry| &entry.textures)
    }

    /// An uploaded mesh as it was given (the renderer keeps it for the reference's grid).
    pub fn mesh(&self, mesh: MeshId) -> Option<&Mesh> {
        self.core.meshes.get(mesh.0).map(|entry| entry.source())
    }

    /// The GPU buffers the loaded scene holds, by what they are and their bytes: each mesh's
    /// vertices and indices, and the object blocks (one 256-byte slot a draw, grown on demand).
    pub fn scene_buffers(&self) -> Vec<(String, u64)> {
        let mut buffers: Vec<(String, u64)> = self
            .core
            .meshes
            .iter()
            .map(|mesh| {
                (
                    format!("mesh {}: vertices and indices", mesh.name()),
                    mesh.vertices.size() + mesh.indices.size(),
                )
            })
            .collect();
        buffers.push(("object blocks".to_owned(), self.core.objects.buffer.size()));
        buffers
    }

    /// The compute path's per-frame buffers as the last frame on that path left them (grown on
    /// demand): the draws' entries, the tile lists, their counts and the dispatch sizes.
    pub fn compute_buffers(&self) -> Vec<(String, u64)> {
        let tiles = &self.compute.tiles;
        [
            ("compute draws", &tiles.draws),
            ("tile lists", &tiles.list),
            ("tile counts", &tiles.counts),
            ("tile dispatch sizes", &tiles.args),
        ]
        .into_iter()
        .map(|(name, buffer)| (name.to_owned(), buffer.size()))
        .collect()
    }

    /// The pipeline variants compiled so far.
    pub fn compiled_variants(&self) -> Vec<VariantKey> {
        self.core.pipelines.compiled()
    }

    /// The texture slots of `material` that are on the GPU.
    pub fn uploaded_textures(&self, material: MaterialId) -> Vec<relief_material::TextureSlot> {
        self.core
            .materials
            .get(material.0)
            .map(|entry| entry.gpu_textures.uploaded_slots())
            .unwrap_or_default()
    }

    /// The GPU memory of `material`'s own uploaded textures, per slot (bytes, all mip levels).
    pub fn texture_memory(&self, material: MaterialId) -> Vec<(relief_material::TextureSlot, u64)> {
        let Some(entry) = self.core.materials.get(material.0) else {
            return Vec::new();
        };
        entry
            .gpu_textures
            .uploaded_slots()
            .into_iter()
            .filter_map(|slot| {
                let image = entry.textures.image(slot)?;
                Some((
                    slot,
                    image.mips.iter().map(|level| level.len() as u64).sum(),
                ))
            })
            .collect()
    }

    /// The first material before `material` whose texture in `slot` is the same GPU texture
    /// (the same image, uploaded once and shared), if any.
    pub fn texture_shared_with(
        &self,
        material: MaterialId,
        slot: relief_material::TextureSlot,
    ) -> Option<MaterialId> {
        let own = self.core.materials.get(material.0)?;
        self.core.materials[..material.0]
            .iter()
            .position(|other| TextureShare::same(&other.gpu_textures, &own.gpu_textures, slot))
            .map(MaterialId)
    }

    /// The materials registered so far.
    pub fn material_ids(&self) -> Vec<MaterialId> {
        (0..self.core.materials.len()).map(MaterialId).collect()
    }

    /// Keeps only the meshes and materials listed and drops the rest (wgpu frees their buffers
    /// and textures once no submitted frame uses them), so replacing a scene does not leak the
    /// old one. The kept ones are renumbered: every id handed out before must go through the
    /// returned map, and an id that was not kept is gone. Pipelines are untouched.
    pub fn retain_resources(
        &mut self,
        meshes: &[MeshId],
        materials: &[MaterialId],
    ) -> ResourceRemap {
        fn compact<T>(items: &mut Vec<T>, keep: &[usize]) -> Vec<Option<usize>> {
            let mut map = vec![None; items.len()];
            let mut next = 0;
            let old = std::mem::take(items);
            for (index, item) in old.into_iter().enumerate() {
                if keep.contains(&index) {
                    map[index] = Some(next);
                    next += 1;
                    items.push(item);
                }
            }
            map
        }
        let mut mesh_keep: Vec<usize> = meshes.iter().map(|id| id.0).collect();
        mesh_keep.sort_unstable();
        mesh_keep.dedup();
        let mut material_keep: Vec<usize> = materials.iter().map(|id| id.0).collect();
        material_keep.sort_unstable();
        material_keep.dedup();
        ResourceRemap {
            meshes: compact(&mut self.core.meshes, &mesh_keep),
            materials: compact(&mut self.core.materials, &material_keep),
        }
    }

    /// How many textures (own images and neutral defaults) `material` has uploaded so far.
    pub fn texture_upload_count(&self, material: MaterialId) -> usize {
        self.core
            .materials
            .get(material.0)
            .map_or(0, |entry| entry.gpu_textures.upload_count())
    }

    /// Transient textures the frame graph has allocated since the renderer was made.
    pub fn transient_allocations(&self) -> usize {
        self.core.transients.allocations()
    }
}
