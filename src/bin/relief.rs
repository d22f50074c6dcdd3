//! The `relief` command line: inspect meshes, bake normal maps, regenerate the bundled assets.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "relief",
    version,
    about = "Inspect meshes and bake surface-detail textures"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Load an OBJ file and print its mesh report (counts, materials, hard cases found).
    Inspect(relief::cli::inspect::InspectArgs),
    /// Derive a tangent-space normal map (OpenGL convention, +Y up) from a height map.
    BakeNormal(relief::cli::bake::BakeNormalArgs),
    /// Regenerate the procedural assets under `assets/` (rock height, normal and albedo, cube OBJ).
    GenAssets(relief::cli::bake::GenAssetsArgs),
}

fn main() -> anyhow::Result<()> {
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or("warn")).init();
    match Cli::parse().command {
        Command::Inspect(args) => relief::cli::inspect::run(&args),
        Command::BakeNormal(args) => relief::cli::bake::run_bake_normal(&args),
        Command::GenAssets(args) => relief::cli::bake::run_gen_assets(&args),
    }
}
