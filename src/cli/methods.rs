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
pub fn run(args: &MethodsArgs) {
    if args.markdown {
        print!("{}", relief_render::method::markdown_table());
    } else {
        println!("{}", relief_render::method::help_lines());
    }
}
