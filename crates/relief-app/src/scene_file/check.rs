//! The validation step: what `serde` read ([`super::model`]) checked table by table and resolved
//! into a [`Scene`]. Each check fails with the file, the line where the value is written and the
//! key, so a bad file is named where it is wrong.

use std::ops::Range;
use std::path::{Path, PathBuf};

use glam::{EulerRot, Quat, Vec3};
use relief_material::{Effects, ShadingMethod};
use toml::Spanned;

use super::model::{
    CameraField, InstanceSpec, InstancesSpec, LightSpec, MaterialSpec, ObjectSpec, SceneFile,
};
use super::{
    AUTO_METHOD, DEFAULT_ERROR_BUDGET_PX, LIGHT_KINDS, MAX_INSTANCES, Overrides, SHAPES, Scene,
    SceneCamera, SceneError, SceneLight, SceneObject, Source,
};

/// Byte offsets into the scene text.
type Span = Range<usize>;

/// Offsets and per-copy (rotation, scale) of an object's copies.
type Copies = (Vec<Vec3>, Vec<(Quat, Vec3)>);

/// The 1-based line of byte `offset` in `text`.
fn line_of(text: &str, offset: usize) -> usize {
    text.as_bytes()[..offset.min(text.len())]
        .iter()
        .filter(|&&b| b == b'\n')
        .count()
        + 1
}

/// The key `objects[index].field`.
fn object_key(index: usize, field: &str) -> Option<String> {
    Some(format!("objects[{index}].{field}"))
}

/// Checks one scene file's text: knows the text (for lines), the file (for messages) and its
/// folder (relative paths resolve against it).
pub(super) struct Checker<'a> {
    text: &'a str,
    path: &'a Path,
    dir: &'a Path,
}

impl<'a> Checker<'a> {
    pub(super) fn new(text: &'a str, path: &'a Path) -> Self {
        Self {
            text,
            path,
            dir: path.parent().unwrap_or(Path::new(".")),
        }
    }

    /// The error for `key` at `span`.
    pub(super) fn fail(
        &self,
        span: Option<Span>,
        key: Option<String>,
        message: String,
    ) -> SceneError {
        SceneError {
            file: self.path.to_owned(),
            line: span.map(|s| line_of(self.text, s.start)),
            key,
            message,
        }
    }

    /// A TOML or type error at `span`: the key written before the `=` on that line is named
    /// where there is one (`translation: invalid length 4, expected …`).
    pub(super) fn fail_at_value(&self, span: Option<Span>, message: String) -> SceneError {
        let key = span.clone().and_then(|span| {
            let start = self.text[..span.start.min(self.text.len())]
                .rfind('\n')
                .map_or(0, |i| i + 1);
            let line = &self.text[start..span.start.min(self.text.len())];
            // The last `key =` before the value: inside an inline table, the inner key.
            let (before, _) = line.rsplit_once('=')?;
            let key = before
                .rsplit([',', '{', ' '])
                .find(|k| !k.is_empty())?
                .trim();
            (!key.is_empty()
                && key
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '.'))
            .then(|| key.to_owned())
        });
        self.fail(span, key, message)
    }

    fn finite(&self, values: &[f32], span: Span, key: String) -> Result<(), SceneError> {
        if values.iter().all(|x| x.is_finite()) {
            Ok(())
        } else {
            Err(self.fail(Some(span), Some(key), "must be finite numbers".into()))
        }
    }

    /// The line of `field = …` inside a table's span (the table's own span when it is written
    /// inline), so a bad value is reported where it is written.
    fn field_span(&self, span: &Span, field: &str) -> Span {
        // A `[[table]]`'s span may end at its header: read on to the next header.
        let body = self.text.get(span.start..).unwrap_or_default();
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
    }

    /// The whole file: top-level numbers, camera, lights, the auto budget and table, objects.
    pub(super) fn scene(&self, file: SceneFile) -> Result<Scene, SceneError> {
        let whole = 0..0;
        self.finite(&file.background, whole.clone(), "background".into())?;
        self.finite(&[file.ambient], whole.clone(), "ambient".into())?;
        if !(0.0..=1.0).contains(&file.ambient) {
            return Err(self.fail(
                Some(self.field_span(&whole, "ambient")),
                Some("ambient".into()),
                format!("{} is outside 0–1 (a fraction of the albedo)", file.ambient),
            ));
        }
        let camera = self.camera(file.camera)?;
        let mut light = None;
        for (index, spanned) in file.lights.iter().enumerate() {
            let checked = self.light(index, spanned)?;
            light = light.or(Some(checked));
        }
        let scene_budget = match &file.error_budget_px {
            None => DEFAULT_ERROR_BUDGET_PX,
            Some(budget) => self.budget(budget, "error_budget_px".into())?,
        };
        let method_table = self.method_table(file.method_table.as_ref())?;
        if file.objects.is_empty() {
            return Err(self.fail(
                None,
                Some("objects".into()),
                "the scene has no objects to draw (add an [[objects]] table)".into(),
            ));
        }
        // Tables and copies count together: each table without instances draws one copy.
        if file.objects.len() as u64 > MAX_INSTANCES {
            return Err(self.fail(
                None,
                Some("objects".into()),
                format!(
                    "{} [[objects]] tables; a scene may draw 1 to {MAX_INSTANCES} copies in all, tables and instances together",
                    file.objects.len()
                ),
            ));
        }
        let mut objects = Vec::with_capacity(file.objects.len());
        let mut total: u64 = 0;
        for (index, spanned) in file.objects.iter().enumerate() {
            objects.push(self.object(index, spanned, scene_budget, &mut total)?);
        }
        Ok(Scene {
            file: self.path.to_owned(),
            background: file.background,
            ambient: file.ambient,
            camera,
            light,
            ignored_lights: file.lights.len().saturating_sub(1),
            objects,
            method_table,
        })
    }

    fn camera(&self, field: CameraField) -> Result<SceneCamera, SceneError> {
        let spec = match field {
            CameraField::Auto(_) => return Ok(SceneCamera::Auto),
            CameraField::Explicit(spec) => spec,
        };
        let key = |k: &str| Some(format!("camera.{k}"));
        let finite = |values: &[f32]| values.iter().all(|x| x.is_finite());
        for (name, values) in [
            ("position", &spec.position[..]),
            ("target", &spec.target[..]),
            ("fov", &[spec.fov][..]),
        ] {
            if !finite(values) {
                return Err(self.fail(None, key(name), "must be finite numbers".into()));
            }
        }
        if !(1.0..=179.0).contains(&spec.fov) {
            return Err(self.fail(
                None,
                key("fov"),
                format!("{} is not between 1 and 179 degrees", spec.fov),
            ));
        }
        let (position, target) = (Vec3::from(spec.position), Vec3::from(spec.target));
        if position.distance(target) < 1e-6 {
            return Err(self.fail(
                None,
                key("target"),
                "the camera's position and target are the same point".into(),
            ));
        }
        Ok(SceneCamera::Explicit {
            position,
            target,
            fov_y: spec.fov.to_radians(),
        })
    }

    /// One `[[lights]]` table: its kind, colour, and the position or direction the kind needs.
    fn light(&self, index: usize, spanned: &Spanned<LightSpec>) -> Result<SceneLight, SceneError> {
        let span = spanned.span();
        let spec = spanned.get_ref();
        let key = |k: &str| Some(format!("lights[{index}].{k}"));
        // The default kind has no span of its own: point at the light's table then.
        let kind_span = Some(spec.kind.span())
            .filter(|s| !s.is_empty())
            .unwrap_or(span.clone());
        let kind = spec.kind.get_ref().as_str();
        if !LIGHT_KINDS.contains(&kind) {
            return Err(self.fail(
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
        self.finite(&all, span.clone(), format!("lights[{index}]"))?;
        // Light is added, never taken away: a negative colour or intensity would darken.
        if spec.intensity < 0.0 || spec.color.iter().any(|c| *c < 0.0) {
            return Err(self.fail(
                Some(self.field_span(&span, "intensity")),
                Some(format!("lights[{index}]")),
                format!(
                    "color {:?} × intensity {} must not be negative",
                    spec.color, spec.intensity
                ),
            ));
        }
        let (position, direction) = match (kind, &spec.position, &spec.direction) {
            ("point", Some(position), None) => {
                self.finite(
                    position.get_ref(),
                    position.span(),
                    format!("lights[{index}].position"),
                )?;
                (Vec3::from(*position.get_ref()), None)
            }
            ("directional", None, Some(direction)) => {
                let v = Vec3::from(*direction.get_ref());
                if !v.is_finite() || v.length_squared() < 1e-12 {
                    return Err(self.fail(
                        Some(direction.span()),
                        key("direction"),
                        format!(
                            "{:?} is not a direction: it needs finite numbers, not all zero",
                            direction.get_ref()
                        ),
                    ));
                }
                (Vec3::ZERO, Some(v.normalize()))
            }
            ("point", _, Some(direction)) => {
                return Err(self.fail(
                    Some(direction.span()),
                    key("direction"),
                    "a point light has a `position`, not a `direction` (or set kind = \"directional\")".into(),
                ));
            }
            ("point", None, None) => {
                return Err(self.fail(
                    Some(span),
                    key("position"),
                    "a point light needs a `position`".into(),
                ));
            }
            (_, Some(position), _) => {
                return Err(self.fail(
                    Some(position.span()),
                    key("position"),
                    "a directional light has a `direction`, not a `position` (or set kind = \"point\")".into(),
                ));
            }
            _ => {
                return Err(self.fail(
                    Some(span),
                    key("direction"),
                    "a directional light needs a `direction` (the way its light travels, e.g. [0, -1, 0] from straight above)".into(),
                ));
            }
        };
        Ok(SceneLight {
            position,
            direction,
            color: Vec3::from(spec.color) * spec.intensity,
        })
    }

    /// An error budget: a finite number of pixels above zero.
    fn budget(&self, budget: &Spanned<f32>, key: String) -> Result<f32, SceneError> {
        let value = *budget.get_ref();
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(self.fail(
                Some(budget.span()),
                Some(key),
                format!("{value} is not a budget: it must be a number of pixels above 0"),
            ))
        }
    }

    fn method_table(
        &self,
        table: Option<&Spanned<PathBuf>>,
    ) -> Result<Option<PathBuf>, SceneError> {
        let Some(table) = table else {
            return Ok(None);
        };
        let resolved = self.dir.join(table.get_ref());
        match relief_fs::check(&resolved, relief_fs::Limit::Scene) {
            Ok(_) => Ok(Some(resolved)),
            Err(error) if error.is_not_found() => Err(self.fail(
                Some(table.span()),
                Some("method_table".into()),
                format!(
                    "method table \"{}\" not found (looked for {}; `relief bench --out DIR` writes DIR/results.json)",
                    table.get_ref().display(),
                    resolved.display()
                ),
            )),
            Err(error) => Err(self.fail(
                Some(table.span()),
                Some("method_table".into()),
                format!(
                    "method table \"{}\" ({}): {}",
                    table.get_ref().display(),
                    resolved.display(),
                    error.reason()
                ),
            )),
        }
    }

    /// One `[[objects]]` table; `total` counts the copies of the objects before it.
    fn object(
        &self,
        index: usize,
        spanned: &Spanned<ObjectSpec>,
        scene_budget: f32,
        total: &mut u64,
    ) -> Result<SceneObject, SceneError> {
        let span = spanned.span();
        let spec = spanned.get_ref();
        let source = self.source(index, &span, spec)?;
        let transform = self.placement(index, &span, spec)?;
        let overrides = match &spec.material {
            None => Overrides::default(),
            Some(material) => self.overrides(index, &span, material, scene_budget)?,
        };
        if overrides.height.is_some() && matches!(source, Source::Shape(_)) {
            return Err(self.fail(
                Some(span),
                object_key(index, "material.height"),
                "applies to an `obj` or `gltf` object; a shape is drawn with the bundled rock"
                    .into(),
            ));
        }
        let (offsets, turns) = match &spec.instances {
            None => {
                *total += 1;
                if *total > MAX_INSTANCES {
                    return Err(self.fail(
                        Some(span),
                        Some(format!("objects[{index}]")),
                        format!(
                            "one copy past the limit: a scene may draw 1 to {MAX_INSTANCES} copies in all, tables and instances together"
                        ),
                    ));
                }
                (vec![Vec3::ZERO], vec![(Quat::IDENTITY, Vec3::ONE)])
            }
            Some(instances) => self.instances(index, instances, total)?,
        };
        Ok(SceneObject {
            source,
            transform,
            overrides,
            offsets,
            turns,
        })
    }

    /// Exactly one of `shape` (a known one), `obj` or `gltf` (a file that exists; `gltf` one
    /// named `.gltf` or `.glb`).
    fn source(&self, index: usize, span: &Span, spec: &ObjectSpec) -> Result<Source, SceneError> {
        match (&spec.shape, &spec.obj, &spec.gltf) {
            (Some(shape), None, None) => {
                if !SHAPES.contains(&shape.get_ref().as_str()) {
                    return Err(self.fail(
                        Some(shape.span()),
                        object_key(index, "shape"),
                        format!(
                            "unknown shape \"{}\" (known: {})",
                            shape.get_ref(),
                            SHAPES.join(", ")
                        ),
                    ));
                }
                Ok(Source::Shape(shape.get_ref().clone()))
            }
            (None, Some(file), None) => self.mesh_file(index, file, "obj", "OBJ"),
            (None, None, Some(file)) => {
                if !relief_mesh::is_gltf(file.get_ref()) {
                    return Err(self.fail(
                        Some(file.span()),
                        object_key(index, "gltf"),
                        format!(
                            "\"{}\" is not named .gltf or .glb",
                            file.get_ref().display()
                        ),
                    ));
                }
                self.mesh_file(index, file, "gltf", "glTF")
            }
            _ => Err(self.fail(
                Some(span.clone()),
                Some(format!("objects[{index}]")),
                "needs exactly one of `shape`, `obj` or `gltf`".into(),
            )),
        }
    }

    /// A mesh file named by an object's `key`, resolved beside the scene file and checked.
    fn mesh_file(
        &self,
        index: usize,
        file: &Spanned<PathBuf>,
        key: &str,
        kind: &str,
    ) -> Result<Source, SceneError> {
        let resolved = self.dir.join(file.get_ref());
        match relief_fs::check(&resolved, relief_fs::Limit::Mesh) {
            Ok(_) => Ok(Source::Obj(resolved)),
            Err(error) => Err(self.fail(
                Some(file.span()),
                object_key(index, key),
                if error.is_not_found() {
                    format!(
                        "{kind} file \"{}\" not found (looked for {})",
                        file.get_ref().display(),
                        resolved.display()
                    )
                } else {
                    format!(
                        "{kind} file \"{}\" ({}): {}",
                        file.get_ref().display(),
                        resolved.display(),
                        error.reason()
                    )
                },
            )),
        }
    }

    /// An object's translation, rotation (degrees) and scale: finite, no zero axis.
    fn placement(
        &self,
        index: usize,
        span: &Span,
        spec: &ObjectSpec,
    ) -> Result<crate::Transform, SceneError> {
        let scale = spec.scale.vec();
        for (field, values) in [
            ("translation", &spec.translation[..]),
            ("rotation", &spec.rotation[..]),
            ("scale", &scale[..]),
        ] {
            self.finite(
                values,
                self.field_span(span, field),
                format!("objects[{index}].{field}"),
            )?;
        }
        if scale.iter().any(|s| s.abs() < 1e-6) {
            return Err(self.fail(
                Some(span.clone()),
                object_key(index, "scale"),
                format!("{scale:?} has a zero axis: the object would be invisible"),
            ));
        }
        let [rx, ry, rz] = spec.rotation.map(f32::to_radians);
        Ok(crate::Transform {
            translation: spec.translation.into(),
            rotation: Quat::from_euler(EulerRot::XYZ, rx, ry, rz),
            scale: scale.into(),
        })
    }

    /// An object's `[material]` table: a known method or `auto` (with its budget), effects,
    /// finite parameters, at least one step.
    fn overrides(
        &self,
        index: usize,
        span: &Span,
        m: &MaterialSpec,
        scene_budget: f32,
    ) -> Result<Overrides, SceneError> {
        let auto = m
            .method
            .as_ref()
            .is_some_and(|id| id.get_ref() == AUTO_METHOD);
        let method = match &m.method {
            None => None,
            Some(_) if auto => None,
            Some(id) => Some(ShadingMethod::from_id(id.get_ref()).ok_or_else(|| {
                let known: Vec<&str> = ShadingMethod::ALL.iter().map(|m| m.id()).collect();
                self.fail(
                    Some(id.span()),
                    object_key(index, "material.method"),
                    format!(
                        "unknown method \"{}\" (known: {}, or {AUTO_METHOD})",
                        shortened(id.get_ref()),
                        known.join(", ")
                    ),
                )
            })?),
        };
        let auto_budget_px = match (&m.error_budget_px, auto) {
            (None, true) => Some(scene_budget),
            (None, false) => None,
            (Some(budget), true) => {
                Some(self.budget(budget, format!("objects[{index}].material.error_budget_px"))?)
            }
            (Some(budget), false) => {
                return Err(self.fail(
                    Some(budget.span()),
                    object_key(index, "material.error_budget_px"),
                    format!("only means something with method = \"{AUTO_METHOD}\""),
                ));
            }
        };
        let effects = match &m.effects {
            None => None,
            Some(list) => Some(self.effects(index, list)?),
        };
        let mut nums = Vec::new();
        nums.extend(m.scale);
        nums.extend(m.bias);
        self.finite(&nums, span.clone(), format!("objects[{index}].material"))?;
        if m.steps == Some(0) {
            return Err(self.fail(
                Some(span.clone()),
                object_key(index, "material.steps"),
                "must be at least 1".into(),
            ));
        }
        self.layer_bounds(index, m, span.clone())?;
        Ok(Overrides {
            method,
            auto_budget_px,
            scale: m.scale,
            bias: m.bias,
            steps: m.steps,
            min_steps: m.min_steps,
            refine_steps: m.refine_steps,
            effects,
            height: match &m.height {
                Some(file) => Some(self.height_file(index, file)?),
                None => None,
            },
        })
    }

    /// A material's `min_steps` (1 up to `steps`, or up to the most layers a shader runs) and
    /// `refine_steps` (up to the most a shader runs).
    fn layer_bounds(
        &self,
        index: usize,
        m: &MaterialSpec,
        span: std::ops::Range<usize>,
    ) -> Result<(), SceneError> {
        let most = m.steps.unwrap_or(relief_render::uniforms::MAX_LAYERS);
        if let Some(min) = m.min_steps
            && !(1..=most).contains(&min)
        {
            return Err(self.fail(
                Some(span),
                object_key(index, "material.min_steps"),
                format!("{min} is not within 1..={most} (the most layers: `steps` or the shaders' bound)"),
            ));
        }
        if let Some(refine) = m.refine_steps
            && refine > relief_render::uniforms::MAX_REFINE_STEPS
        {
            return Err(self.fail(
                Some(span),
                object_key(index, "material.refine_steps"),
                format!(
                    "{refine} is more than the shaders run ({})",
                    relief_render::uniforms::MAX_REFINE_STEPS
                ),
            ));
        }
        Ok(())
    }

    /// A material's `height` file, resolved beside the scene file: a regular image file.
    fn height_file(&self, index: usize, file: &Spanned<PathBuf>) -> Result<PathBuf, SceneError> {
        let resolved = self.dir.join(file.get_ref());
        match relief_fs::check(&resolved, relief_fs::Limit::Image) {
            Ok(_) => Ok(resolved),
            Err(error) => Err(self.fail(
                Some(file.span()),
                object_key(index, "material.height"),
                format!(
                    "height map \"{}\" ({}): {}",
                    file.get_ref().display(),
                    resolved.display(),
                    error.reason()
                ),
            )),
        }
    }

    /// A list of effect ids, together.
    fn effects(&self, index: usize, list: &[Spanned<String>]) -> Result<Effects, SceneError> {
        let mut effects = Effects::NONE;
        for id in list {
            let one: Effects =
                id.get_ref()
                    .parse()
                    .map_err(|e: relief_material::UnknownEffect| {
                        self.fail(
                            Some(id.span()),
                            object_key(index, "material.effects"),
                            e.to_string(),
                        )
                    })?;
            effects.self_shadow |= one.self_shadow;
            effects.silhouette |= one.silhouette;
            effects.depth_offset |= one.depth_offset;
        }
        Ok(effects)
    }

    /// An object's `instances`: a `list` of transforms or a `grid` (with `spacing`), not both.
    fn instances(
        &self,
        index: usize,
        instances: &Spanned<InstancesSpec>,
        total: &mut u64,
    ) -> Result<Copies, SceneError> {
        let span = instances.span();
        match instances.get_ref() {
            InstancesSpec {
                grid: None,
                spacing: None,
                list: Some(list),
            } => self.instance_list(index, span, list, total),
            InstancesSpec {
                grid: Some(grid),
                spacing,
                list: None,
            } => self.instance_grid(index, span, *grid, *spacing, total),
            InstancesSpec { list: Some(_), .. } => Err(self.fail(
                Some(span),
                object_key(index, "instances"),
                "takes either `list` or `grid` (with `spacing`), not both".into(),
            )),
            InstancesSpec { grid: None, .. } => Err(self.fail(
                Some(span),
                object_key(index, "instances"),
                "needs a `grid = [nx, ny, nz]` (with optional `spacing`) or a `list` of transforms"
                    .into(),
            )),
        }
    }

    /// A `list` of copies, each moved, turned and scaled on top of the object.
    fn instance_list(
        &self,
        index: usize,
        span: Span,
        list: &[Spanned<InstanceSpec>],
        total: &mut u64,
    ) -> Result<Copies, SceneError> {
        *total += list.len() as u64;
        if list.is_empty() || *total > MAX_INSTANCES {
            return Err(self.fail(
                Some(span),
                object_key(index, "instances.list"),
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
                self.finite(
                    values,
                    self.field_span(&entry.span(), field),
                    format!("{name}.{field}"),
                )?;
            }
            if scale.iter().any(|s| s.abs() < 1e-6) {
                return Err(self.fail(
                    Some(entry.span()),
                    Some(format!("{name}.scale")),
                    format!("{scale:?} has a zero axis: the copy would be invisible"),
                ));
            }
            let [rx, ry, rz] = one.rotation.map(f32::to_radians);
            offsets.push(Vec3::from(one.translation));
            turns.push((
                Quat::from_euler(EulerRot::XYZ, rx, ry, rz),
                Vec3::from(scale),
            ));
        }
        Ok((offsets, turns))
    }

    /// A `grid` of copies `spacing` apart, centred on the object's translation.
    fn instance_grid(
        &self,
        index: usize,
        span: Span,
        grid: [u32; 3],
        spacing: Option<[f32; 3]>,
        total: &mut u64,
    ) -> Result<Copies, SceneError> {
        let count: u64 = grid.iter().map(|&n| u64::from(n)).product();
        *total += count;
        if count == 0 || *total > MAX_INSTANCES {
            return Err(self.fail(
                Some(span),
                object_key(index, "instances.grid"),
                format!(
                    "{grid:?} makes {count} copies; a scene may have 1 to {MAX_INSTANCES} in all"
                ),
            ));
        }
        let spacing = spacing.unwrap_or([1.0; 3]);
        self.finite(
            &spacing,
            span,
            format!("objects[{index}].instances.spacing"),
        )?;
        let spacing = Vec3::from(spacing);
        let [nx, ny, nz] = grid;
        // Centred on the object's translation, so a grid stays where the object is.
        let half = (Vec3::new(nx as f32, ny as f32, nz as f32) - 1.0) * 0.5;
        let mut offsets = Vec::with_capacity(count as usize);
        for x in 0..nx {
            for y in 0..ny {
                for z in 0..nz {
                    offsets.push((Vec3::new(x as f32, y as f32, z as f32) - half) * spacing);
                }
            }
        }
        let turns = vec![(Quat::IDENTITY, Vec3::ONE); offsets.len()];
        Ok((offsets, turns))
    }
}

/// `text` as a message quotes it: whole when short, else its first 60 characters and how long
/// it was (a 1 MB value is not echoed back).
fn shortened(text: &str) -> String {
    const SHOWN: usize = 60;
    if text.chars().count() <= SHOWN {
        text.to_owned()
    } else {
        let head: String = text.chars().take(SHOWN).collect();
        format!("{head}… ({} characters)", text.chars().count())
    }
}
