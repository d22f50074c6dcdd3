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

/// An effect name that is not one of [`Effects::ids`]'s.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown effect `{0}`; the effects are self_shadow, silhouette and depth_offset")]
pub struct UnknownEffect(pub String);

impl std::str::FromStr for Effects {
    type Err = UnknownEffect;

    /// Parses a comma-separated list of effect ids (`self_shadow,silhouette`); empty is none.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let mut effects = Effects::NONE;
        for id in text.split(',').map(str::trim).filter(|id| !id.is_empty()) {
            match id {
                "self_shadow" => effects.self_shadow = true,
                "silhouette" => effects.silhouette = true,
                "depth_offset" => effects.depth_offset = true,
                other => return Err(UnknownEffect(other.to_owned())),
            }
        }
        Ok(effects)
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

    #[test]
    fn effect_lists_parse_and_name_what_is_unknown() {
        let parsed: Effects = "self_shadow, silhouette".parse().expect("parses");
        assert_eq!(parsed.ids(), ["self_shadow", "silhouette"]);
        assert_eq!("".parse::<Effects>(), Ok(Effects::NONE));
        let all = Effects::ALL.ids().join(",");
        assert_eq!(all.parse::<Effects>(), Ok(Effects::ALL));
        let error = "shadows".parse::<Effects>().expect_err("unknown");
        assert!(error.to_string().contains("`shadows`"), "{error}");
    }
}
