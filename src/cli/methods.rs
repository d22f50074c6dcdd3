//! `relief methods`: the method table, as text or Markdown.

use clap::Args;

/// Arguments of `relief methods`.
#[derive(Args)]
pub struct MethodsArgs {
    /// Print the Markdown table the README and docs embed.
    #[arg(long)]
    pub markdown: bool,
}

/// Runs `relief methods`.
pub fn run(args: &MethodsArgs) -> anyhow::Result<()> {
    if args.markdown {
        super::output::print(&relief_render::method::markdown_table())
    } else {
        super::output::print(&format!("{}\n", relief_render::method::help_lines()))
    }
}
