//! Physical textures behind the transients of a plan.

use crate::compile::GraphPlan;
use crate::execute::Resources;
use crate::graph::TextureInfo;

struct Slot {
    info: TextureInfo,
    // Kept so the view's texture outlives every frame that binds the view.
    _texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// Owns one texture per transient slot and keeps it across frames.
///
/// [`TransientPool::prepare`] only creates a texture when a slot's description changed, so a
/// resize reallocates and a steady frame allocates nothing.
#[derive(Default)]
pub struct TransientPool {
    slots: Vec<Option<Slot>>,
    allocations: usize,
}

impl std::fmt::Debug for TransientPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TransientPool")
            .field("slots", &self.slots.len())
            .field("allocations", &self.allocations)
            .finish()
    }
}

impl TransientPool {
    /// An empty pool.
    pub fn new() -> Self {
        Self::default()
    }

    /// Makes sure every slot of `plan` has a texture matching its description.
    pub fn prepare(&mut self, device: &wgpu::Device, plan: &GraphPlan) {
        let count = plan.slot_count();
        // Slots the plan no longer uses are dropped to give their memory back.
        self.slots.truncate(count);
        self.slots.resize_with(count, || None);
        for transient in &plan.transients {
            let Some(entry) = self.slots.get_mut(transient.slot) else {
                continue;
            };
            let current = entry
                .as_ref()
                .is_some_and(|slot| slot.info.compatible(&transient.info));
            if current {
                continue;
            }
            let label = transient
                .info
                .label
                .clone()
                .unwrap_or_else(|| transient.resource.clone());
            let label = format!("relief-graph slot {}: {label}", transient.slot);
            let (width, height) = transient.info.size;
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(&label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: transient.info.format,
                usage: transient.info.usage,
                view_formats: &[],
            });
            let view = texture.create_view(&wgpu::TextureViewDescriptor::default());
            self.allocations += 1;
            log::debug!("allocated {label} {width}x{height}");
            *entry = Some(Slot {
                info: transient.info.clone(),
                _texture: texture,
                view,
            });
        }
    }

    /// Textures created since the pool was made.
    pub fn allocations(&self) -> usize {
        self.allocations
    }

    /// Binds the views of `plan`'s transients; add imported views with
    /// [`Resources::insert`]. Transients of slots not yet prepared stay unbound.
    pub fn resources(&self, plan: &GraphPlan) -> Resources<'_> {
        let mut resources = Resources::new();
        for transient in &plan.transients {
            if let Some(Some(slot)) = self.slots.get(transient.slot) {
                resources.insert(&transient.resource, &slot.view);
            }
        }
        resources
    }
}
