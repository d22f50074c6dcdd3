//! The app: one ECS world, its systems, and the renderer, shared by the window and headless runs.

use std::path::{Path, PathBuf};

use hecs::World;
use relief_input::{InputEvent, InputState, KeyMap};
use relief_material::ShadingMethod;
use relief_mesh::MeshReport;
use relief_render::{
    FrameReport, FrameTarget, GpuContext, MaterialId, OverlayPass, Renderer, Specular,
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
        let scene = extract_system(&self.world, &self.settings);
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
