//! `relief view`: a scene file, an OBJ or a glTF file in the window (orbit camera, the overlay, the method
//! keys), the interactive side of `relief render`.

use std::path::PathBuf;

use clap::Args;
use relief_app::window::{WindowError, WindowOptions};
use relief_render::path_choice::PathRequest;

/// Arguments of `relief view`.
#[derive(Args)]
pub struct ViewArgs {
    /// A scene file (`.toml`, see docs/scenes.md), an OBJ or a glTF file (`.gltf`, `.glb`).
    pub file: PathBuf,
    /// Initial window size, WIDTHxHEIGHT.
    #[arg(long, default_value = "1024x720", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// A key map whose bindings replace the defaults of the actions it lists.
    #[arg(long)]
    pub keymap: Option<PathBuf>,
    /// The shading path: forward, compute, or auto (measure both once here).
    #[arg(long, default_value = "forward", value_parser = super::path_parser())]
    pub path: PathRequest,
}

/// Runs `relief view`.
pub fn run(args: &ViewArgs) -> anyhow::Result<()> {
    // Check the file before a window opens, so a typo is an error, not an empty window.
    anyhow::ensure!(
        args.file.is_file(),
        "{} is not a file (a scene .toml, an OBJ or a glTF file)",
        args.file.display()
    );
    let options = WindowOptions {
        size: args.size,
        obj: Some(args.file.clone()),
        keymap: args.keymap.clone(),
        assets: None,
        path: args.path,
    };
    match relief_app::window::run(options) {
        Err(WindowError::NoDisplay(reason)) => anyhow::bail!(
            "no display is available ({reason}); `relief render {} --out DIR` draws it headless",
            args.file.display()
        ),
        other => Ok(other?),
    }
}
