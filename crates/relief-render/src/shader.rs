//! Loading and validating WGSL from `shaders/`.

use std::path::{Path, PathBuf};

use crate::RenderError;

/// WGSL source text with the file it came from, so errors can name it.
#[derive(Clone, Debug)]
pub struct ShaderSource {
    /// Where the text was read from (for messages; the bundled copy names its repository path).
    pub path: PathBuf,
    /// The WGSL text.
    pub text: String,
}

/// The surface shader as bundled at build time from `shaders/surface.wgsl`.
pub fn bundled_surface_shader() -> ShaderSource {
    ShaderSource {
        path: PathBuf::from("shaders/surface.wgsl"),
        text: include_str!("../../../shaders/surface.wgsl").to_owned(),
    }
}

/// Reads a WGSL file from disk and validates it, so a broken edit is reported with its file and
/// line before wgpu sees it (wgpu would otherwise raise a device error).
pub fn load_shader(path: &Path) -> Result<ShaderSource, RenderError> {
    let text = std::fs::read_to_string(path).map_err(|error| RenderError::Shader {
        path: path.to_owned(),
        message: error.to_string(),
    })?;
    let source = ShaderSource {
        path: path.to_owned(),
        text,
    };
    validate(&source)?;
    Ok(source)
}

/// Parses and validates WGSL with naga, returning the module for reflection.
pub fn validate(source: &ShaderSource) -> Result<naga::Module, RenderError> {
    let module =
        naga::front::wgsl::parse_str(&source.text).map_err(|error| RenderError::Shader {
            path: source.path.clone(),
            message: error
                .emit_to_string_with_path(&source.text, &source.path.display().to_string()),
        })?;
    naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .map_err(|error| RenderError::Shader {
        path: source.path.clone(),
        message: error.emit_to_string_with_path(&source.text, &source.path.display().to_string()),
    })?;
    Ok(module)
}

/// Validates a surface shader and checks that it has every entry point the variant table
/// names, so a pipeline can never be asked for a function the file lacks.
pub fn validate_surface(source: &ShaderSource) -> Result<naga::Module, RenderError> {
    let module = validate(source)?;
    for key in relief_material::VariantKey::all() {
        let shader = crate::variant::variant_shader(key);
        for (name, stage) in [
            (shader.vertex_entry, naga::ShaderStage::Vertex),
            (shader.fragment_entry, naga::ShaderStage::Fragment),
        ] {
            if !module
                .entry_points
                .iter()
                .any(|entry| entry.name == name && entry.stage == stage)
            {
                return Err(RenderError::Shader {
                    path: source.path.clone(),
                    message: format!(
                        "no {stage:?} entry point `{name}` (needed by {} shading)",
                        key.method.id()
                    ),
                });
            }
        }
    }
    Ok(module)
}
