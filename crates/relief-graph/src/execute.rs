//! Recording a compiled plan into a command encoder.

use std::collections::HashMap;

use crate::compile::GraphPlan;
use crate::error::GraphError;

/// Texture views by resource name, for imported and transient resources alike.
#[derive(Debug, Default)]
pub struct Resources<'a> {
    views: HashMap<String, &'a wgpu::TextureView>,
}

impl<'a> Resources<'a> {
    /// No views bound.
    pub fn new() -> Self {
        Self::default()
    }

    /// Binds (or rebinds) the view of a resource, typically an imported one.
    pub fn insert(&mut self, name: &str, view: &'a wgpu::TextureView) -> &mut Self {
        self.views.insert(name.to_owned(), view);
        self
    }

    /// The view bound to `name`.
    pub fn view(&self, name: &str) -> Result<&'a wgpu::TextureView, GraphError> {
        self.views
            .get(name)
            .copied()
            .ok_or_else(|| GraphError::MissingView {
                resource: name.to_owned(),
            })
    }
}

/// Records the GPU work of one pass.
pub trait PassNode<C> {
    /// Records into `encoder`, looking up textures in `resources`; `context` carries whatever
    /// else the app shares between passes (queue, pipelines, per-frame data). A resource the
    /// pass needs but cannot find is an error the frame returns, not a black frame.
    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        resources: &Resources<'_>,
        context: &mut C,
    ) -> Result<(), GraphError>;
}

/// Records the scheduled passes of `plan` in order; culled passes need no node.
///
/// Every scheduled pass is checked for a node before anything is recorded, so a missing one
/// leaves the encoder untouched.
pub fn execute<'n, C>(
    plan: &GraphPlan,
    nodes: &mut HashMap<String, Box<dyn PassNode<C> + 'n>>,
    encoder: &mut wgpu::CommandEncoder,
    resources: &Resources<'_>,
    context: &mut C,
) -> Result<(), GraphError> {
    if let Some(missing) = plan.order.iter().find(|pass| !nodes.contains_key(*pass)) {
        return Err(GraphError::MissingNode {
            pass: missing.clone(),
        });
    }
    for pass in &plan.order {
        let Some(node) = nodes.get_mut(pass) else {
            continue;
        };
        // No push_debug_group around the node: lavapipe (the CI adapter) segfaults on debug
        // labels in command buffers; nodes label their own passes instead.
        node.record(encoder, resources, context)?;
    }
    Ok(())
}
