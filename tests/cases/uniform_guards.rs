//! Bad data never reaches the GPU unguarded: NaN, ±∞, ±10³⁰, 0 and subnormals in the camera,
//! the light, the transform, the material parameters and the specular look give a finite frame,
//! and the very frame the documented clamp of that value gives. (The exact block contents are
//! checked field by field in `relief-render`'s `uniforms` unit tests; this checks what a game
//! would see.)
//!
//! Frames are drawn lit, into a float target: an 8-bit target would show NaN as black or white.

use glam::{Mat4, Vec3};
use relief::material::{Effects, ParallaxParams, ShadingMethod};
use relief::render::shader::ShaderLibrary;
use relief::render::uniforms::{MAX_COORDINATE, MAX_INTENSITY, MAX_SCALE};
use relief::render::variant::FragmentOutput;
use relief::render::{
    Camera, DrawItem, FrameScene, FrameTarget, GpuContext, MaterialId, MeshId, OffscreenTarget,
    PROBE_FORMAT, PointLight, Renderer, Specular,
};

use super::support::gpu;

const SIZE: u32 = 48;
const SUBNORMAL: f32 = 1e-40;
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
/// The clear colour: negative, so covered pixels (colours ≥ 0) are told from the background.
const CLEAR: f64 = -1.0;

/// A lit plane drawn into a float target.
struct Lit {
    gpu: GpuContext,
    renderer: Renderer,
    plane: MeshId,
    material: MaterialId,
    target: OffscreenTarget,
}

impl Lit {
    fn new() -> Option<Self> {
        let gpu = gpu()?;
        let mut renderer = Renderer::with_library(
            &gpu,
            PROBE_FORMAT,
            ShaderLibrary::bundled(),
            FragmentOutput::Shaded,
        )
        .expect("renderer");
        let plane = renderer.add_mesh(&gpu, &relief::mesh::shapes::plane(1.0));
        let material = Self::material(&mut renderer, &gpu, Specular::default());
        let target = OffscreenTarget::with_format(&gpu, SIZE, SIZE, PROBE_FORMAT).expect("target");
        Some(Self {
            gpu,
            renderer,
            plane,
            material,
            target,
        })
    }

    /// A small procedural rock with every effect on, so the self-shadow march, silhouettes and
    /// the depth offset read the guarded values too.
    fn material(renderer: &mut Renderer, gpu: &GpuContext, specular: Specular) -> MaterialId {
        let height = relief::material::procedural::rock_height(32, 3);
        let normal = relief::material::bake::normal_from_height(&height, 0.04, true);
        let textures = super::support::textures(
            &super::support::solid([180; 3]),
            Some(&image::DynamicImage::ImageRgb8(normal)),
            Some(&height),
        );
        let id = renderer.add_material_textures(
            gpu,
            textures,
            ParallaxParams::with_scale_bias(0.04, -0.02),
            specular,
        );
        renderer
            .set_effects(id, Effects::ALL)
            .expect("the material exists");
        id
    }

    fn scene(&self) -> FrameScene {
        FrameScene {
            camera: Camera {
                eye: Vec3::new(0.6, 0.9, 1.2),
                target: Vec3::ZERO,
                fov_y: 0.9,
                near: 0.05,
                far: 20.0,
            },
            light: PointLight {
                position: Vec3::new(1.5, 2.0, 0.5),
                color: Vec3::new(1.0, 0.9, 0.8),
                ambient: 0.1,
                kind: relief::render::LightKind::Point,
            },
            draws: vec![DrawItem {
                mesh: self.plane,
                material: self.material,
                submesh: None,
                transform: Mat4::IDENTITY,
                method: ShadingMethod::Occlusion,
            }],
            clear_color: [CLEAR; 3],
            view: relief_render::views::ViewMode::Single,
        }
    }

    fn frame(&mut self, scene: &FrameScene) -> Vec<[f32; 4]> {
        self.renderer
            .render(
                &self.gpu,
                scene,
                FrameTarget {
                    view: &self.target.view,
                    size: self.target.size,
                },
                None,
            )
            .expect("renders");
        self.target.read_rgba32f(&self.gpu).expect("reads back")
    }
}

fn non_finite(frame: &[[f32; 4]]) -> usize {
    frame
        .iter()
        .filter(|t| t.iter().any(|x| !x.is_finite()))
        .count()
}

fn covered(frame: &[[f32; 4]]) -> usize {
    frame.iter().filter(|t| t[0] >= 0.0).count()
}

/// Bit-exact equality of two frames (NaN included).
fn same(a: &[[f32; 4]], b: &[[f32; 4]]) -> bool {
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Positions: NaN → 0, subnormal → 0, clamped to ±10⁶ (`Camera::sanitized`,
/// `PointLight::sanitized`).
fn coordinate(v: f32) -> f32 {
    if v.is_nan() || v.is_subnormal() {
        0.0
    } else {
        v.clamp(-MAX_COORDINATE, MAX_COORDINATE)
    }
}

/// Light colour and ambient: NaN → 0, subnormal → 0, clamped to [0, 10³].
fn intensity(v: f32) -> f32 {
    if v.is_nan() || v.is_subnormal() {
        0.0
    } else {
        v.clamp(0.0, MAX_INTENSITY)
    }
}

/// Draws `hostile` and `clamped` and asserts both frames finite and identical.
fn assert_guarded(lit: &mut Lit, what: &str, hostile: &FrameScene, clamped: &FrameScene) {
    let bad = lit.frame(hostile);
    assert_eq!(non_finite(&bad), 0, "{what}: non-finite pixels");
    let good = lit.frame(clamped);
    assert!(
        same(&bad, &good),
        "{what}: differs from its documented clamp"
    );
}

#[test]
fn hostile_cameras_and_lights_draw_the_frame_of_their_documented_clamp() {
    let Some(mut lit) = Lit::new() else { return };
    let base = lit.frame(&lit.scene());
    assert!(covered(&base) > 100, "the plane is in view");
    for v in HOSTILE {
        for axis in 0..3 {
            let (mut hostile, mut clamped) = (lit.scene(), lit.scene());
            hostile.light.position[axis] = v;
            clamped.light.position[axis] = coordinate(v);
            assert_eq!(hostile.light.sanitized(), clamped.light);
            assert_guarded(
                &mut lit,
                &format!("light position[{axis}] = {v}"),
                &hostile,
                &clamped,
            );

            let (mut hostile, mut clamped) = (lit.scene(), lit.scene());
            hostile.light.color[axis] = v;
            clamped.light.color[axis] = intensity(v);
            assert_guarded(
                &mut lit,
                &format!("light colour[{axis}] = {v}"),
                &hostile,
                &clamped,
            );

            let (mut hostile, mut clamped) = (lit.scene(), lit.scene());
            hostile.camera.eye[axis] = v;
            clamped.camera.eye[axis] = coordinate(v);
            assert_eq!(hostile.camera.sanitized(), clamped.camera);
            assert_guarded(&mut lit, &format!("eye[{axis}] = {v}"), &hostile, &clamped);

            let (mut hostile, mut clamped) = (lit.scene(), lit.scene());
            hostile.camera.target[axis] = v;
            clamped.camera.target[axis] = coordinate(v);
            assert_guarded(
                &mut lit,
                &format!("target[{axis}] = {v}"),
                &hostile,
                &clamped,
            );
        }
        let (mut hostile, mut clamped) = (lit.scene(), lit.scene());
        hostile.light.ambient = v;
        clamped.light.ambient = intensity(v);
        assert_guarded(&mut lit, &format!("ambient = {v}"), &hostile, &clamped);

        // Projection parameters: compared with `Camera::sanitized`, whose docs give the ranges
        // (the unit tests spell out each value).
        for (field, set) in [
            (
                "fov_y",
                (|c: &mut Camera, v| c.fov_y = v) as fn(&mut Camera, f32),
            ),
            ("near", |c, v| c.near = v),
            ("far", |c, v| c.far = v),
        ] {
            let mut hostile = lit.scene();
            set(&mut hostile.camera, v);
            let clamped = FrameScene {
                camera: hostile.camera.sanitized(),
                ..hostile.clone()
            };
            let c = clamped.camera;
            assert!(
                c.fov_y.is_finite() && c.near > 0.0 && c.far > c.near && c.far.is_finite(),
                "{field} = {v}: {c:?}"
            );
            assert_guarded(&mut lit, &format!("{field} = {v}"), &hostile, &clamped);
        }
    }
    // The eye on the target: look along −Z instead of a NaN view matrix that draws nothing.
    let mut on_target = lit.scene();
    on_target.camera.eye = Vec3::new(0.0, 1.0, 0.0);
    on_target.camera.target = on_target.camera.eye;
    on_target.camera.near = 0.01;
    let frame = lit.frame(&on_target);
    assert_eq!(non_finite(&frame), 0, "eye = target");
}

#[test]
fn hostile_parameters_draw_the_frame_of_their_documented_clamp() {
    let Some(mut lit) = Lit::new() else { return };
    let material = lit.material;
    let depth = |v: f32| {
        if !v.is_finite() || v.is_subnormal() {
            0.0
        } else {
            v.clamp(-MAX_SCALE, MAX_SCALE)
        }
    };
    let scene = lit.scene();
    for v in HOSTILE {
        for (field, hostile, clamped) in [
            (
                "s",
                ParallaxParams::with_scale_bias(v, -0.02),
                ParallaxParams::with_scale_bias(depth(v), -0.02),
            ),
            (
                "b",
                ParallaxParams::with_scale_bias(0.04, v),
                ParallaxParams::with_scale_bias(0.04, depth(v)),
            ),
        ] {
            lit.renderer
                .set_parallax(&lit.gpu, material, hostile)
                .expect("the material exists");
            assert_eq!(
                lit.renderer.parallax(material),
                Some(clamped),
                "{field} = {v}"
            );
            let bad = lit.frame(&scene);
            lit.renderer
                .set_parallax(&lit.gpu, material, clamped)
                .expect("the material exists");
            let good = lit.frame(&scene);
            assert_eq!(non_finite(&bad), 0, "{field} = {v}");
            assert!(same(&bad, &good), "{field} = {v}: differs from its clamp");
        }
    }
    // Counts past every loop bound run the bound.
    let huge = ParallaxParams {
        min_layers: u32::MAX,
        max_layers: u32::MAX,
        refine_steps: u32::MAX,
        cone_steps: u32::MAX,
        shadow_steps: u32::MAX,
        ..ParallaxParams::with_scale_bias(0.04, -0.02)
    };
    lit.renderer
        .set_parallax(&lit.gpu, material, huge)
        .expect("the material exists");
    let clamped = lit
        .renderer
        .parallax(material)
        .expect("the material exists");
    use relief::render::uniforms::{
        MAX_CONE_STEPS, MAX_LAYERS, MAX_REFINE_STEPS, MAX_SHADOW_STEPS,
    };
    assert_eq!(
        (
            clamped.min_layers,
            clamped.max_layers,
            clamped.refine_steps,
            clamped.cone_steps,
            clamped.shadow_steps
        ),
        (
            MAX_LAYERS,
            MAX_LAYERS,
            MAX_REFINE_STEPS,
            MAX_CONE_STEPS,
            MAX_SHADOW_STEPS
        )
    );
    for method in ShadingMethod::ALL {
        let mut scene = lit.scene();
        scene.draws[0].method = *method;
        assert_eq!(
            non_finite(&lit.frame(&scene)),
            0,
            "{method} at the loop bounds"
        );
    }
}

#[test]
fn hostile_specular_looks_draw_the_frame_of_their_documented_clamp() {
    let Some(mut lit) = Lit::new() else { return };
    let frame_with = |lit: &mut Lit, specular: Specular| {
        let material = Lit::material(&mut lit.renderer, &lit.gpu, specular);
        let mut scene = lit.scene();
        scene.draws[0].material = material;
        // Light and eye mirrored about the normal at the centre: the highlight's peak, where
        // n·h = 1 and an infinite exponent would be 0·∞.
        scene.light.position = Vec3::new(-0.6, 0.9, -1.2);
        lit.frame(&scene)
    };
    for v in HOSTILE {
        let exponent = if v.is_nan() { 32.0 } else { v.clamp(1.0, 1e4) };
        let plain = Specular::default();
        let bad = frame_with(
            &mut lit,
            Specular {
                exponent: v,
                ..plain
            },
        );
        let good = frame_with(&mut lit, Specular { exponent, ..plain });
        assert_eq!(non_finite(&bad), 0, "exponent = {v}");
        assert!(same(&bad, &good), "exponent = {v}: differs from {exponent}");
        let bad = frame_with(
            &mut lit,
            Specular {
                strength: v,
                ..plain
            },
        );
        let good = frame_with(
            &mut lit,
            Specular {
                strength: intensity(v),
                ..plain
            },
        );
        assert_eq!(non_finite(&bad), 0, "strength = {v}");
        assert!(same(&bad, &good), "strength = {v}: differs from its clamp");
    }
}

#[test]
fn hostile_transforms_draw_the_frame_of_their_documented_clamp() {
    let Some(mut lit) = Lit::new() else { return };
    let empty = vec![[CLEAR as f32, CLEAR as f32, CLEAR as f32, 1.0]; (SIZE * SIZE) as usize];
    let with = |lit: &Lit, transform: Mat4| {
        let mut scene = lit.scene();
        scene.draws[0].transform = transform;
        scene
    };
    for v in HOSTILE {
        for element in 0..16 {
            let mut columns = Mat4::IDENTITY.to_cols_array();
            columns[element] = v;
            let hostile = with(&lit, Mat4::from_cols_array(&columns));
            let what = format!("model element {element} = {v}");
            let frame = lit.frame(&hostile);
            assert_eq!(non_finite(&frame), 0, "{what}");
            if !v.is_finite() {
                // A non-finite transform collapses the draw: nothing is drawn.
                assert!(same(&frame, &empty), "{what}: something was drawn");
                continue;
            }
            // Finite: each element clamped to ±10⁶ (subnormals flushed), the projective row
            // (elements 3, 7, 11, 15) set to (0, 0, 0, 1).
            let mut clamped = Mat4::IDENTITY.to_cols_array();
            if element % 4 != 3 {
                clamped[element] = coordinate(v);
            }
            let clamped = with(&lit, Mat4::from_cols_array(&clamped));
            assert_guarded(&mut lit, &what, &hostile, &clamped);
        }
    }
    // A plane squashed along its own normal is still that plane, lit as it was: the normal
    // matrix of a singular transform keeps its surviving faces' normals.
    let identity = lit.frame(&lit.scene());
    let flattened = lit.frame(&with(&lit, Mat4::from_scale(Vec3::new(1.0, 0.0, 1.0))));
    assert_eq!(non_finite(&flattened), 0);
    assert!(
        same(&flattened, &identity),
        "a plane scaled flat along its normal is lit differently"
    );
}
