use serde::{Deserialize, Serialize};

/// How a surface's detail is shaded.
///
/// The tutorial's three modes come first; later methods (steep, occlusion, relief and cone-step
/// parallax, the true-geometry reference) are added as new variants and new rows in
/// [`ShadingMethod::ALL`], without changing the variant key or the renderer's structure.
///
/// Deliberately not `#[non_exhaustive]`: the renderer matches on it exhaustively, so adding a
/// method fails to compile until its shader entry point is named there.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ShadingMethod {
    /// (a) No bump, no parallax: per-pixel lighting with the interpolated vertex normal.
    Flat,
    /// (b) Normal mapping: the tangent-space normal from the normal map, through the TBN frame.
    NormalMapped,
    /// (c) Normal mapping plus parallax with offset limiting: `t_n = t_0 + (h·s + b)·v.xy`.
    ParallaxOffset,
}

/// A texture a shading method may read.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum TextureSlot {
    /// Base colour, sampled as sRGB.
    Albedo,
    /// Tangent-space normal map (OpenGL convention, +Y up), linear.
    Normal,
    /// Height map (white = high), linear, single channel.
    Height,
}

impl ShadingMethod {
    /// Every method, in the order the user cycles through them.
    pub const ALL: &'static [ShadingMethod] =
        &[Self::Flat, Self::NormalMapped, Self::ParallaxOffset];

    /// Stable identifier used in key maps, file names and reports.
    pub fn id(self) -> &'static str {
        match self {
            Self::Flat => "flat",
            Self::NormalMapped => "normal_mapped",
            Self::ParallaxOffset => "parallax_offset",
        }
    }

    /// Human-readable name for overlays and docs.
    pub fn label(self) -> &'static str {
        match self {
            Self::Flat => "(a) no bump, no parallax",
            Self::NormalMapped => "(b) normal mapping",
            Self::ParallaxOffset => "(c) normal + parallax (offset limiting)",
        }
    }

    /// Looks a method up by its [`id`](Self::id).
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|m| m.id() == id)
    }

    /// The textures this method samples; nothing else is uploaded or bound for it.
    pub fn texture_slots(self) -> &'static [TextureSlot] {
        match self {
            Self::Flat => &[TextureSlot::Albedo],
            Self::NormalMapped => &[TextureSlot::Albedo, TextureSlot::Normal],
            Self::ParallaxOffset => &[
                TextureSlot::Albedo,
                TextureSlot::Normal,
                TextureSlot::Height,
            ],
        }
    }

    /// Whether the method needs a per-vertex tangent frame.
    pub fn needs_tangents(self) -> bool {
        self.texture_slots().contains(&TextureSlot::Normal)
    }

    /// The next method in [`ALL`](Self::ALL), wrapping around.
    pub fn next(self) -> Self {
        let index = Self::ALL.iter().position(|&m| m == self).unwrap_or(0);
        Self::ALL[(index + 1) % Self::ALL.len()]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cycle_visits_every_method_once() {
        let mut seen = vec![ShadingMethod::Flat];
        let mut method = ShadingMethod::Flat.next();
        while method != ShadingMethod::Flat {
            seen.push(method);
            method = method.next();
        }
        assert_eq!(seen, ShadingMethod::ALL);
    }

    #[test]
    fn ids_round_trip_and_flat_reads_only_albedo() {
        for &method in ShadingMethod::ALL {
            assert_eq!(ShadingMethod::from_id(method.id()), Some(method));
        }
        assert_eq!(ShadingMethod::from_id("bumpy"), None);
        assert_eq!(ShadingMethod::Flat.texture_slots(), &[TextureSlot::Albedo]);
        assert!(!ShadingMethod::Flat.needs_tangents());
        assert!(ShadingMethod::ParallaxOffset.needs_tangents());
    }
}
