//! relief: a mini-engine that teaches and measures how a flat surface is made to look bumpy.
//!
//! This facade re-exports the crates a user builds scenes with and hosts the `relief` command
//! line. Each crate owns one concern; see `ARCHITECTURE.md` for what each may and may not know.

pub mod bench;
pub mod cli;
pub mod probe;
pub mod stability;

pub use relief_app as app;
pub use relief_graph as graph;
pub use relief_input as input;
pub use relief_material as material;
pub use relief_mesh as mesh;
pub use relief_render as render;
