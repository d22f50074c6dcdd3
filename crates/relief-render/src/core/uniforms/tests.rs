//! Every field of every block's constructor fed NaN, ±∞, ±10³⁰, 0 and subnormals: the block
//! is finite and equals the clamp its constructor documents. The expected values are spelled
//! out here from the docs, not computed with `clamp_finite`.

use super::*;
use crate::core::material::{Specular, sanitize};
use crate::core::method::spec;
use glam::{Mat3, Vec3};
use relief_material::{ParallaxParams, ShadingMethod};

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
        kind: crate::core::scene::LightKind::Point,
    }
}

#[test]
fn a_directional_light_is_a_unit_vector_towards_it_with_w_zero() {
    use crate::core::scene::LightKind;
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
        let check = |c: Camera, expected: Camera, aspect_in: f32, aspect_out: f32, what: &str| {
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
                crate::core::scene::LightKind::Point
            } else {
                crate::core::scene::LightKind::Directional {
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
                assert_eq!(block.handedness, 1.0);
                assert_eq!(
                    (block.grid_steps, block.uv_length, block.world_uv_length),
                    (7, 1.0, 0.0)
                );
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
    assert_eq!(
        (
            identity.grid_steps,
            identity.uv_length,
            identity.world_uv_length
        ),
        (0, 1.0, 1.0)
    );
    // A mirror keeps outward normals (as M⁻ᵀ does) and says it mirrors.
    let mirror = ObjectUniform::new(
        Mat4::from_scale(Vec3::new(-1.0, 1.0, 1.0)),
        0,
        1.0,
        [0.0; 4],
    );
    assert_eq!(mirror.handedness, -1.0);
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
    assert_eq!(flat.handedness, 1.0);
    assert_eq!(flat.world_uv_length, 0.0, "no volume, no depth offset");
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
        assert_eq!(block.uv_length, uv_length, "uv_length = {v}");
        let world = (f64::from(uv_length) * det.cbrt()).clamp(0.0, 1e6) as f32;
        assert!(
            (block.world_uv_length - world).abs() <= world * 1e-6,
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
    for (steps, expected) in [(0, 0), (1, 1), (65_535, 65_535), (u32::MAX, 65_535)] {
        let block = ObjectUniform::new(model(), steps, 1.0, [0.0; 4]);
        assert_eq!(block.grid_steps, expected, "grid steps {steps}");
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
