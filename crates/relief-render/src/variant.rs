//! The table from pipeline-variant keys to shader entry points and vertex layouts.

use relief_material::{ShadingMethod, TextureSlot, VariantKey, VertexLayout};
use relief_mesh::Vertex;

/// What a [`VariantKey`] means to the shader: entry points and the vertex attributes they read.
///
/// This is the one table that maps key bits to shader settings; every entry point it names lives
/// in `shaders/surface.wgsl`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VariantShader {
    /// Vertex entry point for the key's vertex layout.
    pub vertex_entry: &'static str,
    /// Fragment entry point for the key's shading method.
    pub fragment_entry: &'static str,
}

/// Looks up the shader entry points for `key`.
pub fn variant_shader(key: VariantKey) -> VariantShader {
    let vertex_entry = match key.layout {
        VertexLayout::PositionNormalUv => "vs_position_normal_uv",
        VertexLayout::PositionNormalUvTangent => "vs_position_normal_uv_tangent",
    };
    let fragment_entry = match key.method {
        ShadingMethod::Flat => "fs_flat",
        ShadingMethod::NormalMapped => "fs_normal_mapped",
        ShadingMethod::ParallaxOffset => "fs_parallax_offset",
    };
    VariantShader {
        vertex_entry,
        fragment_entry,
    }
}

/// The binding index of each material texture in group 2 (`shaders/surface.wgsl`).
pub fn texture_binding(slot: TextureSlot) -> u32 {
    match slot {
        TextureSlot::Albedo => 2,
        TextureSlot::Normal => 3,
        TextureSlot::Height => 4,
    }
}

const POSITION_NORMAL_UV: [wgpu::VertexAttribute; 3] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
const POSITION_NORMAL_UV_TANGENT: [wgpu::VertexAttribute; 4] =
    wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2, 3 => Float32x4];

/// The vertex buffer layout for `layout`. Both read the same interleaved [`Vertex`] buffer; the
/// layout without tangents simply does not fetch them.
pub fn vertex_buffer_layout(layout: VertexLayout) -> wgpu::VertexBufferLayout<'static> {
    let attributes: &'static [wgpu::VertexAttribute] = match layout {
        VertexLayout::PositionNormalUv => &POSITION_NORMAL_UV,
        VertexLayout::PositionNormalUvTangent => &POSITION_NORMAL_UV_TANGENT,
    };
    wgpu::VertexBufferLayout {
        array_stride: std::mem::size_of::<Vertex>() as wgpu::BufferAddress,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_method_has_its_own_fragment_entry() {
        let entries: std::collections::HashSet<_> = ShadingMethod::ALL
            .iter()
            .map(|&m| variant_shader(VariantKey::new(m, true)).fragment_entry)
            .collect();
        assert_eq!(entries.len(), ShadingMethod::ALL.len());
    }

    #[test]
    fn vertex_layout_matches_the_mesh_vertex() {
        let layout = vertex_buffer_layout(VertexLayout::PositionNormalUvTangent);
        assert_eq!(layout.array_stride, 48);
        let tangent = layout.attributes[3];
        assert_eq!(tangent.offset, std::mem::offset_of!(Vertex, tangent) as u64);
        assert_eq!(
            layout.attributes[2].offset,
            std::mem::offset_of!(Vertex, uv) as u64
        );
    }
}
