//! The shader library: WGSL files under `shaders/`, composed into one module per shading method
//! and validated with naga before wgpu sees them.
//!
//! A composed module is: the uniform structs generated from Rust (`core/uniforms`), the prelude,
//! every method family file, two glue functions from the method's row of the method table
//! (`method_hit` calls the method's function, `method_normal` picks its normal source), then the
//! vertex and fragment entry points. Errors are reported against the file and line the user
//! edited, not the composed text.

use std::path::{Path, PathBuf};

use relief_material::{Effects, ShadingMethod};

use crate::RenderError;
use crate::core::method::{NormalSource, VertexStage, spec};

/// One WGSL file with the path it came from, so errors can name it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderFile {
    /// Where the text was read from (the bundled copy names its repository path).
    pub path: PathBuf,
    /// The WGSL text.
    pub text: String,
}

/// The shader library's files, written once: `LIBRARY_FILES` names them in composition order and
/// `BUNDLED` holds their text as built into the binary, so the two cannot disagree.
macro_rules! library {
    ($($name:literal),+ $(,)?) => {
        /// The files of the shader library, in composition order.
        pub const LIBRARY_FILES: [&str; [$($name),+].len()] = [$($name),+];
        /// Each library file's name and its text as bundled at build time from `shaders/`.
        const BUNDLED: [(&str, &str); [$($name),+].len()] =
            [$(($name, include_str!(concat!("../../../../shaders/", $name)))),+];
    };
}

library!(
    "prelude.wgsl",
    "flat.wgsl",
    "march.wgsl",
    "cone.wgsl",
    "exact.wgsl",
    "effects.wgsl",
    "shadow_map.wgsl",
    "visibility.wgsl",
    "reference.wgsl",
    "vertex.wgsl",
    "fragment.wgsl",
    "gbuffer.wgsl",
    "compute.wgsl",
    "visibility_raster.wgsl",
    "raster_compute.wgsl",
);

/// The files with the raster pipelines' entry points (the rest, but [`COMPUTE_FILES`], define
/// the shared functions).
pub const ENTRY_FILES: [&str; 3] = ["vertex.wgsl", "fragment.wgsl", "gbuffer.wgsl"];

/// The files with the compute shading path's entry point.
pub const COMPUTE_FILES: [&str; 1] = ["compute.wgsl"];

/// The files with the visibility buffer's raster entry point (`fs_visibility`), composed only
/// into [`ShaderLibrary::compose_visibility_raster`]: it reads `@builtin(primitive_index)`, which
/// a device without wgpu's `PRIMITIVE_INDEX` feature rejects in any module.
pub const VISIBILITY_RASTER_FILES: [&str; 1] = ["visibility_raster.wgsl"];

/// The files with the compute raster's entry points (`cs_raster_setup`, `cs_raster`), composed
/// only into [`ShaderLibrary::compose_compute_raster`].
pub const COMPUTE_RASTER_FILES: [&str; 1] = ["raster_compute.wgsl"];

/// The compute entry points every compute composition must have, with the file defining them.
pub const COMPUTE_ENTRY_POINTS: [(&str, &str); 4] = [
    ("cs_tiles", "compute.wgsl"),
    ("cs_tile_args", "compute.wgsl"),
    ("cs_shade", "compute.wgsl"),
    ("cs_shade_visibility", "compute.wgsl"),
];

/// The shader library: every file of [`LIBRARY_FILES`].
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShaderLibrary {
    /// The files, in [`LIBRARY_FILES`] order.
    pub files: Vec<ShaderFile>,
}

/// Entry points every composed module must have, with their stages and the file that defines
/// them (named in the error when one is missing).
pub const ENTRY_POINTS: [(&str, naga::ShaderStage, &str); 10] = [
    ("vs_surface", naga::ShaderStage::Vertex, "vertex.wgsl"),
    (
        "vs_surface_tangent",
        naga::ShaderStage::Vertex,
        "vertex.wgsl",
    ),
    ("vs_grid", naga::ShaderStage::Vertex, "vertex.wgsl"),
    ("vs_seam", naga::ShaderStage::Vertex, "vertex.wgsl"),
    ("vs_cap", naga::ShaderStage::Vertex, "vertex.wgsl"),
    ("fs_shade", naga::ShaderStage::Fragment, "fragment.wgsl"),
    (
        "fs_shade_depth",
        naga::ShaderStage::Fragment,
        "fragment.wgsl",
    ),
    ("fs_probe", naga::ShaderStage::Fragment, "fragment.wgsl"),
    ("fs_steps", naga::ShaderStage::Fragment, "fragment.wgsl"),
    ("fs_gbuffer", naga::ShaderStage::Fragment, "gbuffer.wgsl"),
];

impl ShaderLibrary {
    /// The library as bundled at build time from `shaders/`.
    pub fn bundled() -> Self {
        Self {
            files: BUNDLED
                .iter()
                .map(|(name, text)| ShaderFile {
                    path: Path::new("shaders").join(name),
                    text: (*text).to_owned(),
                })
                .collect(),
        }
    }

    /// Reads every library file from `dir` and validates each method's composition, so a broken
    /// edit is reported with its file and line before wgpu sees it.
    pub fn load(dir: &Path) -> Result<Self, RenderError> {
        let files = LIBRARY_FILES
            .iter()
            .map(|name| {
                let path = dir.join(name);
                relief_fs::read_text(&path, relief_fs::Limit::Shader)
                    .map(|text| ShaderFile {
                        path: path.clone(),
                        text,
                    })
                    .map_err(|error| RenderError::Shader {
                        path,
                        message: error.to_string(),
                    })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let library = Self { files };
        library.validate_all()?;
        Ok(library)
    }

    /// The file called `name`, if the library has it.
    pub fn file_mut(&mut self, name: &str) -> Option<&mut ShaderFile> {
        self.files
            .iter_mut()
            .find(|file| file.path.file_name().is_some_and(|n| n == name))
    }

    /// The module for `method`: [`compose_functions`](Self::compose_functions) followed by the
    /// vertex and fragment entry points.
    pub fn compose(&self, method: ShadingMethod) -> Composed {
        self.compose_with(method, Effects::NONE)
    }

    /// The module for `method` with `effects` (already masked to what the method supports).
    pub fn compose_with(&self, method: ShadingMethod, effects: Effects) -> Composed {
        let mut composed = self.compose_functions_with(method, effects);
        for file in self.entry_files() {
            composed.push(&file.path, &file.text);
        }
        composed
    }

    /// Everything but the entry points for `method`: the generated uniforms, the prelude, every
    /// method family and the method's glue (`method_hit`, `method_normal`). A compute entry point
    /// appended to this calls exactly the functions the fragment shaders call.
    pub fn compose_functions(&self, method: ShadingMethod) -> Composed {
        self.compose_functions_with(method, Effects::NONE)
    }

    /// [`compose_functions`](Self::compose_functions) with `effects`: the glue's `method_light`
    /// and `method_keep` call the effects' functions only when they are on, so a variant
    /// without an effect never runs (or fetches for) it.
    pub fn compose_functions_with(&self, method: ShadingMethod, effects: Effects) -> Composed {
        let mut composed = Composed::default();
        self.push_functions(&mut composed, method, effects);
        composed
    }

    fn push_functions(&self, composed: &mut Composed, method: ShadingMethod, effects: Effects) {
        let row = spec(method);
        composed.push(
            Path::new("crates/relief-render/src/core/uniforms/mod.rs (generated)"),
            &crate::core::uniforms::wgsl_declarations(),
        );
        for file in self.definition_files() {
            composed.push(&file.path, &file.text);
        }
        let normal = match row.normal {
            NormalSource::Vertex => "s.tbn.normal",
            NormalSource::NormalMap => "mapped_normal(s.tbn, uv, s.ddx, s.ddy)",
        };
        let light = match (effects.self_shadow, row.vertex) {
            (false, _) => "1.0".to_owned(),
            (true, VertexStage::Surface) => format!("{}(s, hit)", row.shadow),
            (true, VertexStage::DisplacedGrid) => {
                "shadow_map_visibility(s.world_position)".to_owned()
            }
        };
        let keep = if effects.silhouette {
            "inside_silhouette(s, hit)"
        } else {
            "true"
        };
        composed.push(
            Path::new("crates/relief-render/src/core/shader.rs (glue from the method row)"),
            &format!(
                "// The `{id}` row of the method table, effects: [{effects}].\n\
                 fn method_hit(s: Surface) -> Hit {{\n    return {function}(s);\n}}\n\
                 fn method_normal(s: Surface, uv: vec2<f32>) -> vec3<f32> {{\n    return {normal};\n}}\n\
                 fn method_light(s: Surface, hit: Hit) -> f32 {{\n    return {light};\n}}\n\
                 fn method_keep(s: Surface, hit: Hit) -> bool {{\n    return {keep};\n}}\n",
                id = method.id(),
                function = row.function,
                effects = effects.ids().join(", "),
            ),
        );
    }

    fn named(&self, names: &[&str]) -> impl Iterator<Item = &ShaderFile> {
        self.files.iter().filter(move |file| {
            file.path
                .file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| names.contains(&n))
        })
    }

    // Every file but the entry points' defines the shared functions.
    fn definition_files(&self) -> impl Iterator<Item = &ShaderFile> {
        self.files.iter().filter(|file| {
            file.path
                .file_name()
                .and_then(|n| n.to_str())
                .is_none_or(|n| {
                    !ENTRY_FILES.contains(&n)
                        && !COMPUTE_FILES.contains(&n)
                        && !VISIBILITY_RASTER_FILES.contains(&n)
                        && !COMPUTE_RASTER_FILES.contains(&n)
                })
        })
    }

    fn entry_files(&self) -> impl Iterator<Item = &ShaderFile> {
        self.named(&ENTRY_FILES)
    }

    /// The compute shading path's module for `method` with `effects` storing `shaded`:
    /// [`compose_functions_with`](Self::compose_functions_with), `compute.wgsl`'s entry points,
    /// and the `ShadedOut` alias naming the result's storage format.
    pub fn compose_compute(
        &self,
        method: ShadingMethod,
        effects: Effects,
        shaded: crate::core::formats::ShadedFormat,
    ) -> Composed {
        let mut composed = self.compose_functions_with(method, effects);
        composed.push(
            Path::new("crates/relief-render/src/core/shader.rs (generated)"),
            &format!(
                "alias ShadedOut = texture_storage_2d<{}, write>;",
                shaded.wgsl()
            ),
        );
        for file in self.named(&COMPUTE_FILES) {
            composed.push(&file.path, &file.text);
        }
        composed
    }

    /// The visibility buffer's raster module: `enable primitive_index;`, the flat method's
    /// functions, the surface vertex stages (`vertex.wgsl`) and `fs_visibility`. Create it only on
    /// a device with `wgpu::Features::PRIMITIVE_INDEX`.
    pub fn compose_visibility_raster(&self) -> Composed {
        let mut composed = Composed::default();
        // Enable directives must precede every declaration.
        composed.push(
            Path::new("crates/relief-render/src/core/shader.rs (generated)"),
            "enable primitive_index;",
        );
        self.push_functions(&mut composed, ShadingMethod::Flat, Effects::NONE);
        for file in self.named(&["vertex.wgsl"]) {
            composed.push(&file.path, &file.text);
        }
        for file in self.named(&VISIBILITY_RASTER_FILES) {
            composed.push(&file.path, &file.text);
        }
        composed
    }

    /// The compute raster's module: the flat method's functions (for the frame and object
    /// blocks and the object slots) and `raster_compute.wgsl`.
    pub fn compose_compute_raster(&self) -> Composed {
        let mut composed = Composed::default();
        self.push_functions(&mut composed, ShadingMethod::Flat, Effects::NONE);
        for file in self.named(&COMPUTE_RASTER_FILES) {
            composed.push(&file.path, &file.text);
        }
        composed
    }

    /// Appends `extra` WGSL (named `path` in errors) to `composed`.
    pub fn append(composed: &mut Composed, path: &Path, extra: &str) {
        composed.push(path, extra);
    }

    /// Composes and validates every method's module, checking its entry points.
    pub fn validate_all(&self) -> Result<(), RenderError> {
        let variants = ShadingMethod::ALL.iter().flat_map(|&method| {
            [Effects::NONE, Effects::ALL.masked(spec(method).effects)]
                .map(|effects| (method, effects))
        });
        for (method, effects) in variants {
            if spec(method)
                .paths
                .contains(&crate::core::method::ShadingPath::Compute)
            {
                let compute = Effects {
                    depth_offset: false,
                    ..effects
                };
                // The result's format changes one generated alias; the shader tests validate
                // both.
                let shaded = crate::core::formats::ShadedFormat::Float;
                let module = self.compose_compute(method, compute, shaded).validate()?;
                for (name, home) in COMPUTE_ENTRY_POINTS {
                    self.require_entry(&module, name, naga::ShaderStage::Compute, home, method)?;
                }
            }
            let composed = self.compose_with(method, effects);
            let module = composed.validate()?;
            for (name, stage, home) in ENTRY_POINTS {
                self.require_entry(&module, name, stage, home, method)?;
            }
        }
        let raster = self.compose_visibility_raster().validate()?;
        for (name, stage, home) in [
            ("vs_surface", naga::ShaderStage::Vertex, "vertex.wgsl"),
            (
                "vs_surface_tangent",
                naga::ShaderStage::Vertex,
                "vertex.wgsl",
            ),
            (
                "fs_visibility",
                naga::ShaderStage::Fragment,
                "visibility_raster.wgsl",
            ),
        ] {
            self.require_entry(&raster, name, stage, home, ShadingMethod::Flat)?;
        }
        let compute_raster = self.compose_compute_raster().validate()?;
        for name in ["cs_raster_setup", "cs_raster"] {
            let stage = naga::ShaderStage::Compute;
            let home = COMPUTE_RASTER_FILES[0];
            self.require_entry(&compute_raster, name, stage, home, ShadingMethod::Flat)?;
        }
        Ok(())
    }

    /// An error naming `home` unless `module` has the `stage` entry point `name`.
    fn require_entry(
        &self,
        module: &naga::Module,
        name: &str,
        stage: naga::ShaderStage,
        home: &str,
        method: ShadingMethod,
    ) -> Result<(), RenderError> {
        if module
            .entry_points
            .iter()
            .any(|entry| entry.name == name && entry.stage == stage)
        {
            return Ok(());
        }
        let path = self
            .named(&[home])
            .next()
            .map_or_else(|| PathBuf::from(home), |file| file.path.clone());
        Err(RenderError::Shader {
            path,
            message: format!(
                "no {stage:?} entry point `{name}` (needed by {} shading)",
                method.id()
            ),
        })
    }
}

/// One composed module: its text, and which file each stretch of lines came from.
#[derive(Clone, Debug, Default)]
pub struct Composed {
    /// The WGSL text.
    pub text: String,
    segments: Vec<Segment>,
}

#[derive(Clone, Debug)]
struct Segment {
    path: PathBuf,
    /// First line of the segment in the composed text (1-based).
    first_line: usize,
    lines: usize,
}

impl Composed {
    fn push(&mut self, path: &Path, text: &str) {
        let first_line = self.text.lines().count() + 1;
        self.text.push_str(text);
        if !self.text.ends_with('\n') {
            self.text.push('\n');
        }
        self.segments.push(Segment {
            path: path.to_owned(),
            first_line,
            lines: text.lines().count().max(1),
        });
    }

    /// The file and its 1-based line for a 1-based line of the composed text.
    pub fn locate(&self, line: usize) -> (PathBuf, usize) {
        self.segments
            .iter()
            .find(|segment| line >= segment.first_line && line < segment.first_line + segment.lines)
            .map_or_else(
                || (PathBuf::from("<composed>"), line),
                |segment| (segment.path.clone(), line - segment.first_line + 1),
            )
    }

    fn error(&self, location: Option<naga::SourceLocation>, message: String) -> RenderError {
        let Some(location) = location else {
            let path = self
                .segments
                .last()
                .map_or_else(PathBuf::new, |s| s.path.clone());
            return RenderError::Shader { path, message };
        };
        let line = location.line_number as usize;
        let (path, local) = self.locate(line);
        let source_line = self.text.lines().nth(line.saturating_sub(1)).unwrap_or("");
        RenderError::Shader {
            path: path.clone(),
            message: format!(
                "{}:{local}:{}: {message}\n    {}",
                path.display(),
                location.line_position,
                source_line.trim()
            ),
        }
    }

    /// Parses and validates the module with naga, returning it for reflection.
    pub fn validate(&self) -> Result<naga::Module, RenderError> {
        let module = naga::front::wgsl::parse_str(&self.text).map_err(|error| {
            let labels: Vec<String> = error.labels().map(|(_, label)| label.to_owned()).collect();
            let message = if labels.is_empty() {
                error.message().to_owned()
            } else {
                format!("{} ({})", error.message(), labels.join("; "))
            };
            self.error(error.location(&self.text), message)
        })?;
        naga::valid::Validator::new(
            naga::valid::ValidationFlags::all(),
            naga::valid::Capabilities::all(),
        )
        .validate(&module)
        .map_err(|error| {
            let mut message = error.as_inner().to_string();
            let mut source: Option<&dyn std::error::Error> =
                std::error::Error::source(error.as_inner());
            while let Some(inner) = source {
                message.push_str(&format!(": {inner}"));
                source = inner.source();
            }
            self.error(error.location(&self.text), message)
        })?;
        Ok(module)
    }
}
