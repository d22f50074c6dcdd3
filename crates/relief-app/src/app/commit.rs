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
        let path = prepared.path.clone();
        let kind = prepared.kind;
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
        let loaded = self.commit_into_world(prepared.content).map(|opened| {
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
                let (materials, report) = crate::scenes::spawn_prepared_obj(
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
        self.commit_into_world(prepared.content)
    }

    /// Spawns a prepared scene file: objects (each OBJ object's meshes and materials uploaded
    /// for it, shapes once per scene, the rock material once for every object that follows the
    /// global settings), the light, the camera and the auto method table.
    ///
    /// A material an object sets parameters or effects for is the scene's: it is kept out of
    /// the list the global settings are applied to each frame, so the override survives.
    fn commit_scene(&mut self, prepared: PreparedSceneFile) -> Result<SceneReport, AppError> {
        let PreparedSceneFile {
            scene,
            shapes,
            rock,
            mut objs,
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
        let mut shape_meshes: Vec<(String, MeshId, glam::Vec3, f32)> = Vec::new();
        let mut shared_rock: Option<MaterialId> = None;
        // Bounding spheres of every drawn copy, for `camera = "auto"` and the light's reach.
        let mut spheres: Vec<(glam::Vec3, f32)> = Vec::new();
        for object in &scene.objects {
            // An auto object starts normal mapped; its first frame chooses before it is drawn.
            let method = match object.overrides.auto_budget_px {
                Some(_) => ShadingMethod::NormalMapped,
                None => object.overrides.method.unwrap_or(self.settings.method),
            };
            if !report.methods.contains(&method) {
                report.methods.push(method);
            }
            let owned = object.overrides.owns_material();
            // (mesh, material, submesh) parts of the object, its materials that take the
            // overrides, and its local bounding sphere.
            let (parts, materials, centre, radius) = match &object.source {
                Source::Shape(name) => {
                    let (mesh, centre, radius) = match shape_meshes.iter().find(|m| &m.0 == name) {
                        Some(&(_, mesh, centre, radius)) => (mesh, centre, radius),
                        None => {
                            // Prepared for every shape name the scene uses.
                            let Some((_, shape)) = shapes.iter().find(|(n, _)| n == name) else {
                                continue;
                            };
                            let bounds = shape.bounds();
                            let (min, max) =
                                (glam::Vec3::from(bounds.min), glam::Vec3::from(bounds.max));
                            let entry = (
                                self.renderer.add_mesh(&self.gpu, shape),
                                (min + max) * 0.5,
                                (max - min).length() * 0.5,
                            );
                            shape_meshes.push((name.clone(), entry.0, entry.1, entry.2));
                            entry
                        }
                    };
                    let material = match shared_rock.filter(|_| !owned) {
                        Some(material) => material,
                        None => {
                            let Some((textures, effects)) = &rock else {
                                continue;
                            };
                            let material = self.renderer.add_material_textures(
                                &self.gpu,
                                textures.clone(),
                                self.settings.parallax,
                                Specular::default(),
                            );
                            self.renderer.set_effects(material, *effects)?;
                            if !owned {
                                shared_rock = Some(material);
                                self.materials.push(material);
                            }
                            material
                        }
                    };
                    // The shared material is in the settings' list already; only an owned one
                    // goes through the override step below.
                    let materials = if owned { vec![material] } else { Vec::new() };
                    (vec![(mesh, material, None)], materials, centre, radius)
                }
                Source::Obj(file) => {
                    let Some(at) = objs.iter().position(|(p, _, _)| p == file) else {
                        continue;
                    };
                    // The last object using an OBJ takes it; earlier ones upload a copy (each
                    // object owns its GPU materials, as overrides may differ).
                    let obj = if objs[at].2 <= 1 {
                        objs.swap_remove(at).1
                    } else {
                        objs[at].2 -= 1;
                        objs[at].1.clone()
                    };
                    let uploaded =
                        upload_obj(&mut self.renderer, &self.gpu, obj, self.settings.parallax);
                    (
                        uploaded.parts,
                        uploaded.materials,
                        uploaded.centre,
                        uploaded.radius,
                    )
                }
            };
            for &material in &materials {
                if owned {
                    let overrides = &object.overrides;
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
                    self.renderer.set_parallax(&self.gpu, material, params)?;
                    self.renderer.set_effects(
                        material,
                        overrides.effects.unwrap_or(self.settings.effects),
                    )?;
                    report.scene_owned_materials += 1;
                } else {
                    self.materials.push(material);
                }
            }
            for transform in object.copy_transforms() {
                let max_scale = transform.scale.abs().max_element();
                spheres.push((
                    transform.matrix().transform_point3(centre),
                    radius * max_scale,
                ));
                for &(mesh, material, submesh) in &parts {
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
                        let _ = self
                            .world
                            .insert_one(entity, crate::components::AutoMethod { budget_px });
                    }
                    report.draws += 1;
                }
            }
        }
        let (min, max) = spheres.iter().fold(
            (
                glam::Vec3::splat(f32::INFINITY),
                glam::Vec3::splat(f32::NEG_INFINITY),
            ),
            |(min, max), &(c, r)| (min.min(c - r), max.max(c + r)),
        );
        let (centre, radius) = if min.is_finite() && max.is_finite() {
            ((min + max) * 0.5, ((max - min).length() * 0.5).max(1e-3))
        } else {
            (glam::Vec3::ZERO, 1.0)
        };
        let camera = match scene.camera {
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
        };
        let lights: Vec<hecs::Entity> = self
            .world
            .query::<(hecs::Entity, &Light)>()
            .iter()
            .map(|(e, _)| e)
            .collect();
        for entity in lights {
            let _ = self.world.despawn(entity);
        }
        match scene.light {
            Some(light) => {
                // The extract system places the light at `target + reach · offset(settings)`:
                // with a reach of 1, these settings put it exactly where the file says. A
                // directional light shines along −offset: only the direction matters, and three
                // scene radii keep the overlay's height slider in range.
                let (offset, reach) = match light.direction {
                    Some(direction) => (-direction * 3.0, radius),
                    None => (light.position - camera.target, 1.0),
                };
                self.settings.light_radius = offset.x.hypot(offset.z);
                self.settings.light_angle = offset.x.atan2(offset.z);
                self.settings.light_height = offset.y;
                let entity = self.world.spawn((Light {
                    color: light.color,
                    ambient: scene.ambient,
                    reach,
                },));
                if light.direction.is_some() {
                    let _ = self
                        .world
                        .insert_one(entity, crate::components::DirectionalLight);
                }
            }
            None => {
                self.world.spawn((Light {
                    color: glam::Vec3::ONE,
                    ambient: scene.ambient,
                    reach: radius,
                },));
            }
        }
        self.set_camera(camera);
        self.spawn_method_table(method_table);
        self.background = Some(scene.background);
        self.camera_spec = Some(scene.camera);
        for warning in &report.warnings {
            log::warn!("{warning}");
        }
        Ok(report)
    }
}
