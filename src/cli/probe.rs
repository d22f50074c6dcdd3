//! `relief probe`: the flags, their checks, and the files the lab's probe is written to (the
//! OpenEXR image, its setup as JSON, the lit image and the heat map of loop iterations).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use relief_lab::probe::{
    ProbeImage, ProbeMaterial, ProbeView, Prober, StepStats, heat_map, loop_scale,
};
use relief_material::{Effects, HeightConvention, ParallaxParams, ShadingMethod};
use relief_render::GpuContext;

use super::output;

/// Arguments of `relief probe`.
#[derive(clap::Args, Debug)]
pub struct ProbeArgs {
    /// The height map (white = high), 8- or 16-bit greyscale.
    #[arg(long)]
    pub height: PathBuf,
    /// Its tangent-space normal map (OpenGL convention); baked from the heights when absent.
    #[arg(long)]
    pub normal: Option<PathBuf>,
    /// An albedo for the lit image (default: a UV checker of 8 × 8 squares).
    #[arg(long)]
    pub albedo: Option<PathBuf>,
    /// The map is a depth map (white = deep, like Bevy's `cube_depth.png`): height = 1 − depth.
    #[arg(long)]
    pub depth: bool,
    /// The method, by id (the method table; `relief methods` explains each).
    #[arg(long, value_parser = super::method_parser())]
    pub method: ShadingMethod,
    /// The method's maximum layer count.
    #[arg(long, default_value_t = 32)]
    pub steps: u32,
    /// Binary refinement steps (relief mapping).
    #[arg(long, default_value_t = ParallaxParams::DEFAULT_REFINE_STEPS)]
    pub refine: u32,
    /// Relief depth s in UV units.
    #[arg(long, allow_negative_numbers = true)]
    pub scale: f32,
    /// Height of h = 0 in UV units (default −s: the face is the top of the relief).
    #[arg(long, allow_negative_numbers = true)]
    pub bias: Option<f32>,
    /// Degrees above the face (90 = straight down).
    #[arg(long, allow_negative_numbers = true)]
    pub elevation: f32,
    /// Degrees around the face normal.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub azimuth: f32,
    /// Image size, WIDTHxHEIGHT.
    #[arg(long, default_value = "512x512", value_parser = super::parse_size)]
    pub size: (u32, u32),
    /// Vertical field of view in degrees.
    #[arg(long, default_value_t = 30.0)]
    pub fov: f32,
    /// Camera distance from the face centre (default: the face fills the frame from above).
    #[arg(long)]
    pub distance: Option<f32>,
    /// Where to write the probe (RGBA 32-bit float OpenEXR); PATH.json is written beside it.
    #[arg(long)]
    pub out: PathBuf,
    /// Also write the lit image of the same view.
    #[arg(long)]
    pub shaded: Option<PathBuf>,
    /// Cone steps of the cone methods.
    #[arg(long, default_value_t = ParallaxParams::DEFAULT_CONE_STEPS)]
    pub cone_steps: u32,
    /// Self-shadowing: the probe's alpha becomes 0.5 + 0.5 · light visibility.
    #[arg(long)]
    pub shadow: bool,
    /// Self-shadow samples.
    #[arg(long, default_value_t = ParallaxParams::DEFAULT_SHADOW_STEPS)]
    pub shadow_steps: u32,
    /// Silhouettes: pixels whose marched UV leaves the face are not covered.
    #[arg(long)]
    pub silhouette: bool,
    /// The light's direction as ELEVATION,AZIMUTH in degrees (a distant light); default: above
    /// and behind the camera.
    #[arg(long, value_parser = parse_direction, allow_negative_numbers = true)]
    pub light: Option<(f32, f32)>,
    /// Also write a heat map of each pixel's loop iterations (PNG; the legend along the bottom runs
    /// from 0 to the method's loop budget).
    #[arg(long)]
    pub heat: Option<PathBuf>,
    /// The shading path (`auto` measures both once on this adapter).
    #[arg(long, default_value = "forward", value_parser = super::path_parser())]
    pub path: relief_render::path_choice::PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = super::ATTRIBUTES_HELP)]
    pub attributes: relief_render::compute_path::Attributes,
}

fn parse_direction(text: &str) -> Result<(f32, f32), String> {
    let (e, a) = text
        .split_once(',')
        .ok_or_else(|| format!("expected ELEVATION,AZIMUTH in degrees, not `{text}`"))?;
    let parse = |part: &str| -> Result<f32, String> {
        part.trim()
            .parse::<f32>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| format!("`{part}` is not a finite number of degrees"))
    };
    Ok((parse(e)?, parse(a)?))
}

/// Refuses flags outside what the shaders and the camera take, naming the flag.
fn validate(args: &ProbeArgs) -> anyhow::Result<()> {
    for (name, value) in [
        ("--scale", args.scale),
        ("--elevation", args.elevation),
        ("--azimuth", args.azimuth),
        ("--fov", args.fov),
    ] {
        anyhow::ensure!(
            value.is_finite(),
            "{name} must be a finite number, not {value}"
        );
    }
    anyhow::ensure!(
        args.fov > 0.0 && args.fov < 180.0,
        "--fov must lie between 0 and 180 degrees, not {}",
        args.fov
    );
    if let Some(bias) = args.bias {
        anyhow::ensure!(
            bias.is_finite(),
            "--bias must be a finite number, not {bias}"
        );
    }
    anyhow::ensure!(
        (1..=relief_render::uniforms::MAX_LAYERS).contains(&args.steps),
        "--steps must be from 1 to {} (the shader's loop bound), not {}",
        relief_render::uniforms::MAX_LAYERS,
        args.steps
    );
    anyhow::ensure!(
        args.refine <= relief_render::uniforms::MAX_REFINE_STEPS,
        "--refine must be at most {}, not {}",
        relief_render::uniforms::MAX_REFINE_STEPS,
        args.refine
    );
    if let Some(distance) = args.distance {
        output::checked("--distance", distance, 1e-3..=1e6)?;
    }
    // Above the face from 0° (grazing) to 90° (straight down); below it down to −90° (the
    // back-facing views the grazing tests take).
    output::checked("--elevation", args.elevation, -90.0..=90.0)?;
    for (name, value, max) in [
        (
            "--cone-steps",
            args.cone_steps,
            relief_render::uniforms::MAX_CONE_STEPS,
        ),
        (
            "--shadow-steps",
            args.shadow_steps,
            relief_render::uniforms::MAX_SHADOW_STEPS,
        ),
    ] {
        anyhow::ensure!(
            (1..=max).contains(&value),
            "{name} must be from 1 to {max} (the shader's loop bound), not {value}"
        );
    }
    Ok(())
}

/// Runs `relief probe`.
pub fn run(args: &ProbeArgs) -> anyhow::Result<()> {
    validate(args)?;
    let json = args.out.with_extension("json");
    let mut inputs: Vec<&Path> = vec![&args.height];
    inputs.extend(args.normal.as_deref());
    inputs.extend(args.albedo.as_deref());
    let outputs: Vec<&Path> = [
        Some(args.out.as_path()),
        Some(json.as_path()),
        args.shaded.as_deref(),
        args.heat.as_deref(),
    ]
    .into_iter()
    .flatten()
    .collect();
    output::ensure_distinct(&outputs)?;
    for file in &outputs {
        output::ensure_not_an_input(file, &inputs)?;
        output::writable_target(file)?;
    }
    let convention = if args.depth {
        HeightConvention::Depth
    } else {
        HeightConvention::Height
    };
    let material = ProbeMaterial::load_with_albedo(
        &args.height,
        args.normal.as_deref(),
        args.albedo.as_deref(),
        args.scale,
        convention,
    )
    .with_context(|| format!("reading {}", args.height.display()))?;
    let gpu = GpuContext::headless()?;
    let path = args.path.resolve(&gpu, args.size)?;
    let mut prober = Prober::new(gpu, material)?;
    let mut params = ParallaxParams::with_scale_bias(args.scale, args.bias.unwrap_or(-args.scale))
        .with_steps(args.steps);
    params.refine_steps = args.refine;
    params.cone_steps = args.cone_steps;
    params.shadow_steps = args.shadow_steps;
    let view = ProbeView {
        method: args.method,
        params,
        elevation: args.elevation,
        azimuth: args.azimuth,
        size: args.size,
        fov: args.fov,
        distance: args.distance,
        effects: Effects {
            self_shadow: args.shadow,
            silhouette: args.silhouette,
            depth_offset: false,
        },
        light: args.light,
        path: path.path_of(args.method),
        attributes: path.attributes_or(args.attributes),
        raster: Default::default(),
    };
    let probe = prober.probe(&view)?;
    if let Some(parent) = args.out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .with_context(|| format!("creating {}", parent.display()))?;
    }
    write_exr(&probe, &args.out)?;
    write_json(&probe, &json)?;
    let covered = probe.texels.iter().filter(|t| t[3] > 0.0).count();
    output::print(&format!(
        "{} at {}° elevation: {covered} of {} pixels covered; {} and {}{}\n",
        args.method.id(),
        args.elevation,
        probe.texels.len(),
        args.out.display(),
        json.display(),
        probe.setup.gpu_ms.map_or_else(String::new, |ms| format!(
            "; shading pass {ms:.3} ms on {}",
            probe.setup.adapter
        )),
    ))?;
    if let Some(path) = &args.shaded {
        let pixels = prober.shaded(&view)?;
        let image = image::RgbaImage::from_raw(pixels.width, pixels.height, pixels.rgba)
            .context("the lit image does not match its size")?;
        output::save_image(&image.into(), path, image::ImageFormat::Png)?;
        output::print(&format!("lit image: {}\n", path.display()))?;
    }
    if let Some(path) = &args.heat {
        let steps = prober.steps(&view)?;
        let stats = StepStats::of(&steps);
        let image = heat_map(&steps, view.size, loop_scale(view.method, &view.params));
        output::save_image(&image.into(), path, image::ImageFormat::Png)?;
        output::print(&format!(
            "heat map of loop iterations: {}{}\n",
            path.display(),
            stats.map_or_else(String::new, |s| format!(
                " (mean {:.1}, p95 {}, max {} of {} pixels)",
                s.mean, s.p95, s.max, s.count
            ))
        ))?;
    }
    Ok(())
}

/// Writes `probe` as an RGBA 32-bit float OpenEXR file.
pub fn write_exr(probe: &ProbeImage, path: &Path) -> anyhow::Result<()> {
    let image = probe
        .exr_image()
        .context("probe texels do not match the image size")?;
    output::save_image(
        &image::DynamicImage::ImageRgba32F(image),
        path,
        image::ImageFormat::OpenExr,
    )
}

/// Writes `probe`'s setup as JSON.
pub fn write_json(probe: &ProbeImage, path: &Path) -> anyhow::Result<()> {
    let text = probe.setup_json()?;
    output::write_atomic(path, |writer| {
        std::io::Write::write_all(writer, text.as_bytes())?;
        Ok(())
    })
}
