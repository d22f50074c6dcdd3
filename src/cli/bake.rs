//! `relief bake-normal` and `relief gen-assets`: owned by the relief-material work.
use std::path::Path;

use anyhow::Context as _;
use clap::Args;
use relief_material::bake::normal_from_height;
use relief_material::procedural::{rock_albedo, rock_height};
use relief_material::{HeightConvention, HeightField, ParallaxParams, decode_image};

/// Arguments of `relief bake-normal`.
#[derive(Args)]
pub struct BakeNormalArgs {
    /// The height map (white = high), 8- or 16-bit greyscale.
    pub height: std::path::PathBuf,
    /// Where to write the normal map (PNG).
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// Relief depth of a full black-to-white step, in units of the texture's width (the same
    /// quantity as the parallax scale s when the texture covers the UV square once).
    #[arg(long, default_value_t = DEFAULT_STRENGTH, allow_negative_numbers = true)]
    pub strength: f32,
    /// The input is a depth map (white = deep): it is inverted before baking.
    #[arg(long)]
    pub depth: bool,
    /// Treat the height map as not tileable: one-sided differences at the edges instead of
    /// wrapping around.
    #[arg(long)]
    pub no_wrap: bool,
}

/// Arguments of `relief gen-assets`.
#[derive(Args)]
pub struct GenAssetsArgs {
    /// Output folder.
    #[arg(long, default_value = "assets")]
    pub out: std::path::PathBuf,
    /// Width and height of the generated textures, in texels.
    #[arg(long, default_value_t = 1024)]
    pub size: u32,
    /// Seed of the procedural rock.
    #[arg(long, default_value_t = 7)]
    pub seed: u32,
    /// Strength of the baked normal map (see `bake-normal --strength`).
    #[arg(long, default_value_t = DEFAULT_STRENGTH, allow_negative_numbers = true)]
    pub strength: f32,
}

/// The default baking strength: a relief as deep as the default parallax scale, so the normal map
/// and the parallax offset describe the same surface.
const DEFAULT_STRENGTH: f32 = ParallaxParams::DEFAULT_SCALE;

fn save(image: impl Into<image::DynamicImage>, path: &Path) -> anyhow::Result<()> {
    super::output::save_image(&image.into(), path, image::ImageFormat::Png)
}

/// The largest `--strength`: a relief 100 texture widths deep is already a wall of normals.
const MAX_STRENGTH: f32 = 100.0;
/// The largest `gen-assets --size`: 16384² 16-bit heights are half a gigabyte of texels.
const MAX_SIZE: u32 = 16_384;

/// Runs `relief bake-normal`.
pub fn run_bake_normal(args: &BakeNormalArgs) -> anyhow::Result<()> {
    super::output::checked("--strength", args.strength, 0.0..=MAX_STRENGTH)?;
    super::output::ensure_not_an_input(&args.out, &[&args.height])?;
    super::output::writable_target(&args.out)?;
    super::output::ensure_extension("--out", &args.out, "png", "a PNG")?;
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
    let height = HeightField::from_image(&image, convention);
    let normal = normal_from_height(&height, args.strength, !args.no_wrap);
    save(normal, &args.out)?;
    super::output::print(&format!(
        "{} ({}x{}) -> {} (strength {}{})\n",
        args.height.display(),
        height.width,
        height.height,
        args.out.display(),
        args.strength,
        if args.depth { ", depth inverted" } else { "" }
    ))?;
    Ok(())
}

/// Runs `relief gen-assets`.
pub fn run_gen_assets(args: &GenAssetsArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        (1..=MAX_SIZE).contains(&args.size),
        "--size must be from 1 to {MAX_SIZE} texels, not {}",
        args.size
    );
    super::output::checked("--strength", args.strength, 0.0..=MAX_STRENGTH)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let height = rock_height(args.size, args.seed);
    let height_path = args.out.join("rock_height.png");
    save(
        image::DynamicImage::ImageLuma16(height.to_luma16()),
        &height_path,
    )?;
    let normal_path = args.out.join("rock_normal.png");
    save(
        normal_from_height(&height, args.strength, true),
        &normal_path,
    )?;
    let albedo_path = args.out.join("rock_albedo.png");
    save(rock_albedo(&height, args.seed), &albedo_path)?;
    // Two synthetic height maps that stress the methods (docs/accuracy.md): thin pillars with
    // vertical walls, and a smooth sine field. 512² whatever --size: they are test patterns.
    for (name, field) in [
        (
            "pillars_height.png",
            relief_material::procedural::pillars(512, 32, args.seed),
        ),
        (
            "sine_height.png",
            relief_material::procedural::sine_field(512, 4),
        ),
    ] {
        save(
            image::DynamicImage::ImageLuma16(field.to_luma16()),
            &args.out.join(name),
        )?;
    }
    // The tutorial's cube, each face mapped to the whole texture, as an OBJ a user can edit.
    let cube_path = args.out.join("cube.obj");
    let obj = relief_mesh::shapes::cube(1.0).to_obj_string();
    super::output::write_atomic(&cube_path, |writer| {
        std::io::Write::write_all(writer, obj.as_bytes())?;
        Ok(())
    })?;
    // The cone map goes into the cache next to the height map, under the name the renderer
    // looks for, so the demo never bakes one at start-up. It is derived from the written file
    // (16-bit heights), as the renderer will derive it.
    let (_, cone_source) =
        relief_material::cone_map_for(&height_path, HeightConvention::Height, true)
            .with_context(|| format!("baking the cone map of {}", height_path.display()))?;
    let cone_path = match cone_source {
        relief_material::ConeSource::Baked(path) | relief_material::ConeSource::Cached(path) => {
            path
        }
        relief_material::ConeSource::BakedNotCached(reason) => anyhow::bail!(
            "could not write the cone map of {}: {reason}",
            height_path.display()
        ),
    };
    // Cone maps of earlier rocks (another seed, size or format version) are stale: remove them
    // so the regenerated folder holds only the one in use. Only our own naming is touched:
    // `rock_height.cone-<16 hex digits>.png`.
    for entry in std::fs::read_dir(&args.out).into_iter().flatten().flatten() {
        let name = entry.file_name();
        let stale = name.to_str().is_some_and(|name| {
            name.strip_prefix("rock_height.cone-")
                .and_then(|rest| rest.strip_suffix(".png"))
                .is_some_and(|hash| hash.len() == 16 && hash.bytes().all(|b| b.is_ascii_hexdigit()))
        }) && Some(name.as_os_str()) != cone_path.file_name();
        if stale && let Err(error) = std::fs::remove_file(entry.path()) {
            log::warn!("could not remove stale {}: {error}", entry.path().display());
        }
    }
    for path in [
        &height_path,
        &normal_path,
        &albedo_path,
        &cube_path,
        &cone_path,
    ] {
        super::output::print(&format!("wrote {}\n", path.display()))?;
    }
    Ok(())
}
