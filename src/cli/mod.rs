//! Subcommands of the `relief` binary, each in its own module so the binary stays a thin shell.

pub mod bake;
pub mod inspect;
