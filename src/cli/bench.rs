//! `relief bench`: the flags, the progress bar, and the files the lab's sweep is written to
//! (`results.csv`, `results.json`, `report.md`, the Pareto plots and the FLIP maps).

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use relief_lab::bench::{HeightSpec, Sweep, SweepOptions, measure, parse_height, plot, report};
use relief_material::{HeightConvention, ParallaxParams};
use relief_render::GpuContext;

use super::output;

/// Arguments of `relief bench`.
#[derive(clap::Args, Debug)]
pub struct BenchArgs {
    /// Methods by id, comma-separated, or `all`. The reference (the truth every error is measured
    /// against) and `normal_mapped` (the cost baseline of the report) are always added.
    #[arg(long, default_value = "all")]
    pub methods: String,
    /// Step settings: max layers of steep/occlusion/relief, cone steps of the cone methods;
    /// methods without a step count get one row [default: 4,8,16,32,64; --quick: 8,32].
    #[arg(long, value_delimiter = ',')]
    pub steps: Option<Vec<u32>>,
    /// Elevations in degrees above the face [default: 90,60,45,30,15,5; --quick: 90,45].
    // A list starting with a minus is still this flag's value (`--elevations -90,0,90`); each
    // number is then checked against the range.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub elevations: Option<Vec<f32>>,
    /// Height maps, comma-separated; append `:depth` for depth maps (white = deep).
    /// Default: the bundled rock height map.
    #[arg(long, value_delimiter = ',')]
    pub heights: Vec<String>,
    /// Relief depth s in UV units (b = −s: the face is the top of the relief).
    #[arg(long, default_value_t = ParallaxParams::DEFAULT_SCALE, allow_negative_numbers = true)]
    pub scale: f32,
    /// Image size, WIDTHxHEIGHT [default: 256x256; --quick: 128x128].
    #[arg(long, value_parser = super::parse_size)]
    pub size: Option<(u32, u32)>,
    /// Timed frames per case [default: 20; --quick: 3].
    #[arg(long)]
    pub frames: Option<u32>,
    /// Untimed frames before them [default: 3; --quick: 1].
    #[arg(long)]
    pub warmup: Option<u32>,
    /// The shading path (`auto` measures both once on this adapter).
    #[arg(long, default_value = "forward", value_parser = super::path_parser())]
    pub path: relief_render::path_choice::PathRequest,
    /// The compute path's raster attributes.
    #[arg(long, default_value = "visibility", help = super::ATTRIBUTES_HELP)]
    pub attributes: relief_render::compute_path::Attributes,
    /// Which raster writes the compute path's visibility buffer: auto (the compute raster for
    /// frames of few triangles), hardware or compute.
    #[arg(long, default_value = "auto")]
    pub raster: relief_render::compute_path::RasterChoice,
    /// A short sweep (steps 8,32; elevations 90,45; 128²; 3 frames after 1 warm-up); flags given
    /// explicitly still win.
    #[arg(long)]
    pub quick: bool,
    /// The folder the results are written to (created if missing).
    #[arg(long)]
    pub out: PathBuf,
}

impl BenchArgs {
    /// The sweep's options as the lab takes them; without `--heights`, the demo's rock height
    /// map (wherever relief finds or generates its assets).
    pub fn options(&self) -> anyhow::Result<SweepOptions> {
        let heights = if self.heights.is_empty() {
            vec![HeightSpec {
                path: relief_app::scenes::DemoAssets::locate()?
                    .dir
                    .join("rock_height.png"),
                convention: HeightConvention::Height,
            }]
        } else {
            self.heights.iter().map(|h| parse_height(h)).collect()
        };
        Ok(SweepOptions {
            methods: self.methods.clone(),
            steps: self.steps.clone(),
            elevations: self.elevations.clone(),
            heights,
            scale: self.scale,
            size: self.size,
            frames: self.frames,
            warmup: self.warmup,
            attributes: self.attributes,
            raster: self.raster,
            quick: self.quick,
        })
    }
}

/// Runs the sweep with a bar on a terminal; hidden when stderr is a file or pipe, where the
/// per-case lines are the progress.
fn measure_with_progress(
    sweep: &Sweep,
    gpu: GpuContext,
    path: &relief_render::path_choice::PathChoice,
) -> anyhow::Result<relief_lab::bench::Results> {
    let bar = indicatif::ProgressBar::new(sweep.case_count() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} cases, {elapsed} elapsed, ~{eta} left",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let results = measure(sweep, gpu, path, &mut |done| {
        // `suspend` rather than `println`: the latter is dropped when the bar is hidden.
        bar.suspend(|| eprintln!("{}", done.line()));
        bar.inc(1);
    })?;
    bar.finish_and_clear();
    Ok(results)
}

/// Runs `relief bench`.
pub fn run(args: &BenchArgs) -> anyhow::Result<()> {
    let mut sweep = Sweep::new(&args.options()?)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let inputs: Vec<&Path> = sweep.heights.iter().map(|h| h.path.as_path()).collect();
    let outputs = ["results.csv", "results.json", "report.md"].map(|n| args.out.join(n));
    for file in &outputs {
        output::ensure_not_an_input(file, &inputs)?;
    }
    let gpu = GpuContext::headless()?;
    let path = args.path.resolve(&gpu, sweep.size)?;
    sweep.attributes = path.attributes_or(sweep.attributes);
    let results = measure_with_progress(&sweep, gpu, &path)?;
    let drawn = plot::draw_all(&results).map_err(|error| {
        anyhow::anyhow!(
            "{}: {}",
            args.out.join(&error.file).display(),
            error.message
        )
    })?;
    let mut plots = Vec::new();
    for (name, image) in drawn.into_iter().chain(results.flip_maps.iter().cloned()) {
        output::save_image(
            &image::DynamicImage::ImageRgb8(image),
            &args.out.join(&name),
            image::ImageFormat::Png,
        )?;
        plots.push(name);
    }
    for (name, text) in report::files(&results, &plots)? {
        output::write_atomic(&args.out.join(name), |writer| {
            std::io::Write::write_all(writer, text.as_bytes())?;
            Ok(())
        })?;
    }
    output::print(&format!(
        "{} cases on {}: {}, {}, {}{}\n",
        results.cases.len(),
        results.machine.adapter,
        outputs[0].display(),
        outputs[1].display(),
        outputs[2].display(),
        plots
            .iter()
            .map(|p| format!(", {}", args.out.join(p).display()))
            .collect::<String>(),
    ))
}
