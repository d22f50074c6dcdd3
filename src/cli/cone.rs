//! `relief bake-cone`: bakes the relaxed cone map of a height map (`relief_material::cone`) into
//! a 16-bit PNG and summarises it.
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context as _;
use clap::Args;
use relief_material::cone::bake;
use relief_material::{HeightConvention, HeightField, ParallaxParams, decode_image};

/// Arguments of `relief bake-cone`.
#[derive(Args)]
pub struct BakeConeArgs {
    /// The height map (white = high), 8- or 16-bit greyscale.
    pub height: PathBuf,
    /// Where to write the cone map (16-bit greyscale PNG).
    #[arg(long)]
    pub out: PathBuf,
    /// Relief depth s, in UV units, used only for the summary's cone angle: the map itself holds
    /// ratios per unit height, which a relief of depth s divides by s.
    #[arg(long, default_value_t = ParallaxParams::DEFAULT_SCALE, allow_negative_numbers = true)]
    pub scale: f32,
    /// The input is a depth map (white = deep): it is inverted before baking.
    #[arg(long)]
    pub depth: bool,
    /// Treat the height map as not tileable: its surface is clamped at the edges, and only the
    /// map itself constrains a cone.
    #[arg(long)]
    pub no_wrap: bool,
}

/// Runs `relief bake-cone`.
pub fn run(args: &BakeConeArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.scale.is_finite() && args.scale > 0.0,
        "--scale must be a finite number greater than 0, not {}",
        args.scale
    );
    super::output::ensure_not_an_input(&args.out, &[&args.height])?;
    super::output::writable_target(&args.out)?;
    super::output::ensure_extension("--out", &args.out, "png", "a 16-bit PNG")?;
    let image = decode_image(&args.height)
        .with_context(|| format!("reading height map {}", args.height.display()))?;
    if image.color().has_color() {
        log::warn!(
            "{} is not greyscale; using its luminance as height",
            args.height.display()
        );
    }
    let convention = if args.depth {
        HeightConvention::Depth
    } else {
        HeightConvention::Height
    };
    let field = HeightField::from_image(&image, convention);
    let wrap = !args.no_wrap;
    let start = Instant::now();
    // What the file holds: every ratio rounded down to its 16-bit code.
    let map = bake(&field, wrap).quantized();
    let elapsed = start.elapsed();
    super::output::save_image(
        &image::DynamicImage::ImageLuma16(map.to_luma16()),
        &args.out,
        image::ImageFormat::Png,
    )?;
    let stats = map.stats();
    let half_angle = (f64::from(stats.median) / f64::from(args.scale))
        .atan()
        .to_degrees();
    super::output::print(&format!(
        "{} ({}x{}, {}{}) -> {}\n\
         baked in {:.2} s on the CPU\n\
         cone ratio (UV per unit height): min {:.5}, median {:.5}, mean {:.5}\n\
         median cone half-angle at relief depth {}: {half_angle:.1} degrees\n",
        args.height.display(),
        field.width,
        field.height,
        if wrap { "tileable" } else { "not tileable" },
        if args.depth { ", depth inverted" } else { "" },
        args.out.display(),
        elapsed.as_secs_f64(),
        stats.min,
        stats.median,
        stats.mean,
        args.scale,
    ))?;
    Ok(())
}
