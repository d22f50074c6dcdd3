//! Scene files: a TOML description of objects, lights, camera, ambient and background
//! (`docs/scenes.md` documents every key). Parsing checks everything it can before any GPU
//! work, so a bad file fails with the file, the line and the key rather than half a scene.

use std::path::{Path, PathBuf};

use relief_material::{Effects, ShadingMethod};
use serde::Deserialize;
use toml::Spanned;

/// The built-in shapes an object's `shape` may name (see `relief_mesh::shapes`).
pub const SHAPES: &[&str] = &["cube", "plane"];
/// The light kinds a scene may use; the renderer draws one light, point or directional.
pub const LIGHT_KINDS: &[&str] = &["point", "directional"];
/// The most draws one object's instancing may make: beyond it a typo (`grid = [1000, 1000, 1]`)
/// would allocate for minutes before anything is drawn.
pub const MAX_INSTANCES: u64 = 10_000;

/// A scene file that could not be read or is invalid.
#[derive(Debug, thiserror::Error)]
#[error("{}{}: {}{message}", file.display(), line.map(|l| format!(":{l}")).unwrap_or_default(), key.as_ref().map(|k| format!("{k}: ")).unwrap_or_default())]
pub struct SceneError {
    /// The scene file.
    pub file: PathBuf,
    /// The 1-based line of the offending value, where known.
    pub line: Option<usize>,
    /// The key at fault (`objects[1].material.method`), where known.
    pub key: Option<String>,
    /// What is wrong, and what would be right.
    pub message: String,
}

/// The scene file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Clear colour, linear RGB.
    #[serde(default = "default_background")]
    pub background: [f32; 3],
    /// Ambient light strength (0–1).
    #[serde(default = "default_ambient")]
    pub ambient: f32,
    /// The camera, or `"auto"` to frame every object.
    #[serde(default)]
    pub camera: CameraField,
    /// Lights; the renderer draws the first.
    #[serde(default)]
    pub lights: Vec<Spanned<LightSpec>>,
    /// The largest expected error, in pixels, of the method `method = "auto"` picks.
    #[serde(default)]
    pub error_budget_px: Option<Spanned<f32>>,
    /// The accuracy/time table (`relief bench`'s `results.json`) `method = "auto"` reads,
    /// relative to the scene file; the bundled `assets/method_table.json` without it.
    #[serde(default)]
    pub method_table: Option<Spanned<PathBuf>>,
    /// The objects drawn.
    #[serde(default)]
    pub objects: Vec<Spanned<ObjectSpec>>,
}

fn default_background() -> [f32; 3] {
    [0.02, 0.02, 0.025]
}

fn default_ambient() -> f32 {
    0.08
}

/// `camera = "auto"` or a `[camera]` table.
#[derive(Debug, Deserialize)]
#[serde(untagged)]
pub enum CameraField {
    /// The word `auto`.
    Auto(AutoWord),
    /// An explicit camera.
    Explicit(CameraSpec),
}

impl Default for CameraField {
    fn default() -> Self {
        Self::Auto(AutoWord::Auto)
    }
}

/// The only word `camera` accepts.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum AutoWord {
    /// Frame the bounds of every object.
    Auto,
}

/// An explicit camera.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    /// Eye position, world units.
    pub position: [f32; 3],
    /// The point looked at, world units.
    #[serde(default)]
    pub target: [f32; 3],
    /// Vertical field of view, degrees.
    #[serde(default = "default_fov")]
    pub fov: f32,
}

fn default_fov() -> f32 {
    45.0
}

/// A light.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LightSpec {
    /// `point` or `directional`.
    #[serde(default = "default_kind")]
    pub kind: Spanned<String>,
    /// World position (point lights).
    pub position: Option<Spanned<[f32; 3]>>,
    /// The direction the light travels (directional lights), any length but not zero.
    pub direction: Option<Spanned<[f32; 3]>>,
    /// Linear RGB colour.
    #[serde(default = "one3")]
    pub color: [f32; 3],
    /// Multiplies the colour.
    #[serde(default = "one")]
    pub intensity: f32,
}

fn default_kind() -> Spanned<String> {
    Spanned::new(0..0, "point".to_owned())
}

fn one3() -> [f32; 3] {
    [1.0; 3]
}

fn one() -> f32 {
    1.0
}

/// `scale = 2.0` or `scale = [1.0, 2.0, 1.0]`.
#[derive(Debug, Deserialize, Clone, Copy)]
#[serde(untagged)]
pub enum ScaleField {
    /// The same on every axis.
    Uniform(f32),
    /// Per axis.
    PerAxis([f32; 3]),
}

impl ScaleField {
    /// The per-axis scale.
    pub fn vec(self) -> [f32; 3] {
        match self {
            Self::Uniform(s) => [s; 3],
            Self::PerAxis(v) => v,
        }
    }
}

/// An object: a built-in shape or an OBJ file, placed, with optional material overrides and
/// instancing.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// A built-in shape (`cube`, `plane`), drawn with the bundled rock material.
    pub shape: Option<Spanned<String>>,
    /// An OBJ file relative to the scene file, drawn with its MTL materials.
    pub obj: Option<Spanned<PathBuf>>,
    /// World position.
    #[serde(default)]
    pub translation: [f32; 3],
    /// XYZ Euler angles, degrees.
    #[serde(default)]
    pub rotation: [f32; 3],
    /// Scale, one number or per axis.
    #[serde(default = "unit_scale")]
    pub scale: ScaleField,
    /// Material overrides.
    #[serde(default)]
    pub material: Option<MaterialSpec>,
    /// Instancing.
    #[serde(default)]
    pub instances: Option<Spanned<InstancesSpec>>,
}

/// The word `method = "auto"` takes in place of a method id.
pub const AUTO_METHOD: &str = "auto";

fn unit_scale() -> ScaleField {
    ScaleField::Uniform(1.0)
}

/// Per-object material overrides; what is left out follows the app's global settings.
#[derive(Debug, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    /// A method id of the method table.
    pub method: Option<Spanned<String>>,
    /// Relief depth `s`, UV units.
    pub scale: Option<f32>,
    /// Height of `h = 0`, UV units.
    pub bias: Option<f32>,
    /// Most layers marched (and cone steps of the cone methods).
    pub steps: Option<u32>,
    /// Effect ids.
    pub effects: Option<Vec<Spanned<String>>>,
    /// With `method = "auto"`: this object's error budget in pixels (the scene's otherwise).
    pub error_budget_px: Option<Spanned<f32>>,
}

/// Copies of an object: a grid, or a list of transforms.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstancesSpec {
    /// Copies along X, Y and Z.
    pub grid: Option<[u32; 3]>,
    /// Distance between copies along each axis, world units.
    #[serde(default)]
    pub spacing: Option<[f32; 3]>,
    /// One transform per copy, on top of the object's own.
    pub list: Option<Vec<Spanned<InstanceSpec>>>,
}

/// One copy of a `list`: moved, turned and scaled relative to the object's placement.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceSpec {
    /// Added to the object's translation, world units (world axes, as a grid's offsets).
    #[serde(default)]
    pub translation: [f32; 3],
    /// XYZ Euler angles, degrees, applied after the object's rotation (about the copy's centre).
    #[serde(default)]
    pub rotation: [f32; 3],
    /// Multiplies the object's scale, one number or per axis.
    #[serde(default = "unit_scale")]
    pub scale: ScaleField,
}

/// Where an object's geometry comes from, checked.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A built-in shape.
    Shape(String),
    /// An OBJ file, resolved against the scene's folder.
    Obj(PathBuf),
}

/// Checked material overrides.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// The method (`None` with `auto` set, or when left out).
    pub method: Option<ShadingMethod>,
    /// `method = "auto"`: the error budget in pixels (the object's, else the scene's).
    pub auto_budget_px: Option<f32>,
    /// Relief depth.
    pub scale: Option<f32>,
    /// Bias.
    pub bias: Option<f32>,
    /// Steps.
    pub steps: Option<u32>,
    /// Effects.
    pub effects: Option<Effects>,
}

impl Overrides {
    /// Whether the material's parameters or effects (not only the method) are the scene's own.
    /// An `auto` object's are too: the auto-method system sets its step count.
    pub fn owns_material(&self) -> bool {
        self.auto_budget_px.is_some()
            || self.scale.is_some()
            || self.bias.is_some()
            || self.steps.is_some()
            || self.effects.is_some()
    }
}

/// One checked object.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneObject {
    /// Its geometry.
    pub source: Source,
    /// Its placement, before instancing.
    pub transform: crate::Transform,
    /// Material overrides.
    pub overrides: Overrides,
    /// Offsets of its copies' translations (one zero offset without instancing).
    pub offsets: Vec<glam::Vec3>,
    /// Each copy's own rotation and scale on top of the object's, one per offset (identity for
    /// a grid or without instancing).
    pub turns: Vec<(glam::Quat, glam::Vec3)>,
}

impl SceneObject {
    /// The world placement of each copy: the object's translation plus the copy's offset, the
    /// copy's rotation after the object's, the two scales multiplied.
    pub fn copy_transforms(&self) -> impl Iterator<Item = crate::Transform> + '_ {
        let base = self.transform;
        self.offsets
            .iter()
            .zip(&self.turns)
            .map(move |(offset, (rotation, scale))| crate::Transform {
                translation: base.translation + *offset,
                rotation: (*rotation * base.rotation).normalize(),
                scale: base.scale * *scale,
            })
    }
}

/// The checked camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SceneCamera {
    /// Frame every object.
    Auto,
    /// Eye, target, vertical fov in radians.
    Explicit {
        /// Eye.
        position: glam::Vec3,
        /// Target.
        target: glam::Vec3,
        /// Vertical fov, radians.
        fov_y: f32,
    },
}

/// The checked light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneLight {
    /// World position of a point light (zero for a directional one).
    pub position: glam::Vec3,
    /// A directional light's unit direction of travel; `None` for a point light.
    pub direction: Option<glam::Vec3>,
    /// Colour × intensity.
    pub color: glam::Vec3,
}

/// A scene file, checked and resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// The file it came from.
    pub file: PathBuf,
    /// Clear colour.
    pub background: [f32; 3],
    /// Ambient.
    pub ambient: f32,
    /// Camera.
    pub camera: SceneCamera,
    /// The light used (the first), if any.
    pub light: Option<SceneLight>,
    /// Lights written but not drawn (the renderer has one point light).
    pub ignored_lights: usize,
    /// Objects.
    pub objects: Vec<SceneObject>,
    /// The accuracy/time table `method = "auto"` reads (resolved against the scene's folder);
    /// `None` for the bundled one.
    pub method_table: Option<PathBuf>,
}

/// The error budget of `method = "auto"` when neither the object nor the scene sets one, pixels.
pub const DEFAULT_ERROR_BUDGET_PX: f32 = 0.5;

/// The 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// Reads and checks a scene file.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = std::fs::read_to_string(path).map_err(|e| SceneError {
        file: path.to_owned(),
        line: None,
        key: None,
        message: e.to_string(),
    })?;
    parse(&text, path)
}

/// Checks scene text; `path` names the file in errors and OBJ paths are relative to its folder.
pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let fail =
        |span: Option<std::ops::Range<usize>>, key: Option<String>, message: String| SceneError {
            file: path.to_owned(),
            line: span.map(|s| line_of(text, s.start)),
            key,
            message,
        };
    let file: SceneFile = toml::from_str(text)
        .map_err(|e| fail(e.span(), None, e.message().trim().replace('\n', " ")))?;
    let finite = |v: &[f32], span: std::ops::Range<usize>, key: String| {
        if v.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(fail(Some(span), Some(key), "must be finite numbers".into()))
        }
    };
    // The line of `field = …` inside a table's span (the table's own span when it is written
    // inline), so a bad value is reported where it is written.
    let field_span = |span: &std::ops::Range<usize>, field: &str| {
        // A `[[table]]`'s span may end at its header: read on to the next header.
        let body = text.get(span.start..).unwrap_or_default();
        let mut offset = 0;
        for (number, line) in body.split_inclusive('\n').enumerate() {
            let trimmed = line.trim_start();
            if number > 0 && trimmed.starts_with('[') && span.start + offset >= span.end {
                break;
            }
            if let Some(rest) = trimmed.strip_prefix(field)
                && rest.trim_start().starts_with('=')
            {
                return span.start + offset..span.start + offset + line.len();
            }
            offset += line.len();
        }
        span.clone()
    };
    let whole = 0..0;
    finite(&file.background, whole.clone(), "background".into())?;
    finite(&[file.ambient], whole.clone(), "ambient".into())?;
    let camera = match file.camera {
        CameraField::Auto(_) => SceneCamera::Auto,
        CameraField::Explicit(spec) => {
            let key = |k: &str| Some(format!("camera.{k}"));
            let mut all = spec.position.to_vec();
            all.extend(spec.target);
            all.push(spec.fov);
            if !all.iter().all(|x| x.is_finite()) {
                return Err(fail(None, key("position"), "must be finite numbers".into()));
            }
            if !(1.0..=179.0).contains(&spec.fov) {
                return Err(fail(
                    None,
                    key("fov"),
                    format!("{} is not between 1 and 179 degrees", spec.fov),
                ));
            }
            let (position, target) = (
                glam::Vec3::from(spec.position),
                glam::Vec3::from(spec.target),
            );
            if position.distance(target) < 1e-6 {
                return Err(fail(
                    None,
                    key("target"),
                    "the camera's position and target are the same point".into(),
                ));
            }
            SceneCamera::Explicit {
                position,
                target,
                fov_y: spec.fov.to_radians(),
            }
        }
    };
    let mut light = None;
    for (index, spanned) in file.lights.iter().enumerate() {
        let span = spanned.span();
        let spec = spanned.get_ref();
        let key = |k: &str| Some(format!("lights[{index}].{k}"));
        // The default kind has no span of its own: point at the light's table then.
        let kind_span = Some(spec.kind.span())
            .filter(|s| !s.is_empty())
            .unwrap_or(span.clone());
        let kind = spec.kind.get_ref().as_str();
        if !LIGHT_KINDS.contains(&kind) {
            return Err(fail(
                Some(kind_span),
                key("kind"),
                format!(
                    "unknown light kind \"{kind}\" (known: {})",
                    LIGHT_KINDS.join(", ")
                ),
            ));
        }
        let mut all = spec.color.to_vec();
        all.push(spec.intensity);
        finite(&all, span.clone(), format!("lights[{index}]"))?;
        let (position, direction) = match (kind, &spec.position, &spec.direction) {
            ("point", Some(position), None) => {
                finite(
                    position.get_ref(),
                    position.span(),
                    format!("lights[{index}].position"),
                )?;
                (glam::Vec3::from(*position.get_ref()), None)
            }
            ("directional", None, Some(direction)) => {
                let v = glam::Vec3::from(*direction.get_ref());
                if !v.is_finite() || v.length_squared() < 1e-12 {
                    return Err(fail(
                        Some(direction.span()),
                        key("direction"),
                        format!(
                            "{:?} is not a direction: it needs finite numbers, not all zero",
                            direction.get_ref()
                        ),
                    ));
                }
                (glam::Vec3::ZERO, Some(v.normalize()))
            }
            ("point", _, Some(direction)) => {
                return Err(fail(
                    Some(direction.span()),
                    key("direction"),
                    "a point light has a `position`, not a `direction` (or set kind = \"directional\")".into(),
                ));
            }
            ("point", None, None) => {
                return Err(fail(
                    Some(span),
                    key("position"),
                    "a point light needs a `position`".into(),
                ));
            }
            (_, Some(position), _) => {
                return Err(fail(
                    Some(position.span()),
                    key("position"),
                    "a directional light has a `direction`, not a `position` (or set kind = \"point\")".into(),
                ));
            }
            _ => {
                return Err(fail(
                    Some(span),
                    key("direction"),
                    "a directional light needs a `direction` (the way its light travels, e.g. [0, -1, 0] from straight above)".into(),
                ));
            }
        };
        if light.is_none() {
            light = Some(SceneLight {
                position,
                direction,
                color: glam::Vec3::from(spec.color) * spec.intensity,
            });
        }
    }
    let scene_budget = match &file.error_budget_px {
        None => DEFAULT_ERROR_BUDGET_PX,
        Some(budget) => check_budget(budget, "error_budget_px".into(), &fail)?,
    };
    let dir = path.parent().unwrap_or(Path::new("."));
    let method_table = match &file.method_table {
        None => None,
        Some(table) => {
            let resolved = dir.join(table.get_ref());
            if !resolved.is_file() {
                return Err(fail(
                    Some(table.span()),
                    Some("method_table".into()),
                    format!(
                        "method table \"{}\" not found (looked for {}; `relief bench --out DIR` writes DIR/results.json)",
                        table.get_ref().display(),
                        resolved.display()
                    ),
                ));
            }
            Some(resolved)
        }
    };
    if file.objects.is_empty() {
        return Err(fail(
            None,
            Some("objects".into()),
            "the scene has no objects to draw (add an [[objects]] table)".into(),
        ));
    }
    let mut objects = Vec::with_capacity(file.objects.len());
    let mut total: u64 = 0;
    for (index, spanned) in file.objects.iter().enumerate() {
        let span = spanned.span();
        let spec = spanned.get_ref();
        let key = |k: &str| Some(format!("objects[{index}].{k}"));
        let source = match (&spec.shape, &spec.obj) {
            (Some(shape), None) => {
                if !SHAPES.contains(&shape.get_ref().as_str()) {
                    return Err(fail(
                        Some(shape.span()),
                        key("shape"),
                        format!(
                            "unknown shape \"{}\" (known: {})",
                            shape.get_ref(),
                            SHAPES.join(", ")
                        ),
                    ));
                }
                Source::Shape(shape.get_ref().clone())
            }
            (None, Some(obj)) => {
                let resolved = dir.join(obj.get_ref());
                if !resolved.is_file() {
                    return Err(fail(
                        Some(obj.span()),
                        key("obj"),
                        format!(
                            "OBJ file \"{}\" not found (looked for {})",
                            obj.get_ref().display(),
                            resolved.display()
                        ),
                    ));
                }
                Source::Obj(resolved)
            }
            _ => {
                return Err(fail(
                    Some(span),
                    Some(format!("objects[{index}]")),
                    "needs exactly one of `shape` or `obj`".into(),
                ));
            }
        };
        let scale = spec.scale.vec();
        for (field, values) in [
            ("translation", &spec.translation[..]),
            ("rotation", &spec.rotation[..]),
            ("scale", &scale[..]),
        ] {
            finite(
                values,
                field_span(&span, field),
                format!("objects[{index}].{field}"),
            )?;
        }
        if scale.iter().any(|s| s.abs() < 1e-6) {
            return Err(fail(
                Some(span),
                key("scale"),
                format!("{scale:?} has a zero axis: the object would be invisible"),
            ));
        }
        let [rx, ry, rz] = spec.rotation.map(f32::to_radians);
        let transform = crate::Transform {
            translation: spec.translation.into(),
            rotation: glam::Quat::from_euler(glam::EulerRot::XYZ, rx, ry, rz),
            scale: scale.into(),
        };
        let overrides = match &spec.material {
            None => Overrides::default(),
            Some(m) => {
                let auto = m
                    .method
                    .as_ref()
                    .is_some_and(|id| id.get_ref() == AUTO_METHOD);
                let method = match &m.method {
                    None => None,
                    Some(_) if auto => None,
                    Some(id) => Some(ShadingMethod::from_id(id.get_ref()).ok_or_else(|| {
                        let known: Vec<&str> = ShadingMethod::ALL.iter().map(|m| m.id()).collect();
                        fail(
                            Some(id.span()),
                            key("material.method"),
                            format!(
                                "unknown method \"{}\" (known: {}, or {AUTO_METHOD})",
                                id.get_ref(),
                                known.join(", ")
                            ),
                        )
                    })?),
                };
                let auto_budget_px = match (&m.error_budget_px, auto) {
                    (None, true) => Some(scene_budget),
                    (None, false) => None,
                    (Some(budget), true) => Some(check_budget(
                        budget,
                        format!("objects[{index}].material.error_budget_px"),
                        &fail,
                    )?),
                    (Some(budget), false) => {
                        return Err(fail(
                            Some(budget.span()),
                            key("material.error_budget_px"),
                            format!("only means something with method = \"{AUTO_METHOD}\""),
                        ));
                    }
                };
                let effects = match &m.effects {
                    None => None,
                    Some(list) => {
                        let mut effects = Effects::NONE;
                        for id in list {
                            let one: Effects = id.get_ref().parse().map_err(
                                |e: relief_material::UnknownEffect| {
                                    fail(Some(id.span()), key("material.effects"), e.to_string())
                                },
                            )?;
                            effects.self_shadow |= one.self_shadow;
                            effects.silhouette |= one.silhouette;
                            effects.depth_offset |= one.depth_offset;
                        }
                        Some(effects)
                    }
                };
                let mut nums = Vec::new();
                nums.extend(m.scale);
                nums.extend(m.bias);
                finite(&nums, span.clone(), format!("objects[{index}].material"))?;
                if m.steps == Some(0) {
                    return Err(fail(
                        Some(span),
                        key("material.steps"),
                        "must be at least 1".into(),
                    ));
                }
                Overrides {
                    method,
                    auto_budget_px,
                    scale: m.scale,
                    bias: m.bias,
                    steps: m.steps,
                    effects,
                }
            }
        };
        let identity = (glam::Quat::IDENTITY, glam::Vec3::ONE);
        let (offsets, turns) = match &spec.instances {
            None => (vec![glam::Vec3::ZERO], vec![identity]),
            Some(instances) => match instances.get_ref() {
                InstancesSpec {
                    grid: None,
                    spacing: None,
                    list: Some(list),
                } => {
                    total += list.len() as u64;
                    if list.is_empty() || total > MAX_INSTANCES {
                        return Err(fail(
                            Some(instances.span()),
                            key("instances.list"),
                            format!(
                                "{} copies; a scene may have 1 to {MAX_INSTANCES} in all",
                                list.len()
                            ),
                        ));
                    }
                    let mut offsets = Vec::with_capacity(list.len());
                    let mut turns = Vec::with_capacity(list.len());
                    for (copy, entry) in list.iter().enumerate() {
                        let one = entry.get_ref();
                        let scale = one.scale.vec();
                        let name = format!("objects[{index}].instances.list[{copy}]");
                        for (field, values) in [
                            ("translation", &one.translation[..]),
                            ("rotation", &one.rotation[..]),
                            ("scale", &scale[..]),
                        ] {
                            finite(
                                values,
                                field_span(&entry.span(), field),
                                format!("{name}.{field}"),
                            )?;
                        }
                        if scale.iter().any(|s| s.abs() < 1e-6) {
                            return Err(fail(
                                Some(entry.span()),
                                Some(format!("{name}.scale")),
                                format!("{scale:?} has a zero axis: the copy would be invisible"),
                            ));
                        }
                        let [rx, ry, rz] = one.rotation.map(f32::to_radians);
                        offsets.push(glam::Vec3::from(one.translation));
                        turns.push((
                            glam::Quat::from_euler(glam::EulerRot::XYZ, rx, ry, rz),
                            glam::Vec3::from(scale),
                        ));
                    }
                    (offsets, turns)
                }
                InstancesSpec {
                    grid: Some(grid),
                    spacing,
                    list: None,
                } => {
                    let count: u64 = grid.iter().map(|&n| u64::from(n)).product();
                    total += count;
                    if count == 0 || total > MAX_INSTANCES {
                        return Err(fail(
                            Some(instances.span()),
                            key("instances.grid"),
                            format!(
                                "{grid:?} makes {count} copies; a scene may have 1 to {MAX_INSTANCES} in all"
                            ),
                        ));
                    }
                    let spacing = spacing.unwrap_or([1.0; 3]);
                    finite(
                        &spacing,
                        instances.span(),
                        format!("objects[{index}].instances.spacing"),
                    )?;
                    let spacing = glam::Vec3::from(spacing);
                    let [nx, ny, nz] = *grid;
                    // Centred on the object's translation, so a grid stays where the object is.
                    let half = (glam::Vec3::new(nx as f32, ny as f32, nz as f32) - 1.0) * 0.5;
                    let mut offsets = Vec::with_capacity(count as usize);
                    for x in 0..nx {
                        for y in 0..ny {
                            for z in 0..nz {
                                offsets.push(
                                    (glam::Vec3::new(x as f32, y as f32, z as f32) - half)
                                        * spacing,
                                );
                            }
                        }
                    }
                    let turns = vec![identity; offsets.len()];
                    (offsets, turns)
                }
                InstancesSpec { list: Some(_), .. } => {
                    return Err(fail(
                        Some(instances.span()),
                        key("instances"),
                        "takes either `list` or `grid` (with `spacing`), not both".into(),
                    ));
                }
                InstancesSpec { grid: None, .. } => {
                    return Err(fail(
                        Some(instances.span()),
                        key("instances"),
                        "needs a `grid = [nx, ny, nz]` (with optional `spacing`) or a `list` of transforms".into(),
                    ));
                }
            },
        };
        objects.push(SceneObject {
            source,
            transform,
            overrides,
            offsets,
            turns,
        });
    }
    Ok(Scene {
        file: path.to_owned(),
        background: file.background,
        ambient: file.ambient,
        camera,
        light,
        ignored_lights: file.lights.len().saturating_sub(1),
        objects,
        method_table,
    })
}

/// An error budget: a finite number of pixels above zero.
fn check_budget(
    budget: &Spanned<f32>,
    key: String,
    fail: &dyn Fn(Option<std::ops::Range<usize>>, Option<String>, String) -> SceneError,
) -> Result<f32, SceneError> {
    let value = *budget.get_ref();
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(fail(
            Some(budget.span()),
            Some(key),
            format!("{value} is not a budget: it must be a number of pixels above 0"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> SceneError {
        parse(text, Path::new("bad.toml")).expect_err("invalid")
    }

    #[test]
    fn errors_name_the_line_and_key() {
        let e = error("ambient = 0.1\n[[objects]]\nshape = \"cube\"\nsclae = 2.0\n");
        assert_eq!(e.line, Some(4), "{e}");
        assert!(
            e.to_string().contains("sclae") && e.to_string().starts_with("bad.toml:"),
            "{e}"
        );
        let e = error("[[objects]]\nshape = \"cube\"\nmaterial = { method = \"pom\" }\n");
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.to_string().contains("occlusion"), "{e}");
        let e = error("[[objects]]\nshape = \"cube\"\n\nmaterial = { effects = [\"shadows\"] }\n");
        assert_eq!(e.line, Some(4), "{e}");
        assert!(e.to_string().contains("self_shadow"), "{e}");
        let e = error("ambient = \"lots\"\n");
        assert_eq!(e.line, Some(1), "{e}");
    }

    #[test]
    fn a_grid_is_centred_and_scale_may_be_one_number() {
        let scene = parse(
            "[[objects]]\nshape = \"cube\"\nscale = 2.0\ninstances = { grid = [3, 1, 1], spacing = [1.0, 0.0, 0.0] }\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        let object = &scene.objects[0];
        assert_eq!(object.transform.scale, glam::Vec3::splat(2.0));
        assert_eq!(object.offsets.len(), 3);
        assert_eq!(object.offsets[0], glam::Vec3::new(-1.0, 0.0, 0.0));
        assert_eq!(scene.camera, SceneCamera::Auto);
    }

    #[test]
    fn an_instance_list_places_each_copy_on_top_of_the_object() {
        let scene = parse(
            "[[objects]]\nshape = \"cube\"\ntranslation = [1.0, 0.0, 0.0]\nscale = 2.0\n\
             rotation = [0.0, 90.0, 0.0]\n\
             instances = { list = [\n  { translation = [0.0, 3.0, 0.0] },\n  \
             { translation = [0.0, 0.0, -4.0], rotation = [90.0, 0.0, 0.0], scale = [1.0, 0.5, 1.0] },\n\
             ] }\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        let copies: Vec<crate::Transform> = scene.objects[0].copy_transforms().collect();
        assert_eq!(copies.len(), 2);
        assert_eq!(copies[0].translation, glam::Vec3::new(1.0, 3.0, 0.0));
        assert_eq!(copies[0].scale, glam::Vec3::splat(2.0));
        assert!(
            copies[0]
                .rotation
                .angle_between(scene.objects[0].transform.rotation)
                < 1e-6
        );
        assert_eq!(copies[1].translation, glam::Vec3::new(1.0, 0.0, -4.0));
        assert_eq!(copies[1].scale, glam::Vec3::new(2.0, 1.0, 2.0));
        // The copy's turn comes after the object's: the object's 90° about Y keeps +Y, then the
        // copy's 90° about X takes it to +Z; and the object's +X goes to −Z then on to +Y.
        let up = copies[1].rotation * glam::Vec3::Y;
        assert!(up.distance(glam::Vec3::Z) < 1e-5, "{up}");
        let x = copies[1].rotation * glam::Vec3::X;
        assert!(x.distance(glam::Vec3::Y) < 1e-5, "{x}");
    }

    #[test]
    fn an_instance_list_may_be_an_array_of_tables() {
        let scene = parse(
            "[[objects]]\nshape = \"cube\"\n\
             [[objects.instances.list]]\ntranslation = [1.0, 0.0, 0.0]\n\
             [[objects.instances.list]]\nscale = 2.0\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        let copies: Vec<crate::Transform> = scene.objects[0].copy_transforms().collect();
        assert_eq!(copies.len(), 2);
        assert_eq!(copies[0].translation, glam::Vec3::X);
        assert_eq!(copies[1].scale, glam::Vec3::splat(2.0));
    }

    #[test]
    fn instance_lists_are_checked_with_file_line_and_key() {
        let e = error(
            "[[objects]]\nshape = \"cube\"\ninstances = { list = [\n{ translation = [0.0, 0.0, 0.0] },\n{ scale = 0.0 },\n] }\n",
        );
        assert_eq!(e.line, Some(5), "{e}");
        assert_eq!(
            e.key.as_deref(),
            Some("objects[0].instances.list[1].scale"),
            "{e}"
        );
        let e = error(
            "[[objects]]\nshape = \"cube\"\ninstances = { list = [{ translation = [nan, 0.0, 0.0] }] }\n",
        );
        assert!(
            e.to_string()
                .starts_with("bad.toml:3: objects[0].instances.list[0]"),
            "{e}"
        );
        let e = error("[[objects]]\nshape = \"cube\"\ninstances = { list = [] }\n");
        assert!(e.to_string().contains("1 to 10000"), "{e}");
        let e =
            error("[[objects]]\nshape = \"cube\"\ninstances = { grid = [1, 1, 1], list = [{}] }\n");
        assert!(e.to_string().contains("not both"), "{e}");
        let e = error(
            "[[objects]]\nshape = \"cube\"\ninstances = { list = [{ turn = [1.0, 0.0, 0.0] }] }\n",
        );
        assert_eq!(e.line, Some(3), "{e}");
        assert!(e.to_string().contains("turn"), "{e}");
        // The limit counts list copies and grid copies together.
        let mut text =
            String::from("[[objects]]\nshape = \"cube\"\ninstances = { grid = [100, 100, 1] }\n");
        text.push_str("[[objects]]\nshape = \"cube\"\ninstances = { list = [{}] }\n");
        let e = error(&text);
        assert_eq!(e.key.as_deref(), Some("objects[1].instances.list"), "{e}");
    }

    #[test]
    fn directional_lights_are_parsed_and_checked() {
        let scene = parse(
            "[[lights]]\nkind = \"directional\"\ndirection = [0.0, -2.0, 0.0]\nintensity = 2.0\n\
             [[objects]]\nshape = \"plane\"\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        let light = scene.light.expect("a light");
        assert_eq!(light.direction, Some(glam::Vec3::NEG_Y));
        assert_eq!(light.color, glam::Vec3::splat(2.0));
        for (text, line, key, words) in [
            (
                "[[lights]]\nkind = \"directional\"\ndirection = [0.0, 0.0, 0.0]\n",
                3,
                "lights[0].direction",
                "not all zero",
            ),
            (
                "[[lights]]\nkind = \"directional\"\n\ndirection = [nan, 1.0, 0.0]\n",
                4,
                "lights[0].direction",
                "finite",
            ),
            (
                "[[lights]]\nkind = \"directional\"\nposition = [1.0, 1.0, 1.0]\n",
                3,
                "lights[0].position",
                "`direction`",
            ),
            (
                "[[lights]]\nkind = \"directional\"\n",
                1,
                "lights[0].direction",
                "needs a `direction`",
            ),
            (
                "[[lights]]\nposition = [1.0, 1.0, 1.0]\ndirection = [0.0, -1.0, 0.0]\n",
                3,
                "lights[0].direction",
                "point light",
            ),
            (
                "[[lights]]\nkind = \"spot\"\nposition = [1.0, 1.0, 1.0]\n",
                2,
                "lights[0].kind",
                "directional",
            ),
        ] {
            let e = error(&format!("{text}[[objects]]\nshape = \"plane\"\n"));
            assert_eq!(e.line, Some(line), "{text}: {e}");
            assert_eq!(e.key.as_deref(), Some(key), "{text}: {e}");
            assert!(
                e.to_string().starts_with("bad.toml:") && e.to_string().contains(words),
                "{text}: {e}"
            );
        }
    }

    #[test]
    fn auto_takes_the_scene_budget_or_the_object_own() {
        let scene = parse(
            "error_budget_px = 0.8\n\
             [[objects]]\nshape = \"cube\"\nmaterial = { method = \"auto\" }\n\
             [[objects]]\nshape = \"cube\"\nmaterial = { method = \"auto\", error_budget_px = 0.25 }\n\
             [[objects]]\nshape = \"cube\"\nmaterial = { method = \"relief\" }\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        let budgets: Vec<Option<f32>> = scene
            .objects
            .iter()
            .map(|o| o.overrides.auto_budget_px)
            .collect();
        assert_eq!(budgets, [Some(0.8), Some(0.25), None]);
        assert_eq!(scene.objects[0].overrides.method, None);
        assert!(scene.objects[0].overrides.owns_material());
        let default = parse(
            "[[objects]]\nshape = \"cube\"\nmaterial = { method = \"auto\" }\n",
            Path::new("ok.toml"),
        )
        .expect("valid");
        assert_eq!(
            default.objects[0].overrides.auto_budget_px,
            Some(DEFAULT_ERROR_BUDGET_PX)
        );
        let e = error("error_budget_px = -1.0\n[[objects]]\nshape = \"cube\"\n");
        assert_eq!(
            (e.line, e.key.as_deref()),
            (Some(1), Some("error_budget_px")),
            "{e}"
        );
        let e = error(
            "[[objects]]\nshape = \"cube\"\nmaterial = { method = \"relief\", error_budget_px = 1.0 }\n",
        );
        assert!(
            e.to_string()
                .contains("only means something with method = \"auto\""),
            "{e}"
        );
        let e = error("method_table = \"nowhere.json\"\n[[objects]]\nshape = \"cube\"\n");
        assert!(
            e.to_string().starts_with("bad.toml:1: method_table:")
                && e.to_string().contains("nowhere.json"),
            "{e}"
        );
    }
}
