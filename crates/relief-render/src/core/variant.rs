//! Pipeline variants: the key that names one, and what a key means to the shader (entry points,
//! vertex buffers, bindings). Everything here follows from the method table (`method.rs`).

use relief_material::{Effects, ShadingMethod, TextureSlot};
use relief_mesh::Vertex;

use crate::core::method::{VertexStage, spec};

/// The vertex attributes a mesh provides to the pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VertexLayout {
    /// Position, normal and UV: enough for flat shading.
    PositionNormalUv,
    /// Position, normal, UV and a tangent with its handedness in `w`.
    PositionNormalUvTangent,
}

/// Names one render-pipeline variant. Pipelines are compiled lazily and cached by this key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VariantKey {
    /// The shading method the pipeline implements.
    pub method: ShadingMethod,
    /// The vertex layout the pipeline consumes.
    pub layout: VertexLayout,
    /// The material's effects the method supports (always masked by its row).
    pub effects: Effects,
}

impl VariantKey {
    /// Builds the key for drawing a mesh with `method`.
    ///
    /// A method that needs a tangent frame cannot run on a mesh without one; such a mesh is drawn
    /// flat instead, and [`VariantKey::degraded_from`] tells the caller it happened so it can say so.
    pub fn new(method: ShadingMethod, mesh_has_tangents: bool) -> Self {
        if mesh_has_tangents {
            Self {
                method,
                layout: VertexLayout::PositionNormalUvTangent,
                effects: Effects::NONE,
            }
        } else if spec(method).needs_tangents() {
            Self {
                method: ShadingMethod::Flat,
                layout: VertexLayout::PositionNormalUv,
                effects: Effects::NONE,
            }
        } else {
            Self {
                method,
                layout: VertexLayout::PositionNormalUv,
                effects: Effects::NONE,
            }
        }
    }

    /// The same key with a material's `effects`, keeping only those the method's row supports.
    #[must_use]
    pub fn with_effects(mut self, effects: Effects) -> Self {
        self.effects = effects.masked(spec(self.method).effects);
        self
    }

    /// Every key [`VariantKey::new`] can produce without effects, and each with all the effects
    /// its method supports, in key order: enough to compile every shader path once.
    pub fn all() -> Vec<Self> {
        let mut keys: Vec<Self> = ShadingMethod::ALL
            .iter()
            .flat_map(|&method| {
                [
                    Self::new(method, true),
                    Self::new(method, false),
                    Self::new(method, true).with_effects(Effects::ALL),
                ]
            })
            .collect();
        keys.sort();
        keys.dedup();
        keys
    }

    /// Whether the variant reads the shadow map (group 3): real geometry with self-shadowing.
    pub fn uses_shadow_map(self) -> bool {
        self.effects.self_shadow && spec(self.method).vertex == VertexStage::DisplacedGrid
    }

    /// Returns the requested method when this key had to fall back to a simpler one.
    pub fn degraded_from(self, requested: ShadingMethod) -> Option<ShadingMethod> {
        (self.method != requested).then_some(requested)
    }

    /// The draws this variant makes per mesh: the surface, or the reference's grid and seams.
    pub fn parts(self) -> &'static [DrawPart] {
        match spec(self.method).vertex {
            VertexStage::Surface => &[DrawPart::Surface],
            VertexStage::DisplacedGrid => &[DrawPart::Grid, DrawPart::Seam, DrawPart::Cap],
        }
    }

    /// Whether its draws may drop their back faces where their mesh is closed and the eye
    /// outside it: it draws the mesh's own surface, and no silhouette cuts a notch that would
    /// show the inside. Such a variant also gets a pipeline whose rasteriser culls back faces.
    pub fn may_cull(self) -> bool {
        spec(self.method).vertex == VertexStage::Surface && !self.effects.silhouette
    }
}

/// One draw of a variant: which vertex entry point and vertex buffers it uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum DrawPart {
    /// The mesh's own triangles.
    Surface,
    /// The displaced grid, one instance per triangle.
    Grid,
    /// The seam strips, one instance per split edge.
    Seam,
    /// The corner caps, one triangle per instance where three or more split vertices meet.
    Cap,
}

/// What a renderer's fragment stage writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FragmentOutput {
    /// The lit colour.
    Shaded,
    /// The probe record: UV, height estimate, coverage (a float target).
    Probe,
    /// The method's loop iterations per pixel (a float target): R = steps, G = light
    /// visibility, A = coverage.
    Steps,
}

impl FragmentOutput {
    /// The fragment entry point for `key`: shaded variants with a depth offset write depth.
    pub fn entry(self, key: VariantKey) -> &'static str {
        match self {
            Self::Shaded if key.effects.depth_offset => "fs_shade_depth",
            Self::Shaded => "fs_shade",
            Self::Probe => "fs_probe",
            Self::Steps => "fs_steps",
        }
    }
}

/// The vertex entry point of `part` for a key.
pub fn vertex_entry(key: VariantKey, part: DrawPart) -> &'static str {
    match (part, key.layout) {
        (DrawPart::Surface, VertexLayout::PositionNormalUv) => "vs_surface",
        (DrawPart::Surface, VertexLayout::PositionNormalUvTangent) => "vs_surface_tangent",
        (DrawPart::Grid, _) => "vs_grid",
        (DrawPart::Seam, _) => "vs_seam",
        (DrawPart::Cap, _) => "vs_cap",
    }
}

/// The binding index of each material texture in group 2 (`shaders/prelude.wgsl`).
pub fn texture_binding(slot: TextureSlot) -> u32 {
    match slot {
        TextureSlot::Albedo => 2,
        TextureSlot::Normal => 3,
        TextureSlot::Height => 4,
        TextureSlot::Cone => 6,
        TextureSlot::Pyramid => 7,
    }
}

/// The binding of the method's parameter block in group 2.
pub const METHOD_PARAMS_BINDING: u32 = 5;

const POSITION_NORMAL_UV: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
const POSITION_NORMAL_UV_TANGENT: [wgpu::VertexAttribute; 4] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4];
const VERTEX_SIZE: u64 = std::mem::size_of::<Vertex>() as u64;
const TRIANGLE_INSTANCE: [wgpu::VertexAttribute; 12] = instance_attributes::<12>();
const SEAM_INSTANCE: [wgpu::VertexAttribute; 16] = instance_attributes::<16>();

/// `N / 4` whole vertices as consecutive attributes (position, normal, uv, tangent each).
const fn instance_attributes<const N: usize>() -> [wgpu::VertexAttribute; N] {
    let formats = [
        wgpu::VertexFormat::Float32x3,
        wgpu::VertexFormat::Float32x3,
        wgpu::VertexFormat::Float32x2,
        wgpu::VertexFormat::Float32x4,
    ];
    let offsets = [
        std::mem::offset_of!(Vertex, position) as u64,
        std::mem::offset_of!(Vertex, normal) as u64,
        std::mem::offset_of!(Vertex, uv) as u64,
        std::mem::offset_of!(Vertex, tangent) as u64,
    ];
    let mut attributes = [wgpu::VertexAttribute {
        format: wgpu::VertexFormat::Float32,
        offset: 0,
        shader_location: 0,
    }; N];
    let mut i = 0;
    while i < N {
        attributes[i] = wgpu::VertexAttribute {
            format: formats[i % 4],
            offset: (i / 4) as u64 * VERTEX_SIZE + offsets[i % 4],
            shader_location: i as u32,
        };
        i += 1;
    }
    attributes
}

/// The vertex buffer layout `part` of `key` reads: the mesh's interleaved [`Vertex`] buffer for
/// surfaces (the layout without tangents simply does not fetch them), instance buffers of whole
/// vertices for the reference's grid, seams and caps.
pub fn vertex_buffer_layout(key: VariantKey, part: DrawPart) -> wgpu::VertexBufferLayout<'static> {
    let (stride, step_mode, attributes): (u64, _, &'static [wgpu::VertexAttribute]) = match part {
        DrawPart::Surface => (
            VERTEX_SIZE,
            wgpu::VertexStepMode::Vertex,
            match key.layout {
                VertexLayout::PositionNormalUv => &POSITION_NORMAL_UV,
                VertexLayout::PositionNormalUvTangent => &POSITION_NORMAL_UV_TANGENT,
            },
        ),
        DrawPart::Grid | DrawPart::Cap => (
            3 * VERTEX_SIZE,
            wgpu::VertexStepMode::Instance,
            &TRIANGLE_INSTANCE,
        ),
        DrawPart::Seam => (
            4 * VERTEX_SIZE,
            wgpu::VertexStepMode::Instance,
            &SEAM_INSTANCE,
        ),
    };
    wgpu::VertexBufferLayout {
        array_stride: stride,
        step_mode,
        attributes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_without_tangents_degrades_to_flat() {
        let key = VariantKey::new(ShadingMethod::Relief, false);
        assert_eq!(key.method, ShadingMethod::Flat);
        assert_eq!(key.layout, VertexLayout::PositionNormalUv);
        assert_eq!(
            key.degraded_from(ShadingMethod::Relief),
            Some(ShadingMethod::Relief)
        );
        assert_eq!(
            VariantKey::new(ShadingMethod::Flat, true).degraded_from(ShadingMethod::Flat),
            None
        );
    }

    #[test]
    fn vertex_layouts_match_the_mesh_vertex() {
        let key = VariantKey::new(ShadingMethod::Reference, true);
        let layout = vertex_buffer_layout(key, DrawPart::Surface);
        assert_eq!(layout.array_stride, 48);
        assert_eq!(
            layout.attributes[3].offset,
            std::mem::offset_of!(Vertex, tangent) as u64
        );
        let seam = vertex_buffer_layout(key, DrawPart::Seam);
        assert_eq!(seam.array_stride, 192);
        assert_eq!(
            seam.attributes[14].offset,
            3 * 48 + std::mem::offset_of!(Vertex, uv) as u64
        );
        assert_eq!(seam.attributes[14].shader_location, 14);
        assert_eq!(key.parts(), [DrawPart::Grid, DrawPart::Seam, DrawPart::Cap]);
    }
}
