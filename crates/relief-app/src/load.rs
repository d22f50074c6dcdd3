//! The CPU half of loading: reading and checking a scene file, parsing its OBJs and MTLs,
//! decoding textures and building meshes with tangents. It is safe on a worker thread
//! ([`Loading`]) and reports its progress, so the window keeps drawing the previous scene
//! meanwhile. The GPU half, which uploads, spawns and swaps the scene in all or nothing, is the
//! app's ([`App::commit`](crate::App::commit)); this module never touches the GPU or the world.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError};

use relief_material::{Effects, MaterialTextures, ParallaxParams};
use relief_mesh::Mesh;

use crate::AppError;
use crate::opened::{FileKind, obj_files};
use crate::progress::shown_name;
pub use crate::progress::{LoadProgress, ProgressSink, Stage, mesh_stage_span};
use crate::scene_file::{Scene, Source};
use crate::scenes::{DemoAssets, PreparedObj, prepare_obj, prepare_obj_with_height};

/// The part of [`LoadProgress::overall`] the CPU half fills; the commit takes the rest.
pub(crate) const CPU_SHARE: f32 = 0.95;

/// A scene or OBJ file loaded on the CPU, not yet shown: everything [`App::commit`](crate::App::commit) needs
/// except the GPU. It is `Send`, so it can be built on a worker thread.
#[derive(Debug)]
pub struct PreparedScene {
    path: PathBuf,
    kind: FileKind,
    content: Content,
}

/// What a prepared file holds: a scene file's parts, or one OBJ.
#[derive(Debug)]
pub(crate) enum Content {
    Scene(Box<PreparedSceneFile>),
    Obj(Box<PreparedObj>),
}

/// A mesh file and the height map a scene object puts on its materials: objects that differ in
/// either are prepared apart.
pub(crate) type ObjKey = (PathBuf, Option<PathBuf>);

/// A scene file's CPU half: the checked file, the meshes of its shapes, the rock's textures when
/// a shape uses them, each distinct OBJ prepared once, and the auto method table.
#[derive(Debug)]
pub(crate) struct PreparedSceneFile {
    pub(crate) scene: Scene,
    pub(crate) shapes: Vec<(String, Mesh)>,
    pub(crate) rock: Option<(MaterialTextures, Effects)>,
    /// Per distinct mesh file and height override: the prepared file, and how many objects
    /// use it.
    pub(crate) objs: Vec<(ObjKey, PreparedObj, usize)>,
    pub(crate) method_table: Option<crate::auto_method::MethodTable>,
    pub(crate) files: Vec<PathBuf>,
    pub(crate) warnings: Vec<String>,
}

impl PreparedScene {
    /// The CPU half of opening `path` as `kind`: reads and checks every file, parses meshes,
    /// decodes textures (bump maps are baked at `parallax.scale`, as [`App::open`](crate::App::open) does with the
    /// settings' parallax). Reports to `progress` up to 95 % (the commit does the rest). Fails
    /// with the error [`App::open`](crate::App::open) would give, and nothing is uploaded either way.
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

    /// Its path, kind and what was read, for the commit.
    pub(crate) fn into_parts(self) -> (PathBuf, FileKind, Content) {
        (self.path, self.kind, self.content)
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
                let key = (file.clone(), object.overrides.height.clone());
                if let Some(entry) = prepared.objs.iter_mut().find(|(k, _, _)| *k == key) {
                    entry.2 += 1;
                    continue;
                }
                let (lo, hi) = next_step();
                let obj = progress.within(lo, hi, |sink| {
                    prepare_obj_with_height(file, key.1.as_deref(), parallax, &mut cache, sink)
                })?;
                for read in obj_files(obj.report()) {
                    if !prepared.files.contains(&read) {
                        prepared.files.push(read);
                    }
                }
                prepared.objs.push((key, obj, 1));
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
            // Measured on this adapter at first use, then cached (crate::device_table).
            None => crate::device_table::for_this_adapter(
                &mut |line| log::info!(target: "relief_app::device_table", "{line}"),
            )?,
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
    /// The CPU half finished: commit it with [`App::commit`](crate::App::commit), or show the error.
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
