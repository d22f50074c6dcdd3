//! GPU meshes: a [`relief_mesh::Mesh`]'s vertex and index buffers, its UV extent and bounds, and
//! (made on first use) the reference's displaced-grid instances and their index patterns.

use std::ops::Range;

use relief_mesh::Mesh;
use relief_mesh::displace::{DisplacedGrid, UvExtent, displaced_grid, uv_extent};
use wgpu::util::DeviceExt;

/// A mesh's vertex and index buffers on the GPU, and (built the first time the reference draws
/// it) its displaced-grid instances.
pub(crate) struct GpuMesh {
    pub(crate) vertices: wgpu::Buffer,
    pub(crate) indices: wgpu::Buffer,
    pub(crate) submeshes: Vec<Range<u32>>,
    /// Whether the mesh has a tangent frame the shaders can use: it says it has tangents and at
    /// least one of them is usable ([`usable_tangent`]). A mesh whose tangents are all unusable is
    /// treated as having none, so methods that need a frame degrade to flat and the frame report
    /// says so, instead of shading with the shader's arbitrary per-pixel fallback frame.
    pub(crate) has_tangents: bool,
    /// UV length and bounds, for depth offsets and silhouettes of every method.
    pub(crate) uv: UvExtent,
    /// Object-space bounds of the vertex positions (finite ones), for the light's frustum.
    pub(crate) bounds: (glam::Vec3, glam::Vec3),
    /// Whether the surface is closed (`Mesh::is_closed`): seen from outside its bounds, its back
    /// faces need no shading.
    pub(crate) closed: bool,
    source: Mesh,
    pub(crate) grid: Option<GpuGrid>,
}

/// The reference's instance buffers of one mesh.
pub(crate) struct GpuGrid {
    pub(crate) data: DisplacedGrid,
    pub(crate) triangles: wgpu::Buffer,
    pub(crate) seams: Option<wgpu::Buffer>,
    pub(crate) caps: Option<wgpu::Buffer>,
}

impl GpuMesh {
    /// The mesh's name (its OBJ object or the built-in shape).
    pub(crate) fn name(&self) -> &str {
        &self.source.name
    }

    pub(crate) fn upload(device: &wgpu::Device, mesh: &Mesh) -> Self {
        let vertices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} vertices", mesh.name)),
            contents: bytemuck::cast_slice(&mesh.vertices),
            // Storage too: the visibility buffer's compute pass fetches each pixel's triangle.
            usage: wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::STORAGE,
        });
        let indices = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
            label: Some(&format!("{} indices", mesh.name)),
            contents: bytemuck::cast_slice(&mesh.indices),
            usage: wgpu::BufferUsages::INDEX | wgpu::BufferUsages::STORAGE,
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
            has_tangents: has_usable_tangents(mesh),
            uv: uv_extent(mesh),
            bounds: position_bounds(mesh),
            closed: mesh.is_closed(),
            source: mesh.clone(),
            grid: None,
        }
    }

    /// The mesh as it was uploaded.
    pub(crate) fn source(&self) -> &Mesh {
        &self.source
    }

    /// The index ranges a draw of `submesh` covers (every submesh for `None`; nothing for an
    /// index the mesh lacks).
    pub(crate) fn index_ranges(&self, submesh: Option<usize>) -> Vec<Range<u32>> {
        match submesh {
            Some(index) => self.submeshes.get(index).into_iter().cloned().collect(),
            None => self.submeshes.clone(),
        }
    }

    /// The displaced-grid instances, built and uploaded on first use.
    pub(crate) fn grid(&mut self, device: &wgpu::Device) -> &GpuGrid {
        let source = &self.source;
        self.grid.get_or_insert_with(|| {
            let data = displaced_grid(source);
            let triangles = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("{} reference triangles", source.name)),
                contents: bytemuck::cast_slice(&data.triangles),
                usage: wgpu::BufferUsages::VERTEX,
            });
            let seams = (!data.seams.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{} reference seams", source.name)),
                    contents: bytemuck::cast_slice(&data.seams),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            });
            let caps = (!data.caps.is_empty()).then(|| {
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some(&format!("{} reference caps", source.name)),
                    contents: bytemuck::cast_slice(&data.caps),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            });
            GpuGrid {
                data,
                triangles,
                seams,
                caps,
            }
        })
    }
}

/// Whether a vertex tangent can span a frame: finite (handedness included), with a squared
/// length in `(1e-20, 1e30)`: the shader's `safe_normalize` bounds, outside which it substitutes
/// its fallback tangent anyway.
pub(crate) fn usable_tangent(tangent: [f32; 4]) -> bool {
    let [x, y, z, _] = tangent;
    let length_squared = x * x + y * y + z * z;
    tangent.iter().all(|c| c.is_finite()) && length_squared > 1e-20 && length_squared < 1e30
}

/// Whether `mesh` claims tangents and any vertex has a usable one. Meshes with some bad tangents
/// keep the frame: the shader's per-pixel fallback covers those vertices' neighbourhoods.
fn has_usable_tangents(mesh: &Mesh) -> bool {
    if !mesh.has_tangents {
        return false;
    }
    let usable = mesh.vertices.iter().any(|v| usable_tangent(v.tangent));
    if !usable && !mesh.vertices.is_empty() {
        log::warn!(
            "mesh {:?}: every tangent is zero or non-finite; methods that need a tangent frame draw it flat",
            mesh.name
        );
    }
    usable || mesh.vertices.is_empty()
}

fn position_bounds(mesh: &Mesh) -> (glam::Vec3, glam::Vec3) {
    let finite = mesh
        .vertices
        .iter()
        .map(|v| glam::Vec3::from_array(v.position))
        .filter(|p| p.is_finite());
    let (min, max) = finite.fold(
        (
            glam::Vec3::splat(f32::INFINITY),
            glam::Vec3::splat(f32::NEG_INFINITY),
        ),
        |(min, max), p| (min.min(p), max.max(p)),
    );
    if min.cmple(max).all() {
        (min, max)
    } else {
        (glam::Vec3::ZERO, glam::Vec3::ZERO)
    }
}

/// The shared index patterns of one grid step count.
pub(crate) struct GridPattern {
    pub(crate) grid: wgpu::Buffer,
    pub(crate) grid_len: u32,
    pub(crate) seam: wgpu::Buffer,
    pub(crate) seam_len: u32,
}

impl GridPattern {
    pub(crate) fn new(device: &wgpu::Device, steps: u32) -> Self {
        let grid = relief_mesh::displace::grid_pattern(steps);
        let seam = relief_mesh::displace::seam_pattern(steps);
        Self {
            grid: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("grid pattern {steps}")),
                contents: bytemuck::cast_slice(&grid),
                usage: wgpu::BufferUsages::INDEX,
            }),
            grid_len: grid.len() as u32,
            seam: device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(&format!("seam pattern {steps}")),
                contents: bytemuck::cast_slice(&seam),
                usage: wgpu::BufferUsages::INDEX,
            }),
            seam_len: seam.len() as u32,
        }
    }
}

/// The one range holding `ranges` (a draw's submeshes). A mesh's submeshes cover its index list
/// (`relief_mesh::Mesh::submeshes`), so a draw of every submesh is the whole list and a draw of
/// one is its range: the span holds no index the draw does not draw.
pub(crate) fn index_span(ranges: &[std::ops::Range<u32>]) -> Option<std::ops::Range<u32>> {
    let start = ranges.iter().map(|r| r.start).min()?;
    let end = ranges.iter().map(|r| r.end).max()?;
    Some(start..end)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_and_non_finite_tangents_are_unusable() {
        assert!(usable_tangent([1.0, 0.0, 0.0, 1.0]));
        assert!(usable_tangent([1.0, 0.0, 0.0, -1.0]));
        assert!(usable_tangent([1e-9, 0.0, 0.0, 1.0]));
        for bad in [
            [0.0; 4],
            [0.0, 0.0, 0.0, 1.0],
            [f32::NAN; 4],
            [1.0, f32::NAN, 0.0, 1.0],
            [f32::INFINITY, 0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0, f32::NAN],
            [1e-30, 0.0, 0.0, 1.0],
            [3e19, 3e19, 0.0, 1.0],
        ] {
            assert!(!usable_tangent(bad), "{bad:?}");
        }
    }

    #[test]
    fn a_mesh_is_without_tangents_only_when_all_of_them_are_unusable() {
        let mut mesh = relief_mesh::shapes::plane(1.0);
        assert!(mesh.has_tangents && has_usable_tangents(&mesh));
        mesh.vertices[0].tangent = [f32::NAN; 4];
        assert!(
            has_usable_tangents(&mesh),
            "one bad tangent keeps the frame"
        );
        for tangent in [[0.0; 4], [f32::NAN; 4]] {
            for vertex in &mut mesh.vertices {
                vertex.tangent = tangent;
            }
            assert!(!has_usable_tangents(&mesh), "{tangent:?}");
        }
        mesh.has_tangents = false;
        mesh.vertices[0].tangent = [1.0, 0.0, 0.0, 1.0];
        assert!(
            !has_usable_tangents(&mesh),
            "the mesh's own flag is respected"
        );
    }
}
