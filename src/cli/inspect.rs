//! `relief inspect`: owned by the relief-mesh work.
use anyhow::Context;
use clap::Args;

/// Arguments of `relief inspect`.
#[derive(Args)]
pub struct InspectArgs {
    /// The mesh file to load: OBJ (`.obj`) or glTF (`.gltf`, `.glb`).
    pub file: std::path::PathBuf,
    /// Print the report as JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// Runs `relief inspect`: loads the mesh file (with MikkTSpace tangents where it has none) and
/// prints its report.
pub fn run(args: &InspectArgs) -> anyhow::Result<()> {
    let bar = super::progress::LoadBar::new();
    let name = args.file.file_name().map_or_else(
        || args.file.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let scene = relief_mesh::load_mesh_file_with_progress(
        &args.file,
        &relief_mesh::LoadOptions::default(),
        &mut |p| {
            // The bar of the app's loads, without its texture and GPU parts.
            let (lo, hi) = relief_app::load::mesh_stage_span(p.stage);
            let overall = lo + (hi - lo) * p.fraction;
            let message = format!("{} {name} {:.0} %", p.stage.label(), p.fraction * 100.0);
            bar.show(overall, &message);
        },
    );
    drop(bar);
    let scene = scene.with_context(|| format!("inspecting {}", args.file.display()))?;
    if args.json {
        let text = serde_json::to_string_pretty(&scene.report)
            .with_context(|| format!("writing the report of {} as JSON", args.file.display()))?;
        super::output::print(&format!("{text}\n"))?;
    } else {
        super::output::print(&scene.report.to_string())?;
    }
    Ok(())
}
