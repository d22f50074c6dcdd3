use crate::ShadingMethod;

/// The vertex attributes a mesh provides to the pipeline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VertexLayout {
    /// Position, normal and UV: enough for flat shading.
    PositionNormalUv,
    /// Position, normal, UV and a tangent with its handedness in `w`.
    PositionNormalUvTangent,
}

/// Names one render-pipeline variant. Pipelines are compiled lazily and cached by this key.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct VariantKey {
    /// The shading method the pipeline implements.
    pub method: ShadingMethod,
    /// The vertex layout the pipeline consumes.
    pub layout: VertexLayout,
}

impl VariantKey {
    /// Builds the key for drawing a mesh with `method`.
    ///
    /// A method that needs a tangent frame cannot run on a mesh without one; such a mesh is drawn
    /// flat instead, and [`VariantKey::degraded_from`] tells the caller it happened so it can say so.
    pub fn new(method: ShadingMethod, mesh_has_tangents: bool) -> Self {
        if mesh_has_tangents {
            Self {
                method,
                layout: VertexLayout::PositionNormalUvTangent,
            }
        } else if method.needs_tangents() {
            Self {
                method: ShadingMethod::Flat,
                layout: VertexLayout::PositionNormalUv,
            }
        } else {
            Self {
                method,
                layout: VertexLayout::PositionNormalUv,
            }
        }
    }

    /// Every key [`VariantKey::new`] can produce, in key order: the pipelines a renderer may
    /// ever be asked for.
    pub fn all() -> Vec<Self> {
        let mut keys: Vec<Self> = ShadingMethod::ALL
            .iter()
            .flat_map(|&method| [Self::new(method, true), Self::new(method, false)])
            .collect();
        keys.sort();
        keys.dedup();
        keys
    }

    /// Returns the requested method when this key had to fall back to a simpler one.
    pub fn degraded_from(self, requested: ShadingMethod) -> Option<ShadingMethod> {
        (self.method != requested).then_some(requested)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mesh_without_tangents_degrades_to_flat() {
        let key = VariantKey::new(ShadingMethod::ParallaxOffset, false);
        assert_eq!(key.method, ShadingMethod::Flat);
        assert_eq!(key.layout, VertexLayout::PositionNormalUv);
        assert_eq!(
            key.degraded_from(ShadingMethod::ParallaxOffset),
            Some(ShadingMethod::ParallaxOffset)
        );
    }

    #[test]
    fn distinct_methods_give_distinct_keys() {
        let keys: std::collections::HashSet<_> = ShadingMethod::ALL
            .iter()
            .map(|&m| VariantKey::new(m, true))
            .collect();
        assert_eq!(keys.len(), ShadingMethod::ALL.len());
        assert_eq!(
            VariantKey::new(ShadingMethod::Flat, true).degraded_from(ShadingMethod::Flat),
            None
        );
    }
}
