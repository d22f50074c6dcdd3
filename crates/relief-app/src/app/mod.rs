//! The app: one ECS world, its systems, and the renderer, shared by the window and headless runs.

mod commit;
mod precompile;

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
use crate::load::{PreparedScene, ProgressSink};
use crate::opened::{FileKind, Opened, SceneReport};
use crate::scenes::{DemoAssets, spawn_demo_cube};
use crate::settings::Settings;
use crate::systems::{extract_stage, method_system, update_stage};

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
            shader_path: crate::scenes::locate_shaders().unwrap_or_default(),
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
        let prepared = PreparedScene::load(
            path,
            FileKind::Obj,
            self.settings.parallax,
            &mut ProgressSink::silent(),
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
    /// The CPU work is [`PreparedScene::load`], shared with [`App::open`].
    pub fn load_scene(&mut self, path: &Path) -> Result<SceneReport, AppError> {
        let prepared = PreparedScene::load(
            path,
            FileKind::Scene,
            self.settings.parallax,
            &mut ProgressSink::silent(),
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
        let prepared = PreparedScene::load(
            path,
            kind,
            self.settings.parallax,
            &mut ProgressSink::silent(),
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
        method_system(&mut self.world, &mut self.settings);
    }

    /// Runs the update stage ([`update_stage`]: input, method, update) for a frame `dt` seconds
    /// long, then applies the settings to the materials and compiles what they newly need.
    pub fn update(&mut self, dt: f32) {
        update_stage(&mut self.world, &self.input, &mut self.settings, dt);
        self.input.end_frame();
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
    /// shader library from; by default the one [`crate::scenes::locate_shaders`] finds (none for
    /// an installed program: its shaders are compiled in, and nothing is watched).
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

    /// Runs the extract stage ([`extract_stage`]: auto methods, extract) for `target` and draws
    /// the frame, with `overlay` on top when given.
    pub fn render(
        &mut self,
        target: FrameTarget<'_>,
        overlay: Option<&mut dyn OverlayPass>,
    ) -> Result<&FrameReport, AppError> {
        let mut scene = extract_stage(
            &mut self.world,
            &mut self.renderer,
            &self.gpu,
            &self.settings,
            target.size.1,
        );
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
