//! What opening a file takes and gives: the kinds of file the app opens, told by the
//! extension, and the report of what was opened. The loaders, the app and the window all speak
//! these types; this module knows nothing of how a file is read or drawn.

use std::path::{Path, PathBuf};

use relief_material::ShadingMethod;
use relief_mesh::MeshReport;

use crate::AppError;

/// What [`App::open`](crate::App::open) opened.
#[derive(Clone, Debug)]
pub enum Opened {
    /// A scene file.
    Scene(SceneReport),
    /// A mesh file (OBJ or glTF).
    Obj(Box<MeshReport>),
}

/// The kinds of file [`App::open`](crate::App::open) takes, told by the extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileKind {
    /// `.toml`: a scene file (`docs/scenes.md`).
    Scene,
    /// A mesh file: `.obj` (with its MTL materials), `.gltf` or `.glb` (glTF 2.0).
    Obj,
}

impl FileKind {
    /// What the error for any other file says is accepted.
    pub const ACCEPTED: &'static str =
        "a scene file (.toml), an OBJ file (.obj) or a glTF file (.gltf, .glb)";

    /// The kind of `path` by its extension (any case), or an error naming the file and what is
    /// accepted.
    pub fn of(path: &Path) -> Result<Self, AppError> {
        let extension = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match extension.as_deref() {
            Some("toml") => Ok(Self::Scene),
            Some("obj" | "gltf" | "glb") => Ok(Self::Obj),
            _ => Err(AppError::Unsupported {
                path: path.to_owned(),
                accepted: Self::ACCEPTED,
            }),
        }
    }
}

/// Every file a mesh load read or looked for: the OBJ or glTF file, its MTL libraries and their
/// textures (not the images a glTF file embeds: they have no file of their own).
pub(crate) fn obj_files(report: &MeshReport) -> Vec<PathBuf> {
    let mut files = vec![report.file.clone()];
    files.extend(report.mtl_files.iter().cloned());
    for material in &report.materials {
        for texture in [
            &material.albedo_map,
            &material.normal_map,
            &material.height_map,
        ]
        .into_iter()
        .flatten()
        .filter(|texture| texture.embedded.is_none())
        {
            files.push(texture.path.clone());
        }
    }
    files
}

/// What [`App::load_scene`](crate::App::load_scene) built.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneReport {
    /// Objects in the file.
    pub objects: usize,
    /// Entities spawned (one per object, instance and OBJ submesh).
    pub draws: usize,
    /// Distinct methods the scene's objects start with.
    pub methods: Vec<ShadingMethod>,
    /// Materials whose parameters or effects the scene sets (they ignore the global settings).
    pub scene_owned_materials: usize,
    /// Things the file asks for that are not drawn as written.
    pub warnings: Vec<String>,
    /// Every file the scene was built from or looked for: the scene file, its OBJs, their MTL
    /// libraries and textures, and the bundled rock's textures when a shape uses them (what hot
    /// reload watches).
    pub files: Vec<PathBuf>,
}

#[cfg(test)]
mod tests {
    use super::FileKind;
    use std::path::Path;

    #[test]
    fn gltf_files_open_and_drop_as_mesh_files_and_others_are_refused_naming_them() {
        for name in ["a.gltf", "b.GLB", "c.obj"] {
            assert_eq!(
                FileKind::of(Path::new(name)).ok(),
                Some(FileKind::Obj),
                "{name}"
            );
        }
        let error = FileKind::of(Path::new("d.fbx")).expect_err("not a kind relief opens");
        let text = error.to_string();
        assert!(
            text.contains("d.fbx") && text.contains(".gltf, .glb"),
            "{text}"
        );
    }
}
