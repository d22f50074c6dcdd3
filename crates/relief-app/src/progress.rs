//! How far a load is: the stages a load goes through, the progress reports it sends, and the
//! sink that places each nested step within the whole bar and carries the cancel flag. The
//! loaders report here; they need not know who listens (a progress line, the overlay, nobody).

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::AppError;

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
pub(crate) fn shown_name(path: &Path) -> String {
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
