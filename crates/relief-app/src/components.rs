//! Components of the app's ECS world. Plain data: systems give them meaning.

use glam::{Mat4, Quat, Vec3};
use relief_material::ShadingMethod;
use relief_render::{MaterialId, MeshId};

/// Position, orientation and size of an entity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// World position.
    pub translation: Vec3,
    /// World orientation.
    pub rotation: Quat,
    /// Per-axis scale.
    pub scale: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self {
            translation: Vec3::ZERO,
            rotation: Quat::IDENTITY,
            scale: Vec3::ONE,
        }
    }
}

impl Transform {
    /// The object → world matrix.
    pub fn matrix(&self) -> Mat4 {
        Mat4::from_scale_rotation_translation(self.scale, self.rotation, self.translation)
    }
}

/// A mesh drawn with a material; both live in the renderer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Renderable {
    /// The uploaded mesh.
    pub mesh: MeshId,
    /// The registered material.
    pub material: MaterialId,
    /// The submesh drawn with that material; `None` draws the whole mesh.
    pub submesh: Option<usize>,
}

/// How an entity's surface detail is shaded; a method key sets it on the selected entities.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shading(pub ShadingMethod);

/// Marks the entities a method key applies to; with none marked, keys apply to all.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Selected;

/// Turns an entity steadily about an axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Spin {
    /// Unit rotation axis.
    pub axis: Vec3,
    /// Angular speed.
    pub radians_per_second: f32,
}

/// A camera orbiting a target; mouse drag changes yaw and pitch, the wheel the distance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrbitCamera {
    /// The point looked at.
    pub target: Vec3,
    /// Distance from the target.
    pub distance: f32,
    /// Rotation about +Y, radians.
    pub yaw: f32,
    /// Elevation above the XZ plane, radians.
    pub pitch: f32,
    /// Vertical field of view, radians.
    pub fov_y: f32,
}

impl OrbitCamera {
    /// Closest and farthest zoom, as multiples of the initial distance's scale.
    pub const MIN_DISTANCE: f32 = 0.5;
    /// Farthest zoom.
    pub const MAX_DISTANCE: f32 = 100.0;

    /// The camera's world position.
    pub fn eye(&self) -> Vec3 {
        let (sin_yaw, cos_yaw) = self.yaw.sin_cos();
        let (sin_pitch, cos_pitch) = self.pitch.sin_cos();
        self.target + self.distance * Vec3::new(cos_pitch * sin_yaw, sin_pitch, cos_pitch * cos_yaw)
    }
}

/// A point light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Light {
    /// Linear RGB intensity.
    pub color: Vec3,
    /// Ambient strength.
    pub ambient: f32,
    /// The scene's size: the overlay's light radius and height are multiples of it.
    pub reach: f32,
}

/// Marks the [`Light`] entity as a directional light: it shines from the direction of the
/// position the overlay's light controls give, towards the camera's target, from infinitely far
/// away (`relief_render::LightKind::Directional`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DirectionalLight;

/// Marks an entity whose shading method `method = "auto"` chooses each frame
/// ([`crate::systems::auto_method_system`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoMethod {
    /// The largest expected error allowed, pixels.
    pub budget_px: f32,
}

/// What the auto-method system chose for an entity in the last frame (for the overlay,
/// `relief render`'s `frame.json` and tests).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AutoChosen(pub crate::auto_method::AutoChoice);

/// The world's method table for `method = "auto"`, on an entity of its own (one per world), with
/// the facings of each mesh measured once.
#[derive(Debug)]
pub struct AutoMethodTable {
    /// The table.
    pub table: crate::auto_method::MethodTable,
    /// Facings per (mesh, submesh), filled on first use.
    pub facings: std::collections::HashMap<
        (relief_render::MeshId, Option<usize>),
        crate::auto_method::Facings,
    >,
}
