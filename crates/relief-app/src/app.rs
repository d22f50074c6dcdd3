//! The app: one ECS world, its systems, and the renderer, shared by the window and headless runs.

use std::path::{Path, PathBuf};

use hecs::World;
use relief_input::{InputEvent, InputState, KeyMap};
use relief_material::ShadingMethod;
use relief_mesh::MeshReport;
use relief_render::{
    FrameReport, FrameTarget, GpuContext, MaterialId, MeshId, OverlayPass, Renderer, Specular,
};

use crate::AppError;
use crate::components::{Light, OrbitCamera, Renderable, Shading, Transform};
use crate::scenes::{DemoAssets, spawn_demo_cube, spawn_obj_scene};

use crate::settings::Settings;
use crate::systems::{extract_system, input_system, method_system, update_system};

/// The default key map, kept as data in `assets/keymap.toml`.
pub const DEFAULT_KEYMAP: &str = include_str!("../../../assets/keymap.toml");

/// The method keys of the default key map, generated from the method table's `key` column.
pub fn method_key_defaults() -> String {
    let mut text = String::from("[bindings]\n");
    for row in relief_render::method::all_specs() {
        text.push_str(&format!(
            "\"{}{}\" = [\"{}\"]\n",
            crate::systems::actions::SHADING_PREFIX,
            row.method.id(),
            row.key
        ));
    }
    text
}

/// Builds the default key map (the method keys from the method table, the rest from
/// `assets/keymap.toml`), with `user_file`'s bindings replacing those actions' defaults.
pub fn load_keymap(user_file: Option<&Path>) -> Result<KeyMap, AppError> {
    let mut map = KeyMap::from_toml_str(&method_key_defaults(), "the method table's keys")?;
    map.merge(&KeyMap::from_toml_str(
        DEFAULT_KEYMAP,
        "assets/keymap.toml",
    )?);
    if let Some(path) = user_file {
        let user = KeyMap::load(path)?;
        let known = crate::systems::actions::known();
        // A misspelt action would otherwise bind a key to nothing, silently.
        if let Some(unknown) = user
            .actions()
            .find(|action| !known.iter().any(|k| k == action))
        {
            return Err(AppError::UnknownAction {
                path: path.to_owned(),
                action: unknown.to_owned(),
                known,
            });
        }
        map.merge(&user);
    }
    Ok(map)
}

/// The world, its systems and the renderer.
pub struct App {
    /// The GPU the app renders with.
    pub gpu: GpuContext,
    /// The renderer holding the scene's meshes, materials and pipelines.
    pub renderer: Renderer,
    /// Entities and their components.
    pub world: World,
    /// User choices (method, pause, overlay, parallax, light).
    pub settings: Settings,
    input: InputState,
    materials: Vec<MaterialId>,
    last_report: FrameReport,
    shader_path: PathBuf,
    /// A loaded scene file's clear colour; `None` keeps the extract system's default.
    background: Option<[f32; 3]>,
}

/// What [`App::load_scene`] built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneReport {
    /// Objects in the file.
    pub objects: usize,
    /// Entities spawned (one per object, instance and OBJ submesh).
    pub draws: usize,
    /// Distinct methods the scene's objects start with.
    pub methods: Vec<ShadingMethod>,
    /// Materials whose parameters or effects the scene sets (they ignore the global settings).
    pub scene_owned_materials: usize,
    /// Things the file asks for that are not drawn as written.
    pub warnings: Vec<String>,
}

impl App {
    /// Creates an empty app rendering into `color_format` targets.
    pub fn new(
        gpu: GpuContext,
        color_format: wgpu::TextureFormat,
        keymap: KeyMap,
    ) -> Result<Self, AppError> {
        let renderer = Renderer::new(&gpu, color_format)?;
        Ok(Self {
            gpu,
            renderer,
            world: World::new(),
            settings: Settings::default(),
            input: InputState::new(keymap),
            materials: Vec::new(),
            last_report: FrameReport::default(),
            shader_path: PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../shaders")),
            background: None,
        })
    }

    /// Adds the tutorial's rock cube.
    pub fn load_demo_cube(&mut self, assets: &DemoAssets) -> Result<(), AppError> {
        let materials = spawn_demo_cube(
            &mut self.world,
            &mut self.renderer,
            &self.gpu,
            assets,
            &self.settings,
        )?;
        self.materials.extend(materials);
        Ok(())
    }

    /// Adds every mesh of an OBJ file with its materials and returns the mesh report.
    pub fn load_obj(&mut self, path: &Path) -> Result<MeshReport, AppError> {
        let (materials, report) = spawn_obj_scene(
            &mut self.world,
            &mut self.renderer,
            &self.gpu,
            path,
            &self.settings,
        )?;
        self.materials.extend(materials);
        Ok(report)
    }

    /// Adds one surface of a custom scene: `mesh` drawn with `textures` at `transform`, shaded by
    /// the current method. Its material follows the parallax settings like the demo's.
    pub fn spawn_surface(
        &mut self,
        mesh: &relief_mesh::Mesh,
        textures: relief_material::MaterialTextures,
        transform: Transform,
    ) -> hecs::Entity {
        let mesh = self.renderer.add_mesh(&self.gpu, mesh);
        let material = self.renderer.add_material_textures(
            &self.gpu,
            textures,
            self.settings.parallax,
            Specular::default(),
        );
        self.materials.push(material);
        self.world.spawn((
            transform,
            Renderable {
                mesh,
                material,
                submesh: None,
            },
            Shading(self.settings.method),
        ))
    }

    /// Adds the objects, light and camera of a scene file (`docs/scenes.md`).
    ///
    /// Objects with a `shape` get the bundled rock material, objects with an `obj` their MTL
    /// materials. A material an object sets parameters or effects for is the scene's: it is kept
    /// out of the list the global settings are applied to each frame, so the override survives.
    pub fn load_scene(&mut self, path: &Path) -> Result<SceneReport, AppError> {
        let scene = crate::scene_file::load(path)?;
        let mut report = SceneReport {
            objects: scene.objects.len(),
            ..SceneReport::default()
        };
        if scene.ignored_lights > 0 {
            report.warnings.push(format!(
                "{}: the renderer has one point light; {} more ignored",
                path.display(),
                scene.ignored_lights
            ));
        }
        let mut assets: Option<DemoAssets> = None;
        // Shapes are uploaded once per scene, and the rock material once for every object that
        // follows the global settings; an object that owns its material gets its own.
        let mut shape_meshes: Vec<(String, MeshId, glam::Vec3, f32)> = Vec::new();
        let mut shared_rock: Option<MaterialId> = None;
        // Bounding spheres of every drawn copy, for `camera = "auto"` and the light's reach.
        let mut spheres: Vec<(glam::Vec3, f32)> = Vec::new();
        for object in &scene.objects {
            let method = object.overrides.method.unwrap_or(self.settings.method);
            if !report.methods.contains(&method) {
                report.methods.push(method);
            }
            // (mesh, material, submesh) parts of the object, and its local bounding sphere.
            let (parts, materials, centre, radius) = match &object.source {
                crate::scene_file::Source::Shape(name) => {
                    let (mesh, centre, radius) = match shape_meshes.iter().find(|m| &m.0 == name) {
                        Some(&(_, mesh, centre, radius)) => (mesh, centre, radius),
                        None => {
                            let mesh = if name == "plane" {
                                relief_mesh::shapes::plane(1.0)
                            } else {
                                relief_mesh::shapes::cube(1.0)
                            };
                            let bounds = mesh.bounds();
                            let (min, max) =
                                (glam::Vec3::from(bounds.min), glam::Vec3::from(bounds.max));
                            let entry = (
                                self.renderer.add_mesh(&self.gpu, &mesh),
                                (min + max) * 0.5,
                                (max - min).length() * 0.5,
                            );
                            shape_meshes.push((name.clone(), entry.0, entry.1, entry.2));
                            entry
                        }
                    };
                    let owned = object.overrides.owns_material();
                    let material = match shared_rock.filter(|_| !owned) {
                        Some(material) => material,
                        None => {
                            let found = match assets.take() {
                                Some(found) => found,
                                None => DemoAssets::locate()?,
                            };
                            let mut rock = found.rock_material();
                            assets = Some(found);
                            rock.params = self.settings.parallax;
                            let material = self.renderer.add_material(&self.gpu, &rock, "rock")?;
                            if !owned {
                                shared_rock = Some(material);
                                self.materials.push(material);
                            }
                            material
                        }
                    };
                    // The shared material is in the settings' list already; only an owned one
                    // goes through the override step below.
                    let materials = if owned { vec![material] } else { Vec::new() };
                    (vec![(mesh, material, None)], materials, centre, radius)
                }
                crate::scene_file::Source::Obj(file) => {
                    // The OBJ path of `relief view --obj`, into a world of its own: its entities
                    // are copied in with the object's transform; its camera and light are not.
                    let mut loaded = World::new();
                    let (materials, _) = spawn_obj_scene(
                        &mut loaded,
                        &mut self.renderer,
                        &self.gpu,
                        file,
                        &self.settings,
                    )?;
                    let parts = loaded
                        .query::<&Renderable>()
                        .iter()
                        .map(|r| (r.mesh, r.material, r.submesh))
                        .collect();
                    let (centre, radius) = loaded
                        .query::<&OrbitCamera>()
                        .iter()
                        .next()
                        .map_or((glam::Vec3::ZERO, 1.0), |c| (c.target, c.distance / 2.4));
                    (parts, materials, centre, radius)
                }
            };
            let owned = object.overrides.owns_material();
            for &material in &materials {
                if owned {
                    let overrides = &object.overrides;
                    let mut params = self.settings.parallax;
                    if let Some(scale) = overrides.scale {
                        params.scale = scale;
                    }
                    if overrides.bias.is_some() {
                        params.bias = overrides.bias;
                    }
                    if let Some(steps) = overrides.steps {
                        params = params.with_steps(steps);
                        params.cone_steps = steps;
                    }
                    self.renderer.set_parallax(&self.gpu, material, params)?;
                    self.renderer.set_effects(
                        material,
                        overrides.effects.unwrap_or(self.settings.effects),
                    )?;
                    report.scene_owned_materials += 1;
                } else {
                    self.materials.push(material);
                }
            }
            let max_scale = object.transform.scale.abs().max_element();
            for offset in &object.offsets {
                let transform = Transform {
                    translation: object.transform.translation + *offset,
                    ..object.transform
                };
                spheres.push((
                    transform.matrix().transform_point3(centre),
                    radius * max_scale,
                ));
                for &(mesh, material, submesh) in &parts {
                    self.world.spawn((
                        transform,
                        Renderable {
                            mesh,
                            material,
                            submesh,
                        },
                        Shading(method),
                    ));
                    report.draws += 1;
                }
            }
        }
        let (min, max) = spheres.iter().fold(
            (
                glam::Vec3::splat(f32::INFINITY),
                glam::Vec3::splat(f32::NEG_INFINITY),
            ),
            |(min, max), &(c, r)| (min.min(c - r), max.max(c + r)),
        );
        let (centre, radius) = if min.is_finite() && max.is_finite() {
            ((min + max) * 0.5, ((max - min).length() * 0.5).max(1e-3))
        } else {
            (glam::Vec3::ZERO, 1.0)
        };
        let camera = match scene.camera {
            crate::scene_file::SceneCamera::Auto => {
                let fov_y = 45f32.to_radians();
                // The bounding sphere fits the vertical field of view (and a wider image's
                // horizontal one), with a margin.
                OrbitCamera {
                    target: centre,
                    distance: radius / (fov_y * 0.5).sin() * 1.05,
                    yaw: 0.55,
                    pitch: 0.42,
                    fov_y,
                }
            }
            crate::scene_file::SceneCamera::Explicit {
                position,
                target,
                fov_y,
            } => {
                let d = position - target;
                let distance = d.length();
                OrbitCamera {
                    target,
                    distance,
                    yaw: d.x.atan2(d.z),
                    pitch: (d.y / distance).clamp(-1.0, 1.0).asin(),
                    fov_y,
                }
            }
        };
        let lights: Vec<hecs::Entity> = self
            .world
            .query::<(hecs::Entity, &Light)>()
            .iter()
            .map(|(e, _)| e)
            .collect();
        for entity in lights {
            let _ = self.world.despawn(entity);
        }
        match scene.light {
            Some(light) => {
                // The extract system places the light at `target + reach · offset(settings)`:
                // with a reach of 1, these settings put it exactly where the file says.
                let offset = light.position - camera.target;
                self.settings.light_radius = offset.x.hypot(offset.z);
                self.settings.light_angle = offset.x.atan2(offset.z);
                self.settings.light_height = offset.y;
                self.world.spawn((Light {
                    color: light.color,
                    ambient: scene.ambient,
                    reach: 1.0,
                },));
            }
            None => {
                self.world.spawn((Light {
                    color: glam::Vec3::ONE,
                    ambient: scene.ambient,
                    reach: radius,
                },));
            }
        }
        self.set_camera(camera);
        self.background = Some(scene.background);
        for warning in &report.warnings {
            log::warn!("{warning}");
        }
        Ok(report)
    }

    /// Replaces the camera (and adds a white light if the world has none).
    pub fn set_camera(&mut self, camera: OrbitCamera) {
        let cameras: Vec<hecs::Entity> = self
            .world
            .query::<(hecs::Entity, &OrbitCamera)>()
            .iter()
            .map(|(e, _)| e)
            .collect();
        for entity in cameras {
            let _ = self.world.despawn(entity);
        }
        self.world.spawn((camera,));
        if self.world.query::<&Light>().iter().next().is_none() {
            self.world.spawn((Light {
                color: glam::Vec3::ONE,
                ambient: 0.08,
                reach: 1.0,
            },));
        }
    }

    /// Feeds one device event to the input system.
    pub fn handle_input(&mut self, event: &InputEvent) {
        self.input.handle(event);
    }

    /// Sets the shading method of the selected entities (all when none is selected), as a
    /// method key would.
    pub fn set_method(&mut self, method: ShadingMethod) {
        self.settings.requested_method = Some(method);
        crate::systems::method_system(&mut self.world, &mut self.settings);
    }

    /// Runs the input and update systems for a frame `dt` seconds long.
    pub fn update(&mut self, dt: f32) {
        input_system(&mut self.world, &self.input, &mut self.settings);
        self.input.end_frame();
        // The overlay may have asked for a method since the input system ran.
        method_system(&mut self.world, &mut self.settings);
        update_system(&mut self.world, &self.settings, dt);
        self.apply_parallax();
        if std::mem::take(&mut self.settings.shader_reload_requested) {
            self.reload_shader();
        }
    }

    /// The folder [`actions::SHADER_RELOAD`](crate::systems::actions::SHADER_RELOAD) reads the
    /// shader library from; by default this repository's `shaders/`.
    pub fn set_shader_path(&mut self, path: PathBuf) {
        self.shader_path = path;
    }

    fn reload_shader(&mut self) {
        let result = relief_render::shader::ShaderLibrary::load(&self.shader_path)
            .and_then(|library| self.renderer.reload_shaders(&self.gpu, library));
        self.settings.shader_error = match result {
            Ok(()) => {
                log::info!("reloaded {}", self.shader_path.display());
                None
            }
            Err(error) => {
                log::error!("{error}; keeping the previous shader");
                Some(error.to_string())
            }
        };
    }

    fn apply_parallax(&mut self) {
        for &material in &self.materials {
            if self.renderer.effects(material) != Some(self.settings.effects)
                && let Err(error) = self.renderer.set_effects(material, self.settings.effects)
            {
                log::warn!("{error}");
            }
            if self.renderer.parallax(material) != Some(self.settings.parallax)
                && let Err(error) =
                    self.renderer
                        .set_parallax(&self.gpu, material, self.settings.parallax)
            {
                log::warn!("{error}");
            }
        }
    }

    /// Extracts the frame from the world and draws it, with `overlay` on top when given.
    pub fn render(
        &mut self,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<&FrameReport, AppError> {
        let mut scene = extract_system(&self.world, &self.settings);
        if let Some(background) = self.background {
            scene.clear_color = background.map(f64::from);
        }
        self.last_report = self.renderer.render(&self.gpu, &scene, target, overlay)?;
        Ok(&self.last_report)
    }

    /// What the last rendered frame did.
    pub fn last_report(&self) -> &FrameReport {
        &self.last_report
    }
}

#[cfg(test)]
mod tests {
    use crate::{AppError, load_keymap};

    #[test]
    fn every_method_has_its_table_key_in_the_default_map() {
        let map = load_keymap(None).expect("defaults");
        for row in relief_render::method::all_specs() {
            let action = format!("shading.{}", row.method.id());
            let triggers = map.triggers_for(&action);
            assert_eq!(triggers.len(), 1, "{action}");
            assert_eq!(
                triggers[0],
                relief_input::Trigger::parse(row.key).expect("a key name"),
                "{action}"
            );
        }
        assert!(
            !map.triggers_for("pause").is_empty(),
            "the file's bindings stay"
        );
    }

    #[test]
    fn a_user_key_map_overrides_defaults_and_a_misspelt_action_is_named() {
        let dir = std::env::temp_dir().join(format!("relief-keymap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let good = dir.join("good.toml");
        std::fs::write(&good, "[bindings]\n\"pause\" = [\"P\"]\n").expect("write");
        let map = load_keymap(Some(&good)).expect("a valid user map loads");
        assert_eq!(map.triggers_for("pause").len(), 1);
        assert_eq!(
            map.triggers_for("pause")[0].to_string().to_lowercase(),
            "keyp"
        );
        assert!(
            !map.triggers_for("quit").is_empty(),
            "unlisted actions keep their defaults"
        );

        let typo = dir.join("typo.toml");
        std::fs::write(&typo, "[bindings]\n\"pasue\" = [\"P\"]\n").expect("write");
        let error = load_keymap(Some(&typo)).expect_err("a misspelt action is an error");
        assert!(matches!(error, AppError::UnknownAction { .. }));
        let message = error.to_string();
        assert!(
            message.contains("typo.toml")
                && message.contains("\"pasue\"")
                && message.contains("pause"),
            "{message}"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }
}
