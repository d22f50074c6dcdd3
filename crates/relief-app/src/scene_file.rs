//! Scene files: a TOML description of objects, lights, camera, ambient and background
//! (`docs/scenes.md` documents every key). Parsing checks everything it can before any GPU
//! work, so a bad file fails with the file, the line and the key rather than half a scene.

use std::path::{Path, PathBuf};

use relief_material::{Effects, ShadingMethod};
use serde::Deserialize;
use toml::Spanned;

/// The built-in shapes an object's `shape` may name (see `relief_mesh::shapes`).
pub const SHAPES: &[&str] = &["cube", "plane"];
/// The light kinds a scene may use; the renderer has one point light today.
pub const LIGHT_KINDS: &[&str] = &["point"];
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
    /// Lights; only the first is used today.
    #[serde(default)]
    pub lights: Vec<Spanned<LightSpec>>,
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
    /// `point` (the only kind today).
    #[serde(default = "default_kind")]
    pub kind: String,
    /// World position.
    pub position: [f32; 3],
    /// Linear RGB colour.
    #[serde(default = "one3")]
    pub color: [f32; 3],
    /// Multiplies the colour.
    #[serde(default = "one")]
    pub intensity: f32,
}

fn default_kind() -> String {
    "point".to_owned()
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
}

/// A grid of copies.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstancesSpec {
    /// Copies along X, Y and Z.
    pub grid: [u32; 3],
    /// Distance between copies along each axis, world units.
    #[serde(default = "one3")]
    pub spacing: [f32; 3],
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
    /// The method.
    pub method: Option<ShadingMethod>,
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
    pub fn owns_material(&self) -> bool {
        self.scale.is_some()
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
    /// Offsets of its copies (one zero offset without instancing).
    pub offsets: Vec<glam::Vec3>,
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
    /// World position.
    pub position: glam::Vec3,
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
}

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
        if !LIGHT_KINDS.contains(&spec.kind.as_str()) {
            return Err(fail(
                Some(span),
                Some(format!("lights[{index}].kind")),
                format!(
                    "unknown light kind \"{}\" (known: {})",
                    spec.kind,
                    LIGHT_KINDS.join(", ")
                ),
            ));
        }
        let mut all = spec.position.to_vec();
        all.extend(spec.color);
        all.push(spec.intensity);
        finite(&all, span, format!("lights[{index}]"))?;
        if light.is_none() {
            light = Some(SceneLight {
                position: spec.position.into(),
                color: glam::Vec3::from(spec.color) * spec.intensity,
            });
        }
    }
    if file.objects.is_empty() {
        return Err(fail(
            None,
            Some("objects".into()),
            "the scene has no objects to draw (add an [[objects]] table)".into(),
        ));
    }
    let dir = path.parent().unwrap_or(Path::new("."));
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
        let mut all = spec.translation.to_vec();
        all.extend(spec.rotation);
        all.extend(scale);
        finite(&all, span.clone(), format!("objects[{index}]"))?;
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
                let method = match &m.method {
                    None => None,
                    Some(id) => Some(ShadingMethod::from_id(id.get_ref()).ok_or_else(|| {
                        let known: Vec<&str> = ShadingMethod::ALL.iter().map(|m| m.id()).collect();
                        fail(
                            Some(id.span()),
                            key("material.method"),
                            format!(
                                "unknown method \"{}\" (known: {})",
                                id.get_ref(),
                                known.join(", ")
                            ),
                        )
                    })?),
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
                    scale: m.scale,
                    bias: m.bias,
                    steps: m.steps,
                    effects,
                }
            }
        };
        let offsets = match &spec.instances {
            None => vec![glam::Vec3::ZERO],
            Some(instances) => {
                let grid = instances.get_ref();
                let count: u64 = grid.grid.iter().map(|&n| u64::from(n)).product();
                total += count;
                if count == 0 || total > MAX_INSTANCES {
                    return Err(fail(
                        Some(instances.span()),
                        key("instances.grid"),
                        format!(
                            "{:?} makes {count} copies; a scene may have 1 to {MAX_INSTANCES} in all",
                            grid.grid
                        ),
                    ));
                }
                finite(
                    &grid.spacing,
                    instances.span(),
                    format!("objects[{index}].instances.spacing"),
                )?;
                let spacing = glam::Vec3::from(grid.spacing);
                let [nx, ny, nz] = grid.grid;
                // Centred on the object's translation, so a grid stays where the object is.
                let half = (glam::Vec3::new(nx as f32, ny as f32, nz as f32) - 1.0) * 0.5;
                let mut offsets = Vec::with_capacity(count as usize);
                for x in 0..nx {
                    for y in 0..ny {
                        for z in 0..nz {
                            offsets.push(
                                (glam::Vec3::new(x as f32, y as f32, z as f32) - half) * spacing,
                            );
                        }
                    }
                }
                offsets
            }
        };
        objects.push(SceneObject {
            source,
            transform,
            overrides,
            offsets,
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
    })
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
}
