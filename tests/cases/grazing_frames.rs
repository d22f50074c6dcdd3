//! Grazing frames: the rock cube and the probe face drawn into `Rgba32Float` targets at the
//! poses where parallax arithmetic breaks (views 5°, 1° and 0.1° above a face, the eye inside
//! the relief's depth, the eye exactly in the face's plane), by every method with and without
//! every effect, counting non-finite pixels; and meshes whose tangents are unusable.
//!
//! Three renderers look at each pose, because each hides NaN differently: the probe output
//! (UV, height, coverage) and the step counts write `finite_or(…)` of what they computed, so they
//! only show NaN that escapes those guards; the lit colour is unguarded, and an 8-bit target
//! would turn NaN into black or white, so the colour is drawn into a float target too.

use glam::{Mat4, Vec3};
use relief::material::{Effects, MaterialTextures, ParallaxParams, ShadingMethod};
use relief::mesh::{Mesh, shapes};
use relief::render::shader::ShaderLibrary;
use relief::render::variant::FragmentOutput;
use relief::render::{
    Camera, DrawItem, FrameReport, FrameScene, FrameTarget, GpuContext, MaterialId, MeshId,
    OffscreenTarget, PROBE_FORMAT, PointLight, Renderer, Specular,
};

use super::support::gpu;

/// Image side: small, lavapipe is slow.
const SIZE: u32 = 64;
/// `s`, with the centred bias `b = −s/2`: the relief spans `±s/2` around the face, so an eye
/// `s/4` above or below the face is inside it either way.
const SCALE: f32 = 0.04;
/// What each renderer writes, named for the report.
const OUTPUTS: [(&str, FragmentOutput); 3] = [
    ("probe", FragmentOutput::Probe),
    ("steps", FragmentOutput::Steps),
    ("colour", FragmentOutput::Shaded),
];
const EFFECTS: [(&str, Effects); 2] = [("none", Effects::NONE), ("all", Effects::ALL)];

/// One renderer with the rock material and every mesh of the rig.
struct Lane {
    name: &'static str,
    renderer: Renderer,
    material: MaterialId,
    meshes: Vec<MeshId>,
}

/// The three renderers over one GPU and one float target.
struct Rig {
    gpu: GpuContext,
    lanes: Vec<Lane>,
    target: OffscreenTarget,
}

fn params() -> ParallaxParams {
    ParallaxParams {
        // A coarse reference grid (32 steps a side instead of 1024): the reference's NaN
        // behaviour does not depend on the density, and the fine grid costs a second a frame.
        grid_density: 1.0 / 32.0,
        ..ParallaxParams::with_scale_bias(SCALE, -SCALE / 2.0)
    }
}

impl Rig {
    fn new() -> Option<Self> {
        Self::with_library(ShaderLibrary::bundled())
    }

    /// A rig whose renderers compose `library` (a deliberately broken one shows the counts work).
    fn with_library(library: ShaderLibrary) -> Option<Self> {
        let gpu = gpu()?;
        let assets = super::support::repo_assets();
        let textures =
            MaterialTextures::load(&assets.rock_material(), "rock").expect("the rock loads");
        let lanes = OUTPUTS
            .iter()
            .map(|&(name, output)| {
                let mut renderer =
                    Renderer::with_library(&gpu, PROBE_FORMAT, library.clone(), output)
                        .expect("renderer");
                let material = renderer.add_material_textures(
                    &gpu,
                    textures.clone(),
                    params(),
                    Specular::default(),
                );
                Lane {
                    name,
                    renderer,
                    material,
                    meshes: Vec::new(),
                }
            })
            .collect();
        let target = OffscreenTarget::with_format(&gpu, SIZE, SIZE, PROBE_FORMAT).expect("target");
        Some(Self { gpu, lanes, target })
    }

    /// Adds `mesh` to every lane; returns its index for [`Rig::render`].
    fn add_mesh(&mut self, mesh: &Mesh) -> usize {
        for lane in &mut self.lanes {
            let id = lane.renderer.add_mesh(&self.gpu, mesh);
            lane.meshes.push(id);
        }
        self.lanes[0].meshes.len() - 1
    }

    /// Raw texels of lane `lane` drawing mesh `mesh` at `pose`: nothing zeroed or filtered.
    fn render(
        &mut self,
        lane: usize,
        mesh: usize,
        pose: &Pose,
        method: ShadingMethod,
        effects: Effects,
    ) -> (Vec<[f32; 4]>, FrameReport) {
        let lane = &mut self.lanes[lane];
        lane.renderer
            .set_effects(lane.material, effects)
            .expect("material exists");
        let scene = FrameScene {
            camera: Camera {
                eye: pose.eye,
                target: pose.target,
                fov_y: 0.9,
                near: pose.near,
                far: 50.0,
            },
            light: PointLight {
                position: pose.light,
                color: Vec3::ONE,
                ambient: 0.1,
                kind: relief::render::LightKind::Point,
            },
            draws: vec![DrawItem {
                mesh: lane.meshes[mesh],
                material: lane.material,
                submesh: None,
                transform: Mat4::IDENTITY,
                method,
            }],
            clear_color: [0.0; 3],
            view: relief_render::views::ViewMode::Single,
        };
        let report = lane
            .renderer
            .render(
                &self.gpu,
                &scene,
                FrameTarget {
                    view: &self.target.view,
                    size: self.target.size,
                },
                None,
            )
            .expect("renders");
        (
            self.target.read_rgba32f(&self.gpu).expect("reads back"),
            report,
        )
    }
}

fn non_finite(texels: &[[f32; 4]]) -> usize {
    texels
        .iter()
        .filter(|t| t.iter().any(|x| !x.is_finite()))
        .count()
}

/// A camera and light placement relative to a face lying in the plane `y = face_y`, facing +Y.
struct Pose {
    name: String,
    eye: Vec3,
    target: Vec3,
    near: f32,
    light: Vec3,
    /// Whether the face must cover some pixels (so the pose is not vacuous).
    visible: bool,
}

/// A unit direction `elevation` degrees above the XZ plane, `azimuth` degrees around +Y from +Z.
fn direction(elevation: f32, azimuth: f32) -> Vec3 {
    let (e, a) = (elevation.to_radians(), azimuth.to_radians());
    Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos())
}

/// The grazing poses of a face at height `face_y` seen from `distance` away.
fn poses(face_y: f32, distance: f32) -> Vec<Pose> {
    let centre = Vec3::new(0.0, face_y, 0.0);
    let low_light = centre + 100.0 * direction(20.0, 60.0);
    let mut poses: Vec<Pose> = [5.0f32, 1.0, 0.1]
        .into_iter()
        .map(|elevation| Pose {
            name: format!("{elevation}° above"),
            eye: centre + distance * direction(elevation, 30.0),
            target: centre,
            near: 0.01,
            light: low_light,
            visible: true,
        })
        .collect();
    // sin(0) = 0: the eye's y is the face's y exactly. The light lies in the plane as well.
    poses.push(Pose {
        name: "in the plane".into(),
        eye: centre + distance * direction(0.0, 30.0),
        target: centre,
        near: 0.01,
        light: centre + 100.0 * direction(0.0, -45.0),
        visible: false,
    });
    // Over the face, inside the relief's depth or exactly in the plane, looking across it.
    for (name, height, visible) in [
        ("in the relief, s/4 above", SCALE / 4.0, true),
        ("in the relief, s/4 below", -SCALE / 4.0, true),
        ("in the plane, over the face", 0.0, false),
    ] {
        poses.push(Pose {
            name: name.into(),
            eye: Vec3::new(0.1, face_y + height, 0.3),
            target: Vec3::new(-0.1, face_y, -0.4),
            near: 1e-3,
            light: low_light,
            visible,
        });
    }
    poses
}

#[test]
fn grazing_frames_of_every_method_and_effect_have_no_non_finite_pixels() {
    let Some(mut rig) = Rig::new() else { return };
    let assets = super::support::repo_assets();
    let cube = rig.add_mesh(&assets.cube_mesh().expect("cube"));
    let mut face = shapes::plane(1.0);
    face.name = "probe face".into();
    let face = rig.add_mesh(&face);

    let mut failures = Vec::new();
    println!("non-finite pixels per pose ({SIZE}², summed over methods × effects none/all):");
    println!(
        "{:<40} {:>8} {:>6} {:>6} {:>6}",
        "pose", "covered", "probe", "steps", "colour"
    );
    // The cube's top face is at y = 0.5 (its faces map the texture 1:1, as the probe face does).
    for (mesh, mesh_name, face_y, distance) in [(face, "face", 0.0, 1.5), (cube, "cube", 0.5, 2.5)]
    {
        for pose in poses(face_y, distance) {
            let mut counts = [0usize; 3];
            let mut covered = 0;
            for &method in ShadingMethod::ALL {
                for (effects_name, effects) in EFFECTS {
                    for (lane, count) in counts.iter_mut().enumerate() {
                        let (texels, _) = rig.render(lane, mesh, &pose, method, effects);
                        let bad = non_finite(&texels);
                        *count += bad;
                        if lane == 0 {
                            covered += texels.iter().filter(|t| t[3] > 0.0).count();
                        }
                        if bad > 0 {
                            failures.push(format!(
                                "{mesh_name}, {}: {method} with effects {effects_name}, {} output: {bad} px",
                                pose.name, rig.lanes[lane].name
                            ));
                        }
                    }
                }
            }
            println!(
                "{:<40} {covered:>8} {:>6} {:>6} {:>6}",
                format!("{mesh_name}, {}", pose.name),
                counts[0],
                counts[1],
                counts[2]
            );
            if pose.visible {
                assert!(
                    covered > 0,
                    "{mesh_name}, {}: nothing drawn, the pose tests nothing",
                    pose.name
                );
            }
        }
    }
    assert!(
        failures.is_empty(),
        "non-finite pixels:\n{}",
        failures.join("\n")
    );
}

/// `mesh` with every vertex tangent replaced by `tangent` (the mesh still claims tangents).
fn with_tangents(mut mesh: Mesh, tangent: impl Fn(usize) -> [f32; 4]) -> Mesh {
    assert!(
        mesh.has_tangents,
        "{}: the shapes come with tangents",
        mesh.name
    );
    for (i, vertex) in mesh.vertices.iter_mut().enumerate() {
        vertex.tangent = tangent(i);
    }
    mesh
}

#[test]
fn meshes_with_unusable_tangents_draw_flat_without_nan_and_say_so() {
    let Some(mut rig) = Rig::new() else { return };
    let zero = |_| [0.0; 4];
    let nan = |_| [f32::NAN; 4];
    let all_bad = [
        (
            "plane, zero tangents",
            with_tangents(shapes::plane(1.0), zero),
        ),
        (
            "plane, NaN tangents",
            with_tangents(shapes::plane(1.0), nan),
        ),
        (
            "cube, zero tangents",
            with_tangents(shapes::cube(1.0), zero),
        ),
        ("cube, NaN tangents", with_tangents(shapes::cube(1.0), nan)),
    ];
    // Every other vertex bad (zero, NaN, infinite, NaN handedness): the frame is kept and the
    // shader's per-pixel fallback takes over around those vertices.
    let mixed = with_tangents(shapes::grid(1.0, 4), |i| match i % 8 {
        1 => [0.0; 4],
        3 => [f32::NAN; 4],
        5 => [f32::INFINITY, 0.0, 0.0, 1.0],
        7 => [1.0, 0.0, 0.0, f32::NAN],
        _ => [1.0, 0.0, 0.0, 1.0],
    });
    let poses = [
        Pose {
            name: "30° above".into(),
            eye: 2.0 * direction(30.0, 30.0),
            target: Vec3::ZERO,
            near: 0.01,
            light: 100.0 * direction(20.0, 60.0),
            visible: true,
        },
        Pose {
            name: "1° above".into(),
            eye: 2.0 * direction(1.0, 30.0),
            target: Vec3::ZERO,
            near: 0.01,
            light: 100.0 * direction(20.0, 60.0),
            visible: true,
        },
    ];
    let mut failures = Vec::new();
    let mut check = |rig: &mut Rig, name: &str, mesh: usize, expect_flat: bool| {
        let mut counts = [0usize; 3];
        for pose in &poses {
            for &method in ShadingMethod::ALL {
                let needs_frame = relief::render::method::spec(method).needs_tangents();
                for (effects_name, effects) in EFFECTS {
                    for (lane, count) in counts.iter_mut().enumerate() {
                        let (texels, report) = rig.render(lane, mesh, pose, method, effects);
                        let bad = non_finite(&texels);
                        *count += bad;
                        if bad > 0 {
                            failures.push(format!(
                                "{name}, {}: {method}, effects {effects_name}, {}: {bad} non-finite px",
                                pose.name, rig.lanes[lane].name
                            ));
                        }
                        let flat = expect_flat && needs_frame;
                        let degraded = if flat {
                            vec![relief::render::method::Fallback {
                                requested: method,
                                used: ShadingMethod::Flat,
                                why: relief::render::method::FallbackReason::NoTangents,
                            }]
                        } else {
                            Vec::new()
                        };
                        assert_eq!(report.degraded, degraded, "{name}: {method}");
                        let drawn = if flat { ShadingMethod::Flat } else { method };
                        assert!(
                            report.variants.iter().all(|key| key.method == drawn),
                            "{name}: {method} drew {:?}",
                            report.variants
                        );
                        // Silhouettes may legitimately discard a face seen this flat.
                        if lane == 0
                            && effects == Effects::NONE
                            && texels.iter().all(|t| t[3] <= 0.0)
                        {
                            failures.push(format!("{name}, {}: {method} drew nothing", pose.name));
                        }
                    }
                }
            }
        }
        println!(
            "{name:<28} non-finite px: probe {} steps {} colour {}",
            counts[0], counts[1], counts[2]
        );
    };
    for (name, mesh) in &all_bad {
        let id = rig.add_mesh(mesh);
        check(&mut rig, name, id, true);
    }
    let id = rig.add_mesh(&mixed);
    check(&mut rig, "grid, mixed tangents", id, false);
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

#[test]
fn the_counts_see_nan_that_reaches_a_frame() {
    // A control: a library whose lighting computes sqrt(−ambient) = NaN must show up in the
    // colour count, so a zero above means no NaN, not a target or readback that hides it. (The
    // same experiment with `finite_or` disabled, or the march's grazing guard removed, still
    // counts zero at every pose: rasterised fragments always see their face from the front,
    // and huge but finite UVs are sampled like any other.)
    let mut library = ShaderLibrary::bundled();
    let prelude = library.file_mut("prelude.wgsl").expect("the prelude");
    let ambient = "let ambient = frame.light_color.a;";
    assert!(prelude.text.contains(ambient), "the control's line moved");
    prelude.text = prelude
        .text
        .replace(ambient, "let ambient = sqrt(-frame.light_color.a);");
    let Some(mut rig) = Rig::with_library(library) else {
        return;
    };
    let face = rig.add_mesh(&shapes::plane(1.0));
    let pose = &poses(0.0, 1.5)[0];
    let (texels, _) = rig.render(2, face, pose, ShadingMethod::Occlusion, Effects::NONE);
    let covered = rig
        .render(0, face, pose, ShadingMethod::Occlusion, Effects::NONE)
        .0;
    let covered = covered.iter().filter(|t| t[3] > 0.0).count();
    assert!(covered > 0);
    assert_eq!(non_finite(&texels), covered, "every covered pixel is NaN");
}
