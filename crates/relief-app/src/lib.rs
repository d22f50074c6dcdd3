//! The app: an ECS world (`hecs`), the systems that run each frame, the window with its egui
//! overlay, and headless rendering to PNG.
//!
//! It owns the frame loop input → update → extract → render ([`systems`]), loading files in a
//! CPU half that may run on a worker thread ([`load`], reporting through [`progress`]) and a GPU
//! half that swaps the scene in all or nothing ([`App::commit`]), the scene-file format
//! ([`scene_file`]), `method = "auto"` ([`auto_method`]), picking, hot reload and the render
//! plan. It is the glue between crates: key-map actions become [`Settings`] changes, components
//! become a [`relief_render::FrameScene`].
//!
//! It must never know how meshes are parsed, how textures are encoded, how passes are ordered
//! or which shader entry point a method uses; those belong to `relief-mesh`,
//! `relief-material`, `relief-graph` and `relief-render`. Per-method figures (textures,
//! parameters, loop bounds) come from the method's row in `relief_render::method`.
//!
//! Modules import one way: the leaves ([`components`], [`progress`], the file kinds and
//! reports, [`scene_file`], [`auto_method`]) know nothing of the app; the loaders know the
//! leaves; the app knows the loaders; the window, headless runs, the plan and hot reload know
//! the app.

mod app;
pub mod auto_method;
pub mod components;
pub mod device_table;
pub mod headless;
mod keymap;
pub mod load;
mod opened;
pub mod overlay;
pub mod pick;
pub mod plan;
pub mod progress;
pub mod scene_file;
pub mod scenes;
mod settings;
pub mod systems;
pub mod watch;
pub mod window;

use std::path::PathBuf;

pub use app::App;
pub use components::{Light, OrbitCamera, Renderable, Selected, Shading, Spin, Transform};
pub use keymap::{DEFAULT_KEYMAP, load_keymap};
pub use opened::{FileKind, Opened, SceneReport};
pub use settings::Settings;

/// Everything that can stop the app from starting or drawing.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum AppError {
    /// The renderer failed.
    #[error(transparent)]
    Render(#[from] relief_render::RenderError),
    /// A mesh failed to load.
    #[error(transparent)]
    Mesh(#[from] relief_mesh::MeshError),
    /// A material's texture failed to load.
    #[error(transparent)]
    Material(#[from] relief_material::MaterialError),
    /// A scene file was invalid (the error names the file, line and key).
    #[error(transparent)]
    Scene(#[from] scene_file::SceneError),
    /// The method table of `method = "auto"` could not be read (the error names the file).
    #[error(transparent)]
    MethodTable(#[from] auto_method::TableError),
    /// The key map was invalid.
    #[error(transparent)]
    KeyMap(#[from] relief_input::KeyMapError),
    /// A key map named an action the app does not have.
    #[error("{}: unknown action \"{action}\" (known: {})", path.display(), known.join(", "))]
    UnknownAction {
        /// The key map file.
        path: PathBuf,
        /// The action it named.
        action: String,
        /// The actions the app knows.
        known: Vec<String>,
    },
    /// The demo's textures were not found.
    #[error(
        "the demo's assets (rock_albedo.png, …) are not in {}; pass --assets DIR, or make them with `relief gen-assets --out DIR`",
        looked_in.join(", ")
    )]
    AssetsNotFound {
        /// The folders searched (relative to the executable and the working directory).
        looked_in: Vec<String>,
    },
    /// The demo's assets could not be generated.
    #[error("{}: cannot write the demo's generated assets: {message}", path.display())]
    AssetsNotWritten {
        /// The file or folder.
        path: PathBuf,
        /// Why.
        message: String,
    },
    /// The geometry is too small, too large or too far out for 32-bit rendering.
    #[error(
        "{}: the geometry spans {min:?} to {max:?}; relief draws scenes between 1e-6 and 1e12 units across, within 1e12 of the origin (scale the model, or move it nearer the origin)",
        path.display()
    )]
    OutOfRange {
        /// The file.
        path: PathBuf,
        /// Smallest corner of the bounds.
        min: [f32; 3],
        /// Largest corner of the bounds.
        max: [f32; 3],
    },
    /// A file of a kind the app does not open (dropped onto the window, say).
    #[error("{}: not a file relief opens; it takes {accepted}", path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is accepted.
        accepted: &'static str,
    },
    /// A load was superseded by a newer one before it finished (see [`load::Loading`]).
    #[error("the load was superseded by a newer one")]
    Cancelled,
    /// The thread loading a file stopped without a result (a bug: it panicked).
    #[error("{}: loading stopped unexpectedly (the loader thread panicked)", .0.display())]
    LoadPanicked(PathBuf),
    /// A file had nothing to draw.
    #[error("{}: the file has no triangles to draw", .0.display())]
    EmptyScene(PathBuf),
    /// Writing an output file failed.
    #[error("{}: {source}", path.display())]
    Write {
        /// The file being written.
        path: PathBuf,
        /// Why it failed.
        source: image::ImageError,
    },
    /// An output folder could not be created.
    #[error("{}: {source}", path.display())]
    Io {
        /// The folder or file.
        path: PathBuf,
        /// Why it failed.
        source: std::io::Error,
    },
}
