//! Writes the procedural rock (height, normal, albedo) to a folder, the same way
//! `relief gen-assets` does: `cargo run --release -p relief-material --example rock_preview -- OUT [SIZE] [SEED]`.

use relief_material::ParallaxParams;
use relief_material::bake::normal_from_height;
use relief_material::procedural::{rock_albedo, rock_height};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let out = std::path::PathBuf::from(args.next().unwrap_or_else(|| "rock_preview".into()));
    let size = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1024);
    let seed = args.next().map(|s| s.parse()).transpose()?.unwrap_or(7);
    std::fs::create_dir_all(&out)?;
    let height = rock_height(size, seed);
    image::DynamicImage::ImageLuma16(height.to_luma16()).save(out.join("rock_height.png"))?;
    normal_from_height(&height, ParallaxParams::DEFAULT_SCALE, true)
        .save(out.join("rock_normal.png"))?;
    rock_albedo(&height, seed).save(out.join("rock_albedo.png"))?;
    println!("wrote {}", out.display());
    Ok(())
}
