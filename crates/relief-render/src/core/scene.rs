//! What the app hands the renderer each frame: the camera, the light, the draws and what the
//! frame shows ([`ViewMode`]). Plain data; it must never know how it is drawn.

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
    /// The vertical field of view a NaN one is replaced by (the app's default, about 46°).
    pub const DEFAULT_FOV_Y: f32 = 0.8;
    /// The near plane a NaN one is replaced by.
    pub const DEFAULT_NEAR: f32 = 0.1;

    /// The camera with every value in the range the projection is finite on:
    ///
    /// - `eye`, `target`: per component NaN → 0, subnormal → 0, clamped to
    ///   ±[`MAX_COORDINATE`](crate::names::MAX_COORDINATE) (so ±∞ → ±10⁶).
    /// - `fov_y`: NaN → [`Self::DEFAULT_FOV_Y`], clamped to `[MIN_FOV_Y, π − MIN_FOV_Y]`
    ///   ([`MIN_FOV_Y`](crate::names::MIN_FOV_Y) = 10⁻³ rad).
    /// - `near`: NaN → [`Self::DEFAULT_NEAR`], clamped to `[MIN_NEAR, MAX_COORDINATE]`
    ///   (zero and negative near planes → [`MIN_NEAR`](crate::names::MIN_NEAR) = 10⁻⁶).
    /// - `far`: NaN → [`MAX_FAR`](crate::names::MAX_FAR), clamped to
    ///   `[near · (1 + 10⁻³), MAX_FAR]`: never at or before the near plane, which would divide by
    ///   zero.
    ///
    /// `eye == target` is left alone: [`Self::view_projection`] then looks along −Z.
    #[must_use]
    pub fn sanitized(&self) -> Self {
        use crate::names::{MAX_COORDINATE, MAX_FAR, MIN_FOV_Y, MIN_NEAR, clamp_finite};
        let position = |p: Vec3| p.map(|x| clamp_finite(x, 0.0, -MAX_COORDINATE, MAX_COORDINATE));
        let near = clamp_finite(self.near, Self::DEFAULT_NEAR, MIN_NEAR, MAX_COORDINATE);
        Self {
            eye: position(self.eye),
            target: position(self.target),
            fov_y: clamp_finite(
                self.fov_y,
                Self::DEFAULT_FOV_Y,
                MIN_FOV_Y,
                std::f32::consts::PI - MIN_FOV_Y,
            ),
            near,
            far: clamp_finite(self.far, MAX_FAR, near * (1.0 + 1e-3), MAX_FAR),
        }
    }

    /// The world → clip matrix for a viewport of `aspect` = width / height (wgpu depth 0..1),
    /// always finite: it is built from [`Self::sanitized`], looks along −Z when the eye sits on
    /// the target, and takes `aspect` as 1 when it is not a finite positive number, else clamps
    /// it to `[1e-4, 1e4]`.
    pub fn view_projection(&self, aspect: f32) -> Mat4 {
        let camera = self.sanitized();
        let forward = (camera.target - camera.eye).normalize_or(Vec3::NEG_Z);
        // Looking straight up or down makes Y a degenerate up vector; Z is then as good as any.
        let up = if forward.cross(Vec3::Y).length_squared() < 1e-8 {
            Vec3::Z
        } else {
            Vec3::Y
        };
        let aspect = if aspect.is_finite() && aspect > 0.0 {
            aspect.clamp(1e-4, 1e4)
        } else {
            1.0
        };
        // look_to with the guarded direction: look_at would normalise target − eye itself, and
        // that is NaN when the two coincide.
        Mat4::perspective_rh(camera.fov_y, aspect, camera.near, camera.far)
            * Mat4::look_to_rh(camera.eye, forward, up)
    }
}

/// Where a [`PointLight`]'s light comes from.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum LightKind {
    /// From the light's `position`, in every direction.
    #[default]
    Point,
    /// From infinitely far away, every ray parallel to `direction` (the way the light travels:
    /// `-Y` is light from straight above); the light's `position` is not used.
    Directional {
        /// The direction the light travels, world space, any length.
        direction: Vec3,
    },
}

/// The scene's one light (a point light, or a directional one: [`LightKind`]) with a constant
/// ambient term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointLight {
    /// Light position in world space (unused by a directional light).
    pub position: Vec3,
    /// Linear RGB intensity.
    pub color: Vec3,
    /// Ambient strength added to every lit surface.
    pub ambient: f32,
    /// Point or directional.
    pub kind: LightKind,
}

impl PointLight {
    /// The light with every value finite:
    ///
    /// - `position`: per component NaN → 0, subnormal → 0, clamped to
    ///   ±[`MAX_COORDINATE`](crate::names::MAX_COORDINATE).
    /// - `color` (per channel) and `ambient`: NaN → 0 (a broken light adds nothing rather than
    ///   washing the scene out), subnormal → 0, clamped to
    ///   `[0, MAX_INTENSITY]` ([`MAX_INTENSITY`](crate::names::MAX_INTENSITY) = 10³):
    ///   negative light does not exist.
    #[must_use]
    pub fn sanitized(&self) -> Self {
        use crate::names::{MAX_COORDINATE, MAX_INTENSITY, clamp_finite};
        let intensity = |x: f32| clamp_finite(x, 0.0, 0.0, MAX_INTENSITY);
        Self {
            position: self
                .position
                .map(|x| clamp_finite(x, 0.0, -MAX_COORDINATE, MAX_COORDINATE)),
            color: self.color.map(intensity),
            ambient: intensity(self.ambient),
            kind: match self.kind {
                LightKind::Point => LightKind::Point,
                LightKind::Directional { direction } => LightKind::Directional {
                    direction: unit_direction(direction),
                },
            },
        }
    }

    /// The unit vector from a surface point towards a directional light, or `None` for a point
    /// light (whose direction depends on the point).
    pub fn towards_directional(&self) -> Option<Vec3> {
        match self.sanitized().kind {
            LightKind::Point => None,
            LightKind::Directional { direction } => Some(-direction),
        }
    }
}

/// `direction` as a unit vector, finite: NaN and subnormal components → 0, ±∞ → ±`f32::MAX`,
/// then a zero vector → straight down (−Y), the light a scene most often means.
fn unit_direction(direction: Vec3) -> Vec3 {
    use crate::names::clamp_finite;
    let v = direction.map(|x| clamp_finite(x, 0.0, -f32::MAX, f32::MAX));
    // Divided by its largest component first, so a huge vector's length does not overflow.
    let largest = v.abs().max_element();
    if largest > 0.0 {
        (v / largest).normalize()
    } else {
        Vec3::NEG_Y
    }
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
    /// What the frame shows: the scene, or one of the compare views.
    pub view: ViewMode,
}

/// What a frame shows.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ViewMode {
    /// The scene, each object with its own method.
    #[default]
    Single,
    /// Vertical strips of equal width, strip `i` drawn with `methods[i]` on every object (at most
    /// [`MAX_STRIPS`](crate::views::MAX_STRIPS); more are dropped).
    Split {
        /// One method per strip, left to right.
        methods: Vec<ShadingMethod>,
    },
    /// Each object's method's UV error against the reference, `0..=scale_texels` on the ramp.
    Error {
        /// The error in texels at the ramp's red end (larger errors saturate).
        scale_texels: f32,
    },
    /// Each object's method's loop iterations per pixel, `0..=scale_steps` on the ramp.
    Heat {
        /// The iteration count at the ramp's red end.
        scale_steps: f32,
    },
}

impl ViewMode {
    /// A short name for overlays and reports.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Single => "single",
            Self::Split { .. } => "split",
            Self::Error { .. } => "error",
            Self::Heat { .. } => "heat",
        }
    }

    /// The ramp's full scale and its unit, for views that show one.
    pub fn legend(&self) -> Option<(f32, &'static str)> {
        match self {
            Self::Error { scale_texels } => Some((*scale_texels, "texels")),
            Self::Heat { scale_steps } => Some((*scale_steps, "steps")),
            Self::Single | Self::Split { .. } => None,
        }
    }
}
