//! `relief inspect`: owned by the relief-mesh work.
use anyhow::Context;
use clap::Args;

/// Arguments of `relief inspect`.
#[derive(Args)]
pub struct InspectArgs {
    /// The OBJ file to load.
    pub file: std::path::PathBuf,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `relief inspect`: loads the OBJ (with MikkTSpace tangents) and prints its report.
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let scene = relief_mesh::load_obj(&args.file, &relief_mesh::LoadOptions::default())
        .with_context(|| format!("inspecting {}", args.file.display()))?;
    if args.json {
        let text = serde_json::to_string_pretty(&scene.report)
            .with_context(|| format!("writing the report of {} as JSON", args.file.display()))?;
        super::output::print(&format!("{text}\n"))?;
    } else {
        super::output::print(&scene.report.to_string())?;
    }
    Ok(())
}
