use std::ops::Range;

use relief_mesh::Mesh;
use wgpu::util::DeviceExt;

/// A mesh's vertex and index buffers on the GPU.
pub(crate) struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) submeshes: Vec<Range<u32>>,
    pub(crate) has_tangents: bool,
}

impl GpuMesh {
    pub(crate) fn upload(device: &wgpu::Device, mesh: &Mesh) -> Self {
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} vertices", mesh.name)),
            contents: bytemuck::cast_slice(&mesh.vertices),
            usage: wgpu::BufferUsages::VERTEX,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} indices", mesh.name)),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX,
        });
        let whole = 0..mesh.indices.len() as u32;
        let submeshes = if mesh.submeshes.is_empty() {
            std::iter::once(whole).collect()
        } else {
            mesh.submeshes
                .iter()
                .map(|submesh| submesh.indices.clone())
                .collect()
        };
        Self {
            vertices,
            indices,
            submeshes,
            has_tangents: mesh.has_tangents,
        }
    }
}
