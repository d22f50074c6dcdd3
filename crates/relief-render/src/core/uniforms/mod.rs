//! The uniform blocks the shaders read, declared once in Rust. The WGSL structs are generated
//! from these declarations and prepended to every composed shader, so the two cannot drift; a
//! reflection test compares naga's layout of the generated text with Rust's `offset_of!`.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};

use crate::core::scene::{Camera, PointLight};
pub use crate::names::{
    MAX_CONE_STEPS, MAX_COORDINATE, MAX_FAR, MAX_GRID_STEPS, MAX_INTENSITY, MAX_LAYERS,
    MAX_REFINE_STEPS, MAX_SCALE, MAX_SHADOW_STEPS, MAX_SPECULAR_EXPONENT, MAX_TRACE_STEPS, MAX_UV,
    MIN_FOV_Y, MIN_NEAR, MIN_VIEW_COS, OBJECT_UNIFORM_STRIDE, clamp_finite,
};

/// One field of a uniform struct: its name, WGSL type, and byte offset in the Rust struct.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UniformField {
    /// Field name, the same in Rust and WGSL.
    pub name: &'static str,
    /// WGSL type.
    pub wgsl: &'static str,
    /// Byte offset in the `#[repr(C)]` Rust struct.
    pub offset: usize,
}

/// A uniform struct's WGSL mirror.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct UniformLayout {
    /// WGSL struct name.
    pub name: &'static str,
    /// Fields in declaration order.
    pub fields: &'static [UniformField],
    /// `size_of` the Rust struct.
    pub size: usize,
}

impl UniformLayout {
    /// The WGSL declaration.
    pub fn wgsl(&self) -> String {
        let fields: String = self
            .fields
            .iter()
            .map(|field| format!("    {}: {},\n", field.name, field.wgsl))
            .collect();
        format!("struct {} {{\n{fields}}};\n", self.name)
    }
}

/// Declares a `#[repr(C)]` uniform struct and its [`UniformLayout`] from one list of fields.
macro_rules! uniform_struct {
    ($(#[$doc:meta])* $vis:vis struct $name:ident as $wgsl_name:literal {
        $($(#[$fdoc:meta])* $field:ident: $ty:ty => $wgsl:literal,)+
    }) => {
        $(#[$doc])*
        #[repr(C)]
        #[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
        $vis struct $name {
            $($(#[$fdoc])* pub $field: $ty,)+
        }

        impl $name {
            /// The WGSL mirror of this struct.
            pub const LAYOUT: UniformLayout = UniformLayout {
                name: $wgsl_name,
                fields: &[$(UniformField {
                    name: stringify!($field),
                    wgsl: $wgsl,
                    offset: std::mem::offset_of!($name, $field),
                }),+],
                size: std::mem::size_of::<$name>(),
            };
        }
    };
}

uniform_struct! {
    /// Per frame: camera and light.
    pub struct FrameUniform as "Frame" {
        /// World → clip space of the camera.
        view_proj: [[f32; 4]; 4] => "mat4x4<f32>",
        /// The camera's world position (w = 1).
        camera_position: [f32; 4] => "vec4<f32>",
        /// w = 1: xyz is the world position of a point light; w = 0: xyz is the unit vector
        /// towards a directional light. `xyz − world_position · w` points at the light either way.
        light_position: [f32; 4] => "vec4<f32>",
        /// rgb: light colour; a: ambient strength.
        light_color: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per draw, at a dynamic offset.
    pub struct ObjectUniform as "Object" {
        /// Object → world.
        model: [[f32; 4]; 4] => "mat4x4<f32>",
        /// Inverse-transpose of the model matrix, so normals stay perpendicular under non-uniform
        /// scale (up to a positive factor, which the shader normalises away: `ObjectUniform::new`).
        normal_matrix: [[f32; 4]; 4] => "mat4x4<f32>",
        /// +1, or −1 when the model matrix mirrors (negative determinant): a mirror flips the
        /// screen winding of every triangle and the sign of cross(N, T).
        handedness: f32 => "f32",
        /// The index in the frame of this block's draw (`ObjectUniform::place`).
        draw_index: u32 => "u32",
        /// This block's slot in the object buffer, the `instance_index` its draw starts at: an
        /// instanced call of consecutive draws shares its first block and tells its draws apart
        /// by `draw_index + instance_index − slot`.
        slot: u32 => "u32",
        /// The reference grid's steps per triangle side.
        grid_steps: u32 => "u32",
        /// The object length of one UV unit: how far the reference displaces per unit of height.
        uv_length: f32 => "f32",
        /// The world length of one UV unit (the model's mean scale times `uv_length`), for depth
        /// offsets.
        world_uv_length: f32 => "f32",
        /// 1 where the fragment stage discards back faces: a closed mesh seen from outside its
        /// bounds, without silhouettes (whose notches show the inside), where they are always
        /// hidden behind its front faces and shading them is wasted work.
        cull_back: u32 => "u32",
        /// Pads `uv_bounds` to the 16-byte alignment WGSL gives a `vec4`.
        pad: u32 => "u32",
        /// The mesh's UV bounds (min u, min v, max u, max v): silhouettes discard marched UVs
        /// outside them.
        uv_bounds: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per material: colour and specular look.
    pub struct MaterialUniform as "MaterialParams" {
        /// The albedo's tint, linear RGB and alpha.
        base_color: [f32; 4] => "vec4<f32>",
        /// x: Blinn–Phong exponent, y: specular strength.
        specular: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per material and method: the method's parameter block.
    pub struct MethodUniform as "MethodParams" {
        /// s, UV units.
        scale: f32 => "f32",
        /// b, UV units (the method's default already applied).
        bias: f32 => "f32",
        /// Layers at a frontal view.
        min_layers: u32 => "u32",
        /// Layers at the most grazing view.
        max_layers: u32 => "u32",
        /// Binary refinement steps.
        refine_steps: u32 => "u32",
        /// The grazing guard: v.z is never taken smaller than this.
        min_view_cos: f32 => "f32",
        /// Cone steps of the cone-stepping methods.
        cone_steps: u32 => "u32",
        /// Samples of the self-shadow march.
        shadow_steps: u32 => "u32",
    }
}

uniform_struct! {
    /// The shadow map's view from the light, for variants that read it (the reference with
    /// self-shadowing).
    pub struct ShadowUniform as "ShadowParams" {
        /// World → the light's clip space (the shadow pass's `view_proj`).
        light_view_proj: [[f32; 4]; 4] => "mat4x4<f32>",
        /// x: depth bias subtracted before the comparison; yzw: unused.
        params: [f32; 4] => "vec4<f32>",
    }
}

/// Every uniform block and shared constant, as WGSL: the head of every composed shader.
pub fn wgsl_declarations() -> String {
    let mut text =
        String::from("// Generated from crates/relief-render/src/core/uniforms: edit the Rust.\n");
    for layout in [
        FrameUniform::LAYOUT,
        ObjectUniform::LAYOUT,
        MaterialUniform::LAYOUT,
        MethodUniform::LAYOUT,
        ShadowUniform::LAYOUT,
    ] {
        text.push_str(&layout.wgsl());
    }
    text.push_str(&format!(
        "const MAX_LAYERS: u32 = {MAX_LAYERS}u;\nconst MAX_REFINE_STEPS: u32 = {MAX_REFINE_STEPS}u;\n\
         const MAX_CONE_STEPS: u32 = {MAX_CONE_STEPS}u;\nconst MAX_SHADOW_STEPS: u32 = {MAX_SHADOW_STEPS}u;\n\
         const MAX_TRACE_STEPS: u32 = {MAX_TRACE_STEPS}u;\n"
    ));
    text
}

/// Every generated layout, for reflection tests.
pub fn layouts() -> [UniformLayout; 5] {
    [
        FrameUniform::LAYOUT,
        ObjectUniform::LAYOUT,
        MaterialUniform::LAYOUT,
        MethodUniform::LAYOUT,
        ShadowUniform::LAYOUT,
    ]
}

impl FrameUniform {
    /// The frame block: the camera's view-projection and position, the light's position,
    /// colour and ambient, every value finite.
    ///
    /// The camera and light pass through [`Camera::sanitized`] and [`PointLight::sanitized`]
    /// (their docs list each clamp: positions NaN → 0 and clamped to ±[`MAX_COORDINATE`], light
    /// colour and ambient NaN → 0 and clamped to `[0, MAX_INTENSITY]`, field of view, near and far
    /// planes kept in the ranges `Mat4::perspective_rh` is finite on), and `aspect` is taken as 1
    /// when it is not a finite positive number, else clamped to `[1e-4, 1e4]`
    /// ([`Camera::view_projection`]). With those bounds every element of `view_proj` is finite
    /// (below 10¹⁴ in magnitude).
    pub fn new(camera: &Camera, light: &PointLight, aspect: f32) -> Self {
        let camera = camera.sanitized();
        let light = light.sanitized();
        Self {
            view_proj: camera.view_projection(aspect).to_cols_array_2d(),
            camera_position: camera.eye.extend(1.0).to_array(),
            light_position: match light.towards_directional() {
                None => light.position.extend(1.0),
                Some(towards) => towards.extend(0.0),
            }
            .to_array(),
            light_color: light.color.extend(light.ambient).to_array(),
        }
    }

    /// The frame block of a view given by its matrix (the orthographic shadow view of a
    /// directional light), with `eye` as the camera position; the light as in [`Self::new`].
    pub fn with_view_proj(view_proj: Mat4, eye: Vec3, light: &PointLight) -> Self {
        let camera = Camera {
            eye,
            target: eye + Vec3::NEG_Z,
            fov_y: Camera::DEFAULT_FOV_Y,
            near: Camera::DEFAULT_NEAR,
            far: 1.0,
        };
        let mut block = Self::new(&camera, light, 1.0);
        block.view_proj = view_proj.to_cols_array_2d();
        block
    }
}

impl FrameUniform {
    /// The stability harness's frame: camera at the origin (its view-projection unused), a
    /// white point light at `light` with ambient 0.1.
    pub fn harness(light: [f32; 3]) -> Self {
        Self {
            view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            camera_position: [0.0, 0.0, 0.0, 1.0],
            light_position: [light[0], light[1], light[2], 1.0],
            light_color: [1.0, 1.0, 1.0, 0.1],
        }
    }
}

/// A model matrix safe to upload: any non-finite element collapses the whole transform to the
/// origin (every vertex lands on one point, so the draw rasterises nothing, deterministically,
/// where a NaN matrix would be up to the driver); otherwise each element is flushed (subnormal →
/// 0) and clamped to ±[`MAX_COORDINATE`], and the projective row is set to (0, 0, 0, 1): the
/// vertex stage keeps `world.xyz` and ignores `w`, so the normal matrix must not see that row.
fn sanitized_model(model: Mat4) -> Mat4 {
    if !model.is_finite() {
        return Mat4::from_cols(Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::W);
    }
    let mut columns = model
        .to_cols_array()
        .map(|x| clamp_finite(x, 0.0, -MAX_COORDINATE, MAX_COORDINATE));
    for column in 0..4 {
        columns[column * 4 + 3] = if column == 3 { 1.0 } else { 0.0 };
    }
    Mat4::from_cols_array(&columns)
}

/// The normal matrix of `linear` up to a positive factor, and its determinant.
///
/// `det · M⁻ᵀ` is the cofactor matrix, whose columns are cross products of M's columns: it
/// exists for every matrix, so a transform that flattens an axis (det = 0) still gives the
/// surviving faces their true normal, and a scale of 10⁻⁶ gives the same directions as one of 1.
/// Multiplying by sign(det) keeps normals outward under mirrors (as `M⁻ᵀ` does), and dividing by
/// the largest element keeps the block near unit size whatever the scale: the shader
/// normalises. Computed in f64 on M divided by its largest element, so products of tiny scales
/// never underflow. A matrix of rank ≤ 1 (a mesh squashed onto a line or point, which
/// rasterises nothing) gets the identity.
fn normal_matrix(linear: glam::Mat3) -> (glam::Mat3, f64) {
    let m = glam::DMat3::from_cols(
        linear.x_axis.as_dvec3(),
        linear.y_axis.as_dvec3(),
        linear.z_axis.as_dvec3(),
    );
    let largest = m.to_cols_array().iter().fold(0.0f64, |a, x| a.max(x.abs()));
    if largest == 0.0 {
        return (glam::Mat3::IDENTITY, 0.0);
    }
    let det = m.determinant();
    let unit = m * (1.0 / largest);
    let cofactor = glam::DMat3::from_cols(
        unit.y_axis.cross(unit.z_axis),
        unit.z_axis.cross(unit.x_axis),
        unit.x_axis.cross(unit.y_axis),
    );
    let cofactor = if det < 0.0 { -cofactor } else { cofactor };
    let biggest = cofactor
        .to_cols_array()
        .iter()
        .fold(0.0f64, |a, x| a.max(x.abs()));
    // Relative to unit-sized columns, cofactors below 1e-30 are rounding noise of a rank-1 matrix.
    if biggest < 1e-30 {
        return (glam::Mat3::IDENTITY, det);
    }
    (cofactor.mul_scalar(1.0 / biggest).as_mat3(), det)
}

impl ObjectUniform {
    /// The per-draw block, every value finite.
    ///
    /// - `model`: a non-finite element collapses the draw to a point (nothing rasterised);
    ///   otherwise elements are clamped to ±[`MAX_COORDINATE`] (subnormals flushed to 0) and the
    ///   projective row is set to (0, 0, 0, 1).
    /// - `normal_matrix`: `|det|·M⁻ᵀ` of the upper 3×3, scaled so its largest element is 1:
    ///   the inverse-transpose's directions, also for singular transforms (a plane scaled flat
    ///   keeps its normal); the identity for a matrix of rank ≤ 1 or the collapsed draw.
    /// - `handedness`: −1 when det < 0, else +1 (a singular transform counts as unmirrored).
    /// - `grid_steps`: `min(grid_steps, MAX_GRID_STEPS)`.
    /// - `uv_length`: NaN → 1 (one object unit per UV unit), subnormal → 0, clamped
    ///   to `[0, MAX_COORDINATE]` (so −∞ → 0, +∞ → 10⁶).
    /// - `world_uv_length`: `uv_length · cbrt|det|`, clamped to `[0, MAX_COORDINATE]` (0 for a singular
    ///   transform: its depth offsets vanish).
    /// - `uv_bounds`: NaN in a minimum → −[`MAX_UV`], in a maximum → +[`MAX_UV`] (that side
    ///   unbounded), subnormal → 0, each clamped to ±`MAX_UV`. The order is kept: inverted bounds
    ///   discard every silhouette pixel, as they describe no UV at all.
    pub fn new(model: Mat4, grid_steps: u32, uv_length: f32, uv_bounds: [f32; 4]) -> Self {
        let model = sanitized_model(model);
        let (normal, det) = normal_matrix(glam::Mat3::from_mat4(model));
        let uv_length = clamp_finite(uv_length, 1.0, 0.0, MAX_COORDINATE);
        // The world length of one UV unit (the model's mean scale), for depth offsets.
        let world_uv_length = (f64::from(uv_length) * det.abs().cbrt()) as f32;
        let [min_u, min_v, max_u, max_v] = uv_bounds;
        let lower = |x: f32| clamp_finite(x, -MAX_UV, -MAX_UV, MAX_UV);
        let upper = |x: f32| clamp_finite(x, MAX_UV, -MAX_UV, MAX_UV);
        Self {
            model: model.to_cols_array_2d(),
            normal_matrix: Mat4::from_mat3(normal).to_cols_array_2d(),
            handedness: if det < 0.0 { -1.0 } else { 1.0 },
            draw_index: 0,
            slot: 0,
            grid_steps: grid_steps.min(MAX_GRID_STEPS),
            uv_length,
            world_uv_length: clamp_finite(world_uv_length, 0.0, 0.0, MAX_COORDINATE),
            cull_back: 0,
            pad: 0,
            uv_bounds: [lower(min_u), lower(min_v), upper(max_u), upper(max_v)],
        }
    }
}

impl ObjectUniform {
    /// Stores where the block's draw sits: its index in the frame (the G-buffer's draw field and
    /// `draw_index` in `vertex.wgsl`) and its slot, so an instanced call of consecutive draws
    /// tells its draws apart.
    pub(crate) fn place(&mut self, index: u32, slot: usize) {
        self.draw_index = index;
        self.slot = slot as u32;
    }

    /// Sets whether the fragment stage discards back faces (`cull_back`).
    pub(crate) fn cull_back_faces(&mut self, cull: bool) {
        self.cull_back = u32::from(cull);
    }

    /// The bits of the values the fragment stages read that vary per draw (`handedness`,
    /// `world_uv_length`, `cull_back`): draws batched into one instanced call share the first
    /// one's block, so these must agree.
    pub(crate) fn batch_tag(&self) -> [u32; 3] {
        [
            self.handedness.to_bits(),
            self.world_uv_length.to_bits(),
            self.cull_back,
        ]
    }
}

#[cfg(test)]
mod tests;
