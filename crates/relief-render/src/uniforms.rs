//! CPU mirrors of the uniform structs in `shaders/surface.wgsl`; field order and padding match.

use bytemuck::{Pod, Zeroable};
use glam::Mat4;

use crate::scene::{Camera, PointLight};

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct FrameUniform {
    view_proj: [[f32; 4]; 4],
    camera_position: [f32; 4],
    light_position: [f32; 4],
    light_color: [f32; 4],
}

impl FrameUniform {
    pub(crate) fn new(camera: &Camera, light: &PointLight, aspect: f32) -> Self {
        Self {
            view_proj: camera.view_projection(aspect).to_cols_array_2d(),
            camera_position: camera.eye.extend(1.0).to_array(),
            light_position: light.position.extend(1.0).to_array(),
            light_color: light.color.extend(light.ambient).to_array(),
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct ObjectUniform {
    model: [[f32; 4]; 4],
    normal_matrix: [[f32; 4]; 4],
    orientation: [f32; 4],
}

impl ObjectUniform {
    pub(crate) fn new(model: Mat4) -> Self {
        // A singular transform has no inverse; its normals are meaningless, so keep the model matrix.
        let normal_matrix = if model.determinant().abs() > f32::EPSILON {
            model.inverse().transpose()
        } else {
            model
        };
        let mirrored = model.determinant() < 0.0;
        Self {
            model: model.to_cols_array_2d(),
            normal_matrix: normal_matrix.to_cols_array_2d(),
            orientation: [if mirrored { -1.0 } else { 1.0 }, 0.0, 0.0, 0.0],
        }
    }
}

#[repr(C)]
#[derive(Clone, Copy, Pod, Zeroable)]
pub(crate) struct MaterialUniform {
    pub(crate) base_color: [f32; 4],
    pub(crate) parallax_and_specular: [f32; 4],
}

/// Dynamic uniform offsets must be multiples of this on every backend we target.
pub(crate) const OBJECT_UNIFORM_STRIDE: u64 = 256;
