//! The uniform blocks the shaders read, declared once in Rust. The WGSL structs are generated
//! from these declarations and prepended to every composed shader, so the two cannot drift; a
//! reflection test compares naga's layout of the generated text with Rust's `offset_of!`.

use bytemuck::{Pod, Zeroable};
use glam::{Mat4, Vec3, Vec4};
use relief_material::{ParallaxParams, ShadingMethod};

use crate::material::{Specular, sanitize};
use crate::method::spec;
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
        /// w = 1: xyz is the world position of a point light; w = 0: xyz is the unit vector
        /// towards a directional light. `xyz − world_position · w` points at the light either way.
        light_position: [f32; 4] => "vec4<f32>",
        /// rgb: light colour; a: ambient strength.
        light_color: [f32; 4] => "vec4<f32>",
    }
}

uniform_struct! {
    /// Per draw, at a dynamic offset.
    pub(crate) struct ObjectUniform as "Object" {
        model: [[f32; 4]; 4] => "mat4x4<f32>",
        /// Inverse-transpose of the model matrix, so normals stay perpendicular under non-uniform
        /// scale (up to a positive factor, which the shader normalises away: `ObjectUniform::new`).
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

/// The largest magnitude of a world or object coordinate that reaches the GPU: camera and light
/// positions, and every element of a model matrix (a scale or translation of a million). Beyond
/// it f32 positions are spaced more than 0.06 apart and relief depths of a few hundredths vanish.
pub const MAX_COORDINATE: f32 = 1e6;
/// The farthest far plane: the diagonal of the `±MAX_COORDINATE` cube is 3.5·10⁶, so a camera
/// anywhere in it still sees everything else.
pub const MAX_FAR: f32 = 1e7;
/// The nearest near plane; closer ones leave no depth precision at all (and 0 none to divide by).
pub const MIN_NEAR: f32 = 1e-6;
/// The narrowest vertical field of view, in radians (about 0.06°); the widest is `π − MIN_FOV_Y`.
pub const MIN_FOV_Y: f32 = 1e-3;
/// The largest light colour channel, ambient strength, base colour channel or specular
/// strength: HDR intensities, but nothing near f32's overflow once multiplied together.
pub const MAX_INTENSITY: f32 = 1e3;
/// The largest Blinn–Phong exponent (OBJ `Ns` files stop at 1000). `pow` is `exp2(y·log2 x)` on
/// GPUs, so an infinite exponent at `n·h = 1` would be `0·∞ = NaN`.
pub const MAX_SPECULAR_EXPONENT: f32 = 1e4;
/// The largest `|s|` and `|b|`, in UV units: a relief a hundred textures deep, the deepest the
/// stability suite exercises. Deeper ones only overflow the marches' UV arithmetic.
pub const MAX_SCALE: f32 = 100.0;
/// The largest `|u|` or `|v|` of a mesh's UV bounds: ten times the far-away tiled floor's 10⁷.
pub const MAX_UV: f32 = 1e8;
/// The most reference-grid steps per triangle side (`DisplacedGrid::steps_for` caps there too;
/// exact in f32).
pub const MAX_GRID_STEPS: u32 = 65_535;

/// `value` made safe for a uniform: NaN becomes `nan`, a subnormal becomes 0 (GPUs flush them to
/// zero anyway; doing it here makes the CPU's view agree with the GPU's), and the rest is clamped
/// to `[min, max]`, so ±∞ land on the bounds. `nan` is returned as given.
pub(crate) fn clamp_finite(value: f32, nan: f32, min: f32, max: f32) -> f32 {
    if value.is_nan() {
        return nan;
    }
    let value = if value.is_subnormal() { 0.0 } else { value };
    value.clamp(min, max)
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
    pub(crate) fn new(camera: &Camera, light: &PointLight, aspect: f32) -> Self {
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
    pub(crate) fn with_view_proj(view_proj: Mat4, eye: Vec3, light: &PointLight) -> Self {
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
    pub(crate) fn harness(light: [f32; 3]) -> Self {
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
    /// - `orientation.x`: −1 when det < 0, else +1 (a singular transform counts as unmirrored).
    /// - `grid.x`: `min(grid_steps, MAX_GRID_STEPS)`.
    /// - `grid.y` (`uv_length`): NaN → 1 (one object unit per UV unit), subnormal → 0, clamped
    ///   to `[0, MAX_COORDINATE]` (so −∞ → 0, +∞ → 10⁶).
    /// - `grid.z`: `grid.y · cbrt|det|`, clamped to `[0, MAX_COORDINATE]` (0 for a singular
    ///   transform: its depth offsets vanish).
    /// - `uv_bounds`: NaN in a minimum → −[`MAX_UV`], in a maximum → +[`MAX_UV`] (that side
    ///   unbounded), subnormal → 0, each clamped to ±`MAX_UV`. The order is kept: inverted bounds
    ///   discard every silhouette pixel, as they describe no UV at all.
    pub(crate) fn new(model: Mat4, grid_steps: u32, uv_length: f32, uv_bounds: [f32; 4]) -> Self {
        let model = sanitized_model(model);
        let (normal, det) = normal_matrix(glam::Mat3::from_mat4(model));
        let uv_length = clamp_finite(uv_length, 1.0, 0.0, MAX_COORDINATE);
        // z: the world length of one UV unit (the model's mean scale), for depth offsets.
        let world_uv_length = (f64::from(uv_length) * det.abs().cbrt()) as f32;
        let [min_u, min_v, max_u, max_v] = uv_bounds;
        let lower = |x: f32| clamp_finite(x, -MAX_UV, -MAX_UV, MAX_UV);
        let upper = |x: f32| clamp_finite(x, MAX_UV, -MAX_UV, MAX_UV);
        Self {
            model: model.to_cols_array_2d(),
            normal_matrix: Mat4::from_mat3(normal).to_cols_array_2d(),
            orientation: [if det < 0.0 { -1.0 } else { 1.0 }, 0.0, 0.0, 0.0],
            grid: [
                grid_steps.min(MAX_GRID_STEPS) as f32,
                uv_length,
                clamp_finite(world_uv_length, 0.0, 0.0, MAX_COORDINATE),
                0.0,
            ],
            uv_bounds: [lower(min_u), lower(min_v), upper(max_u), upper(max_v)],
        }
    }
}

impl MaterialUniform {
    /// The per-material colour block, every value finite.
    ///
    /// - `base_color` rgb: NaN → 1 (the albedo texture's own colour), subnormal → 0, clamped to
    ///   `[0, MAX_INTENSITY]`; alpha: NaN → 1, clamped to `[0, 1]`.
    /// - `specular.x` (exponent): NaN → 32 ([`Specular::default`]), clamped to
    ///   `[1, MAX_SPECULAR_EXPONENT]` (the shader takes `max(x, 1)` too, so OBJ's `Ns 0` is 1).
    /// - `specular.y` (strength): NaN → 0 (no highlight), subnormal → 0, clamped to
    ///   `[0, MAX_INTENSITY]`.
    pub(crate) fn new(base_color: [f32; 4], specular: Specular) -> Self {
        let [r, g, b, a] = base_color;
        let channel = |x: f32| clamp_finite(x, 1.0, 0.0, MAX_INTENSITY);
        Self {
            base_color: [
                channel(r),
                channel(g),
                channel(b),
                clamp_finite(a, 1.0, 0.0, 1.0),
            ],
            specular: [
                clamp_finite(
                    specular.exponent,
                    Specular::default().exponent,
                    1.0,
                    MAX_SPECULAR_EXPONENT,
                ),
                clamp_finite(specular.strength, 0.0, 0.0, MAX_INTENSITY),
                0.0,
                0.0,
            ],
        }
    }
}

impl MethodUniform {
    /// The parameter block of `method`, from `params` through [`sanitize`], so every value is
    /// finite and every count within its loop bound (`sanitize` lists the clamps: `s` and `b`
    /// non-finite → 0 and clamped to ±[`MAX_SCALE`], layers to `[1, MAX_LAYERS]`, refinement to
    /// `[0, MAX_REFINE_STEPS]`, cone and shadow steps to `[1, MAX_CONE_STEPS]` and
    /// `[1, MAX_SHADOW_STEPS]`). An unset bias takes the method's default from the sanitised
    /// scale; the grazing guard is always [`MIN_VIEW_COS`].
    pub(crate) fn new(method: ShadingMethod, params: &ParallaxParams) -> Self {
        let params = sanitize(*params);
        Self {
            scale: params.scale,
            bias: spec(method).bias(&params),
            min_layers: params.min_layers,
            max_layers: params.max_layers,
            refine_steps: params.refine_steps,
            min_view_cos: MIN_VIEW_COS,
            cone_steps: params.cone_steps,
            shadow_steps: params.shadow_steps,
        }
    }
}

/// Dynamic uniform offsets must be multiples of this on every backend we target.
pub(crate) const OBJECT_UNIFORM_STRIDE: u64 = 256;

#[cfg(test)]
mod tests {
    //! Every field of every block's constructor fed NaN, ±∞, ±10³⁰, 0 and subnormals: the block
    //! is finite and equals the clamp its constructor documents. The expected values are spelled
    //! out here from the docs, not computed with `clamp_finite`.

    use super::*;
    use glam::{Mat3, Vec3};

    const SUBNORMAL: f32 = 1e-40;
    /// The hostile inputs, each fed to each field.
    const HOSTILE: [f32; 8] = [
        f32::NAN,
        f32::INFINITY,
        f32::NEG_INFINITY,
        1e30,
        -1e30,
        0.0,
        SUBNORMAL,
        -SUBNORMAL,
    ];

    fn floats<T: Pod>(block: &T) -> Vec<f32> {
        bytemuck::cast_slice::<u8, f32>(bytemuck::bytes_of(block)).to_vec()
    }

    fn assert_finite<T: Pod + std::fmt::Debug>(block: &T, what: &str) {
        assert!(
            floats(block).iter().all(|x| x.is_finite()),
            "{what}: non-finite block {block:?}"
        );
    }

    /// Bit-exact equality (so −0 and +0 differ, and the test says which).
    fn same<T: Pod>(a: &T, b: &T) -> bool {
        bytemuck::bytes_of(a) == bytemuck::bytes_of(b)
    }

    /// Positions: NaN → 0, subnormal → 0, clamped to ±10⁶.
    fn coordinate(v: f32) -> f32 {
        if v.is_nan() || v.is_subnormal() {
            0.0
        } else {
            v.clamp(-1e6, 1e6)
        }
    }

    /// Light colour, ambient, specular strength: NaN → 0, subnormal → 0, clamped to [0, 10³].
    fn light_intensity(v: f32) -> f32 {
        if v.is_nan() || v.is_subnormal() {
            0.0
        } else {
            v.clamp(0.0, 1e3)
        }
    }

    fn camera() -> Camera {
        Camera {
            eye: Vec3::new(1.0, 2.0, 3.0),
            target: Vec3::new(0.0, 0.5, 0.0),
            fov_y: 0.9,
            near: 0.05,
            far: 20.0,
        }
    }

    fn light() -> PointLight {
        PointLight {
            position: Vec3::new(3.0, 4.0, 5.0),
            color: Vec3::new(1.0, 0.9, 0.8),
            ambient: 0.1,
            kind: crate::scene::LightKind::Point,
        }
    }

    #[test]
    fn a_directional_light_is_a_unit_vector_towards_it_with_w_zero() {
        use crate::scene::LightKind;
        let directional = |direction: Vec3| {
            let mut l = light();
            l.kind = LightKind::Directional { direction };
            FrameUniform::new(&camera(), &l, 1.5).light_position
        };
        let [x, y, z, w] = directional(Vec3::new(0.0, -2.0, 0.0));
        assert_eq!(
            (x, y, z, w),
            (0.0, 1.0, 0.0, 0.0),
            "towards the light, not along it"
        );
        let [x, y, z, w] = directional(Vec3::new(-3.0, -4.0, 0.0));
        assert!((x - 0.6).abs() < 1e-6 && (y - 0.8).abs() < 1e-6 && z == 0.0 && w == 0.0);
        // A broken direction lights from straight above rather than producing NaN.
        for bad in [Vec3::ZERO, Vec3::NAN, Vec3::new(f32::NAN, 0.0, 0.0)] {
            assert_eq!(directional(bad), [0.0, 1.0, 0.0, 0.0], "{bad}");
        }
        let [x, y, z, w] = directional(Vec3::new(f32::INFINITY, 0.0, 0.0));
        assert_eq!([x, y, z, w], [-1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn frame_positions_and_light_are_clamped_as_documented() {
        for v in HOSTILE {
            for axis in 0..3 {
                let mut c = camera();
                c.eye[axis] = v;
                let block = FrameUniform::new(&c, &light(), 1.5);
                assert_finite(&block, &format!("eye[{axis}] = {v}"));
                assert_eq!(
                    block.camera_position[axis],
                    coordinate(v),
                    "eye[{axis}] = {v}"
                );
                let mut clamped = camera();
                clamped.eye[axis] = coordinate(v);
                assert!(same(&block, &FrameUniform::new(&clamped, &light(), 1.5)));

                let mut c = camera();
                c.target[axis] = v;
                let block = FrameUniform::new(&c, &light(), 1.5);
                assert_finite(&block, &format!("target[{axis}] = {v}"));
                let mut clamped = camera();
                clamped.target[axis] = coordinate(v);
                assert!(same(&block, &FrameUniform::new(&clamped, &light(), 1.5)));
                assert_eq!(c.sanitized().target[axis], coordinate(v));

                let mut l = light();
                l.position[axis] = v;
                let block = FrameUniform::new(&camera(), &l, 1.5);
                assert_finite(&block, &format!("light position[{axis}] = {v}"));
                assert_eq!(block.light_position[axis], coordinate(v));

                let mut l = light();
                l.color[axis] = v;
                let block = FrameUniform::new(&camera(), &l, 1.5);
                assert_finite(&block, &format!("light colour[{axis}] = {v}"));
                assert_eq!(block.light_color[axis], light_intensity(v));
            }
            let mut l = light();
            l.ambient = v;
            let block = FrameUniform::new(&camera(), &l, 1.5);
            assert_finite(&block, &format!("ambient = {v}"));
            assert_eq!(block.light_color[3], light_intensity(v));
            assert_eq!(block.light_position[3], 1.0);
            assert_eq!(block.camera_position[3], 1.0);
        }
    }

    #[test]
    fn frame_projection_parameters_are_clamped_as_documented() {
        use std::f32::consts::PI;
        let fov = |v: f32| {
            if v.is_nan() {
                0.8
            } else {
                v.clamp(1e-3, PI - 1e-3)
            }
        };
        let near = |v: f32| if v.is_nan() { 0.1 } else { v.clamp(1e-6, 1e6) };
        let far = |v: f32, near: f32| {
            if v.is_nan() {
                1e7
            } else {
                v.clamp(near * 1.001, 1e7)
            }
        };
        let aspect = |v: f32| {
            if v.is_finite() && v > 0.0 {
                v.clamp(1e-4, 1e4)
            } else {
                1.0
            }
        };
        for v in HOSTILE {
            let check =
                |c: Camera, expected: Camera, aspect_in: f32, aspect_out: f32, what: &str| {
                    let block = FrameUniform::new(&c, &light(), aspect_in);
                    assert_finite(&block, what);
                    assert_eq!(c.sanitized(), expected, "{what}");
                    assert!(
                        same(&block, &FrameUniform::new(&expected, &light(), aspect_out)),
                        "{what}"
                    );
                };
            let c = Camera {
                fov_y: v,
                ..camera()
            };
            let expected = Camera {
                fov_y: fov(v),
                ..camera()
            };
            check(c, expected, 1.5, 1.5, &format!("fov_y = {v}"));
            let c = Camera {
                near: v,
                ..camera()
            };
            let expected = Camera {
                near: near(v),
                far: far(20.0, near(v)),
                ..camera()
            };
            check(c, expected, 1.5, 1.5, &format!("near = {v}"));
            let c = Camera { far: v, ..camera() };
            let expected = Camera {
                far: far(v, 0.05),
                ..camera()
            };
            check(c, expected, 1.5, 1.5, &format!("far = {v}"));
            check(camera(), camera(), v, aspect(v), &format!("aspect = {v}"));
        }
        // The eye on the target looks along −Z instead of normalising a zero vector.
        let on_target = Camera {
            eye: Vec3::ONE,
            target: Vec3::ONE,
            ..camera()
        };
        assert_finite(
            &FrameUniform::new(&on_target, &light(), 1.0),
            "eye = target",
        );
    }

    /// A small deterministic generator: every field of both structs drawn from the hostile values
    /// and a few ordinary ones at once.
    fn pick(state: &mut u64) -> f32 {
        const ORDINARY: [f32; 4] = [1.0, -0.5, 0.05, 300.0];
        *state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let i = (*state >> 33) as usize % (HOSTILE.len() + ORDINARY.len());
        match i.checked_sub(HOSTILE.len()) {
            Some(j) => ORDINARY[j],
            None => HOSTILE[i],
        }
    }

    #[test]
    fn frames_of_hostile_values_everywhere_at_once_stay_finite() {
        let mut state = 11;
        for _ in 0..20_000 {
            let mut p = || pick(&mut state);
            let c = Camera {
                eye: Vec3::new(p(), p(), p()),
                target: Vec3::new(p(), p(), p()),
                fov_y: p(),
                near: p(),
                far: p(),
            };
            let l = PointLight {
                position: Vec3::new(p(), p(), p()),
                color: Vec3::new(p(), p(), p()),
                ambient: p(),
                kind: if p() > 0.0 {
                    crate::scene::LightKind::Point
                } else {
                    crate::scene::LightKind::Directional {
                        direction: Vec3::new(p(), p(), p()),
                    }
                },
            };
            let aspect = p();
            assert_finite(
                &FrameUniform::new(&c, &l, aspect),
                &format!("{c:?} {l:?} {aspect}"),
            );
        }
    }

    /// A rotation, non-uniform scale and translation: an ordinary instance transform.
    fn model() -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::new(2.0, 0.5, 1.5),
            glam::Quat::from_euler(glam::EulerRot::XYZ, 0.3, -0.7, 1.1),
            Vec3::new(4.0, -1.0, 2.5),
        )
    }

    fn collapsed() -> Mat4 {
        Mat4::from_cols(Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::W)
    }

    /// `normal_matrix · n` has the direction of `M⁻ᵀ · n` for invertible `M`.
    fn assert_normals_like_inverse_transpose(m: Mat4, what: &str) {
        let block = ObjectUniform::new(m, 0, 1.0, [0.0, 0.0, 1.0, 1.0]);
        let ours = Mat3::from_mat4(Mat4::from_cols_array_2d(&block.normal_matrix));
        let truth = glam::DMat3::from_cols(
            m.x_axis.truncate().as_dvec3(),
            m.y_axis.truncate().as_dvec3(),
            m.z_axis.truncate().as_dvec3(),
        )
        .inverse()
        .transpose();
        for n in [Vec3::X, Vec3::Y, Vec3::Z, Vec3::new(0.3, -0.8, 0.5)] {
            let a = (ours * n).normalize();
            let b = (truth * n.as_dvec3()).normalize().as_vec3();
            assert!(a.dot(b) > 1.0 - 1e-5, "{what}: normal {n} → {a}, want {b}");
        }
    }

    #[test]
    fn model_elements_are_clamped_or_collapse_the_draw_as_documented() {
        let bounds = [0.0, 0.0, 1.0, 1.0];
        for v in HOSTILE {
            for element in 0..16 {
                let mut columns = model().to_cols_array();
                columns[element] = v;
                let block = ObjectUniform::new(Mat4::from_cols_array(&columns), 7, 1.0, bounds);
                let what = format!("model element {element} = {v}");
                assert_finite(&block, &what);
                let expected = if v.is_finite() {
                    let mut clamped = model().to_cols_array();
                    clamped[element] = coordinate(v);
                    // The projective row is dropped whatever it held.
                    if element % 4 == 3 {
                        clamped[element] = if element == 15 { 1.0 } else { 0.0 };
                    }
                    Mat4::from_cols_array(&clamped)
                } else {
                    collapsed()
                };
                assert_eq!(Mat4::from_cols_array_2d(&block.model), expected, "{what}");
                assert!(
                    same(&block, &ObjectUniform::new(expected, 7, 1.0, bounds)),
                    "{what}"
                );
                if !v.is_finite() {
                    // Collapsed: a point, identity normals, unmirrored, no depth offset.
                    assert_eq!(block.normal_matrix, Mat4::IDENTITY.to_cols_array_2d());
                    assert_eq!(block.orientation, [1.0, 0.0, 0.0, 0.0]);
                    assert_eq!(block.grid, [7.0, 1.0, 0.0, 0.0]);
                }
            }
        }
    }

    #[test]
    fn the_normal_matrix_has_the_inverse_transposes_directions_at_every_scale() {
        assert_normals_like_inverse_transpose(model(), "an ordinary transform");
        for scale in [
            Vec3::splat(1e-6),
            Vec3::new(1e-6, 1.0, 1e5),
            Vec3::splat(1e5),
            Vec3::new(-1.0, 1.0, 1.0),
            Vec3::new(1e-20, 1e-20, 1e-20),
        ] {
            let m = Mat4::from_scale(scale) * model();
            assert_normals_like_inverse_transpose(m, &format!("scale {scale}"));
            let block = ObjectUniform::new(m, 0, 1.0, [0.0; 4]);
            let largest = block
                .normal_matrix
                .iter()
                .flatten()
                .fold(0.0f32, |a, x| a.max(x.abs()));
            assert!(
                (largest - 1.0).abs() < 1e-6,
                "scale {scale}: largest {largest}"
            );
        }
        // The identity stays exactly the identity (the harness and most draws use it).
        let identity = ObjectUniform::new(Mat4::IDENTITY, 0, 1.0, [0.0; 4]);
        assert_eq!(identity.normal_matrix, Mat4::IDENTITY.to_cols_array_2d());
        assert_eq!(identity.grid, [0.0, 1.0, 1.0, 0.0]);
        // A mirror keeps outward normals (as M⁻ᵀ does) and says it mirrors.
        let mirror = ObjectUniform::new(
            Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
            0,
            1.0,
            [0.0; 4],
        );
        assert_eq!(mirror.orientation[0], -1.0);
        assert_eq!(
            Mat3::from_mat4(Mat4::from_cols_array_2d(&mirror.normal_matrix)) * Vec3::X,
            Vec3::NEG_X
        );
    }

    #[test]
    fn a_flattened_transform_keeps_the_normal_of_its_surviving_faces() {
        // A plane facing +Y squashed to zero height is still a plane facing +Y.
        let flat = ObjectUniform::new(Mat4::from_scale(Vec3::new(2.0, 0.0, 3.0)), 4, 1.0, [0.0; 4]);
        assert_finite(&flat, "scale (2, 0, 3)");
        let normals = Mat3::from_mat4(Mat4::from_cols_array_2d(&flat.normal_matrix));
        assert_eq!((normals * Vec3::Y).normalize(), Vec3::Y);
        assert_eq!(flat.orientation[0], 1.0);
        assert_eq!(flat.grid[2], 0.0, "no volume, no depth offset");
        // Squashed onto a line or a point (subnormal scales flush to 0): identity normals.
        for scale in [Vec3::new(2.0, 0.0, 0.0), Vec3::splat(SUBNORMAL)] {
            let block = ObjectUniform::new(Mat4::from_scale(scale), 0, 1.0, [0.0; 4]);
            assert_finite(&block, &format!("scale {scale}"));
            assert_eq!(block.normal_matrix, Mat4::IDENTITY.to_cols_array_2d());
        }
    }

    #[test]
    fn object_grid_and_uv_bounds_are_clamped_as_documented() {
        let det = f64::from(Mat3::from_mat4(model()).determinant()).abs();
        for v in HOSTILE {
            let block = ObjectUniform::new(model(), 3, v, [0.0, 0.0, 1.0, 1.0]);
            assert_finite(&block, &format!("uv_length = {v}"));
            let uv_length = if v.is_nan() {
                1.0
            } else if v.is_subnormal() {
                0.0
            } else {
                v.clamp(0.0, 1e6)
            };
            assert_eq!(block.grid[1], uv_length, "uv_length = {v}");
            let world = (f64::from(uv_length) * det.cbrt()).clamp(0.0, 1e6) as f32;
            assert!(
                (block.grid[2] - world).abs() <= world * 1e-6,
                "uv_length = {v}"
            );

            for side in 0..4 {
                let mut bounds = [0.25, -0.5, 1.0, 2.0];
                bounds[side] = v;
                let block = ObjectUniform::new(model(), 3, 1.0, bounds);
                assert_finite(&block, &format!("uv_bounds[{side}] = {v}"));
                let expected = if v.is_nan() {
                    if side < 2 { -1e8 } else { 1e8 }
                } else if v.is_subnormal() {
                    0.0
                } else {
                    v.clamp(-1e8, 1e8)
                };
                assert_eq!(block.uv_bounds[side], expected, "uv_bounds[{side}] = {v}");
            }
        }
        for (steps, expected) in [(0, 0.0), (1, 1.0), (65_535, 65_535.0), (u32::MAX, 65_535.0)] {
            let block = ObjectUniform::new(model(), steps, 1.0, [0.0; 4]);
            assert_eq!(block.grid[0], expected, "grid steps {steps}");
        }
        // Everything hostile at once.
        let mut state = 5;
        for _ in 0..20_000 {
            let mut p = || pick(&mut state);
            let m = Mat4::from_cols_array(&std::array::from_fn(|_| p()));
            let block = ObjectUniform::new(m, 9, p(), [p(), p(), p(), p()]);
            assert_finite(&block, &format!("{m:?}"));
        }
    }

    #[test]
    fn material_colour_and_specular_are_clamped_as_documented() {
        let base = [0.5, 0.6, 0.7, 0.8];
        let plain = Specular {
            exponent: 16.0,
            strength: 0.5,
        };
        for v in HOSTILE {
            for channel in 0..4 {
                let mut colour = base;
                colour[channel] = v;
                let block = MaterialUniform::new(colour, plain);
                assert_finite(&block, &format!("base_color[{channel}] = {v}"));
                let top = if channel == 3 { 1.0 } else { 1e3 };
                let expected = if v.is_nan() {
                    1.0
                } else if v.is_subnormal() {
                    0.0
                } else {
                    v.clamp(0.0, top)
                };
                assert_eq!(
                    block.base_color[channel], expected,
                    "base_color[{channel}] = {v}"
                );
            }
            let block = MaterialUniform::new(
                base,
                Specular {
                    exponent: v,
                    ..plain
                },
            );
            assert_finite(&block, &format!("exponent = {v}"));
            let exponent = if v.is_nan() { 32.0 } else { v.clamp(1.0, 1e4) };
            assert_eq!(block.specular, [exponent, 0.5, 0.0, 0.0], "exponent = {v}");
            let block = MaterialUniform::new(
                base,
                Specular {
                    strength: v,
                    ..plain
                },
            );
            assert_finite(&block, &format!("strength = {v}"));
            assert_eq!(
                block.specular,
                [16.0, light_intensity(v), 0.0, 0.0],
                "strength = {v}"
            );
        }
    }

    #[test]
    fn method_parameters_are_clamped_as_documented() {
        // s and b: non-finite → 0 (broken data, not a request), subnormal → 0, else ±100.
        let depth = |v: f32| {
            if !v.is_finite() || v.is_subnormal() {
                0.0
            } else {
                v.clamp(-100.0, 100.0)
            }
        };
        for &method in ShadingMethod::ALL {
            for v in HOSTILE {
                let params = ParallaxParams::with_scale_bias(v, -0.02);
                let block = MethodUniform::new(method, &params);
                assert!(block.scale.is_finite() && block.bias.is_finite());
                assert_eq!(block.scale, depth(v), "{method}: s = {v}");
                assert_eq!(block.bias, -0.02, "{method}: s = {v}");
                let params = ParallaxParams::with_scale_bias(0.04, v);
                let block = MethodUniform::new(method, &params);
                assert_eq!(block.bias, depth(v), "{method}: b = {v}");
                // An unset bias is the method's default of the sanitised scale.
                let params = ParallaxParams {
                    scale: v,
                    bias: None,
                    ..ParallaxParams::default()
                };
                let block = MethodUniform::new(method, &params);
                let expected = spec(method).bias(&ParallaxParams {
                    scale: depth(v),
                    ..params
                });
                assert_eq!(block.bias, expected, "{method}: default bias, s = {v}");
                assert!(block.bias.is_finite());
                assert_eq!(block.min_view_cos, MIN_VIEW_COS);
            }
        }
        let counts = [0, 1, 2, 255, 256, 257, 1000, u32::MAX];
        for n in counts {
            let params = ParallaxParams {
                min_layers: n,
                max_layers: n,
                refine_steps: n,
                cone_steps: n,
                shadow_steps: n,
                ..ParallaxParams::default()
            };
            let block = MethodUniform::new(ShadingMethod::Relief, &params);
            assert_eq!(block.min_layers, n.clamp(1, MAX_LAYERS), "layers {n}");
            assert_eq!(block.max_layers, n.clamp(1, MAX_LAYERS), "layers {n}");
            assert_eq!(block.refine_steps, n.min(MAX_REFINE_STEPS), "refine {n}");
            assert_eq!(block.cone_steps, n.clamp(1, MAX_CONE_STEPS), "cone {n}");
            assert_eq!(
                block.shadow_steps,
                n.clamp(1, MAX_SHADOW_STEPS),
                "shadow {n}"
            );
        }
    }

    #[test]
    fn grid_density_is_clamped_as_documented() {
        for v in HOSTILE.into_iter().chain([0.5, 4.0, 7.0, -2.0]) {
            let params = ParallaxParams {
                grid_density: v,
                ..ParallaxParams::default()
            };
            let expected = if v.is_normal() && v > 0.0 {
                v.min(4.0)
            } else {
                1.0
            };
            assert_eq!(sanitize(params).grid_density, expected, "density {v}");
        }
    }
}
