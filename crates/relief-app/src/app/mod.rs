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
use crate::scenes::{DemoAssets, spawn_demo_cube};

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
    pub(crate) materials: Vec<MaterialId>,
    last_report: FrameReport,
    shader_path: PathBuf,
    /// A loaded scene file's clear colour; `None` keeps the extract system's default.
    pub(crate) background: Option<[f32; 3]>,
    /// The scene or OBJ file [`App::open`] last opened, and the files it was built from.
    pub(crate) source: Option<(PathBuf, FileKind, Vec<PathBuf>)>,
    /// The camera the last scene file asked for (`None` after an OBJ), so a reload knows whether
    /// the file's camera changed or the user's orbit may stay.
    pub(crate) camera_spec: Option<crate::scene_file::SceneCamera>,
    /// Why the last shader reload failed, and why the last scene (re)load failed; shown together.
    shader_failure: Option<String>,
    scene_failure: Option<String>,
}

/// What [`App::open`] opened.
#[derive(Clone, Debug)]
pub enum Opened {
    /// A scene file.
    Scene(SceneReport),
    /// An OBJ file.
    Obj(Box<MeshReport>),
}

/// The kinds of file [`App::open`] takes, told by the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// `.toml`: a scene file (`docs/scenes.md`).
    Scene,
    /// `.obj`: an OBJ file with its MTL materials.
    Obj,
}

impl FileKind {
    /// What the error for any other file says is accepted.
    pub const ACCEPTED: &'static str = "a scene file (.toml) or an OBJ file (.obj)";

    /// The kind of `path` by its extension (any case), or an error naming the file and what is
    /// accepted.
    pub fn of(path: &Path) -> Result<Self, AppError> {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("toml") => Ok(Self::Scene),
            Some("obj") => Ok(Self::Obj),
            _ => Err(AppError::Unsupported {
                path: path.to_owned(),
                accepted: Self::ACCEPTED,
            }),
        }
    }
}

/// Every file an OBJ load read or looked for: the OBJ, its MTL libraries and their textures.
pub(crate) fn obj_files(report: &MeshReport) -> Vec<PathBuf> {
    let mut files = vec![report.file.clone()];
    files.extend(report.mtl_files.iter().cloned());
    for material in &report.materials {
        for texture in [
            &material.albedo_map,
            &material.normal_map,
            &material.height_map,
        ]
        .into_iter()
        .flatten()
        {
            files.push(texture.path.clone());
        }
    }
    files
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
    /// Every file the scene was built from or looked for: the scene file, its OBJs, their MTL
    /// libraries and textures, and the bundled rock's textures when a shape uses them (what hot
    /// reload watches).
    pub files: Vec<PathBuf>,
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
            source: None,
            camera_spec: None,
            shader_failure: None,
            scene_failure: None,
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
        self.precompile_pipelines();
        Ok(())
    }

    /// Adds every mesh of an OBJ file with its materials and returns the mesh report.
    pub fn load_obj(&mut self, path: &Path) -> Result<MeshReport, AppError> {
        let prepared = crate::load::PreparedScene::load(
            path,
            FileKind::Obj,
            self.settings.parallax,
            &mut crate::load::ProgressSink::silent(),
        )?;
        match self.add_prepared(prepared)? {
            Opened::Obj(report) => Ok(*report),
            // An OBJ was prepared, so an OBJ is what was added.
            Opened::Scene(_) => Err(AppError::EmptyScene(path.to_owned())),
        }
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

    /// Adds the objects, light and camera of a scene file (`docs/scenes.md`) to the world.
    ///
    /// Objects with a `shape` get the bundled rock material, objects with an `obj` their MTL
    /// materials. A material an object sets parameters or effects for is the scene's: it is kept
    /// out of the list the global settings are applied to each frame, so the override survives.
    /// The CPU work is [`crate::load::PreparedScene::load`], shared with [`App::open`].
    pub fn load_scene(&mut self, path: &Path) -> Result<SceneReport, AppError> {
        let prepared = crate::load::PreparedScene::load(
            path,
            FileKind::Scene,
            self.settings.parallax,
            &mut crate::load::ProgressSink::silent(),
        )?;
        match self.add_prepared(prepared)? {
            Opened::Scene(report) => Ok(report),
            // A scene file was prepared, so a scene is what was added.
            Opened::Obj(_) => Err(AppError::EmptyScene(path.to_owned())),
        }
    }

    /// Replaces what is shown with a scene file or an OBJ file (told by the extension, see
    /// [`FileKind`]), all or nothing: the new file is loaded into a fresh world first, and on any
    /// error the previous world, camera, materials, settings and GPU resources stay as they were,
    /// so the last good scene keeps rendering. On success the previous scene's meshes and
    /// materials are freed. Opening the file shown again (a reload) keeps the user's orbit unless
    /// the file's camera changed. Window start-up, hot reload and drag-and-drop all come here.
    pub fn open(&mut self, path: &Path) -> Result<Opened, AppError> {
        let kind = FileKind::of(path)?;
        self.open_as(path, kind)
    }

    /// Opens the file shown again, as [`App::open`] would (after its files changed); `None`
    /// when nothing was opened yet.
    pub fn reopen(&mut self) -> Option<Result<Opened, AppError>> {
        let (path, kind, _) = self.source.clone()?;
        Some(self.open_as(&path, kind))
    }

    /// [`App::open`] with the kind given rather than told by the extension (`relief view` reads
    /// any file that is not `.toml` as an OBJ).
    pub fn open_as(&mut self, path: &Path, kind: FileKind) -> Result<Opened, AppError> {
        // The CPU half fails before anything changed; the commit restores what it changed.
        let prepared = crate::load::PreparedScene::load(
            path,
            kind,
            self.settings.parallax,
            &mut crate::load::ProgressSink::silent(),
        )?;
        self.commit(prepared)
    }

    /// The file [`App::open`] last opened successfully, if any.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_ref().map(|(path, _, _)| path.as_path())
    }

    /// How the shown file was read (what a reload reads it as again).
    pub fn source_kind(&self) -> Option<FileKind> {
        self.source.as_ref().map(|(_, kind, _)| *kind)
    }

    /// The files the shown scene was built from or looked for (the scene or OBJ file, OBJs, MTL
    /// libraries, textures): what hot reload watches. Empty before [`App::open`].
    pub fn source_files(&self) -> &[PathBuf] {
        self.source
            .as_ref()
            .map_or(&[], |(_, _, files)| files.as_slice())
    }

    /// Sets (or with `None` clears) the message saying why the last scene load failed; it is
    /// logged by the caller and shown in the overlay beside a shader reload's error.
    pub fn set_scene_error(&mut self, error: Option<String>) {
        self.scene_failure = error;
        self.show_failures();
    }

    fn show_failures(&mut self) {
        let failures: Vec<&str> = [&self.shader_failure, &self.scene_failure]
            .into_iter()
            .flatten()
            .map(String::as_str)
            .collect();
        self.settings.shader_error = (!failures.is_empty()).then(|| failures.join("\n"));
    }

    /// Frees the renderer's meshes and materials that neither the world nor the settings' list
    /// uses, and renumbers the ids of those kept.
    pub(crate) fn free_unused_resources(&mut self) {
        let mut meshes = Vec::new();
        let mut materials = self.materials.clone();
        for renderable in self.world.query_mut::<&Renderable>() {
            meshes.push(renderable.mesh);
            materials.push(renderable.material);
        }
        let remap = self.renderer.retain_resources(&meshes, &materials);
        for renderable in self.world.query_mut::<&mut Renderable>() {
            // Every id of the world was kept, so the maps always have it.
            if let (Some(mesh), Some(material)) = (
                remap.mesh(renderable.mesh),
                remap.material(renderable.material),
            ) {
                renderable.mesh = mesh;
                renderable.material = material;
            }
        }
        self.materials = self
            .materials
            .iter()
            .filter_map(|&material| remap.material(material))
            .collect();
        // The auto-method facings are keyed by mesh id, which the remap may have changed.
        for table in self
            .world
            .query_mut::<&mut crate::components::AutoMethodTable>()
        {
            table.facings.clear();
        }
    }

    /// Gives the world `table` (the method table of the scene's auto objects), replacing any
    /// earlier one; with `None` (no object is auto) it only removes the old one.
    pub(crate) fn spawn_method_table(&mut self, table: Option<crate::auto_method::MethodTable>) {
        let old: Vec<hecs::Entity> = self
            .world
            .query::<(hecs::Entity, &crate::components::AutoMethodTable)>()
            .iter()
            .map(|(e, _)| e)
            .collect();
        for entity in old {
            let _ = self.world.despawn(entity);
        }
        if let Some(table) = table {
            self.world.spawn((crate::components::AutoMethodTable {
                table,
                facings: std::collections::HashMap::new(),
            },));
        }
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
        // New effects (the overlay's toggles) are new variants for every method key: compiled
        // now, once, rather than at each key's first use.
        let effects_changed = self
            .materials
            .iter()
            .any(|&material| self.renderer.effects(material) != Some(self.settings.effects));
        self.apply_parallax();
        if effects_changed {
            self.precompile_pipelines();
        }
        if std::mem::take(&mut self.settings.shader_reload_requested) {
            self.reload_shader();
            // The reloaded cache holds each method with no effects and with all of them.
            self.precompile_pipelines();
        }
    }

    /// The folder [`actions::SHADER_RELOAD`](crate::systems::actions::SHADER_RELOAD) reads the
    /// shader library from; by default this repository's `shaders/`.
    pub fn set_shader_path(&mut self, path: PathBuf) {
        self.shader_path = path;
    }

    /// The folder shaders are reloaded from.
    pub fn shader_path(&self) -> &Path {
        &self.shader_path
    }

    /// Re-reads the shader library and rebuilds every pipeline; on an error the old pipelines
    /// stay and the error is logged and shown in the overlay.
    pub fn reload_shader(&mut self) {
        let result = relief_render::shader::ShaderLibrary::load(&self.shader_path)
            .and_then(|library| self.renderer.reload_shaders(&self.gpu, library));
        self.shader_failure = match result {
            Ok(()) => {
                log::info!("reloaded {}", self.shader_path.display());
                None
            }
            Err(error) => {
                log::error!("{error}; keeping the previous shader");
                Some(error.to_string())
            }
        };
        self.show_failures();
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

    /// Selects the object under pixel `cursor` of a `size` frame seen by `camera` (every
    /// renderable of the same mesh and transform: an OBJ's submeshes together), or nothing.
    pub fn pick_at(
        &mut self,
        camera: &relief_render::Camera,
        cursor: (f64, f64),
        size: (u32, u32),
    ) {
        let Some(ray) = crate::pick::cursor_ray(camera, cursor, size) else {
            return;
        };
        let renderer = &self.renderer;
        let candidates = crate::pick::candidates(&self.world, |renderable| {
            let bounds = renderer.mesh(renderable.mesh)?.bounds();
            Some((glam::Vec3::from(bounds.min), glam::Vec3::from(bounds.max)))
        });
        let hit = crate::pick::pick(candidates.iter().copied(), ray);
        let object = hit.and_then(|entity| {
            let renderable = *self.world.get::<&Renderable>(entity).ok()?;
            let transform = *self.world.get::<&Transform>(entity).ok()?;
            Some((renderable.mesh, transform))
        });
        let together: Vec<hecs::Entity> = match object {
            Some((mesh, transform)) => self
                .world
                .query::<(hecs::Entity, &Renderable, &Transform)>()
                .iter()
                .filter(|(_, r, t)| r.mesh == mesh && **t == transform)
                .map(|(entity, _, _)| entity)
                .collect(),
            None => Vec::new(),
        };
        crate::pick::select(&mut self.world, &together);
    }

    /// Extracts the frame from the world and draws it, with `overlay` on top when given.
    pub fn render(
        &mut self,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<&FrameReport, AppError> {
        crate::systems::auto_method_system(
            &mut self.world,
            &mut self.renderer,
            &self.gpu,
            target.size.1,
        );
        let mut scene = extract_system(&self.world, &self.settings);
        if let Some(cursor) = self.settings.pick_requested.take() {
            self.pick_at(&scene.camera, cursor, target.size);
        }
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
