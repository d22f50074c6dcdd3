use glam::{Mat4, Vec3};
use relief_material::ShadingMethod;

/// A perspective camera looking from `eye` at `target`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Camera position in world space.
    pub eye: Vec3,
    /// The point the camera looks at.
    pub target: Vec3,
    /// Vertical field of view in radians.
    pub fov_y: f32,
    /// Near clip distance.
    pub near: f32,
    /// Far clip distance.
    pub far: f32,
}

impl Camera {
    /// The world → clip matrix for a viewport of `aspect` = width / height (wgpu depth 0..1).
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let forward = (self.target - self.eye).normalize_or(Vec3::NEG_Z);
        // Looking straight up or down makes Y a degenerate up vector; Z is then as good as any.
        let up = if forward.cross(Vec3::Y).length_squared() < 1e-8 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect
        } else {
            1.0
        };
        Mat4::perspective_rh(self.fov_y, aspect, self.near, self.far)
            * Mat4::look_at_rh(self.eye, self.target, up)
    }
}

/// A point light with a constant ambient term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Light position in world space.
    pub position: Vec3,
    /// Linear RGB intensity.
    pub color: Vec3,
    /// Ambient strength added to every lit surface.
    pub ambient: f32,
}

/// Handle of a mesh uploaded to a [`crate::Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshId(pub(crate) usize);

/// Handle of a material registered with a [`crate::Renderer`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MaterialId(pub(crate) usize);

/// One mesh drawn with one material and method.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DrawItem {
    /// The mesh to draw.
    pub mesh: MeshId,
    /// The material its surface uses.
    pub material: MaterialId,
    /// Which of the mesh's per-material submeshes to draw; `None` draws all of them.
    pub submesh: Option<usize>,
    /// Object → world transform.
    pub transform: Mat4,
    /// How the surface detail is shaded.
    pub method: ShadingMethod,
}

/// Everything the renderer needs to draw one frame, extracted from the app's world.
#[derive(Clone, Debug, PartialEq)]
pub struct FrameScene {
    /// The viewpoint.
    pub camera: Camera,
    /// The light.
    pub light: PointLight,
    /// What to draw.
    pub draws: Vec<DrawItem>,
    /// Colour the target is cleared to (linear RGB).
    pub clear_color: [f64; 3],
}
