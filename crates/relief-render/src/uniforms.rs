//! The uniform blocks the shaders read, declared once in Rust. The WGSL structs are generated
//! from these declarations and prepended to every composed shader, so the two cannot drift; a
//! reflection test compares naga's layout of the generated text with Rust's `offset_of!`.

use bytemuck::{Pod, Zeroable};
use glam::Mat4;

use crate::scene::{Camera, PointLight};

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
            $($(#[$fdoc])* pub(crate) $field: $ty,)+
        }

        impl $name {
            /// The WGSL mirror of this struct.
            pub(crate) const LAYOUT: UniformLayout = UniformLayout {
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
    pub(crate) struct FrameUniform as "Frame" {
        view_proj: [[f32; 4]; 4] => "mat4x4<f32>",
        camera_position: [f32; 4] => "vec4<f32>",
        /// xyz: world position of the point light.
        light_position: [f32; 4] => "vec4<f32>",
        /// rgb: light colour; a: ambient strength.
        light_color: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per draw, at a dynamic offset.
    pub(crate) struct ObjectUniform as "Object" {
        model: [[f32; 4]; 4] => "mat4x4<f32>",
        /// Inverse-transpose of the model matrix, so normals stay perpendicular under non-uniform scale.
        normal_matrix: [[f32; 4]; 4] => "mat4x4<f32>",
        /// x: +1, or −1 when the model matrix mirrors (negative determinant): a mirror flips the
        /// screen winding of every triangle and the sign of cross(N, T).
        orientation: [f32; 4] => "vec4<f32>",
        /// The reference grid: x = steps per triangle side, y = object length of one UV unit;
        /// z = world length of one UV unit.
        grid: [f32; 4] => "vec4<f32>",
        /// The mesh's UV bounds (min u, min v, max u, max v): silhouettes discard marched UVs
        /// outside them.
        uv_bounds: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per material: colour and specular look.
    pub(crate) struct MaterialUniform as "MaterialParams" {
        base_color: [f32; 4] => "vec4<f32>",
        /// x: Blinn–Phong exponent, y: specular strength.
        specular: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per material and method: the method's parameter block.
    pub(crate) struct MethodUniform as "MethodParams" {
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
    pub(crate) struct ShadowUniform as "ShadowParams" {
        /// World → the light's clip space (the shadow pass's `view_proj`).
        light_view_proj: [[f32; 4]; 4] => "mat4x4<f32>",
        /// x: depth bias subtracted before the comparison; yzw: unused.
        params: [f32; 4] => "vec4<f32>",
    }
}

/// The largest layer count any loop runs (a compile-time loop bound in WGSL).
pub const MAX_LAYERS: u32 = 256;
/// The largest refinement count any loop runs.
pub const MAX_REFINE_STEPS: u32 = 16;
/// The largest cone-step count any loop runs.
pub const MAX_CONE_STEPS: u32 = 64;
/// The largest self-shadow sample count any loop runs.
pub const MAX_SHADOW_STEPS: u32 = 64;
/// The default grazing guard: views flatter than about 87° are marched as if at that angle.
pub const MIN_VIEW_COS: f32 = 0.05;

/// Every uniform block and shared constant, as WGSL: the head of every composed shader.
pub fn wgsl_declarations() -> String {
    let mut text =
        String::from("// Generated from crates/relief-render/src/uniforms.rs: edit the Rust.\n");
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
         const MAX_CONE_STEPS: u32 = {MAX_CONE_STEPS}u;\nconst MAX_SHADOW_STEPS: u32 = {MAX_SHADOW_STEPS}u;\n"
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
    pub(crate) fn new(camera: &Camera, light: &PointLight, aspect: f32) -> Self {
        Self {
            view_proj: camera.view_projection(aspect).to_cols_array_2d(),
            camera_position: camera.eye.extend(1.0).to_array(),
            light_position: light.position.extend(1.0).to_array(),
            light_color: light.color.extend(light.ambient).to_array(),
        }
    }
}

impl FrameUniform {
    /// The stability harness's frame: camera at the origin (its view-projection unused), a
    /// white point light at `light` with ambient 0.1.
    pub(crate) fn harness(light: [f32; 3]) -> Self {
        Self {
            view_proj: Mat4::IDENTITY.to_cols_array_2d(),
            camera_position: [0.0, 0.0, 0.0, 1.0],
            light_position: [light[0], light[1], light[2], 1.0],
            light_color: [1.0, 1.0, 1.0, 0.1],
        }
    }
}

impl ObjectUniform {
    pub(crate) fn new(model: Mat4, grid_steps: u32, uv_length: f32, uv_bounds: [f32; 4]) -> Self {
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
            // z: the world length of one UV unit (the model's mean scale), for depth offsets.
            grid: [
                grid_steps as f32,
                uv_length,
                uv_length * model.determinant().abs().cbrt(),
                0.0,
            ],
            uv_bounds,
        }
    }
}

/// Dynamic uniform offsets must be multiples of this on every backend we target.
pub(crate) const OBJECT_UNIFORM_STRIDE: u64 = 256;
