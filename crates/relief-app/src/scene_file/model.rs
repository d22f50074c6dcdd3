//! The scene file as written: the TOML tables and keys `serde` reads, with their defaults.
//! Unknown keys are refused here; what the values mean is checked by the validation step
//! (`check.rs`).

use std::path::PathBuf;

use serde::{Deserialize, Deserializer};
use toml::Spanned;

/// Exactly `N` items: serde reads a fixed-size array from a longer TOML array and drops the
/// rest (`translation = [0, 0, 0, nan]`), so every fixed-length key reads a list and checks its
/// length, naming what it expected.
fn exact<'de, D, T, const N: usize>(deserializer: D) -> Result<[T; N], D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    to_array(Vec::deserialize(deserializer)?)
}

/// `items` as an array of exactly `N`, or the error that says how many there were.
fn to_array<E: serde::de::Error, T, const N: usize>(items: Vec<T>) -> Result<[T; N], E> {
    let found = items.len();
    items
        .try_into()
        .map_err(|_| E::invalid_length(found, &format!("an array of exactly {N} numbers").as_str()))
}

/// [`exact`] for an optional key.
fn exact_opt<'de, D, T, const N: usize>(deserializer: D) -> Result<Option<[T; N]>, D::Error>
where
    D: Deserializer<'de>,
    T: Deserialize<'de>,
{
    exact::<D, T, N>(deserializer).map(Some)
}

/// [`exact`] for a key whose value keeps its span.
fn exact_spanned<'de, D, const N: usize>(
    deserializer: D,
) -> Result<Option<Spanned<[f32; N]>>, D::Error>
where
    D: Deserializer<'de>,
{
    let spanned: Spanned<Vec<f32>> = Spanned::deserialize(deserializer)?;
    let span = spanned.span();
    let array: [f32; N] = to_array(spanned.into_inner())?;
    Ok(Some(Spanned::new(span, array)))
}

/// The scene file as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFile {
    /// Clear colour, linear RGB.
    #[serde(default = "default_background", deserialize_with = "exact")]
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

/// `camera = "auto"` or a `[camera]` table (read by hand: an untagged enum would say only
/// "data did not match any variant", hiding which form was meant and what is wrong with it).
#[derive(Debug)]
pub enum CameraField {
    /// The word `auto`.
    Auto(AutoWord),
    /// An explicit camera.
    Explicit(CameraSpec),
}

impl<'de> Deserialize<'de> for CameraField {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        match toml::Value::deserialize(deserializer)? {
            toml::Value::String(word) if word == "auto" => Ok(Self::Auto(AutoWord::Auto)),
            toml::Value::Table(table) => CameraSpec::deserialize(toml::Value::Table(table))
                .map(Self::Explicit)
                .map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "expected \"auto\" or a [camera] table with position (and target, fov), not {other}"
            ))),
        }
    }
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
    #[serde(deserialize_with = "exact")]
    pub position: [f32; 3],
    /// The point looked at, world units.
    #[serde(default, deserialize_with = "exact")]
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
    #[serde(default, deserialize_with = "exact_spanned")]
    pub position: Option<Spanned<[f32; 3]>>,
    /// The direction the light travels (directional lights), any length but not zero.
    #[serde(default, deserialize_with = "exact_spanned")]
    pub direction: Option<Spanned<[f32; 3]>>,
    /// Linear RGB colour.
    #[serde(default = "one3", deserialize_with = "exact")]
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

/// `scale = 2.0` or `scale = [1.0, 2.0, 1.0]` (read by hand, as [`CameraField`]).
#[derive(Debug, Clone, Copy)]
pub enum ScaleField {
    /// The same on every axis.
    Uniform(f32),
    /// Per axis.
    PerAxis([f32; 3]),
}

impl<'de> Deserialize<'de> for ScaleField {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        use serde::de::Error as _;
        match toml::Value::deserialize(deserializer)? {
            toml::Value::Float(s) => Ok(Self::Uniform(s as f32)),
            toml::Value::Integer(s) => Ok(Self::Uniform(s as f32)),
            array @ toml::Value::Array(_) => exact::<_, f32, 3>(array)
                .map(Self::PerAxis)
                .map_err(D::Error::custom),
            other => Err(D::Error::custom(format!(
                "expected a number or an array of 3 numbers, not {other}"
            ))),
        }
    }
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

/// An object: a built-in shape, an OBJ file or a glTF file, placed, with optional material overrides and
/// instancing.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    /// A built-in shape (`cube`, `plane`), drawn with the bundled rock material.
    pub shape: Option<Spanned<String>>,
    /// An OBJ file relative to the scene file, drawn with its MTL materials.
    pub obj: Option<Spanned<PathBuf>>,
    /// A glTF file (`.gltf` or `.glb`) relative to the scene file, drawn with its materials.
    pub gltf: Option<Spanned<PathBuf>>,
    /// World position.
    #[serde(default, deserialize_with = "exact")]
    pub translation: [f32; 3],
    /// XYZ Euler angles, degrees.
    #[serde(default, deserialize_with = "exact")]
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
    /// Layers marched at a frontal view (at most `steps`).
    pub min_steps: Option<u32>,
    /// Binary-search steps after relief mapping's linear search.
    pub refine_steps: Option<u32>,
    /// Effect ids.
    pub effects: Option<Vec<Spanned<String>>>,
    /// With `method = "auto"`: this object's error budget in pixels (the scene's otherwise).
    pub error_budget_px: Option<Spanned<f32>>,
    /// A height map (white = high) for every material of the object's OBJ or glTF file,
    /// relative to the scene file.
    pub height: Option<Spanned<PathBuf>>,
}

/// Copies of an object: a grid, or a list of transforms.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstancesSpec {
    /// Copies along X, Y and Z.
    #[serde(default, deserialize_with = "exact_opt")]
    pub grid: Option<[u32; 3]>,
    /// Distance between copies along each axis, world units.
    #[serde(default, deserialize_with = "exact_opt")]
    pub spacing: Option<[f32; 3]>,
    /// One transform per copy, on top of the object's own.
    pub list: Option<Vec<Spanned<InstanceSpec>>>,
}

/// One copy of a `list`: moved, turned and scaled relative to the object's placement.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InstanceSpec {
    /// Added to the object's translation, world units (world axes, as a grid's offsets).
    #[serde(default, deserialize_with = "exact")]
    pub translation: [f32; 3],
    /// XYZ Euler angles, degrees, applied after the object's rotation (about the copy's centre).
    #[serde(default, deserialize_with = "exact")]
    pub rotation: [f32; 3],
    /// Multiplies the object's scale, one number or per axis.
    #[serde(default = "unit_scale")]
    pub scale: ScaleField,
}
