//! The probe (what `relief probe` runs): one square face seen from a chosen direction, drawn by
//! one method, returning what the method computed per pixel (the UV it shaded with, its height
//! estimate, coverage) so accuracy can be measured in texels against the true-displacement
//! reference, or against the independent CPU ray caster in [`raycast`].
//!
//! The face is `relief_mesh::shapes::plane(1.0)`: the XZ square of side 1 centred at the origin,
//! facing +Y, with texture u along +X and texture v along +Z (UV 0,0 at (−½, 0, −½)), so one UV
//! unit is one world unit. The camera sits at `distance · (cos e · sin a, sin e, cos e · cos a)`
//! for elevation `e` and azimuth `a`, looking at the face centre.

pub mod raycast;

use std::path::{Path, PathBuf};

use glam::Vec3;
use relief_material::{
    Effects, HeightConvention, HeightField, MaterialError, MaterialTextures, ParallaxParams,
    ShadingMethod, TextureImage,
};
use relief_render::{
    Camera, DrawItem, FrameScene, FrameTarget, GpuContext, MaterialId, MeshId, OffscreenTarget,
    PROBE_FORMAT, Pixels, PointLight, RenderError, Renderer, Specular,
};
use serde::Serialize;

/// How one probe is taken.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProbeView {
    /// The method drawn.
    pub method: ShadingMethod,
    /// Scale, bias (set: the probe compares methods at one `s` and `b`), layers, refinement.
    pub params: ParallaxParams,
    /// Degrees above the face (90 = straight down).
    pub elevation: f32,
    /// Degrees around the face normal (0 = from +Z, the v = 1 edge).
    pub azimuth: f32,
    /// Image size in pixels.
    pub size: (u32, u32),
    /// Vertical field of view in degrees.
    pub fov: f32,
    /// Camera distance from the face centre; `None` frames the face: it fills the image height
    /// when seen straight down.
    pub distance: Option<f32>,
    /// Effects drawn on top of the method (self-shadowing, silhouettes, depth offset).
    pub effects: Effects,
    /// The light's direction from the face centre as (elevation, azimuth) in degrees, placed
    /// [`LIGHT_DISTANCE`] away (nearly parallel light); `None`: above and behind the camera.
    pub light: Option<(f32, f32)>,
    /// The shading path: forward, or a raster pass and the compute pass.
    pub path: relief_render::method::ShadingPath,
    /// What the compute path's raster pass keeps (the forward path ignores it).
    pub attributes: relief_render::compute_path::Attributes,
    /// What writes the compute path's visibility buffer (the forward path ignores it).
    pub raster: relief_render::compute_path::RasterChoice,
}

/// How far a light given by direction sits from the face centre: 100 face widths, so its rays
/// over the face are parallel within 0.6°.
pub const LIGHT_DISTANCE: f32 = 100.0;

impl ProbeView {
    /// A view of `method` with `s`, `b = −s`, 32 layers, 6 refinement steps, 128², 30° fov.
    pub fn new(method: ShadingMethod, scale: f32, elevation: f32) -> Self {
        Self {
            method,
            params: ParallaxParams::with_scale_bias(scale, -scale).with_steps(32),
            elevation,
            azimuth: 0.0,
            size: (128, 128),
            fov: 30.0,
            distance: None,
            effects: Effects::NONE,
            light: None,
            path: relief_render::method::ShadingPath::Forward,
            attributes: relief_render::compute_path::Attributes::default(),
            raster: relief_render::compute_path::RasterChoice::default(),
        }
    }

    /// The light's position.
    pub fn light_position(&self) -> Vec3 {
        match self.light {
            Some((elevation, azimuth)) => {
                let (e, a) = (elevation.to_radians(), azimuth.to_radians());
                LIGHT_DISTANCE * Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos())
            }
            None => {
                let eye = self.eye();
                eye + Vec3::new(0.4, 1.5, 0.3) * eye.length().max(1.0)
            }
        }
    }

    /// The camera distance used.
    pub fn camera_distance(&self) -> f32 {
        self.distance
            .filter(|d| d.is_finite() && *d > 0.0)
            .unwrap_or_else(|| 0.5 / (self.fov.to_radians() * 0.5).tan())
    }

    /// The camera position.
    pub fn eye(&self) -> Vec3 {
        let (e, a) = (self.elevation.to_radians(), self.azimuth.to_radians());
        self.camera_distance() * Vec3::new(e.cos() * a.sin(), e.sin(), e.cos() * a.cos())
    }

    fn camera(&self) -> Camera {
        let distance = self.camera_distance();
        Camera {
            eye: self.eye(),
            target: Vec3::ZERO,
            fov_y: self.fov.to_radians(),
            near: distance * 0.01,
            far: distance * 10.0,
        }
    }
}

/// The height map a probe reads, as the GPU sees it and as the CPU ray caster does.
pub struct ProbeMaterial {
    /// The textures (albedo, normal, height).
    pub textures: MaterialTextures,
    /// The heights in `0..=1` as uploaded (the height texture's level 0).
    pub heights: HeightField,
    /// Where they came from.
    pub path: PathBuf,
    /// Bits per channel of the stored image.
    pub bit_depth: u32,
}

impl ProbeMaterial {
    /// Reads a height map (and optionally its normal map), naming the file in every error.
    /// Without a normal map one is baked from the heights at `scale`; the albedo is a UV checker
    /// (8 × 8 squares) so the shaded image shows where each method reads.
    pub fn load(
        height: &Path,
        normal: Option<&Path>,
        scale: f32,
        convention: HeightConvention,
    ) -> Result<Self, MaterialError> {
        Self::load_with_albedo(height, normal, None, scale, convention)
    }

    /// [`load`](Self::load) with an albedo image instead of the UV checker.
    pub fn load_with_albedo(
        height: &Path,
        normal: Option<&Path>,
        albedo: Option<&Path>,
        scale: f32,
        convention: HeightConvention,
    ) -> Result<Self, MaterialError> {
        let image = relief_material::decode_image(height)?;
        let bit_depth =
            u32::from(image.color().bits_per_pixel()) / u32::from(image.color().channel_count());
        let field = HeightField::from_image(&image, convention);
        let normal = match normal {
            Some(path) => relief_material::load_normal_map(path)?,
            None => TextureImage::normal_from_image(&image::DynamicImage::ImageRgb8(
                relief_material::bake::normal_from_height(&field, scale, true),
            ))?,
        };
        let mut material = Self::assemble(field, Some(normal), height.to_owned(), bit_depth);
        if let Some(path) = albedo {
            let albedo = relief_material::load_albedo(path)?;
            let normal = material
                .textures
                .image(relief_material::TextureSlot::Normal)
                .cloned();
            let height = material
                .textures
                .image(relief_material::TextureSlot::Height)
                .cloned();
            material.textures =
                MaterialTextures::from_images("probe", [Some(albedo), normal, height]);
        }
        // Cone maps are cached beside the height file instead of baked on every probe.
        material.textures = material
            .textures
            .with_height_file(height.to_owned(), convention);
        Ok(material)
    }

    /// A probe material from heights in memory (tests), with a normal map baked at `scale`.
    pub fn from_field(field: HeightField, scale: f32) -> Result<Self, MaterialError> {
        let normal = TextureImage::normal_from_image(&image::DynamicImage::ImageRgb8(
            relief_material::bake::normal_from_height(&field, scale, true),
        ))?;
        Ok(Self::assemble(
            field,
            Some(normal),
            PathBuf::from("<in-memory>"),
            32,
        ))
    }

    fn assemble(
        field: HeightField,
        normal: Option<TextureImage>,
        path: PathBuf,
        bit_depth: u32,
    ) -> Self {
        let height = TextureImage::from_height_field(&field);
        // The GPU reads what was uploaded (R16Float keeps 11 significant bits): the CPU side
        // uses the same values so both sample one surface.
        let heights = height.height_field(0).unwrap_or(field);
        let checker = image::RgbImage::from_fn(256, 256, |x, y| {
            if (x / 32 + y / 32) % 2 == 0 {
                image::Rgb([205, 200, 190])
            } else {
                image::Rgb([70, 90, 120])
            }
        });
        let albedo = TextureImage::albedo_from_image(&image::DynamicImage::ImageRgb8(checker));
        Self {
            textures: MaterialTextures::from_images("probe", [Some(albedo), normal, Some(height)]),
            heights,
            path,
            bit_depth,
        }
    }
}

/// Renders probes of one material; the GPU objects are reused across views.
pub struct Prober {
    gpu: GpuContext,
    probe: Renderer,
    probe_ids: (MeshId, MaterialId),
    shaded: Option<(Renderer, MeshId, MaterialId)>,
    steps: Option<(Renderer, MeshId, MaterialId)>,
    textures: MaterialTextures,
    /// The height map's description, for the JSON.
    pub height_map: HeightMapInfo,
    /// The heights the GPU samples.
    pub heights: HeightField,
}

/// The height map as the JSON describes it.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct HeightMapInfo {
    /// The file.
    pub path: PathBuf,
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// Bits per channel as stored.
    pub bit_depth: u32,
}

/// What `PATH.json` holds: enough to cast every pixel's ray independently.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ProbeSetup {
    /// Method id.
    pub method: String,
    /// Maximum layer count.
    pub steps: u32,
    /// Layer count at a frontal view.
    pub min_steps: u32,
    /// Binary refinement steps.
    pub refine: u32,
    /// `s`.
    pub scale: f32,
    /// `b`.
    pub bias: f32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// Degrees above the face.
    pub elevation: f32,
    /// Degrees around the normal.
    pub azimuth: f32,
    /// Camera distance from the face centre.
    pub distance: f32,
    /// Camera position.
    pub camera_position: [f32; 3],
    /// World → clip, column-major, wgpu clip space (depth 0..1).
    pub view_proj: [f32; 16],
    /// World point of UV (0, 0).
    pub face_origin: [f32; 3],
    /// World vector from UV (0,0) to UV (1,0).
    pub u_axis: [f32; 3],
    /// World vector from UV (0,0) to UV (0,1).
    pub v_axis: [f32; 3],
    /// Face normal.
    pub normal: [f32; 3],
    /// The height map.
    pub height_map: HeightMapInfo,
    /// The grazing guard: marching treats `v.z` as at least this.
    pub min_view_cos: f32,
    /// The reference grid's steps per triangle side (0 for other methods).
    pub grid_steps: u32,
    /// Cone steps (cone methods).
    pub cone_steps: u32,
    /// Self-shadow samples (with the `self_shadow` effect).
    pub shadow_steps: u32,
    /// The effects drawn (of those the method supports).
    pub effects: Vec<String>,
    /// The light's world position.
    pub light_position: [f32; 3],
    /// The shading path that drew it (`forward` or `compute`).
    pub path: String,
    /// On the compute path, what its raster pass kept (`gbuffer` or `visibility`: the pass that
    /// ran); `None` on the forward path.
    pub attributes: Option<String>,
    /// The adapter that rendered it.
    pub adapter: String,
    /// GPU time of the frame's passes together, if timestamps are supported.
    pub gpu_ms: Option<f64>,
    /// GPU time of each pass (`surface`; or `gbuffer` or `visibility`, `shade`, `copy`).
    pub gpu_passes: Vec<(String, f64)>,
}

/// One probe: per pixel R, G = UV, B = height estimate z, A = coverage (row 0 at the top).
#[derive(Clone, Debug)]
pub struct ProbeImage {
    /// The setup, as written to JSON.
    pub setup: ProbeSetup,
    /// `width × height` texels.
    pub texels: Vec<[f32; 4]>,
}

impl Prober {
    /// A prober drawing `material` on `gpu`.
    pub fn new(gpu: GpuContext, material: ProbeMaterial) -> Result<Self, RenderError> {
        // The renderer would draw an oversized map as the neutral one; a probe of it would
        // measure a flat face, so it is refused here, naming the file.
        let limit = gpu.device.limits().max_texture_dimension_2d;
        if material.heights.width > limit || material.heights.height > limit {
            return Err(RenderError::Material(
                relief_material::MaterialError::Unsupported {
                    path: material.path.clone(),
                    slot: relief_material::TextureSlot::Height,
                    reason: format!(
                        "it is {}×{} texels, beyond this device's limit of {limit}",
                        material.heights.width, material.heights.height
                    ),
                },
            ));
        }
        let mut probe = Renderer::new_probe(&gpu)?;
        let probe_ids = add_face(&mut probe, &gpu, material.textures.clone());
        let (width, height) = (material.heights.width, material.heights.height);
        Ok(Self {
            gpu,
            probe,
            probe_ids,
            shaded: None,
            steps: None,
            textures: material.textures,
            height_map: HeightMapInfo {
                path: material.path,
                width,
                height,
                bit_depth: material.bit_depth,
            },
            heights: material.heights,
        })
    }

    /// The GPU in use.
    pub fn gpu(&self) -> &GpuContext {
        &self.gpu
    }

    /// Renders the probe of `view`.
    pub fn probe(&mut self, view: &ProbeView) -> Result<ProbeImage, RenderError> {
        let (mesh, material) = self.probe_ids;
        self.probe.set_parallax(&self.gpu, material, view.params)?;
        self.probe.set_effects(material, view.effects)?;
        self.probe.set_shading_path(view.path);
        self.probe.set_compute_attributes(view.attributes);
        self.probe.set_compute_raster(view.raster);
        let target =
            OffscreenTarget::with_format(&self.gpu, view.size.0, view.size.1, PROBE_FORMAT)?;
        let report = self.probe.render(
            &self.gpu,
            &scene(view, mesh, material),
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        let mut texels = target.read_rgba32f(&self.gpu)?;
        for texel in &mut texels {
            // The contract: never NaN or Inf; uncovered pixels are all zero.
            if texel.iter().any(|v| !v.is_finite()) || texel[3] <= 0.0 {
                *texel = [0.0; 4];
            }
        }
        // The frame's GPU time: the surface pass, or on the compute path its raster, shading and
        // copy passes together (each is in `gpu_passes`; the copy is timed where the device
        // writes timestamps between passes).
        let gpu_ms = (!report.timings.is_empty()).then(|| {
            report
                .timings
                .iter()
                .map(|timing| timing.milliseconds)
                .sum::<f64>()
        });
        let gpu_passes = report
            .timings
            .iter()
            .map(|timing| (timing.pass.clone(), timing.milliseconds))
            .collect();
        let params = self.probe.parallax(material).unwrap_or(view.params);
        let camera = view.camera();
        let aspect = view.size.0 as f32 / view.size.1.max(1) as f32;
        Ok(ProbeImage {
            setup: ProbeSetup {
                method: view.method.id().to_owned(),
                steps: params.max_layers,
                min_steps: params.min_layers,
                refine: params.refine_steps,
                scale: params.scale,
                bias: relief_render::method::spec(view.method).bias(&params),
                width: target.size.0,
                height: target.size.1,
                fov: view.fov,
                elevation: view.elevation,
                azimuth: view.azimuth,
                distance: view.camera_distance(),
                camera_position: camera.eye.to_array(),
                view_proj: camera.view_projection(aspect).to_cols_array(),
                face_origin: [-0.5, 0.0, -0.5],
                u_axis: [1.0, 0.0, 0.0],
                v_axis: [0.0, 0.0, 1.0],
                normal: [0.0, 1.0, 0.0],
                height_map: self.height_map.clone(),
                min_view_cos: relief_render::uniforms::MIN_VIEW_COS,
                grid_steps: report.reference_grid.first().map_or(0, |steps| steps.used),
                cone_steps: params.cone_steps,
                shadow_steps: params.shadow_steps,
                effects: report
                    .variants
                    .first()
                    .map(|key| {
                        key.effects
                            .ids()
                            .iter()
                            .map(|id| (*id).to_owned())
                            .collect()
                    })
                    .unwrap_or_default(),
                light_position: view.light_position().to_array(),
                path: view.path.id().to_owned(),
                attributes: relief_render::compute_path::Attributes::ALL
                    .into_iter()
                    .find(|a| report.passes.iter().any(|pass| pass == a.raster_pass()))
                    .map(|a| a.id().to_owned()),
                adapter: self.gpu.adapter_description(),
                gpu_ms,
                gpu_passes,
            },
            texels,
        })
    }

    /// The loop iterations each covered pixel's method took in the same view (layers, cone steps
    /// and refinements as the shader counted them), row-major; `None` where nothing is covered.
    pub fn steps(&mut self, view: &ProbeView) -> Result<Vec<Option<u32>>, RenderError> {
        let counter = match self.steps.take() {
            Some(counter) => counter,
            None => {
                let mut renderer = Renderer::with_library(
                    &self.gpu,
                    PROBE_FORMAT,
                    relief_render::shader::ShaderLibrary::bundled(),
                    relief_render::variant::FragmentOutput::Steps,
                )?;
                let (mesh, material) = add_face(&mut renderer, &self.gpu, self.textures.clone());
                (renderer, mesh, material)
            }
        };
        let (renderer, mesh, material) = self.steps.insert(counter);
        renderer.set_parallax(&self.gpu, *material, view.params)?;
        renderer.set_effects(*material, view.effects)?;
        renderer.set_shading_path(view.path);
        renderer.set_compute_attributes(view.attributes);
        renderer.set_compute_raster(view.raster);
        let target =
            OffscreenTarget::with_format(&self.gpu, view.size.0, view.size.1, PROBE_FORMAT)?;
        renderer.render(
            &self.gpu,
            &scene(view, *mesh, *material),
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        Ok(step_counts(target.read_rgba32f(&self.gpu)?))
    }

    /// The lit image of the same view (checker albedo, light above and behind the camera).
    pub fn shaded(&mut self, view: &ProbeView) -> Result<Pixels, RenderError> {
        let shader = match self.shaded.take() {
            Some(shader) => shader,
            None => {
                let mut renderer = Renderer::new(&self.gpu, relief_render::OFFSCREEN_FORMAT)?;
                let (mesh, material) = add_face(&mut renderer, &self.gpu, self.textures.clone());
                (renderer, mesh, material)
            }
        };
        let (renderer, mesh, material) = self.shaded.insert(shader);
        renderer.set_parallax(&self.gpu, *material, view.params)?;
        renderer.set_effects(*material, view.effects)?;
        renderer.set_shading_path(view.path);
        renderer.set_compute_attributes(view.attributes);
        renderer.set_compute_raster(view.raster);
        let target = OffscreenTarget::new(&self.gpu, view.size.0, view.size.1)?;
        renderer.render(
            &self.gpu,
            &scene(view, *mesh, *material),
            FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )?;
        target.read(&self.gpu)
    }
}

/// The loop iterations of a `Steps` render's texels, row-major: the count in red where something
/// is covered, `None` elsewhere.
pub fn step_counts(texels: Vec<[f32; 4]>) -> Vec<Option<u32>> {
    texels
        .into_iter()
        .map(|t| (t[3] > 0.0 && t[0].is_finite()).then(|| t[0].max(0.0).round() as u32))
        .collect()
}

/// Adds the probe face (a unit plane facing +Y, UV along X and Z) with `textures` to `renderer`.
pub fn add_face(
    renderer: &mut Renderer,
    gpu: &GpuContext,
    textures: MaterialTextures,
) -> (MeshId, MaterialId) {
    let mut mesh = relief_mesh::shapes::plane(1.0);
    mesh.name = "probe face".into();
    let mesh = renderer.add_mesh(gpu, &mesh);
    let material = renderer.add_material_textures(
        gpu,
        textures,
        ParallaxParams::default(),
        Specular::default(),
    );
    (mesh, material)
}

/// The frame a probe of `view` draws: the face, its camera and light.
pub fn scene(view: &ProbeView, mesh: MeshId, material: MaterialId) -> FrameScene {
    let camera = view.camera();
    FrameScene {
        camera,
        light: PointLight {
            position: view.light_position(),
            color: Vec3::ONE,
            ambient: 0.15,
            kind: relief_render::LightKind::Point,
        },
        draws: vec![DrawItem {
            mesh,
            material,
            submesh: None,
            transform: glam::Mat4::IDENTITY,
            method: view.method,
        }],
        clear_color: [0.02, 0.02, 0.025],
        view: relief_render::views::ViewMode::Single,
    }
}

impl ProbeImage {
    /// The probe as an RGBA 32-bit float image (what `relief probe` writes as OpenEXR); `None`
    /// when the texels do not match the setup's size.
    pub fn exr_image(&self) -> Option<image::Rgba32FImage> {
        let data: Vec<f32> = self.texels.iter().flatten().copied().collect();
        image::Rgba32FImage::from_raw(self.setup.width, self.setup.height, data)
    }

    /// The setup as the JSON `relief probe` writes beside the image.
    pub fn setup_json(&self) -> Result<String, serde_json::Error> {
        serde_json::to_string_pretty(&self.setup)
    }

    /// The texel at pixel `(x, y)`.
    pub fn at(&self, x: u32, y: u32) -> [f32; 4] {
        self.texels[(y * self.setup.width + x) as usize]
    }

    /// The setup as the CPU ray caster takes it.
    pub fn raycast_setup(&self) -> raycast::ProbeSetup {
        let d = |v: [f32; 3]| v.map(f64::from);
        raycast::ProbeSetup {
            width: self.setup.width,
            height: self.setup.height,
            view_proj: self.setup.view_proj,
            camera_position: d(self.setup.camera_position),
            face_origin: d(self.setup.face_origin),
            u_axis: d(self.setup.u_axis),
            v_axis: d(self.setup.v_axis),
            normal: d(self.setup.normal),
            scale: f64::from(self.setup.scale),
            bias: f64::from(self.setup.bias),
        }
    }
}

/// Distribution of a per-pixel error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Pixels compared.
    pub count: usize,
    /// Median.
    pub median: f64,
    /// 95th percentile.
    pub p95: f64,
    /// Largest.
    pub max: f64,
}

/// Mean and 95th percentile of per-pixel loop iterations.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepStats {
    /// Pixels counted.
    pub count: usize,
    /// Mean iterations.
    pub mean: f64,
    /// 95th percentile.
    pub p95: u32,
    /// Most iterations of any pixel.
    pub max: u32,
}

impl StepStats {
    /// The statistics of the covered pixels of `steps` (`None` when nothing is covered).
    pub fn of(steps: &[Option<u32>]) -> Option<Self> {
        let mut values: Vec<u32> = steps.iter().flatten().copied().collect();
        if values.is_empty() {
            return None;
        }
        values.sort_unstable();
        let mean = values.iter().map(|&v| f64::from(v)).sum::<f64>() / values.len() as f64;
        Some(Self {
            count: values.len(),
            mean,
            p95: values[((values.len() - 1) as f64 * 0.95).round() as usize],
            max: values[values.len() - 1],
        })
    }
}

impl ErrorStats {
    /// The statistics of `values` (`None` when empty).
    pub fn of(mut values: Vec<f64>) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        values.sort_by(f64::total_cmp);
        let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
        Some(Self {
            count: values.len(),
            median: at(0.5),
            p95: at(0.95),
            max: values[values.len() - 1],
        })
    }
}

/// UV error in texels of `test` against `truth` over pixels both cover, at least `margin`
/// pixels inside the face's silhouette in both (parallax cannot move silhouettes, so the
/// border is reported by [`coverage_mismatch`] instead).
pub fn uv_error(
    test: &ProbeImage,
    truth: &ProbeImage,
    texels: u32,
    margin: u32,
) -> Option<ErrorStats> {
    let (w, h) = (test.setup.width, test.setup.height);
    if (w, h) != (truth.setup.width, truth.setup.height) {
        return None;
    }
    let mut errors = Vec::new();
    for y in 0..h {
        for x in 0..w {
            if interior(test, x, y, margin) && interior(truth, x, y, margin) {
                let (a, b) = (test.at(x, y), truth.at(x, y));
                let du = f64::from(a[0] - b[0]);
                let dv = f64::from(a[1] - b[1]);
                errors.push((du * du + dv * dv).sqrt() * f64::from(texels));
            }
        }
    }
    ErrorStats::of(errors)
}

/// Whether every pixel within `margin` of `(x, y)` is covered by `image`.
fn interior(image: &ProbeImage, x: u32, y: u32, margin: u32) -> bool {
    let (w, h) = (image.setup.width, image.setup.height);
    let m = i64::from(margin);
    (-m..=m).all(|dy| {
        (-m..=m).all(|dx| {
            let (px, py) = (i64::from(x) + dx, i64::from(y) + dy);
            px >= 0
                && py >= 0
                && px < i64::from(w)
                && py < i64::from(h)
                && image.at(px as u32, py as u32)[3] > 0.0
        })
    })
}

/// UV error in texels of `image` against the f64 CPU ray cast ([`raycast`]) of its own setup
/// over `heights`, over the pixels both hit, at least `margin` pixels inside the image's
/// silhouette. The ray cast intersects the bilinear surface; the true-displacement reference
/// draws a triangulation of it, so this is how far that triangulation (and the GPU's f32 and
/// filter) lies from the surface every method describes.
pub fn raycast_error(image: &ProbeImage, heights: &HeightField, margin: u32) -> Option<ErrorStats> {
    ErrorStats::of(raycast_errors(image, heights, margin))
}

/// The per-pixel errors of [`raycast_error`], in texels, in pixel order.
pub fn raycast_errors(image: &ProbeImage, heights: &HeightField, margin: u32) -> Vec<f64> {
    raycast_pairs(image, heights, margin)
        .into_iter()
        .map(|(_, error)| error)
        .collect()
}

/// Of the pixels [`raycast_error`] compares, those more than `texels` from the ray cast's hit,
/// and how many of them the method shaded outside the face's UV square `[0, 1]²`: there the
/// method's wrapped surface goes on while the ray cast has none and meets the face further on.
pub fn raycast_outliers(
    image: &ProbeImage,
    heights: &HeightField,
    margin: u32,
    texels: f64,
) -> (usize, usize) {
    let far: Vec<[f32; 4]> = raycast_pairs(image, heights, margin)
        .into_iter()
        .filter(|&(_, error)| error > texels)
        .map(|(texel, _)| texel)
        .collect();
    let inside = |t: &[f32; 4]| (0.0..=1.0).contains(&t[0]) && (0.0..=1.0).contains(&t[1]);
    let outside = far.iter().filter(|t| !inside(t)).count();
    (far.len(), outside)
}

/// The pixels both `image` and the ray cast hit, at least `margin` inside the silhouette, in
/// pixel order: the method's texel and its UV distance from the ray cast's hit, in texels.
fn raycast_pairs(image: &ProbeImage, heights: &HeightField, margin: u32) -> Vec<([f32; 4], f64)> {
    let field = raycast::Heights {
        width: heights.width,
        height: heights.height,
        data: heights.data.clone(),
    };
    let cast = raycast::cast_all(&image.raycast_setup(), &field);
    let scale = f64::from(heights.width.max(heights.height));
    let mut pairs = Vec::new();
    for (index, hit) in cast.iter().enumerate() {
        let (x, y) = (
            index as u32 % image.setup.width,
            index as u32 / image.setup.width,
        );
        if let (true, Some(hit)) = (interior(image, x, y, margin), hit) {
            let texel = image.at(x, y);
            let error = (f64::from(texel[0]) - hit.u).hypot(f64::from(texel[1]) - hit.v) * scale;
            pairs.push((texel, error));
        }
    }
    pairs
}

/// The fraction of pixels covered by exactly one of the two probes.
pub fn coverage_mismatch(a: &ProbeImage, b: &ProbeImage) -> f64 {
    let differ = a
        .texels
        .iter()
        .zip(&b.texels)
        .filter(|(x, y)| (x[3] > 0.0) != (y[3] > 0.0))
        .count();
    differ as f64 / a.texels.len().max(1) as f64
}

/// Whether a probe pixel is in shadow: its light visibility (alpha = 0.5 + 0.5·visibility) is
/// below one half.
pub fn in_shadow(texel: [f32; 4]) -> bool {
    texel[3] > 0.0 && texel[3] < 0.75
}

/// Self-shadowing against the reference, over the pixels both probes cover.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowAgreement {
    /// The share of the pixels on which both agree about being in shadow.
    pub agreement: f64,
    /// The share the reference has in shadow.
    pub shadowed: f64,
    /// What a method casting no shadow at all would score as [`agreement`](Self::agreement):
    /// `1 − shadowed`. Agreement means something only above it.
    pub baseline: f64,
    /// The intersection over union of the two shadowed sets: 0 for a method casting no shadow
    /// (or every shadow in the wrong place), 1 for the reference's own mask.
    pub iou: f64,
}

/// Self-shadowing of `test` against `truth` (`None` without overlap).
pub fn shadow_agreement(test: &ProbeImage, truth: &ProbeImage) -> Option<ShadowAgreement> {
    let (mut both, mut agree, mut shadowed, mut intersection, mut union) =
        (0usize, 0usize, 0usize, 0usize, 0usize);
    for (x, y) in test.texels.iter().zip(&truth.texels) {
        if x[3] > 0.0 && y[3] > 0.0 {
            let (a, b) = (in_shadow(*x), in_shadow(*y));
            both += 1;
            agree += usize::from(a == b);
            shadowed += usize::from(b);
            intersection += usize::from(a && b);
            union += usize::from(a || b);
        }
    }
    (both > 0).then(|| {
        let shadowed = shadowed as f64 / both as f64;
        ShadowAgreement {
            agreement: agree as f64 / both as f64,
            shadowed,
            baseline: 1.0 - shadowed,
            iou: if union > 0 {
                intersection as f64 / union as f64
            } else {
                1.0
            },
        }
    })
}

/// The iteration count a heat map's hottest colour stands for: the method's loop budget with
/// these parameters (so maps of one method compare across views), at least 1.
pub fn loop_scale(method: ShadingMethod, params: &ParallaxParams) -> u32 {
    let row = relief_render::method::spec(method);
    (row.loop_bound(params) + row.refine_steps(params)).max(1)
}

/// Loop iterations per pixel as a colour ramp (black → blue → green → yellow → white at
/// `scale` and above); uncovered pixels are a dark grey, and an 8-pixel legend runs along the
/// bottom from 0 to `scale`.
pub fn heat_map(steps: &[Option<u32>], size: (u32, u32), scale: u32) -> image::RgbImage {
    const RAMP: [[f32; 3]; 5] = [
        [0.0, 0.0, 0.0],
        [0.1, 0.2, 0.9],
        [0.1, 0.8, 0.3],
        [0.95, 0.9, 0.1],
        [1.0, 1.0, 1.0],
    ];
    let colour = |t: f32| {
        let x = t.clamp(0.0, 1.0) * (RAMP.len() - 1) as f32;
        let i = (x.floor() as usize).min(RAMP.len() - 2);
        let f = x - i as f32;
        let c: [u8; 3] =
            std::array::from_fn(|k| ((RAMP[i][k] * (1.0 - f) + RAMP[i + 1][k] * f) * 255.0) as u8);
        image::Rgb(c)
    };
    let (width, height) = size;
    image::RgbImage::from_fn(width, height, |x, y| {
        if y + 8 >= height {
            return colour(x as f32 / width.max(1) as f32);
        }
        match steps.get((y * width + x) as usize).copied().flatten() {
            Some(n) => colour(n as f32 / scale as f32),
            None => image::Rgb([40, 40, 44]),
        }
    })
}

#[cfg(test)]
mod heat_tests {
    use super::*;

    #[test]
    fn the_heat_map_runs_from_black_to_white_over_the_loop_budget() {
        let steps = [Some(0), Some(16), Some(99), None];
        let image = heat_map(&steps, (4, 9), 16);
        assert_eq!(image.get_pixel(0, 0).0, [0, 0, 0]);
        assert_eq!(image.get_pixel(1, 0).0, [255, 255, 255]);
        // Above the budget saturates; uncovered pixels are grey.
        assert_eq!(image.get_pixel(2, 0).0, [255, 255, 255]);
        assert_eq!(image.get_pixel(3, 0).0, [40, 40, 44]);
        // The legend's left end is the coolest colour.
        assert_eq!(image.get_pixel(0, 8).0, [0, 0, 0]);
        let params = ParallaxParams::default();
        assert_eq!(loop_scale(ShadingMethod::Occlusion, &params), 33);
        assert_eq!(loop_scale(ShadingMethod::ConeRelief, &params), 38);
        assert_eq!(loop_scale(ShadingMethod::Flat, &params), 1);
    }
}
