//! `relief inspect`: owned by the relief-mesh work.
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

/// Runs `relief inspect`.
pub fn run(_args: &InspectArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet implemented")
}
