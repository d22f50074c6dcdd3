//! Cones checked by the truth (`relief::lab::cone_check`): for each height map, how many of the
//! cone march's steps pass through the surface, found with the exact tracer's f64 walk on each
//! step — cone steps (which a correct relaxed cone never lets through) and the layer floor's
//! steps (which, like the linear search's layers, may step over a feature thinner than a layer).
//! Prints the Markdown table of docs/methods.md ("Cones checked by the exact tracer").
//!
//! `cargo run --release --example cone_check -- [--rays 4000] [--heights FILE[:depth],...]`

use std::path::PathBuf;

use clap::Parser;
use relief::lab::cone_check::check;
use relief::material::{
    HeightConvention, HeightField, ParallaxParams, load_height_map, procedural,
};

#[derive(Parser)]
struct Args {
    /// Random views per map.
    #[arg(long, default_value_t = 4000)]
    rays: usize,
    /// Further height maps; append `:depth` for depth maps (white = deep).
    #[arg(long, value_delimiter = ',')]
    heights: Vec<String>,
    /// Relief depth s (b = −s).
    #[arg(long, default_value_t = 0.04)]
    scale: f64,
}

fn main() -> anyhow::Result<()> {
    let args = Args::parse();
    let checker = HeightField::from_fn(
        64,
        64,
        |x, y| if (x / 8 + y / 8) % 2 == 0 { 1.0 } else { 0.0 },
    );
    let mut maps: Vec<(String, HeightField)> = vec![
        (
            "rock 512² (procedural)".into(),
            procedural::rock_height(512, 1),
        ),
        ("pillars 256²".into(), procedural::pillars(256, 16, 3)),
        ("sine 256²".into(), procedural::sine_field(256, 4)),
        ("checkerboard 64² (8-texel squares)".into(), checker),
    ];
    for spec in &args.heights {
        let (path, convention) = match spec.strip_suffix(":depth") {
            Some(path) => (PathBuf::from(path), HeightConvention::Depth),
            None => (PathBuf::from(spec), HeightConvention::Height),
        };
        let image = load_height_map(&path, convention)?;
        let field = image
            .height_field(0)
            .ok_or_else(|| anyhow::anyhow!("{}: not a height image", path.display()))?;
        let name = path
            .file_name()
            .map_or_else(|| spec.clone(), |n| n.to_string_lossy().into_owned());
        maps.push((name, field));
    }
    let params = ParallaxParams::default();
    println!(
        "{} random views per map (elevation 5°–80°), s = {}, {}–{} layers, {} cone steps\n",
        args.rays, args.scale, params.min_layers, params.max_layers, params.cone_steps
    );
    println!(
        "| height map | cone steps | through the surface | floor steps | through the surface | worst cone overshoot (texels) |"
    );
    println!("|---|---|---|---|---|---|");
    for (name, field) in maps {
        let cones = relief::material::cone::bake(&field, true);
        let found = check(&field, &cones, args.scale, &params, (args.rays, 7));
        println!(
            "| {name} | {} | {} | {} | {} | {:.3} |",
            found.cone_steps,
            found.cone_crossings,
            found.floor_steps,
            found.floor_crossings,
            found.worst_cone_overshoot_texels
        );
    }
    Ok(())
}
