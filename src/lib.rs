//! relief: a mini-engine that teaches and measures how a flat surface is made to look bumpy.
//!
//! This facade re-exports the crates a user builds scenes with and hosts the `relief` command
//! line. Each crate owns one concern; see `ARCHITECTURE.md` for what each may and may not know.
//! The measurements live in [`lab`]; `relief::bench`, `relief::probe` and `relief::stability`
//! name its modules, and [`floor`] holds the one piece that needs both the lab and the app.

pub mod cli;
pub mod floor;

pub use relief_app as app;
pub use relief_graph as graph;
pub use relief_input as input;
pub use relief_lab as lab;
pub use relief_lab::{bench, probe, stability};
pub use relief_material as material;
pub use relief_mesh as mesh;
pub use relief_render as render;
