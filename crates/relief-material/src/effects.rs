//! Per-material effects layered on a shading method: things a material turns on, not methods.
//! A material without an effect compiles and runs nothing for it (the renderer's variant key
//! carries the effects, and the shader glue of a variant without one never calls its code).

use serde::{Deserialize, Serialize};

/// The effects a material asks for. Each is ignored (and reported by the renderer) for methods
/// whose method-table row does not support it.
#[derive(
    Clone, Copy, Debug, Default, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[serde(default, deny_unknown_fields)]
pub struct Effects {
    /// Soft self-shadowing: a second march from the hit point towards the light through the
    /// height field (Tatarchuk 2006). The reference draws real geometry and gets a shadow map.
    pub self_shadow: bool,
    /// Silhouettes: pixels whose marched UV leaves the object's UV bounds are discarded, so a
    /// closed mesh's edges show the relief's profile (documented limits in `docs/methods.md`).
    pub silhouette: bool,
    /// Pixel depth offset: the fragment's depth is that of the marched point, so parallax
    /// surfaces intersect other geometry where the true surface would.
    pub depth_offset: bool,
}

impl Effects {
    /// No effect at all.
    pub const NONE: Effects = Effects {
        self_shadow: false,
        silhouette: false,
        depth_offset: false,
    };

    /// Every effect.
    pub const ALL: Effects = Effects {
        self_shadow: true,
        silhouette: true,
        depth_offset: true,
    };

    /// The effects of `self` that `allowed` also has.
    #[must_use]
    pub fn masked(self, allowed: Effects) -> Effects {
        Effects {
            self_shadow: self.self_shadow && allowed.self_shadow,
            silhouette: self.silhouette && allowed.silhouette,
            depth_offset: self.depth_offset && allowed.depth_offset,
        }
    }

    /// Whether no effect is on.
    pub fn is_none(self) -> bool {
        self == Self::NONE
    }

    /// Short ids of the effects that are on, for labels and reports (`self_shadow`, ...).
    pub fn ids(self) -> Vec<&'static str> {
        [
            (self.self_shadow, "self_shadow"),
            (self.silhouette, "silhouette"),
            (self.depth_offset, "depth_offset"),
        ]
        .into_iter()
        .filter_map(|(on, id)| on.then_some(id))
        .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masking_keeps_only_allowed_effects() {
        let asked = Effects {
            self_shadow: true,
            silhouette: true,
            depth_offset: false,
        };
        let allowed = Effects {
            self_shadow: true,
            ..Effects::NONE
        };
        assert_eq!(asked.masked(allowed).ids(), ["self_shadow"]);
        assert!(asked.masked(Effects::NONE).is_none());
        assert_eq!(Effects::ALL.ids().len(), 3);
    }
}
