//! Hot reload and drag-and-drop: a file watcher (the `notify` crate) over the files the shown
//! scene was built from and the shader folder, polled once per frame, and the step that reloads
//! what changed.
//!
//! Folders are watched, not files: many editors save by writing a new file and renaming it over
//! the old one, which ends a watch on the old file's inode; a folder watch sees the new file
//! arrive under the same name. Events are then filtered by path.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, TryRecvError};
use std::time::{Duration, Instant};

use notify::RecursiveMode;
use notify_debouncer_mini::{DebounceEventResult, DebouncedEventBatch, Debouncer};

use crate::{App, AppError, Opened};

/// How long the debouncer waits after a file's last event before reporting it: an editor's save
/// (truncate, write, close, or write-then-rename) arrives as one change, not as a half-written
/// file followed by the whole one.
pub const DEBOUNCE: Duration = Duration::from_millis(120);

/// Why watching could not start or follow a file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum WatchError {
    /// The platform's file watcher could not start.
    #[error("the file watcher could not start: {0}")]
    Start(notify::Error),
    /// A folder could not be watched.
    #[error("{}: cannot watch this folder for changes: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// Why.
        source: notify::Error,
    },
}

/// The files that changed since the last poll, sorted by what they need.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Changes {
    /// Scene files, OBJs, MTL libraries and textures the shown scene was built from.
    pub scene: BTreeSet<PathBuf>,
    /// `.wgsl` files in the shader folder.
    pub shaders: BTreeSet<PathBuf>,
}

impl Changes {
    /// Whether nothing relevant changed.
    pub fn is_empty(&self) -> bool {
        self.scene.is_empty() && self.shaders.is_empty()
    }

    fn merge(&mut self, other: Changes) {
        self.scene.extend(other.scene);
        self.shaders.extend(other.shaders);
    }
}

/// Watches a set of files and a shader folder; [`SceneWatcher::poll`] never blocks.
pub struct SceneWatcher {
    debouncer: Debouncer<notify::RecommendedWatcher>,
    events: Receiver<DebounceEventResult>,
    /// The followed files, as [`normalise`] writes them.
    files: BTreeSet<PathBuf>,
    shader_dir: Option<PathBuf>,
    /// Folders watched now, and how.
    watched: BTreeMap<PathBuf, RecursiveMode>,
}

/// `path` made absolute with its folder's symbolic links resolved, so that it compares equal to
/// the paths notify reports under a watched (canonical) folder. The file itself need not exist:
/// it may be mid-save, or missing until the user creates it.
pub fn normalise(path: &Path) -> PathBuf {
    let absolute = std::path::absolute(path).unwrap_or_else(|_| path.to_owned());
    match (absolute.parent(), absolute.file_name()) {
        (Some(dir), Some(name)) => std::fs::canonicalize(dir)
            .unwrap_or_else(|_| dir.to_owned())
            .join(name),
        _ => absolute,
    }
}

impl SceneWatcher {
    /// Starts a watcher that follows nothing yet.
    pub fn new() -> Result<Self, WatchError> {
        let (sender, events) = std::sync::mpsc::channel();
        let debouncer =
            notify_debouncer_mini::new_debouncer(DEBOUNCE, sender).map_err(WatchError::Start)?;
        Ok(Self {
            debouncer,
            events,
            files: BTreeSet::new(),
            shader_dir: None,
            watched: BTreeMap::new(),
        })
    }

    /// Follows exactly `files` (and the shader folder, if set) from now on. Each file's folder is
    /// watched; a folder that cannot be (it does not exist) is skipped and named in the error,
    /// after the others were set up.
    pub fn follow(&mut self, files: &[PathBuf]) -> Result<(), WatchError> {
        self.files = files.iter().map(|file| normalise(file)).collect();
        self.rewatch()
    }

    /// Watches `dir` (and its subfolders) for `.wgsl` changes.
    pub fn watch_shaders(&mut self, dir: &Path) -> Result<(), WatchError> {
        self.shader_dir = Some(std::fs::canonicalize(dir).unwrap_or_else(|_| normalise(dir)));
        self.rewatch()
    }

    /// The files followed now (normalised).
    pub fn files(&self) -> impl Iterator<Item = &Path> {
        self.files.iter().map(PathBuf::as_path)
    }

    /// Brings the folder watches in line with the followed files and the shader folder.
    fn rewatch(&mut self) -> Result<(), WatchError> {
        let mut wanted: BTreeMap<PathBuf, RecursiveMode> = self
            .files
            .iter()
            .filter_map(|file| file.parent())
            .map(|dir| (dir.to_owned(), RecursiveMode::NonRecursive))
            .collect();
        if let Some(dir) = &self.shader_dir {
            wanted.insert(dir.clone(), RecursiveMode::Recursive);
        }
        let stale: Vec<PathBuf> = self
            .watched
            .iter()
            .filter(|(dir, mode)| wanted.get(*dir) != Some(*mode))
            .map(|(dir, _)| dir.clone())
            .collect();
        for dir in stale {
            // Unwatching a folder that was deleted fails; it is not watched either way.
            let _ = self.debouncer.watcher().unwatch(&dir);
            self.watched.remove(&dir);
        }
        let mut first_error = None;
        for (dir, mode) in wanted {
            if self.watched.contains_key(&dir) {
                continue;
            }
            match self.debouncer.watcher().watch(&dir, mode) {
                Ok(()) => {
                    self.watched.insert(dir, mode);
                }
                Err(source) => {
                    first_error.get_or_insert(WatchError::Folder { path: dir, source });
                }
            }
        }
        first_error.map_or(Ok(()), Err)
    }

    /// What changed since the last call, without waiting.
    pub fn poll(&mut self) -> Changes {
        let mut changes = Changes::default();
        loop {
            match self.events.try_recv() {
                Ok(batch) => changes.merge(self.sort(batch)),
                Err(TryRecvError::Empty | TryRecvError::Disconnected) => return changes,
            }
        }
    }

    /// Waits up to `timeout` for a relevant change and returns what changed (empty on timeout).
    /// For tests and tools; the window uses [`SceneWatcher::poll`].
    pub fn wait(&mut self, timeout: Duration) -> Changes {
        let deadline = Instant::now() + timeout;
        let mut changes = self.poll();
        while changes.is_empty() {
            let left = deadline.saturating_duration_since(Instant::now());
            match self.events.recv_timeout(left) {
                Ok(batch) => changes.merge(self.sort(batch)),
                Err(RecvTimeoutError::Timeout | RecvTimeoutError::Disconnected) => break,
            }
        }
        // A save may touch several files a little apart (an OBJ and its MTL): take what else
        // has arrived by now too.
        changes.merge(self.poll());
        changes
    }

    /// Sorts one batch of debounced events into scene and shader changes.
    fn sort(&self, batch: DebounceEventResult) -> Changes {
        let mut changes = Changes::default();
        match batch {
            Ok(DebouncedEventBatch::Events(events)) => {
                for event in events {
                    let path = normalise(&event.path);
                    if self.files.contains(&path) {
                        changes.scene.insert(path);
                    } else if self
                        .shader_dir
                        .as_ref()
                        .is_some_and(|dir| path.starts_with(dir))
                        && path
                            .extension()
                            .is_some_and(|e| e.eq_ignore_ascii_case("wgsl"))
                    {
                        changes.shaders.insert(path);
                    }
                }
            }
            // Events were lost: anything may have changed.
            Ok(DebouncedEventBatch::Rescan) => {
                changes.scene.extend(self.files.iter().cloned());
                changes.shaders.extend(self.shader_dir.iter().cloned());
            }
            Ok(_) => {}
            Err(error) => log::warn!("file watcher: {error}"),
        }
        changes
    }
}

/// What [`apply_changes`] did.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Reloaded {
    /// The scene was reloaded: `Ok` with its file, or the error shown (the old scene stays).
    pub scene: Option<Result<PathBuf, String>>,
    /// The shaders were reloaded (a failure is in the overlay; the old pipelines stay).
    pub shaders: bool,
}

/// Applies one poll's changes: when any file the shown scene was built from changed, reopens it
/// from its scene or OBJ file (all or nothing, see [`App::open`]); when a `.wgsl` changed,
/// reloads the shaders (as the reload key does). Failures are logged and shown in the overlay
/// and the last good state keeps rendering. The watcher then follows the files of what is shown.
pub fn apply_changes(app: &mut App, watcher: &mut SceneWatcher, changes: &Changes) -> Reloaded {
    let mut reloaded = Reloaded::default();
    if !changes.scene.is_empty()
        && let Some(source) = app.source().map(Path::to_path_buf)
    {
        log::info!(
            "changed: {}; reloading {}",
            changes
                .scene
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            source.display()
        );
        let result = app.reopen().unwrap_or_else(|| app.open(&source));
        reloaded.scene = Some(follow(app, Some(watcher), &source, result).map(|_| source));
    }
    if !changes.shaders.is_empty() {
        app.reload_shader();
        reloaded.shaders = true;
    }
    reloaded
}

/// Opens `path` (a scene or OBJ file) in place of what is shown, as a file dropped onto the
/// window is: on success the overlay's load error clears and `watcher` follows the new file's
/// files; on failure (a file of another kind, or one that does not load) the error is logged and
/// shown in the overlay, and what was shown stays. Returns the error's message.
pub fn open_and_follow(
    app: &mut App,
    watcher: Option<&mut SceneWatcher>,
    path: &Path,
) -> Result<Opened, String> {
    let result = app.open(path);
    follow(app, watcher, path, result)
}

/// The end of every open (here, and the window's background loads once committed): on success
/// the watcher follows the new files and the overlay's load error clears; on failure the error
/// is logged and shown.
pub fn follow(
    app: &mut App,
    watcher: Option<&mut SceneWatcher>,
    path: &Path,
    result: Result<Opened, AppError>,
) -> Result<Opened, String> {
    match result {
        Ok(opened) => {
            log::info!("opened {}", path.display());
            app.set_scene_error(None);
            if let Some(watcher) = watcher
                && let Err(error) = watcher.follow(app.source_files())
            {
                log::warn!("{error}; hot reload may miss changes there");
            }
            Ok(opened)
        }
        Err(error) => {
            let message = error.to_string();
            let kept = match &error {
                AppError::Unsupported { .. } => "not opened",
                _ => "still showing the last good scene",
            };
            log::error!("{message}; {kept}");
            app.set_scene_error(Some(message.clone()));
            Err(message)
        }
    }
}
