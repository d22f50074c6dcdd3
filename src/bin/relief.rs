//! The `relief` command line: inspect meshes, bake normal maps, regenerate the bundled assets.

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "relief",
    version,
    about = "Inspect meshes, bake surface-detail textures, probe and compare shading methods"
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
    /// Bake the relaxed cone map (cone-step mapping) of a height map into a 16-bit PNG.
    BakeCone(relief::cli::cone::BakeConeArgs),
    /// Regenerate the procedural assets under `assets/` (rock height, normal and albedo, cube OBJ).
    GenAssets(relief::cli::bake::GenAssetsArgs),
    /// Render one square face with one method and write what it computed per pixel (UV, height
    /// estimate, coverage) as OpenEXR, with the view's setup as JSON.
    Probe(Box<relief::cli::probe::ProbeArgs>),
    /// Sweep methods × steps × elevations × height maps: GPU time beside the error against the
    /// reference; writes results.csv, results.json, report.md and Pareto plots.
    Bench(Box<relief::cli::bench::BenchArgs>),
    /// List the shading methods (the method table).
    Methods(relief::cli::methods::MethodsArgs),
    /// Open a scene file or an OBJ in the window (orbit camera, overlay, method keys).
    View(relief::cli::view::ViewArgs),
    /// Show what the renderer builds and runs for a scene: the shading path and why, passes,
    /// pipeline variants, textures and transient targets with their GPU memory.
    Plan(relief::cli::plan::PlanArgs),
    /// Render a scene file (or an OBJ) headless: DIR/frame.png and DIR/frame.json with the
    /// passes, pipeline variants, draws and GPU time per pass.
    Render(relief::cli::render::RenderArgs),
    /// CPU time per frame (extract, prepare, record) and draw calls for fields of 100, 1,000 and
    /// 10,000 cubes with mixed methods.
    BenchScene(relief::cli::bench_scene::BenchSceneArgs),
    /// Draw a mixed scene for many frames headless, switching methods every few frames, and
    /// report resident memory and GPU allocations after the warm-up and at the end.
    Soak(relief::cli::soak::SoakArgs),
}

/// Warnings by default, relief's one-line notices about what it generates or measures, and not
/// the GL backend's EGL probe, which reports an error on every machine without a GL driver while
/// the Vulkan adapter serves (a GL failure that matters surfaces as relief's own "no adapter"
/// error; `RUST_LOG=wgpu_hal=warn` shows the probe's).
const DEFAULT_LOG: &str =
    "warn,relief_app::device_table=info,relief_app::assets=info,wgpu_hal::gles::egl=off";

fn main() -> std::process::ExitCode {
    relief::cli::runtime::ensure_private_runtime_dir();
    env_logger::Builder::from_env(env_logger::Env::default().default_filter_or(DEFAULT_LOG)).init();
    match run(Cli::parse().command) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        // The reader of our output went away (`relief inspect big.obj | head -1`): stop quietly.
        Err(error) if relief::cli::output::is_broken_pipe(&error) => {
            std::process::ExitCode::SUCCESS
        }
        Err(error) => {
            eprintln!("Error: {error:#}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Inspect(args) => relief::cli::inspect::run(&args),
        Command::BakeNormal(args) => relief::cli::bake::run_bake_normal(&args),
        Command::BakeCone(args) => relief::cli::cone::run(&args),
        Command::GenAssets(args) => relief::cli::bake::run_gen_assets(&args),
        Command::Probe(args) => relief::cli::probe::run(&args),
        Command::Bench(args) => relief::cli::bench::run(&args),
        Command::Methods(args) => relief::cli::methods::run(&args),
        Command::Plan(args) => relief::cli::plan::run(&args),
        Command::View(args) => relief::cli::view::run(&args),
        Command::Render(args) => relief::cli::render::run(&args),
        Command::BenchScene(args) => relief::cli::bench_scene::run(&args),
        Command::Soak(args) => relief::cli::soak::run(&args),
    }
}
