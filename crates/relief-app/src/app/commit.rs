//! The GPU half of opening a file, on the main thread: uploads what the CPU half
//! ([`crate::load`]) prepared, spawns its entities, light and camera into a fresh world,
//! compiles the pipelines and swaps the scene in all or nothing.

use std::path::Path;

use glam::Vec3;
use relief_material::{Effects, MaterialTextures, ShadingMethod};
use relief_mesh::Mesh;
use relief_render::{MaterialId, MeshId, Specular};

use super::App;
use crate::AppError;
use crate::components::{AutoMethod, DirectionalLight, Light, OrbitCamera, Renderable, Shading};
use crate::load::{
    CPU_SHARE, Content, LoadProgress, Loading, PreparedScene, PreparedSceneFile, ProgressSink,
    Stage,
};
use crate::opened::{FileKind, Opened, SceneReport, obj_files};
use crate::scene_file::{Overrides, SceneCamera, SceneLight, SceneObject, Source};
use crate::scenes::{PreparedObj, spawn_prepared_obj, upload_obj};

/// The resources a scene's objects share while it is committed: the prepared shapes and their
/// uploaded meshes (with each mesh's local bounding sphere), the rock's textures and the one
/// material the objects that follow the settings share, and the OBJs still to upload.
struct SceneUploads {
    shapes: Vec<(String, Mesh)>,
    shape_meshes: Vec<(String, MeshId, Vec3, f32)>,
    rock: Option<(MaterialTextures, Effects)>,
    shared_rock: Option<MaterialId>,
    /// Per distinct OBJ path: the prepared OBJ, and how many objects still use it.
    objs: Vec<(crate::load::ObjKey, PreparedObj, usize)>,
}

/// One object's geometry on the GPU: (mesh, material, submesh) of each draw, the materials that
/// take the object's overrides, and its local bounding sphere.
struct ObjectParts {
    draws: Vec<crate::scenes::ObjDraw>,
    materials: Vec<MaterialId>,
    centre: Vec3,
    radius: f32,
}

impl App {
    /// Starts the CPU half of opening `path` as `kind` on a worker thread, with the current
    /// parallax settings; poll it once a frame and [`App::commit`] what it gives.
    pub fn start_loading(&self, path: &Path, kind: FileKind) -> Loading {
        Loading::start(path, kind, self.settings.parallax)
    }

    /// [`App::open_as`], telling `progress` how far it is: the CPU half's reports, then
    /// "uploading" and, on success, "loaded" at 100 %.
    pub fn open_with_progress(
        &mut self,
        path: &Path,
        kind: FileKind,
        progress: &mut dyn FnMut(&LoadProgress),
    ) -> Result<Opened, AppError> {
        let mut sink = ProgressSink::new(progress);
        let prepared = PreparedScene::load(path, kind, self.settings.parallax, &mut sink)?;
        sink.report(path, Stage::Uploading, 0.0, CPU_SHARE);
        let opened = self.commit(prepared)?;
        sink.report(path, Stage::Done, 1.0, 1.0);
        Ok(opened)
    }

    /// The GPU half of [`App::open`]: uploads a prepared file's meshes and materials, spawns its
    /// entities into a fresh world, compiles its pipelines and swaps it in, all or nothing — on
    /// an error the previous scene, camera, materials, settings and GPU resources stay as they
    /// were. On success the previous scene's meshes and materials are freed; committing the file
    /// shown again (a reload) keeps the user's orbit unless the file's camera changed.
    pub fn commit(&mut self, prepared: PreparedScene) -> Result<Opened, AppError> {
        let (path, kind, content) = prepared.into_parts();
        let reopening = self
            .source
            .as_ref()
            .is_some_and(|(shown, _, _)| *shown == path);
        let old_camera = self.world.query::<&OrbitCamera>().iter().next().copied();
        let old_world = std::mem::take(&mut self.world);
        let old_materials = std::mem::take(&mut self.materials);
        let old_settings = self.settings.clone();
        let old_background = self.background;
        let old_spec = self.camera_spec.take();
        let loaded = self.commit_into_world(content).map(|opened| {
            let files = match &opened {
                Opened::Scene(report) => report.files.clone(),
                Opened::Obj(report) => obj_files(report),
            };
            (opened, files)
        });
        match loaded {
            Ok((opened, files)) => {
                drop(old_world);
                if reopening
                    && self.camera_spec == old_spec
                    && let Some(camera) = old_camera
                {
                    self.set_camera(camera);
                }
                self.source = Some((path, kind, files));
                self.free_unused_resources();
                Ok(opened)
            }
            Err(error) => {
                // Whatever the failed commit uploaded is in the renderer but in no world: freed
                // below, after the old state is back.
                self.world = old_world;
                self.materials = old_materials;
                self.settings = old_settings;
                self.background = old_background;
                self.camera_spec = old_spec;
                self.free_unused_resources();
                Err(error)
            }
        }
    }

    /// Adds a prepared file to the current world (no swap) and compiles its pipelines.
    fn commit_into_world(&mut self, content: Content) -> Result<Opened, AppError> {
        let opened = match content {
            Content::Obj(obj) => {
                let (materials, report) = spawn_prepared_obj(
                    &mut self.world,
                    &mut self.renderer,
                    &self.gpu,
                    *obj,
                    &self.settings,
                );
                self.materials.extend(materials);
                Opened::Obj(Box::new(report))
            }
            Content::Scene(scene) => Opened::Scene(self.commit_scene(*scene)?),
        };
        self.precompile_pipelines();
        Ok(opened)
    }

    /// Adds the CPU half of [`App::open`] to the current world, without the all-or-nothing swap
    /// (what [`App::load_scene`] and [`App::load_obj`] do).
    pub(crate) fn add_prepared(&mut self, prepared: PreparedScene) -> Result<Opened, AppError> {
        self.commit_into_world(prepared.into_parts().2)
    }

    /// Spawns a prepared scene file: objects (each OBJ object's meshes and materials uploaded
    /// for it, shapes once per scene, the rock material once for every object that follows the
    /// global settings), the light, the camera and the auto method table.
    fn commit_scene(&mut self, prepared: PreparedSceneFile) -> Result<SceneReport, AppError> {
        let PreparedSceneFile {
            scene,
            shapes,
            rock,
            objs,
            method_table,
            files,
            warnings,
        } = prepared;
        let mut report = SceneReport {
            objects: scene.objects.len(),
            files,
            warnings,
            ..SceneReport::default()
        };
        let mut uploads = SceneUploads {
            shapes,
            shape_meshes: Vec::new(),
            rock,
            shared_rock: None,
            objs,
        };
        // Bounding spheres of every drawn copy, for `camera = "auto"` and the light's reach.
        let mut spheres: Vec<(Vec3, f32)> = Vec::new();
        for object in &scene.objects {
            self.spawn_scene_object(object, &mut uploads, &mut spheres, &mut report)?;
        }
        let (centre, radius) = enclosing_sphere(&spheres);
        let camera = orbit_camera(scene.camera, centre, radius);
        self.replace_light(scene.light, scene.ambient, camera.target, radius);
        self.set_camera(camera);
        self.spawn_method_table(method_table);
        self.background = Some(scene.background);
        self.camera_spec = Some(scene.camera);
        for warning in &report.warnings {
            log::warn!("{warning}");
        }
        Ok(report)
    }

    /// Uploads one object of a scene file and spawns an entity per draw of each of its copies.
    ///
    /// A material an object sets parameters or effects for is the scene's: it is kept out of
    /// the list the global settings are applied to each frame, so the override survives.
    fn spawn_scene_object(
        &mut self,
        object: &SceneObject,
        uploads: &mut SceneUploads,
        spheres: &mut Vec<(Vec3, f32)>,
        report: &mut SceneReport,
    ) -> Result<(), AppError> {
        // An auto object starts normal mapped; its first frame chooses before it is drawn.
        let method = match object.overrides.auto_budget_px {
            Some(_) => ShadingMethod::NormalMapped,
            None => object.overrides.method.unwrap_or(self.settings.method),
        };
        if !report.methods.contains(&method) {
            report.methods.push(method);
        }
        let owned = object.overrides.owns_material();
        let parts = match &object.source {
            Source::Shape(name) => self.upload_shape(name, owned, uploads)?,
            Source::Obj(file) => {
                self.upload_scene_obj(&(file.clone(), object.overrides.height.clone()), uploads)
            }
        };
        let Some(parts) = parts else {
            return Ok(());
        };
        for &material in &parts.materials {
            if owned {
                self.apply_overrides(material, &object.overrides)?;
                report.scene_owned_materials += 1;
            } else {
                self.materials.push(material);
            }
        }
        self.spawn_copies(object, method, &parts, spheres, report);
        Ok(())
    }

    /// A shape object's mesh (uploaded once per scene) and material: the shared rock material
    /// when the object follows the settings, a rock material of its own when it overrides them.
    /// `None` when the shape or the rock was not prepared.
    fn upload_shape(
        &mut self,
        name: &str,
        owned: bool,
        uploads: &mut SceneUploads,
    ) -> Result<Option<ObjectParts>, AppError> {
        let (mesh, centre, radius) = match uploads.shape_meshes.iter().find(|m| m.0 == name) {
            Some(&(_, mesh, centre, radius)) => (mesh, centre, radius),
            None => {
                // Prepared for every shape name the scene uses.
                let Some((_, shape)) = uploads.shapes.iter().find(|(n, _)| n == name) else {
                    return Ok(None);
                };
                let bounds = shape.bounds();
                let (min, max) = (Vec3::from(bounds.min), Vec3::from(bounds.max));
                let entry = (
                    self.renderer.add_mesh(&self.gpu, shape),
                    (min + max) * 0.5,
                    (max - min).length() * 0.5,
                );
                uploads
                    .shape_meshes
                    .push((name.to_owned(), entry.0, entry.1, entry.2));
                entry
            }
        };
        let material = match uploads.shared_rock.filter(|_| !owned) {
            Some(material) => material,
            None => {
                let Some((textures, effects)) = &uploads.rock else {
                    return Ok(None);
                };
                let material = self.renderer.add_material_textures(
                    &self.gpu,
                    textures.clone(),
                    self.settings.parallax,
                    Specular::default(),
                );
                self.renderer.set_effects(material, *effects)?;
                if !owned {
                    uploads.shared_rock = Some(material);
                    self.materials.push(material);
                }
                material
            }
        };
        // The shared material is in the settings' list already; only an owned one goes
        // through the override step.
        let materials = if owned { vec![material] } else { Vec::new() };
        Ok(Some(ObjectParts {
            draws: vec![(mesh, material, None, None)],
            materials,
            centre,
            radius,
        }))
    }

    /// An OBJ object's meshes and materials, uploaded for it. The last object using an OBJ takes
    /// the prepared file; earlier ones upload a copy (each object owns its GPU materials, as
    /// overrides may differ). `None` when the OBJ was not prepared.
    fn upload_scene_obj(
        &mut self,
        key: &crate::load::ObjKey,
        uploads: &mut SceneUploads,
    ) -> Option<ObjectParts> {
        let at = uploads.objs.iter().position(|(k, _, _)| k == key)?;
        let obj = if uploads.objs[at].2 <= 1 {
            uploads.objs.swap_remove(at).1
        } else {
            uploads.objs[at].2 -= 1;
            uploads.objs[at].1.clone()
        };
        let uploaded = upload_obj(&mut self.renderer, &self.gpu, obj, self.settings.parallax);
        Some(ObjectParts {
            draws: uploaded.parts,
            materials: uploaded.materials,
            centre: uploaded.centre,
            radius: uploaded.radius,
        })
    }

    /// Gives a scene-owned material the object's parameters and effects, the settings' where
    /// the object leaves one out.
    fn apply_overrides(
        &mut self,
        material: MaterialId,
        overrides: &Overrides,
    ) -> Result<(), AppError> {
        let mut params = self.settings.parallax;
        if let Some(scale) = overrides.scale {
            params.scale = scale;
        }
        if overrides.bias.is_some() {
            params.bias = overrides.bias;
        }
        if let Some(steps) = overrides.steps {
            params = params.with_steps(steps);
            params.cone_steps = steps;
        }
        if let Some(min) = overrides.min_steps {
            params.min_layers = min.min(params.max_layers);
        }
        if let Some(refine) = overrides.refine_steps {
            params.refine_steps = refine;
        }
        self.renderer.set_parallax(&self.gpu, material, params)?;
        self.renderer
            .set_effects(material, overrides.effects.unwrap_or(self.settings.effects))?;
        Ok(())
    }

    /// Spawns every draw of every copy of `object`, and records each copy's bounding sphere.
    fn spawn_copies(
        &mut self,
        object: &SceneObject,
        method: ShadingMethod,
        parts: &ObjectParts,
        spheres: &mut Vec<(Vec3, f32)>,
        report: &mut SceneReport,
    ) {
        for transform in object.copy_transforms() {
            let max_scale = transform.scale.abs().max_element();
            spheres.push((
                transform.matrix().transform_point3(parts.centre),
                parts.radius * max_scale,
            ));
            for &(mesh, material, submesh, file_method) in &parts.draws {
                // The scene's own method (or `auto`) wins over the one the mesh file asks for.
                let chosen =
                    object.overrides.method.is_none() && object.overrides.auto_budget_px.is_none();
                let method = file_method.filter(|_| chosen).unwrap_or(method);
                let entity = self.world.spawn((
                    transform,
                    Renderable {
                        mesh,
                        material,
                        submesh,
                    },
                    Shading(method),
                ));
                if let Some(budget_px) = object.overrides.auto_budget_px {
                    let _ = self.world.insert_one(entity, AutoMethod { budget_px });
                }
                report.draws += 1;
            }
        }
    }

    /// Replaces the world's lights with the scene's light, or with a white point light at the
    /// camera's target when the scene has none.
    fn replace_light(
        &mut self,
        light: Option<SceneLight>,
        ambient: f32,
        target: Vec3,
        radius: f32,
    ) {
        let lights: Vec<hecs::Entity> = self
            .world
            .query::<(hecs::Entity, &Light)>()
            .iter()
            .map(|(e, _)| e)
            .collect();
        for entity in lights {
            let _ = self.world.despawn(entity);
        }
        let Some(light) = light else {
            self.world.spawn((Light {
                color: Vec3::ONE,
                ambient,
                reach: radius,
            },));
            return;
        };
        // The extract system places the light at `target + reach · offset(settings)`: with a
        // reach of 1, these settings put it exactly where the file says. A directional light
        // shines along −offset: only the direction matters, and three scene radii keep the
        // overlay's height slider in range.
        let (offset, reach) = match light.direction {
            Some(direction) => (-direction * 3.0, radius),
            None => (light.position - target, 1.0),
        };
        self.settings.light_radius = offset.x.hypot(offset.z);
        self.settings.light_angle = offset.x.atan2(offset.z);
        self.settings.light_height = offset.y;
        let entity = self.world.spawn((Light {
            color: light.color,
            ambient,
            reach,
        },));
        if light.direction.is_some() {
            let _ = self.world.insert_one(entity, DirectionalLight);
        }
    }
}

/// The sphere around every copy's bounding sphere (a unit sphere at the origin when nothing is
/// drawn), kept above a millimetre so a camera can frame it.
fn enclosing_sphere(spheres: &[(Vec3, f32)]) -> (Vec3, f32) {
    let (min, max) = spheres.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(min, max), &(c, r)| (min.min(c - r), max.max(c + r)),
    );
    if min.is_finite() && max.is_finite() {
        ((min + max) * 0.5, ((max - min).length() * 0.5).max(1e-3))
    } else {
        (Vec3::ZERO, 1.0)
    }
}

/// The orbit camera of a scene file's camera; `auto` frames the sphere at `centre`.
fn orbit_camera(camera: SceneCamera, centre: Vec3, radius: f32) -> OrbitCamera {
    match camera {
        SceneCamera::Auto => {
            let fov_y = 45f32.to_radians();
            // The bounding sphere fits the vertical field of view (and a wider image's
            // horizontal one), with a margin.
            OrbitCamera {
                target: centre,
                distance: radius / (fov_y * 0.5).sin() * 1.05,
                yaw: 0.55,
                pitch: 0.42,
                fov_y,
            }
        }
        SceneCamera::Explicit {
            position,
            target,
            fov_y,
        } => {
            let d = position - target;
            let distance = d.length();
            OrbitCamera {
                target,
                distance,
                yaw: d.x.atan2(d.z),
                pitch: (d.y / distance).clamp(-1.0, 1.0).asin(),
                fov_y,
            }
        }
    }
}
