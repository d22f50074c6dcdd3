//! Loading in two halves (issue 8, "Scale"): a CPU half that reads and parses the scene file,
//! its OBJs and MTLs, decodes textures and builds meshes with tangents — safe on a worker thread,
//! reporting its progress — and a GPU half on the main thread, [`App::commit`], that uploads,
//! spawns the entities, compiles the pipelines and swaps the scene in all or nothing.
//! [`App::open`] is the two in a row; the window runs the first on a [`Loading`] worker so its
//! event loop keeps drawing the previous scene meanwhile.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};

use relief_material::{Effects, MaterialTextures, ParallaxParams, ShadingMethod};
use relief_mesh::Mesh;
use relief_render::{MaterialId, MeshId, Specular};

use crate::app::obj_files;
use crate::components::{Light, OrbitCamera, Renderable, Shading};
use crate::scene_file::{Scene, SceneCamera, Source};
use crate::scenes::{DemoAssets, PreparedObj, prepare_obj, upload_obj};
use crate::{App, AppError, FileKind, Opened, SceneReport};

/// What a load is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// Reading and checking a scene file.
    Reading,
    /// A stage of the OBJ loader (reading, parsing, building, tangents).
    Mesh(relief_mesh::LoadStage),
    /// Decoding a material's textures (and baking normals from bump maps).
    Decoding,
    /// Uploading meshes and textures to the GPU and compiling pipelines (the main thread's part).
    Uploading,
    /// Finished: the scene is shown.
    Done,
}

impl Stage {
    /// The stage as a progress line words it ("parsing", "decoding").
    pub fn label(self) -> &'static str {
        match self {
            Stage::Reading => "reading",
            Stage::Mesh(stage) => stage.label(),
            Stage::Decoding => "decoding",
            Stage::Uploading => "uploading",
            Stage::Done => "loaded",
        }
    }
}

/// One progress report of a load.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadProgress {
    /// The file worked on now (its name: "model.obj", "rock_albedo.png").
    pub file: String,
    /// What is done to it.
    pub stage: Stage,
    /// The fraction of this stage done, 0 to 1.
    pub fraction: f32,
    /// The fraction of the whole load done, 0 to 1; never decreases, and is 1 only at
    /// [`Stage::Done`].
    pub overall: f32,
}

impl std::fmt::Display for LoadProgress {
    /// "parsing model.obj 45 %", or "loaded scene.toml".
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.stage {
            Stage::Done => write!(f, "loaded {}", self.file),
            stage => write!(
                f,
                "{} {} {:.0} %",
                stage.label(),
                self.file,
                self.fraction * 100.0
            ),
        }
    }
}

/// The name a progress line shows for `path`: its file name, or the whole path without one.
fn shown_name(path: &Path) -> String {
    path.file_name().map_or_else(
        || path.display().to_string(),
        |name| name.to_string_lossy().into_owned(),
    )
}

/// Where the CPU half's reports go, and whether the load was called off.
///
/// The whole load is the interval 0..1 of [`LoadProgress::overall`]; each step gets a part of
/// the part its caller has ([`ProgressSink::within`]), so nested loaders need not know where
/// they sit.
pub struct ProgressSink<'a> {
    report: Option<&'a mut dyn FnMut(&LoadProgress)>,
    cancel: Option<&'a AtomicBool>,
    span: (f32, f32),
    last: f32,
}

impl<'a> ProgressSink<'a> {
    /// Reports to `report`.
    pub fn new(report: &'a mut dyn FnMut(&LoadProgress)) -> Self {
        Self {
            report: Some(report),
            cancel: None,
            span: (0.0, 1.0),
            last: 0.0,
        }
    }

    /// Reports nowhere.
    pub fn silent() -> Self {
        Self {
            report: None,
            cancel: None,
            span: (0.0, 1.0),
            last: 0.0,
        }
    }

    /// Stops the load with [`AppError::Cancelled`] at its next step once `flag` is set.
    pub fn with_cancel(mut self, flag: &'a AtomicBool) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// Runs `step` with the sub-interval `lo..hi` (fractions of the current interval) as its
    /// whole.
    pub fn within<R>(&mut self, lo: f32, hi: f32, step: impl FnOnce(&mut Self) -> R) -> R {
        let outer = self.span;
        let width = outer.1 - outer.0;
        self.span = (outer.0 + width * lo, outer.0 + width * hi);
        let result = step(self);
        self.span = outer;
        result
    }

    /// Reports `stage` of `file` at `fraction` of the stage, which is `position` (0 to 1) of
    /// the current interval.
    pub fn report(&mut self, file: &Path, stage: Stage, fraction: f32, position: f32) {
        let position = if position.is_finite() {
            position.clamp(0.0, 1.0)
        } else {
            0.0
        };
        let overall = (self.span.0 + (self.span.1 - self.span.0) * position).max(self.last);
        // Only the end says 100 %: a rounding step must not claim it early.
        let overall = if stage == Stage::Done {
            1.0
        } else {
            overall.min(0.999)
        };
        self.last = overall;
        if let Some(report) = self.report.as_mut() {
            report(&LoadProgress {
                file: shown_name(file),
                stage,
                fraction: if fraction.is_finite() {
                    fraction.clamp(0.0, 1.0)
                } else {
                    0.0
                },
                overall,
            });
        }
    }

    /// `Err(AppError::Cancelled)` once the load was called off.
    pub fn check(&self) -> Result<(), AppError> {
        match self.cancel {
            Some(flag) if flag.load(Ordering::Relaxed) => Err(AppError::Cancelled),
            _ => Ok(()),
        }
    }
}

/// Where each stage of the OBJ loader lies within the loader's part of a progress bar (0 to 1),
/// by its share of the time on a large OBJ with MikkTSpace tangents (1 M triangles,
/// `docs/benchmarks.md`: reading 1 %, parsing 24 %, building 7 %, tangents 68 %), so the bar
/// moves at a roughly even pace.
pub fn mesh_stage_span(stage: relief_mesh::LoadStage) -> (f32, f32) {
    match stage {
        relief_mesh::LoadStage::Reading => (0.0, 0.01),
        relief_mesh::LoadStage::Parsing => (0.01, 0.25),
        relief_mesh::LoadStage::Building => (0.25, 0.32),
        relief_mesh::LoadStage::Tangents => (0.32, 1.0),
    }
}

/// The part of [`LoadProgress::overall`] the CPU half fills; the commit takes the rest.
const CPU_SHARE: f32 = 0.95;

/// A scene or OBJ file loaded on the CPU, not yet shown: everything [`App::commit`] needs
/// except the GPU. It is `Send`, so it can be built on a worker thread.
#[derive(Debug)]
pub struct PreparedScene {
    path: PathBuf,
    kind: FileKind,
    content: Content,
}

#[derive(Debug)]
enum Content {
    Scene(Box<PreparedSceneFile>),
    Obj(Box<PreparedObj>),
}

/// A scene file's CPU half: the checked file, the meshes of its shapes, the rock's textures when
/// a shape uses them, each distinct OBJ prepared once, and the auto method table.
#[derive(Debug)]
struct PreparedSceneFile {
    scene: Scene,
    shapes: Vec<(String, Mesh)>,
    rock: Option<(MaterialTextures, Effects)>,
    /// Per distinct OBJ path: the prepared OBJ, and how many objects use it.
    objs: Vec<(PathBuf, PreparedObj, usize)>,
    method_table: Option<crate::auto_method::MethodTable>,
    files: Vec<PathBuf>,
    warnings: Vec<String>,
}

impl PreparedScene {
    /// The CPU half of opening `path` as `kind`: reads and checks every file, parses meshes,
    /// decodes textures (bump maps are baked at `parallax.scale`, as [`App::open`] does with the
    /// settings' parallax). Reports to `progress` up to 95 % (the commit does the rest). Fails
    /// with the error [`App::open`] would give, and nothing is uploaded either way.
    pub fn load(
        path: &Path,
        kind: FileKind,
        parallax: ParallaxParams,
        progress: &mut ProgressSink<'_>,
    ) -> Result<Self, AppError> {
        let content = progress.within(0.0, CPU_SHARE, |sink| match kind {
            FileKind::Obj => {
                let mut cache = relief_material::TextureCache::new();
                prepare_obj(path, parallax, &mut cache, sink).map(|obj| Content::Obj(Box::new(obj)))
            }
            FileKind::Scene => {
                prepare_scene_file(path, parallax, sink).map(|s| Content::Scene(Box::new(s)))
            }
        })?;
        Ok(Self {
            path: path.to_owned(),
            kind,
            content,
        })
    }

    /// The file it was loaded from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How it was read.
    pub fn kind(&self) -> FileKind {
        self.kind
    }
}

fn prepare_scene_file(
    path: &Path,
    parallax: ParallaxParams,
    progress: &mut ProgressSink<'_>,
) -> Result<PreparedSceneFile, AppError> {
    progress.report(path, Stage::Reading, 0.0, 0.0);
    let scene = crate::scene_file::load(path)?;
    progress.report(path, Stage::Reading, 1.0, 0.02);
    let mut prepared = PreparedSceneFile {
        shapes: Vec::new(),
        rock: None,
        objs: Vec::new(),
        method_table: None,
        files: vec![path.to_owned()],
        warnings: Vec::new(),
        scene,
    };
    if prepared.scene.ignored_lights > 0 {
        prepared.warnings.push(format!(
            "{}: the renderer draws one light (point or directional), the first; {} more ignored",
            path.display(),
            prepared.scene.ignored_lights
        ));
    }
    // The steps that take time, evenly spaced over the rest of the bar: each distinct OBJ, and
    // the rock's textures when a shape needs them.
    let mut distinct: Vec<&Path> = Vec::new();
    let mut any_shape = false;
    for object in &prepared.scene.objects {
        match &object.source {
            Source::Obj(file) if !distinct.contains(&file.as_path()) => distinct.push(file),
            Source::Obj(_) => {}
            Source::Shape(_) => any_shape = true,
        }
    }
    let steps = (distinct.len() + usize::from(any_shape)).max(1) as f32;
    let mut step = 0.0;
    let mut next_step = || {
        let lo = 0.02 + 0.98 * step / steps;
        step += 1.0;
        (lo, 0.02 + 0.98 * step / steps)
    };
    // One decode per texture file for the whole scene, however many OBJs name it.
    let mut cache = relief_material::TextureCache::new();
    let objects = std::mem::take(&mut prepared.scene.objects);
    for object in &objects {
        progress.check()?;
        match &object.source {
            Source::Shape(name) => {
                if !prepared.shapes.iter().any(|(shape, _)| shape == name) {
                    let mesh = if name == "plane" {
                        relief_mesh::shapes::plane(1.0)
                    } else {
                        relief_mesh::shapes::cube(1.0)
                    };
                    prepared.shapes.push((name.clone(), mesh));
                }
                if prepared.rock.is_none() {
                    let (lo, hi) = next_step();
                    let assets = DemoAssets::locate()?;
                    let rock = assets.rock_material();
                    progress.within(lo, hi, |sink| {
                        sink.report(
                            &assets.dir.join("rock_albedo.png"),
                            Stage::Decoding,
                            0.0,
                            0.0,
                        )
                    });
                    for source in [
                        Some(&rock.albedo),
                        rock.normal.as_ref(),
                        rock.height.as_ref(),
                    ]
                    .into_iter()
                    .flatten()
                    {
                        if let relief_material::TextureSource::File(file) = source
                            && !prepared.files.contains(file)
                        {
                            prepared.files.push(file.clone());
                        }
                    }
                    let textures = MaterialTextures::load(&rock, "rock")?;
                    prepared.rock = Some((textures, rock.effects));
                }
            }
            Source::Obj(file) => {
                if let Some(entry) = prepared.objs.iter_mut().find(|(p, _, _)| p == file) {
                    entry.2 += 1;
                    continue;
                }
                let (lo, hi) = next_step();
                let obj = progress
                    .within(lo, hi, |sink| prepare_obj(file, parallax, &mut cache, sink))?;
                for read in obj_files(obj.report()) {
                    if !prepared.files.contains(&read) {
                        prepared.files.push(read);
                    }
                }
                prepared.objs.push((file.clone(), obj, 1));
            }
        }
    }
    prepared.scene.objects = objects;
    if prepared
        .scene
        .objects
        .iter()
        .any(|o| o.overrides.auto_budget_px.is_some())
    {
        prepared.method_table = Some(match &prepared.scene.method_table {
            Some(table) => crate::auto_method::MethodTable::load(table)?,
            None => crate::auto_method::MethodTable::bundled()?,
        });
    }
    progress.report(path, Stage::Decoding, 1.0, 1.0);
    Ok(prepared)
}

/// A load running on a worker thread ([`Loading::start`]), polled without blocking.
pub struct Loading {
    path: PathBuf,
    kind: FileKind,
    messages: Receiver<Message>,
    cancel: Arc<AtomicBool>,
    progress: Option<LoadProgress>,
    worker: Option<std::thread::JoinHandle<()>>,
    /// Set when the thread could not start (then this is the result).
    failed: Option<AppError>,
}

enum Message {
    Progress(LoadProgress),
    Done(Box<Result<PreparedScene, AppError>>),
}

/// What [`Loading::poll`] found.
#[derive(Debug)]
pub enum LoadPoll {
    /// Still loading ([`Loading::progress`] says how far).
    Pending,
    /// The CPU half finished: commit it with [`App::commit`], or show the error.
    Ready(Result<PreparedScene, AppError>),
}

impl Loading {
    /// Starts [`PreparedScene::load`] of `path` on a new thread.
    pub fn start(path: &Path, kind: FileKind, parallax: ParallaxParams) -> Self {
        let (sender, messages) = std::sync::mpsc::channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let worker = {
            let path = path.to_owned();
            let cancel = cancel.clone();
            std::thread::Builder::new()
                .name("relief-load".into())
                .spawn(move || {
                    let progress_sender = sender.clone();
                    let mut report = |progress: &LoadProgress| {
                        // A receiver gone means the load was superseded: nobody is listening.
                        let _ = progress_sender.send(Message::Progress(progress.clone()));
                    };
                    let mut sink = ProgressSink::new(&mut report).with_cancel(&cancel);
                    let result = PreparedScene::load(&path, kind, parallax, &mut sink);
                    let _ = sender.send(Message::Done(Box::new(result)));
                })
        };
        let (worker, failed) = match worker {
            Ok(handle) => (Some(handle), None),
            Err(source) => (
                None,
                Some(AppError::Io {
                    path: path.to_owned(),
                    source,
                }),
            ),
        };
        Self {
            path: path.to_owned(),
            kind,
            messages,
            cancel,
            progress: None,
            worker,
            failed,
        }
    }

    /// Takes the reports that arrived since the last call and, once the worker is done, its
    /// result; never waits. `Ready` comes once: drop the `Loading` after it.
    pub fn poll(&mut self) -> LoadPoll {
        if let Some(error) = self.failed.take() {
            return LoadPoll::Ready(Err(error));
        }
        loop {
            match self.messages.try_recv() {
                Ok(Message::Progress(progress)) => self.progress = Some(progress),
                Ok(Message::Done(result)) => {
                    if let Some(worker) = self.worker.take() {
                        // It has sent its last message: this join returns at once.
                        let _ = worker.join();
                    }
                    return LoadPoll::Ready(*result);
                }
                Err(TryRecvError::Empty) => return LoadPoll::Pending,
                Err(TryRecvError::Disconnected) => {
                    // The worker ended without a result: it panicked.
                    self.worker = None;
                    return LoadPoll::Ready(Err(AppError::LoadPanicked(self.path.clone())));
                }
            }
        }
    }

    /// The newest progress report taken by [`Loading::poll`].
    pub fn progress(&self) -> Option<&LoadProgress> {
        self.progress.as_ref()
    }

    /// The file being loaded.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// How it is read.
    pub fn kind(&self) -> FileKind {
        self.kind
    }

    /// Whether the worker thread is still running (its result may not be polled yet).
    pub fn is_running(&self) -> bool {
        self.worker
            .as_ref()
            .is_some_and(|worker| !worker.is_finished())
    }

    /// The overlay's line: "loading scene.toml: parsing model.obj 45 %" (for the file itself,
    /// "loading model.obj: parsing 45 %").
    pub fn status_line(&self) -> String {
        let name = shown_name(&self.path);
        match &self.progress {
            Some(progress) if progress.file == name => format!(
                "loading {name}: {} {:.0} %",
                progress.stage.label(),
                progress.fraction * 100.0
            ),
            Some(progress) => format!("loading {name}: {progress}"),
            None => format!("loading {name}"),
        }
    }
}

impl Drop for Loading {
    /// A load dropped before it finished was superseded: its worker stops at its next step
    /// (between files and textures) and its result is thrown away.
    fn drop(&mut self) {
        self.cancel.store(true, Ordering::Relaxed);
    }
}

impl App {
    /// Starts the CPU half of opening `path` as `kind` on a worker thread, with the current
    /// parallax settings; poll it once a frame and [`App::commit`] what it gives.
    pub fn start_loading(&self, path: &Path, kind: FileKind) -> Loading {
        Loading::start(path, kind, self.settings.parallax)
    }

    /// [`App::open_as`], telling `progress` how far it is: the CPU half's reports, then
    /// "uploading" and, on success, "loaded" at 100 %.
    pub fn open_with_progress(
        &mut self,
        path: &Path,
        kind: FileKind,
        progress: &mut dyn FnMut(&LoadProgress),
    ) -> Result<Opened, AppError> {
        let mut sink = ProgressSink::new(progress);
        let prepared = PreparedScene::load(path, kind, self.settings.parallax, &mut sink)?;
        sink.report(path, Stage::Uploading, 0.0, CPU_SHARE);
        let opened = self.commit(prepared)?;
        sink.report(path, Stage::Done, 1.0, 1.0);
        Ok(opened)
    }

    /// The GPU half of [`App::open`]: uploads a prepared file's meshes and materials, spawns its
    /// entities into a fresh world, compiles its pipelines and swaps it in, all or nothing — on
    /// an error the previous scene, camera, materials, settings and GPU resources stay as they
    /// were. On success the previous scene's meshes and materials are freed; committing the file
    /// shown again (a reload) keeps the user's orbit unless the file's camera changed.
    pub fn commit(&mut self, prepared: PreparedScene) -> Result<Opened, AppError> {
        let path = prepared.path.clone();
        let kind = prepared.kind;
        let reopening = self
            .source
            .as_ref()
            .is_some_and(|(shown, _, _)| *shown == path);
        let old_camera = self.world.query::<&OrbitCamera>().iter().next().copied();
        let old_world = std::mem::take(&mut self.world);
        let old_materials = std::mem::take(&mut self.materials);
        let old_settings = self.settings.clone();
        let old_background = self.background;
        let old_spec = self.camera_spec.take();
        let loaded = self.commit_into_world(prepared.content).map(|opened| {
            let files = match &opened {
                Opened::Scene(report) => report.files.clone(),
                Opened::Obj(report) => obj_files(report),
            };
            (opened, files)
        });
        match loaded {
            Ok((opened, files)) => {
                drop(old_world);
                if reopening
                    && self.camera_spec == old_spec
                    && let Some(camera) = old_camera
                {
                    self.set_camera(camera);
                }
                self.source = Some((path, kind, files));
                self.free_unused_resources();
                Ok(opened)
            }
            Err(error) => {
                // Whatever the failed commit uploaded is in the renderer but in no world: freed
                // below, after the old state is back.
                self.world = old_world;
                self.materials = old_materials;
                self.settings = old_settings;
                self.background = old_background;
                self.camera_spec = old_spec;
                self.free_unused_resources();
                Err(error)
            }
        }
    }

    /// Adds a prepared file to the current world (no swap) and compiles its pipelines.
    fn commit_into_world(&mut self, content: Content) -> Result<Opened, AppError> {
        let opened = match content {
            Content::Obj(obj) => {
                let (materials, report) = crate::scenes::spawn_prepared_obj(
                    &mut self.world,
                    &mut self.renderer,
                    &self.gpu,
                    *obj,
                    &self.settings,
                );
                self.materials.extend(materials);
                Opened::Obj(Box::new(report))
            }
            Content::Scene(scene) => Opened::Scene(self.commit_scene(*scene)?),
        };
        self.precompile_pipelines();
        Ok(opened)
    }

    /// Adds the CPU half of [`App::open`] to the current world, without the all-or-nothing swap
    /// (what [`App::load_scene`] and [`App::load_obj`] do).
    pub(crate) fn add_prepared(&mut self, prepared: PreparedScene) -> Result<Opened, AppError> {
        self.commit_into_world(prepared.content)
    }

    /// Spawns a prepared scene file: objects (each OBJ object's meshes and materials uploaded
    /// for it, shapes once per scene, the rock material once for every object that follows the
    /// global settings), the light, the camera and the auto method table.
    ///
    /// A material an object sets parameters or effects for is the scene's: it is kept out of
    /// the list the global settings are applied to each frame, so the override survives.
    fn commit_scene(&mut self, prepared: PreparedSceneFile) -> Result<SceneReport, AppError> {
        let PreparedSceneFile {
            scene,
            shapes,
            rock,
            mut objs,
            method_table,
            files,
            warnings,
        } = prepared;
        let mut report = SceneReport {
            objects: scene.objects.len(),
            files,
            warnings,
            ..SceneReport::default()
        };
        let mut shape_meshes: Vec<(String, MeshId, glam::Vec3, f32)> = Vec::new();
        let mut shared_rock: Option<MaterialId> = None;
        // Bounding spheres of every drawn copy, for `camera = "auto"` and the light's reach.
        let mut spheres: Vec<(glam::Vec3, f32)> = Vec::new();
        for object in &scene.objects {
            // An auto object starts normal mapped; its first frame chooses before it is drawn.
            let method = match object.overrides.auto_budget_px {
                Some(_) => ShadingMethod::NormalMapped,
                None => object.overrides.method.unwrap_or(self.settings.method),
            };
            if !report.methods.contains(&method) {
                report.methods.push(method);
            }
            let owned = object.overrides.owns_material();
            // (mesh, material, submesh) parts of the object, its materials that take the
            // overrides, and its local bounding sphere.
            let (parts, materials, centre, radius) = match &object.source {
                Source::Shape(name) => {
                    let (mesh, centre, radius) = match shape_meshes.iter().find(|m| &m.0 == name) {
                        Some(&(_, mesh, centre, radius)) => (mesh, centre, radius),
                        None => {
                            // Prepared for every shape name the scene uses.
                            let Some((_, shape)) = shapes.iter().find(|(n, _)| n == name) else {
                                continue;
                            };
                            let bounds = shape.bounds();
                            let (min, max) =
                                (glam::Vec3::from(bounds.min), glam::Vec3::from(bounds.max));
                            let entry = (
                                self.renderer.add_mesh(&self.gpu, shape),
                                (min + max) * 0.5,
                                (max - min).length() * 0.5,
                            );
                            shape_meshes.push((name.clone(), entry.0, entry.1, entry.2));
                            entry
                        }
                    };
                    let material = match shared_rock.filter(|_| !owned) {
                        Some(material) => material,
                        None => {
                            let Some((textures, effects)) = &rock else {
                                continue;
                            };
                            let material = self.renderer.add_material_textures(
                                &self.gpu,
                                textures.clone(),
                                self.settings.parallax,
                                Specular::default(),
                            );
                            self.renderer.set_effects(material, *effects)?;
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
                Source::Obj(file) => {
                    let Some(at) = objs.iter().position(|(p, _, _)| p == file) else {
                        continue;
                    };
                    // The last object using an OBJ takes it; earlier ones upload a copy (each
                    // object owns its GPU materials, as overrides may differ).
                    let obj = if objs[at].2 <= 1 {
                        objs.swap_remove(at).1
                    } else {
                        objs[at].2 -= 1;
                        objs[at].1.clone()
                    };
                    let uploaded =
                        upload_obj(&mut self.renderer, &self.gpu, obj, self.settings.parallax);
                    (
                        uploaded.parts,
                        uploaded.materials,
                        uploaded.centre,
                        uploaded.radius,
                    )
                }
            };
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
            for transform in object.copy_transforms() {
                let max_scale = transform.scale.abs().max_element();
                spheres.push((
                    transform.matrix().transform_point3(centre),
                    radius * max_scale,
                ));
                for &(mesh, material, submesh) in &parts {
                    let entity = self.world.spawn((
                        transform,
                        Renderable {
                            mesh,
                            material,
                            submesh,
                        },
                        Shading(method),
                    ));
                    if let Some(budget_px) = object.overrides.auto_budget_px {
                        let _ = self
                            .world
                            .insert_one(entity, crate::components::AutoMethod { budget_px });
                    }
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
            SceneCamera::Auto => {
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
            SceneCamera::Explicit {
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
                // with a reach of 1, these settings put it exactly where the file says. A
                // directional light shines along −offset: only the direction matters, and three
                // scene radii keep the overlay's height slider in range.
                let (offset, reach) = match light.direction {
                    Some(direction) => (-direction * 3.0, radius),
                    None => (light.position - camera.target, 1.0),
                };
                self.settings.light_radius = offset.x.hypot(offset.z);
                self.settings.light_angle = offset.x.atan2(offset.z);
                self.settings.light_height = offset.y;
                let entity = self.world.spawn((Light {
                    color: light.color,
                    ambient: scene.ambient,
                    reach,
                },));
                if light.direction.is_some() {
                    let _ = self
                        .world
                        .insert_one(entity, crate::components::DirectionalLight);
                }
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
        self.spawn_method_table(method_table);
        self.background = Some(scene.background);
        self.camera_spec = Some(scene.camera);
        for warning in &report.warnings {
            log::warn!("{warning}");
        }
        Ok(report)
    }
}
