//! Shared test plumbing: the GPU (or a clear skip), the demo app, reference-image checks.

use std::path::{Path, PathBuf};

use relief::app::scenes::DemoAssets;
use relief::app::{App, load_keymap};
use relief::material::{HeightField, MaterialTextures, TextureImage};
use relief::render::{GpuContext, OFFSCREEN_FORMAT, Pixels};

/// True when running under CI, where a missing tool is a failure rather than a skip.
pub fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|value| value == "true")
}

/// Reports a missing system tool: fails under CI, otherwise explains and lets the test skip.
pub fn missing_tool(what: &str, install: &str) {
    assert!(!in_ci(), "{what} is missing; CI must install it: {install}");
    eprintln!("SKIPPED: {what} is missing; install it with `{install}` to run this test");
}

/// A GPU context, or `None` (after [`missing_tool`]) when no adapter exists.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::headless() {
        Ok(gpu) => Some(gpu),
        Err(error) => {
            missing_tool(
                &format!("a wgpu adapter ({error})"),
                "apt-get install -y mesa-vulkan-drivers",
            );
            None
        }
    }
}

/// The cube probes' frame: `draws` seen from `eye` towards the origin, lit by a point light at
/// (3, 3, 3), the single view.
pub fn cube_scene(
    eye: glam::Vec3,
    draws: Vec<relief::render::DrawItem>,
    clear_color: [f64; 3],
) -> relief::render::FrameScene {
    use relief::render::{Camera, FrameScene, LightKind, PointLight};
    FrameScene {
        camera: Camera {
            eye,
            target: glam::Vec3::ZERO,
            fov_y: 0.9,
            near: 0.05,
            far: 20.0,
        },
        light: PointLight {
            position: glam::Vec3::splat(3.0),
            color: glam::Vec3::ONE,
            ambient: 0.1,
            kind: LightKind::Point,
        },
        draws,
        clear_color,
        view: relief_render::views::ViewMode::Single,
    }
}

/// Draws `scene` with `renderer` into `target`.
pub fn render_into(
    renderer: &mut relief::render::Renderer,
    gpu: &GpuContext,
    scene: &relief::render::FrameScene,
    target: &relief::render::OffscreenTarget,
) -> relief::render::FrameReport {
    renderer
        .render(
            gpu,
            scene,
            relief::render::FrameTarget {
                view: &target.view,
                size: target.size,
            },
            None,
        )
        .expect("renders")
}

/// An app with an empty world drawing offscreen on `gpu`.
pub fn app_on(gpu: GpuContext) -> App {
    let keymap = load_keymap(None).expect("the bundled key map parses");
    App::new(gpu, OFFSCREEN_FORMAT, keymap).expect("app starts")
}

/// An app with an empty world, or `None` without a GPU.
pub fn empty_app() -> Option<App> {
    Some(app_on(gpu()?))
}

/// An app drawing the demo rock cube offscreen, or `None` without a GPU.
pub fn demo_app() -> Option<App> {
    let mut app = empty_app()?;
    app.load_demo_cube(&repo_assets())
        .expect("bundled assets load");
    Some(app)
}

/// A small image of one colour.
pub fn solid(rgb: [u8; 3]) -> image::DynamicImage {
    image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(4, 4, image::Rgb(rgb)))
}

/// Material textures from in-memory images; absent normal or height maps stay absent.
pub fn textures(
    albedo: &image::DynamicImage,
    normal: Option<&image::DynamicImage>,
    height: Option<&HeightField>,
) -> MaterialTextures {
    MaterialTextures::from_images(
        "test material",
        [
            Some(TextureImage::albedo_from_image(albedo)),
            normal
                .map(|image| TextureImage::normal_from_image(image).expect("a colour normal map")),
            height.map(TextureImage::from_height_field),
        ],
    )
}

/// Mean absolute difference per channel (0–255) between two same-sized images.
pub fn mean_abs_diff(a: &Pixels, b: &Pixels) -> f64 {
    assert_eq!(
        (a.width, a.height),
        (b.width, b.height),
        "images differ in size"
    );
    let total: u64 = a
        .rgba
        .iter()
        .zip(&b.rgba)
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    total as f64 / a.rgba.len() as f64
}

fn rgb(pixels: &Pixels) -> Vec<u8> {
    pixels
        .rgba
        .chunks_exact(4)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect()
}

/// FLIP error statistics of `test` against `reference`: (mean, 99th percentile).
pub fn flip_error(reference: &Pixels, test: &Pixels) -> (f32, f32) {
    let reference_image =
        nv_flip::FlipImageRgb8::with_data(reference.width, reference.height, &rgb(reference));
    let test_image = nv_flip::FlipImageRgb8::with_data(test.width, test.height, &rgb(test));
    let error = nv_flip::flip(
        reference_image,
        test_image,
        nv_flip::DEFAULT_PIXELS_PER_DEGREE,
    );
    let mut pool = nv_flip::FlipPool::from_image(&error);
    (pool.mean(), pool.get_percentile(0.99, false))
}

fn output_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("image-tests");
    std::fs::create_dir_all(&dir).expect("test output folder");
    dir
}

fn save(pixels: &Pixels, path: &Path) {
    image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba.clone())
        .expect("pixel buffer matches its size")
        .save(path)
        .expect("writing a test image");
}

fn load(path: &Path) -> Option<Pixels> {
    let image = image::open(path).ok()?.to_rgba8();
    Some(Pixels {
        width: image.width(),
        height: image.height(),
        rgba: image.into_raw(),
    })
}

/// Compares `actual` with `tests/reference/<name>.png` by FLIP.
///
/// A missing or mismatched reference fails; it is never recreated silently. To accept new
/// output on purpose, run with `RELIEF_BLESS=1`, look at the images, and commit them.
/// On failure `<name>-actual.png` and `<name>-difference.png` are written for inspection.
pub fn assert_matches_reference(name: &str, actual: &Pixels, max_mean: f32, max_p99: f32) {
    let reference_path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/reference")
        .join(format!("{name}.png"));
    if std::env::var("RELIEF_BLESS").is_ok_and(|v| v == "1") {
        save(actual, &reference_path);
        eprintln!("blessed {}", reference_path.display());
        return;
    }
    let actual_path = output_dir().join(format!("{name}-actual.png"));
    let Some(reference) = load(&reference_path) else {
        save(actual, &actual_path);
        panic!(
            "reference image {} is missing; the output is at {} (re-run with RELIEF_BLESS=1 to accept it)",
            reference_path.display(),
            actual_path.display()
        );
    };
    assert_eq!(
        (reference.width, reference.height),
        (actual.width, actual.height),
        "{name}: size differs from {}",
        reference_path.display()
    );
    let (mean, p99) = flip_error(&reference, actual);
    if mean > max_mean || p99 > max_p99 {
        save(actual, &actual_path);
        let error_map: Vec<u8> = {
            let reference_image = nv_flip::FlipImageRgb8::with_data(
                reference.width,
                reference.height,
                &rgb(&reference),
            );
            let test_image =
                nv_flip::FlipImageRgb8::with_data(actual.width, actual.height, &rgb(actual));
            nv_flip::flip(
                reference_image,
                test_image,
                nv_flip::DEFAULT_PIXELS_PER_DEGREE,
            )
            .apply_color_lut(&nv_flip::magma_lut())
            .to_vec()
        };
        let difference_path = output_dir().join(format!("{name}-difference.png"));
        image::RgbImage::from_raw(actual.width, actual.height, error_map)
            .expect("error map size")
            .save(&difference_path)
            .expect("writing the difference image");
        panic!(
            "{name}: FLIP mean {mean:.4} (limit {max_mean}), 99th percentile {p99:.4} (limit {max_p99}); see {} and {}",
            actual_path.display(),
            difference_path.display()
        );
    }
}

/// Brightness at the centre of a 2×2 plane with a constant normal map `encoded`, placed by
/// `transform`, seen from above and lit by a low light at `light_angle` around it
/// (0 = +Z, π/2 = +X, π = −Z).
pub fn tilted_plane_centre(
    encoded: [u8; 3],
    light_angle: f32,
    transform: relief::app::Transform,
) -> Option<u8> {
    let mut app = empty_app()?;
    let textures = textures(&solid([200; 3]), Some(&solid(encoded)), None);
    app.spawn_surface(&relief::mesh::shapes::plane(2.0), textures, transform);
    app.set_camera(relief::app::OrbitCamera {
        target: glam::Vec3::ZERO,
        distance: 3.0,
        yaw: 0.0,
        pitch: 1.5,
        fov_y: 0.6,
    });
    app.settings.light_angle = light_angle;
    app.settings.light_radius = 3.0;
    app.settings.light_height = 1.0;
    app.set_method(relief::material::ShadingMethod::NormalMapped);
    app.update(0.0);
    let target = relief::render::OffscreenTarget::new(&app.gpu, 33, 33).expect("offscreen target");
    let pixels = relief::app::headless::render_to_pixels(&mut app, &target)
        .expect("renders")
        .0;
    Some(pixels.rgba[((16 * 33 + 16) * 4) as usize])
}

/// A fresh, empty folder for one test under the target's temp dir.
pub fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Runs `command` (stdout discarded) and returns its status and stderr, failing the test if it
/// is still running after `seconds`: a hang guard for inputs that once blocked forever.
pub fn finish_within(
    mut command: std::process::Command,
    seconds: u64,
    what: &str,
) -> (std::process::ExitStatus, String) {
    let mut child = command
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("the command starts");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(seconds);
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if std::time::Instant::now() > deadline {
            let _ = child.kill();
            panic!("{what}: still running after {seconds} s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    let mut stderr = String::new();
    std::io::Read::read_to_string(&mut child.stderr.take().expect("stderr"), &mut stderr)
        .expect("stderr");
    (status, stderr)
}

/// The bundled rock cube drawn by a probe renderer (what each pixel's method computed: UV,
/// height estimate, coverage and light), for tests of outlines and coverage.
pub struct CubeProbe {
    /// The device it draws on.
    pub gpu: GpuContext,
    /// Its renderer (a test may switch the shading path).
    pub renderer: relief::render::Renderer,
    mesh: relief::render::MeshId,
    material: relief::render::MaterialId,
    target: std::rc::Rc<relief::render::OffscreenTarget>,
    /// Image side in pixels.
    pub size: u32,
    /// Where the camera sits (looking at the cube's centre).
    pub eye: glam::Vec3,
    /// What the last [`render`](Self::render) ran.
    pub report: relief::render::FrameReport,
}

impl CubeProbe {
    /// A `size²` probe of the rock cube with `params`; `None` without a GPU.
    pub fn new(params: relief::material::ParallaxParams, size: u32) -> Option<Self> {
        use relief::render::{OffscreenTarget, PROBE_FORMAT, Renderer};
        let gpu = gpu()?;
        let mut renderer = Renderer::new_probe(&gpu).expect("probe renderer");
        let assets = repo_assets();
        let mesh = renderer.add_mesh(&gpu, &assets.cube_mesh().expect("cube"));
        let textures = relief::material::MaterialTextures::load(&assets.rock_material(), "rock")
            .expect("rock");
        let material = renderer.add_material_textures(
            &gpu,
            textures,
            params,
            relief::render::Specular::default(),
        );
        let target = std::rc::Rc::new(
            OffscreenTarget::with_format(&gpu, size, size, PROBE_FORMAT).expect("target"),
        );
        Some(Self {
            gpu,
            renderer,
            mesh,
            material,
            target,
            size,
            eye: glam::Vec3::new(1.4, 1.1, 1.7),
            report: relief::render::FrameReport::default(),
        })
    }

    /// The probe texels of the cube drawn with `method` and `effects`.
    pub fn render(
        &mut self,
        method: relief::material::ShadingMethod,
        effects: relief::material::Effects,
    ) -> Vec<[f32; 4]> {
        let target = std::rc::Rc::clone(&self.target);
        self.render_into(&target, method, effects)
    }

    /// [`render`](Self::render) into `target` (a probe-format target of the same size).
    pub fn render_into(
        &mut self,
        target: &relief::render::OffscreenTarget,
        method: relief::material::ShadingMethod,
        effects: relief::material::Effects,
    ) -> Vec<[f32; 4]> {
        self.renderer
            .set_effects(self.material, effects)
            .expect("material exists");
        let draw = relief::render::DrawItem {
            mesh: self.mesh,
            material: self.material,
            submesh: None,
            transform: glam::Mat4::IDENTITY,
            method,
        };
        let scene = cube_scene(self.eye, vec![draw], [0.0; 3]);
        self.report = render_into(&mut self.renderer, &self.gpu, &scene, target);
        target.read_rgba32f(&self.gpu).expect("reads back")
    }

    /// The pipeline variants compiled so far.
    pub fn compiled(&self) -> Vec<relief::render::VariantKey> {
        self.renderer.compiled_variants()
    }

    /// Which pixels `texels` cover.
    pub fn coverage(texels: &[[f32; 4]]) -> Vec<bool> {
        texels.iter().map(|t| t[3] > 0.0).collect()
    }
}

/// This checkout's `assets/` folder (tests run from the checkout; installed programs find theirs
/// with `DemoAssets::locate`).
pub fn repo_assets() -> DemoAssets {
    DemoAssets {
        dir: std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/assets")),
    }
}

/// Makes a FIFO at `path` (reading one blocks until a writer comes: the inputs that once hung).
#[cfg(unix)]
pub fn mkfifo(path: &std::path::Path) {
    let made = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .expect("mkfifo runs");
    assert!(made.success(), "mkfifo {}", path.display());
}
