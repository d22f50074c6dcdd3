//! A small frame graph: passes declare the named textures they create, read and write, and
//! [`RenderGraph::compile`] orders them, culls those no output needs and packs transient
//! textures into as few physical slots as their lifetimes allow; [`TransientPool`] keeps those
//! textures across frames and [`execute`] records the passes in order. It owns scheduling and
//! transient memory only: it must never know what a pass draws, which shading method,
//! material, mesh or window exists, nor how the app reacts to input — passes are opaque
//! [`PassNode`]s and resources are just names.

mod compile;
mod error;
mod execute;
mod graph;
mod pool;
#[cfg(test)]
mod tests;

pub use compile::{GraphPlan, TransientPlan};
pub use error::GraphError;
pub use execute::{PassNode, Resources, execute};
pub use graph::{PassBuilder, PassKind, RenderGraph, TextureInfo};
pub use pool::TransientPool;
