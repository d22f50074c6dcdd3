//! `relief bake-normal` and `relief gen-assets`: owned by the relief-material work.
use clap::Args;

/// Arguments of `relief bake-normal`.
#[derive(Args)]
pub struct BakeNormalArgs {
    /// The height map (white = high), 8- or 16-bit greyscale.
    pub height: std::path::PathBuf,
    /// Where to write the normal map (PNG).
    #[arg(long)]
    pub out: std::path::PathBuf,
}

/// Arguments of `relief gen-assets`.
#[derive(Args)]
pub struct GenAssetsArgs {
    /// Output folder.
    #[arg(long, default_value = "assets")]
    pub out: std::path::PathBuf,
}

/// Runs `relief bake-normal`.
pub fn run_bake_normal(_args: &BakeNormalArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet implemented")
}

/// Runs `relief gen-assets`.
pub fn run_gen_assets(_args: &GenAssetsArgs) -> anyhow::Result<()> {
    anyhow::bail!("not yet implemented")
}
