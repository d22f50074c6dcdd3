//! Scene files: a TOML description of objects, lights, camera, ambient and background
//! (`docs/scenes.md` documents every key). Parsing checks everything it can before any GPU
//! work, so a bad file fails with the file, the line and the key rather than half a scene.

mod check;
mod model;

use std::path::{Path, PathBuf};

use relief_material::{Effects, ShadingMethod};

pub use model::{
    AutoWord, CameraField, CameraSpec, InstanceSpec, InstancesSpec, LightSpec, MaterialSpec,
    ObjectSpec, ScaleField, SceneFile,
};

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

/// The word `method = "auto"` takes in place of a method id.
pub const AUTO_METHOD: &str = "auto";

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
    /// Layers at a frontal view.
    pub min_steps: Option<u32>,
    /// Relief mapping's binary-search steps.
    pub refine_steps: Option<u32>,
    /// Effects.
    pub effects: Option<Effects>,
    /// A height map replacing the height map of every material of the object's mesh file.
    pub height: Option<std::path::PathBuf>,
}

impl Overrides {
    /// Whether the material's parameters or effects (not only the method) are the scene's own.
    /// An `auto` object's are too: the auto-method system sets its step count.
    pub fn owns_material(&self) -> bool {
        self.auto_budget_px.is_some()
            || self.scale.is_some()
            || self.bias.is_some()
            || self.steps.is_some()
            || self.min_steps.is_some()
            || self.refine_steps.is_some()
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

/// Reads and checks a scene file: a regular file of at most the scene limit (docs/limits.md),
/// refused before reading when it is a FIFO, a device, a folder or a link that leads nowhere.
pub fn load(path: &Path) -> Result<Scene, SceneError> {
    let text = relief_fs::read_text(path, relief_fs::Limit::Scene).map_err(|e| SceneError {
        file: path.to_owned(),
        line: None,
        key: None,
        message: e.reason(),
    })?;
    parse(&text, path)
}

/// Checks scene text; `path` names the file in errors and OBJ paths are relative to its folder.
pub fn parse(text: &str, path: &Path) -> Result<Scene, SceneError> {
    let checker = check::Checker::new(text, path);
    // Counted before parsing: the parsed tables take some 50 times the text's bytes.
    let tables = text
        .lines()
        .filter(|line| line.trim_start().starts_with("[[objects]]"))
        .count() as u64;
    if tables > MAX_INSTANCES {
        return Err(SceneError {
            file: path.to_owned(),
            line: None,
            key: Some("objects".into()),
            message: format!(
                "{tables} [[objects]] tables; a scene may draw 1 to {MAX_INSTANCES} copies in all, tables and instances together"
            ),
        });
    }
    let file: SceneFile = toml::from_str(text)
        .map_err(|e| checker.fail_at_value(e.span(), e.message().trim().replace('\n', " ")))?;
    checker.scene(file)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn error(text: &str) -> SceneError {
        parse(text, Path::new("bad.toml")).expect_err("invalid")
    }

    #[test]
    fn a_camera_value_names_its_own_key_and_a_huge_value_is_not_echoed() {
        let cube = "[[objects]]\nshape = \"cube\"\n";
        let fov = error(&format!(
            "[camera]\nposition = [2, 2, 2]\nfov = nan\n{cube}"
        ))
        .to_string();
        assert!(
            fov.contains("camera.fov") && !fov.contains("camera.position"),
            "{fov}"
        );
        let target = error(&format!(
            "[camera]\nposition = [2, 2, 2]\ntarget = [0, inf, 0]\n{cube}"
        ));
        assert!(target.to_string().contains("camera.target"), "{target}");
        let long = "x".repeat(1_000_000);
        let method = error(&format!("{cube}material = {{ method = \"{long}\" }}\n")).to_string();
        assert!(
            method.len() < 600 && method.contains("1000000 characters"),
            "{}",
            &method[..200]
        );
    }

    #[test]
    fn layer_bounds_are_read_and_checked_against_each_other() {
        let scene = parse(
            "[[objects]]\nshape = \"cube\"\nmaterial = { steps = 32, min_steps = 1, refine_steps = 5 }\n",
            Path::new("bevy.toml"),
        )
        .expect("valid");
        let overrides = &scene.objects[0].overrides;
        assert_eq!(
            (overrides.steps, overrides.min_steps, overrides.refine_steps),
            (Some(32), Some(1), Some(5))
        );
        assert!(overrides.owns_material());
        for (text, key) in [
            ("steps = 8, min_steps = 9", "material.min_steps"),
            ("min_steps = 0", "material.min_steps"),
            ("refine_steps = 17", "material.refine_steps"),
        ] {
            let e = error(&format!(
                "[[objects]]\nshape = \"cube\"\nmaterial = {{ {text} }}\n"
            ));
            assert!(e.to_string().contains(key), "{text}: {e}");
        }
    }

    #[test]
    fn documented_ranges_are_enforced_with_the_key_and_value() {
        let cube = "[[objects]]\nshape = \"cube\"\n";
        for (text, words) in [
            (format!("ambient = -5\n{cube}"), ["ambient", "-5"]),
            (
                format!("ambient = 1e30\n{cube}"),
                ["ambient", "1000000000000000000000000000000"],
            ),
            (
                format!(
                    "[[lights]]\nkind = \"directional\"\ndirection = [0, -1, 0]\nintensity = -1\n{cube}"
                ),
                ["lights[0]", "intensity -1"],
            ),
        ] {
            let e = error(&text).to_string();
            for word in words {
                assert!(e.contains(word), "{word:?} in {e}");
            }
        }
    }

    #[test]
    fn either_or_keys_name_the_forms_they_accept() {
        let cube = "[[objects]]\nshape = \"cube\"\n";
        for (text, words) in [
            (
                format!("camera = \"front\"\n{cube}"),
                vec!["camera", "\"auto\" or a [camera] table", "front"],
            ),
            (
                format!("[camera]\nposition = [0, 0]\n{cube}"),
                vec!["exactly 3"],
            ),
            (
                format!("[camera]\nposition = [0, 1, 2]\nzoom = 2\n{cube}"),
                vec!["zoom"],
            ),
            (
                format!("{cube}scale = \"big\"\n"),
                vec!["scale", "a number or an array of 3 numbers", "big"],
            ),
            (
                format!("{cube}scale = [1, 2]\n"),
                vec!["scale", "exactly 3"],
            ),
        ] {
            let e = error(&text).to_string();
            for word in words {
                assert!(e.contains(word), "{word:?} in {e}");
            }
        }
        // Both forms still read.
        let ok = parse(
            &format!("camera = \"auto\"\n{cube}scale = 2\n"),
            Path::new("ok.toml"),
        );
        assert!(ok.is_ok(), "{ok:?}");
    }

    #[test]
    fn fixed_length_arrays_refuse_extra_and_missing_items() {
        for (text, key) in [
            (
                "[[objects]]\nshape = \"cube\"\ntranslation = [0, 0, 0, nan]\n",
                "translation",
            ),
            (
                "background = [0, 0, 0, \"junk\", {a = 1}]\n[[objects]]\nshape = \"cube\"\n",
                "background",
            ),
            (
                "[[objects]]\nshape = \"cube\"\ninstances = { grid = [2, 1, 1, 99999999], spacing = [1, 1, 1] }\n",
                "grid",
            ),
            (
                "[[objects]]\nshape = \"cube\"\nrotation = [0, 0]\n",
                "rotation",
            ),
        ] {
            let e = error(text);
            println!("{e}");
            assert!(
                e.to_string().contains(key) || e.key.as_deref().is_some_and(|k| k.contains(key)),
                "{e}"
            );
        }
    }

    #[test]
    fn tables_and_copies_count_together_against_the_scene_limit() {
        let table = "[[objects]]\nshape = \"cube\"\n";
        // 10 000 tables of one copy each fit; one more does not, before any is checked.
        let fits = table.repeat(MAX_INSTANCES as usize);
        assert_eq!(
            parse(&fits, Path::new("many.toml"))
                .expect("10 000 copies fit")
                .objects
                .len(),
            MAX_INSTANCES as usize
        );
        let e = error(&table.repeat(MAX_INSTANCES as usize + 1));
        assert!(e.to_string().contains("10001 [[objects]] tables"), "{e}");
        // 9 999 copies in a grid plus two tables: the second table is one past.
        let grid = "[[objects]]\nshape = \"cube\"\ninstances = { grid = [99, 1, 101], spacing = [1.0, 1.0, 1.0] }\n";
        let e = error(&format!("{grid}{table}{table}"));
        assert!(
            e.to_string().contains("objects[2]")
                && e.to_string().contains("tables and instances together"),
            "{e}"
        );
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
