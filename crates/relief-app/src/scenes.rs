//! Building worlds: the tutorial's rock cube, and scenes loaded from mesh files (OBJ or glTF).

use std::path::{Path, PathBuf};

use glam::Vec3;
use hecs::World;
use relief_material::{
    HeightConvention, Material, ParallaxParams, ShadingMethod, TextureSlot, TextureSource,
};
use relief_mesh::{LoadOptions, MaterialDesc, Mesh, MeshError, MeshReport, shapes};
use relief_render::{GpuContext, MaterialId, Renderer, Specular};

use crate::AppError;
use crate::components::{Light, OrbitCamera, Renderable, Shading, Spin, Transform};
use crate::progress::{ProgressSink, Stage, mesh_stage_span};
use crate::settings::Settings;

/// The files the demo cube uses, under the `assets/` folder.
pub struct DemoAssets {
    /// The folder holding them.
    pub dir: PathBuf,
}

/// The environment variable that names the demo's assets folder (generated there if it holds
/// none).
pub const ASSETS_ENV: &str = "RELIEF_ASSETS";

/// The file that tells a folder holds the demo's assets.
const MARKER: &str = "rock_albedo.png";

impl DemoAssets {
    /// Finds the demo's assets wherever relief is installed: the folder `RELIEF_ASSETS` names
    /// (generated there if empty), else `assets/` next to the executable (or one or two folders
    /// up, as in `target/release/../../assets`), else `assets/` in the working directory, else
    /// the cache folder's `assets` ([`crate::device_table::cache_dir`]), generated there on
    /// first use with one line saying so. The rock maps are procedural
    /// ([`generate`](Self::generate)), so nothing of a build machine is needed.
    pub fn locate() -> Result<Self, AppError> {
        if let Some(dir) = std::env::var_os(ASSETS_ENV).filter(|d| !d.is_empty()) {
            let assets = Self {
                dir: PathBuf::from(dir),
            };
            if !assets.file(MARKER).is_file() {
                assets.generate()?;
            }
            return Ok(assets);
        }
        let exe_dir = std::env::current_exe()
            .ok()
            .and_then(|exe| exe.parent().map(Path::to_path_buf));
        let mut candidates: Vec<PathBuf> = Vec::new();
        if let Some(dir) = &exe_dir {
            candidates.push(dir.join("assets"));
            if let Some(up) = dir.parent() {
                candidates.push(up.join("assets"));
                if let Some(up2) = up.parent() {
                    candidates.push(up2.join("assets"));
                }
            }
        }
        candidates.push(PathBuf::from("assets"));
        if let Some(dir) = candidates.iter().find(|dir| dir.join(MARKER).is_file()) {
            return Ok(Self { dir: dir.clone() });
        }
        let shown: Vec<String> = candidates.iter().map(|p| p.display().to_string()).collect();
        let Some(cache) = crate::device_table::cache_dir() else {
            return Err(AppError::AssetsNotFound { looked_in: shown });
        };
        let assets = Self {
            dir: cache.join("assets"),
        };
        if !assets.file(MARKER).is_file() {
            assets.generate()?;
        }
        Ok(assets)
    }

    /// Writes the demo's procedural rock (1024² height, normal and albedo maps, seed 7, as
    /// `relief gen-assets` does) into this folder, creating it, and says so in one line.
    pub fn generate(&self) -> Result<(), AppError> {
        let failed = |path: &Path, error: &dyn std::fmt::Display| AppError::AssetsNotWritten {
            path: path.to_owned(),
            message: error.to_string(),
        };
        std::fs::create_dir_all(&self.dir).map_err(|e| failed(&self.dir, &e))?;
        log::info!(
            target: "relief_app::assets",
            "no assets folder found: generating the demo's rock maps into {} (set {ASSETS_ENV} to choose another)",
            self.dir.display()
        );
        let height = relief_material::procedural::rock_height(DEMO_SIZE, DEMO_SEED);
        let images = [
            (
                "rock_height.png",
                image::DynamicImage::ImageLuma16(height.to_luma16()),
            ),
            (
                "rock_normal.png",
                image::DynamicImage::ImageRgb8(relief_material::bake::normal_from_height(
                    &height,
                    ParallaxParams::DEFAULT_SCALE,
                    true,
                )),
            ),
            (
                "rock_albedo.png",
                image::DynamicImage::ImageRgb8(relief_material::procedural::rock_albedo(
                    &height, DEMO_SEED,
                )),
            ),
        ];
        // The marker (the albedo) is written last and renamed into place: a folder holding it
        // holds the rest.
        for (name, image) in images {
            let path = self.file(name);
            let partial = self.dir.join(format!(".{name}.partial"));
            image
                .save_with_format(&partial, image::ImageFormat::Png)
                .map_err(|e| failed(&path, &e))?;
            std::fs::rename(&partial, &path).map_err(|e| failed(&path, &e))?;
        }
        Ok(())
    }

    fn file(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// The rock material: sRGB albedo, linear normal map, 16-bit height map.
    pub fn rock_material(&self) -> Material {
        Material::new(self.file("rock_albedo.png"))
            .with_normal(self.file("rock_normal.png"))
            .with_height(self.file("rock_height.png"), HeightConvention::Height)
    }

    /// The cube mesh from `cube.obj`, or the procedural cube when the file is absent.
    pub fn cube_mesh(&self) -> Result<Mesh, AppError> {
        let path = self.file("cube.obj");
        if !path.exists() {
            return Ok(shapes::cube(1.0));
        }
        let mut scene = relief_mesh::load_obj(&path, &LoadOptions::default())?;
        if scene.meshes.is_empty() {
            return Err(AppError::EmptyScene(path));
        }
        Ok(scene.meshes.swap_remove(0))
    }
}

/// The environment variable that names a shader folder to reload and watch.
pub const SHADERS_ENV: &str = "RELIEF_SHADERS";

/// The shader folder hot reload reads, where one exists on disk: `RELIEF_SHADERS`, else
/// `shaders/` next to the executable (or one or two folders up, as in a checkout's
/// `target/release/`), else `shaders/` in the working directory; a folder counts when it holds
/// `prelude.wgsl`. `None` for an installed program, whose shaders are compiled in.
pub fn locate_shaders() -> Option<PathBuf> {
    if let Some(dir) = std::env::var_os(SHADERS_ENV).filter(|d| !d.is_empty()) {
        return Some(PathBuf::from(dir));
    }
    let exe_dir = std::env::current_exe()
        .ok()
        .and_then(|exe| exe.parent().map(Path::to_path_buf));
    let mut candidates: Vec<PathBuf> = Vec::new();
    let mut dir = exe_dir;
    for _ in 0..3 {
        let Some(d) = dir else { break };
        candidates.push(d.join("shaders"));
        dir = d.parent().map(Path::to_path_buf);
    }
    candidates.push(PathBuf::from("shaders"));
    candidates
        .into_iter()
        .find(|dir| dir.join("prelude.wgsl").is_file())
}

/// The generated rock's side in texels and seed: `relief gen-assets`'s defaults.
const DEMO_SIZE: u32 = 1024;
const DEMO_SEED: u32 = 7;

/// `size` is the scene's radius: the light orbits at multiples of it.
fn spawn_camera_and_light(world: &mut World, target: Vec3, distance: f32, size: f32) {
    world.spawn((OrbitCamera {
        target,
        distance,
        yaw: 0.55,
        pitch: 0.42,
        fov_y: 0.8,
    },));
    world.spawn((Light {
        color: Vec3::splat(1.0),
        ambient: 0.08,
        reach: size,
    },));
}

/// Fills `world` with the tutorial's scene: one rock-textured cube turning slowly under a point light.
pub fn spawn_demo_cube(
    world: &mut World,
    renderer: &mut Renderer,
    gpu: &GpuContext,
    assets: &DemoAssets,
    settings: &Settings,
) -> Result<Vec<MaterialId>, AppError> {
    let mesh = assets.cube_mesh()?;
    let mesh_id = renderer.add_mesh(gpu, &mesh);
    let mut material = assets.rock_material();
    material.params = settings.parallax;
    let material_id = renderer.add_material(gpu, &material, "rock")?;
    world.spawn((
        Transform::default(),
        Renderable {
            mesh: mesh_id,
            material: material_id,
            submesh: None,
        },
        Shading(settings.method),
        Spin {
            axis: Vec3::new(0.25, 1.0, 0.1).normalize(),
            radians_per_second: 0.35,
        },
    ));
    spawn_camera_and_light(world, Vec3::ZERO, 2.7, 1.0);
    Ok(vec![material_id])
}

/// The smallest scene extent drawn (below it triangles are smaller than `f32` resolves).
const MIN_EXTENT: f32 = 1e-6;
/// The largest coordinate or extent drawn (beyond it a view matrix loses the scene's detail).
const MAX_REACH: f32 = 1e12;

/// Fills `world` from an OBJ file: one entity per submesh, each with its MTL material.
///
/// Texture files the MTL names but that are missing or unreadable are reported as warnings and
/// left out; the scene still loads. Returns the materials and the mesh report. This is
/// [`prepare_obj`] (the CPU work) followed by [`upload_obj`] and the spawning.
pub fn spawn_obj_scene(
    world: &mut World,
    renderer: &mut Renderer,
    gpu: &GpuContext,
    path: &Path,
    settings: &Settings,
) -> Result<(Vec<MaterialId>, MeshReport), AppError> {
    let mut cache = relief_material::TextureCache::new();
    let prepared = prepare_obj(
        path,
        settings.parallax,
        &mut cache,
        &mut ProgressSink::silent(),
    )?;
    Ok(spawn_prepared_obj(world, renderer, gpu, prepared, settings))
}

/// Spawns a prepared OBJ into `world` as [`spawn_obj_scene`] does: one entity per submesh at the
/// origin, and a camera and light framing its bounds.
pub(crate) fn spawn_prepared_obj(
    world: &mut World,
    renderer: &mut Renderer,
    gpu: &GpuContext,
    prepared: PreparedObj,
    settings: &Settings,
) -> (Vec<MaterialId>, MeshReport) {
    let uploaded = upload_obj(renderer, gpu, prepared, settings.parallax);
    for &(mesh, material, submesh, method) in &uploaded.parts {
        world.spawn((
            Transform::default(),
            Renderable {
                mesh,
                material,
                submesh,
            },
            Shading(method.unwrap_or(settings.method)),
        ));
    }
    spawn_camera_and_light(
        world,
        uploaded.centre,
        uploaded.radius * 2.4,
        uploaded.radius,
    );
    (uploaded.materials, uploaded.report)
}

/// An OBJ file loaded on the CPU and not yet uploaded: its meshes (those with triangles), the
/// decoded textures of its MTL materials, its report and its bounding sphere. Built by
/// [`prepare_obj`] on any thread; the app's commit hands it to the renderer.
#[derive(Clone, Debug)]
pub struct PreparedObj {
    meshes: Vec<Mesh>,
    /// One per material, in the order the meshes' submeshes index them.
    materials: Vec<PreparedMaterial>,
    report: MeshReport,
    centre: Vec3,
    radius: f32,
}

impl PreparedObj {
    /// What the load read, dropped and repaired (warnings about textures included).
    pub fn report(&self) -> &MeshReport {
        &self.report
    }

    /// Centre and radius of the bounding sphere, in the file's units.
    pub fn bounding_sphere(&self) -> (Vec3, f32) {
        (self.centre, self.radius)
    }
}

/// One material of a mesh file, decoded: its textures, highlight, and the relief parameters
/// the file sets for it (glTF `extras.relief`).
#[derive(Clone, Debug)]
struct PreparedMaterial {
    textures: relief_material::MaterialTextures,
    specular: Specular,
    scale: Option<f32>,
    bias: Option<f32>,
    method: Option<ShadingMethod>,
}

/// Where [`PreparedObj`] went in the renderer.
pub(crate) struct UploadedObj {
    /// (mesh, material, submesh) of each entity to draw, with the method its material's file
    /// asks for.
    pub parts: Vec<ObjDraw>,
    /// The materials, the default one last.
    pub materials: Vec<MaterialId>,
    pub report: MeshReport,
    pub centre: Vec3,
    pub radius: f32,
}

/// One entity an uploaded mesh file draws: (mesh, material, submesh), and the method the file
/// sets for the material (`None`: the settings' or the scene's).
pub(crate) type ObjDraw = (
    relief_render::MeshId,
    MaterialId,
    Option<usize>,
    Option<ShadingMethod>,
);

/// How much of an OBJ's progress span the mesh loader gets; its materials' textures get the rest.
const MESH_SHARE: f32 = 0.85;

/// The CPU half of opening an OBJ, safe on any thread: parses the OBJ and its MTL libraries,
/// builds the meshes with tangents, decodes (and for bump maps bakes, at `parallax.scale`) every
/// texture through `cache`, and checks the bounds; reports through `progress`. Fails on what
/// [`spawn_obj_scene`] fails on: a file that does not load, no triangles, or bounds out of range.
pub fn prepare_obj(
    path: &Path,
    parallax: ParallaxParams,
    cache: &mut relief_material::TextureCache,
    progress: &mut ProgressSink<'_>,
) -> Result<PreparedObj, AppError> {
    prepare_obj_with_height(path, None, parallax, cache, progress)
}

/// [`prepare_obj`] with `height` (a scene object's `material.height`) as the height map of every
/// material of the file.
pub fn prepare_obj_with_height(
    path: &Path,
    height: Option<&Path>,
    parallax: ParallaxParams,
    cache: &mut relief_material::TextureCache,
    progress: &mut ProgressSink<'_>,
) -> Result<PreparedObj, AppError> {
    progress.check()?;
    let mut scene = progress.within(0.0, MESH_SHARE, |sink| {
        relief_mesh::load_mesh_file_with_progress(path, &LoadOptions::default(), &mut |p| {
            let (lo, hi) = mesh_stage_span(p.stage);
            sink.report(
                path,
                Stage::Mesh(p.stage),
                p.fraction,
                lo + (hi - lo) * p.fraction,
            );
        })
    })?;
    if let Some(height) = height {
        if scene.materials.is_empty() {
            scene.report.warnings.push(format!(
                "height map {} not used: the file has no materials to put it on",
                height.display()
            ));
        }
        for desc in &mut scene.materials {
            desc.height_map = Some(relief_mesh::TextureRef::file(height.to_owned(), 1.0, false));
        }
    }
    let count = scene.materials.len();
    let mut materials = Vec::with_capacity(count);
    for (index, desc) in scene.materials.iter().enumerate() {
        progress.check()?;
        let shown = desc
            .albedo_map
            .as_ref()
            .map_or_else(|| PathBuf::from(&desc.name), |t| t.path.clone());
        let done = index as f32 / count as f32;
        progress.report(
            &shown,
            Stage::Decoding,
            done,
            MESH_SHARE + (1.0 - MESH_SHARE) * done,
        );
        let (textures, failed) = obj_material_textures(desc, parallax, cache);
        scene.report.warnings.extend(failed);
        let specular = Specular {
            exponent: desc.shininess.max(1.0),
            ..Specular::default()
        };
        materials.push(PreparedMaterial {
            textures,
            specular,
            scale: desc.relief.scale,
            bias: desc.relief.bias,
            method: file_method(path, desc)?,
        });
    }
    let mut bounds_min = Vec3::splat(f32::INFINITY);
    let mut bounds_max = Vec3::splat(f32::NEG_INFINITY);
    scene.meshes.retain(|mesh| !mesh.indices.is_empty());
    for mesh in &scene.meshes {
        let bounds = mesh.bounds();
        bounds_min = bounds_min.min(Vec3::from(bounds.min));
        bounds_max = bounds_max.max(Vec3::from(bounds.max));
    }
    if !bounds_min.is_finite() {
        return Err(AppError::EmptyScene(path.to_owned()));
    }
    // 32-bit rendering resolves a scene only within a range of sizes: beyond it every triangle
    // collapses (too small) or loses all precision (too large or too far out) and the image is
    // blank. Refuse with the numbers rather than draw nothing with success.
    let extent = (bounds_max - bounds_min).max_element();
    let reach = bounds_min.abs().max(bounds_max.abs()).max_element();
    if !(extent.is_finite() && (MIN_EXTENT..=MAX_REACH).contains(&extent) && reach <= MAX_REACH) {
        return Err(AppError::OutOfRange {
            path: path.to_owned(),
            min: bounds_min.to_array(),
            max: bounds_max.to_array(),
        });
    }
    progress.report(path, Stage::Decoding, 1.0, 1.0);
    Ok(PreparedObj {
        meshes: scene.meshes,
        materials,
        report: scene.report,
        centre: (bounds_min + bounds_max) * 0.5,
        radius: ((bounds_max - bounds_min).length() * 0.5).max(1e-3),
    })
}

/// The GPU half: hands a prepared OBJ's meshes and materials (with `parallax`, plus a default
/// material for faces without one) to the renderer. Main thread; no file is read.
pub(crate) fn upload_obj(
    renderer: &mut Renderer,
    gpu: &GpuContext,
    prepared: PreparedObj,
    parallax: ParallaxParams,
) -> UploadedObj {
    let methods: Vec<Option<ShadingMethod>> = prepared.materials.iter().map(|m| m.method).collect();
    let mut materials: Vec<MaterialId> = prepared
        .materials
        .into_iter()
        .map(|m| {
            let own = ParallaxParams {
                scale: m.scale.unwrap_or(parallax.scale),
                bias: m.bias.or(parallax.bias),
                ..parallax
            };
            renderer.add_material_textures(gpu, m.textures, own, m.specular)
        })
        .collect();
    let fallback = renderer.add_material_textures(
        gpu,
        relief_material::MaterialTextures::from_images("default", [None, None, None]),
        parallax,
        Specular::default(),
    );
    materials.push(fallback);
    let mut parts = Vec::new();
    for mesh in &prepared.meshes {
        let mesh_id = renderer.add_mesh(gpu, mesh);
        for (index, submesh) in mesh.submeshes.iter().enumerate() {
            let material = submesh
                .material
                .and_then(|m| materials.get(m).copied())
                .unwrap_or(fallback);
            let method = submesh
                .material
                .and_then(|m| methods.get(m).copied().flatten());
            parts.push((mesh_id, material, Some(index), method));
        }
    }
    UploadedObj {
        parts,
        materials,
        report: prepared.report,
        centre: prepared.centre,
        radius: prepared.radius,
    }
}

/// The textures of one MTL material as `--obj` scenes use them, and a warning for each texture
/// that failed to load (each is logged too; missing files are already in the mesh report).
///
/// - `map_Kd` is the albedo; without a readable one, the `Kd` colour is.
/// - `norm` is a tangent-space normal map; `disp` / `map_disp` is a height map (white = high).
/// - `map_Bump` / `bump` is decided by content (see [`relief_material::texture::classify_bump`]):
///   a normal-map-looking file stays a normal map; otherwise (a greyscale bump map) it becomes the
///   height texture (unless `disp` gives one) and the normal map is baked from it with strength
///   `parallax.scale × bm`. So at `-bm 1` the baked shading matches the relief that parallax
///   mapping displaces at scale `s`, and `-bm k` makes the normals `k` times as steep (the
///   displacement itself stays at `s`). The multiplier does not apply to a normal map.
/// - A material with no maps is drawn flat (no normal or height slot).
///
/// Each map is loaded on its own: a corrupt or missing normal, bump or height map costs that map
/// (its shading methods degrade), never the albedo; a corrupt albedo costs only the albedo.
pub fn obj_material_textures<'d>(
    desc: &'d MaterialDesc,
    parallax: ParallaxParams,
    cache: &mut relief_material::TextureCache,
) -> (relief_material::MaterialTextures, Vec<String>) {
    use relief_material::texture::BumpMaps;

    let existing = |texture: &'d Option<relief_mesh::TextureRef>| {
        texture.as_ref().and_then(|texture| {
            if texture.exists {
                Some(texture)
            } else {
                log::warn!(
                    "material '{}': texture {} is missing; leaving it out",
                    desc.name,
                    texture.path.display()
                );
                None
            }
        })
    };
    let mut failed = Vec::new();
    let mut warn = |what: &str, error: &dyn std::fmt::Display| {
        let message = format!("material '{}': {what} not used: {error}", desc.name);
        log::warn!("{message}");
        failed.push(message);
    };
    let albedo = existing(&desc.albedo_map)
        .and_then(|texture| {
            load_slot(cache, TextureSlot::Albedo, texture)
                .map_err(|e| warn("albedo", &e))
                .ok()
        })
        .unwrap_or_else(|| match solid_colour(desc.diffuse) {
            TextureSource::Image(image) => relief_material::TextureImage::albedo_from_image(&image),
            _ => relief_material::TextureImage::neutral(TextureSlot::Albedo),
        });
    let mut height = existing(&desc.height_map).and_then(|texture| {
        load_slot(cache, TextureSlot::Height, texture)
            .map_err(|e| warn("height map", &e))
            .ok()
            .map(|image| (image, texture))
    });
    let from_bump = desc.normal_map.as_ref().is_some_and(|t| t.from_bump);
    let normal = existing(&desc.normal_map).and_then(|texture| {
        if !from_bump {
            return load_slot(cache, TextureSlot::Normal, texture)
                .map_err(|e| warn("normal map", &e))
                .ok();
        }
        match cache.load_bump(&texture.path, parallax.scale * texture.bump_multiplier) {
            Ok(BumpMaps::Normal(normal)) => Some(normal),
            Ok(BumpMaps::Height {
                height: bump,
                normal,
            }) => {
                // `disp` is the explicit height map; the bump map only fills the slot without one.
                if height.is_none() {
                    height = Some((bump, texture));
                }
                Some(normal)
            }
            Err(e) => {
                warn("bump map", &e);
                None
            }
        }
    });
    let (height, height_file) = height.unzip();
    let mut textures = relief_material::MaterialTextures::from_images(
        desc.name.as_str(),
        [Some(albedo), normal, height],
    );
    if let Some(texture) = height_file.filter(|t| t.embedded.is_none()) {
        // Cone maps derive from the height file and are cached beside it.
        textures = textures.with_height_file(texture.path.clone(), HeightConvention::Height);
    }
    (textures, failed)
}

/// One map of a material for `slot`: a mesh file's embedded image decoded from its bytes, a
/// glTF normal map with a `scale` decoded and scaled, any other file through `cache`.
fn load_slot(
    cache: &mut relief_material::TextureCache,
    slot: TextureSlot,
    texture: &relief_mesh::TextureRef,
) -> Result<relief_material::TextureImage, relief_material::MaterialError> {
    use relief_material::embedded::{decode_image_bytes, texture_for_slot};

    let scale = if slot == TextureSlot::Normal {
        texture.normal_scale
    } else {
        1.0
    };
    if let Some(bytes) = &texture.embedded {
        let image = decode_image_bytes(&texture.path, bytes)?;
        return texture_for_slot(slot, &image, scale, &texture.path);
    }
    if scale != 1.0 {
        let image = relief_material::texture::decode_image(&texture.path)?;
        return texture_for_slot(slot, &image, scale, &texture.path);
    }
    cache.load(slot, &texture.path, HeightConvention::Height)
}

/// The method a material's file asks for (glTF `extras.relief.method`), refused naming the file
/// and the material when relief has no such method.
fn file_method(path: &Path, desc: &MaterialDesc) -> Result<Option<ShadingMethod>, AppError> {
    let Some(name) = &desc.relief.method else {
        return Ok(None);
    };
    match ShadingMethod::from_id(name) {
        Some(method) => Ok(Some(method)),
        None => Err(AppError::Mesh(MeshError::GltfMaterial {
            path: path.to_owned(),
            material: desc.name.clone(),
            problem: format!(
                "method \"{name}\" is not a shading method (known: {})",
                ShadingMethod::ALL
                    .iter()
                    .map(|m| m.id())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })),
    }
}

/// A 1×1 albedo of an MTL `Kd` colour, for materials without (a readable) `map_Kd`.
fn solid_colour(diffuse: [f32; 3]) -> TextureSource {
    let [r, g, b] = diffuse.map(|c| {
        if c.is_finite() {
            (c.clamp(0.0, 1.0) * 255.0).round() as u8
        } else {
            255
        }
    });
    TextureSource::Image(image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
        1,
        1,
        image::Rgb([r, g, b]),
    )))
}

#[cfg(test)]
mod tests {
    #[test]
    fn missing_assets_name_the_flag_and_no_build_path() {
        let error = crate::AppError::AssetsNotFound {
            looked_in: vec!["/opt/relief/assets".into(), "assets".into()],
        };
        let message = error.to_string();
        assert!(
            message.contains("--assets DIR") && message.contains("gen-assets"),
            "{message}"
        );
        assert!(!message.contains(env!("CARGO_MANIFEST_DIR")), "{message}");
    }
}
