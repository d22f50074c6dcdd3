use serde::{Deserialize, Serialize};

/// Declares [`ShadingMethod`] from one list: each line is a variant and its stable id, and the
/// list of all variants is generated from the same lines, so it can never go stale. Everything
/// else a method needs (label, textures, parameters, shader function) is one row of the
/// renderer's method table, whose exhaustive `match` makes a new variant fail to compile until
/// its row exists.
macro_rules! shading_methods {
    ($($(#[$doc:meta])* $variant:ident = $id:literal,)+) => {
        /// How a surface's detail is shaded: the tutorial's three modes, the parallax-occlusion
        /// family, and the true-displacement reference they are measured against.
        ///
        /// Deliberately not `#[non_exhaustive]`: the renderer's method table matches on it
        /// exhaustively, so adding a method fails to compile until its row is written.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
        pub enum ShadingMethod {
            $($(#[$doc])* #[serde(rename = $id)] $variant,)+
        }

        impl ShadingMethod {
            /// Every method, in the order the user cycles through them (the declaration order).
            pub const ALL: &'static [ShadingMethod] = &[$(Self::$variant),+];

            /// Stable identifier used in key maps, file names, reports and on the command line.
            pub fn id(self) -> &'static str {
                match self {
                    $(Self::$variant => $id,)+
                }
            }
        }
    };
}

shading_methods! {
    /// (a) No bump, no parallax: per-pixel lighting with the interpolated vertex normal.
    Flat = "flat",
    /// (b) Normal mapping: the tangent-space normal from the normal map, through the TBN frame.
    NormalMapped = "normal_mapped",
    /// (c) Normal mapping plus parallax with offset limiting: `t_n = t_0 + (h·s + b)·v.xy`.
    ParallaxOffset = "parallax_offset",
    /// Steep parallax (McGuire & McGuire 2005): march layers down the view ray; the first layer
    /// below the surface wins.
    Steep = "steep",
    /// Parallax occlusion mapping (Tatarchuk 2006): steep plus a linear intersection between the
    /// last two layers.
    Occlusion = "occlusion",
    /// Relief mapping (Policarpo, Oliveira & Comba 2005): linear search, then binary refinement.
    Relief = "relief",
    /// Cone-step mapping (Policarpo & Oliveira, GPU Gems 3 ch. 18): steps as far as the relaxed
    /// cone of empty space above each texel allows, then the secant between the last two points.
    Cone = "cone",
    /// Relaxed cone stepping followed by a short binary search between the last two points.
    ConeRelief = "cone_relief",
    /// The exact tracer: a max-mip hierarchical traversal (Tevs, Ihrke & Seidel 2008) that ends
    /// in the exact intersection of the ray with the bilinear surface of the cell it reaches.
    Exact = "exact",
    /// The true-displacement reference: each face replaced by a displaced grid of real geometry.
    Reference = "reference",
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
    /// Relaxed cone ratios derived from the height map (`relief_material::cone`), one float per
    /// texel, read without filtering.
    Cone,
    /// The height pyramid (`relief_material::pyramid`): per cell of the bilinear surface and per
    /// 2ᵏ block of cells its largest and smallest height, read without filtering.
    Pyramid,
}

impl TextureSlot {
    /// Every slot, in binding order.
    pub const ALL: [TextureSlot; 5] = [
        Self::Albedo,
        Self::Normal,
        Self::Height,
        Self::Cone,
        Self::Pyramid,
    ];

    /// Position of the slot in [`ALL`](Self::ALL).
    pub fn index(self) -> usize {
        match self {
            Self::Albedo => 0,
            Self::Normal => 1,
            Self::Height => 2,
            Self::Cone => 3,
            Self::Pyramid => 4,
        }
    }
}

impl ShadingMethod {
    /// Looks a method up by its [`id`](Self::id).
    pub fn from_id(id: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|m| m.id() == id)
    }

    /// The next method in [`ALL`](Self::ALL), wrapping around.
    pub fn next(self) -> Self {
        let index = Self::ALL.iter().position(|&m| m == self).unwrap_or(0);
        Self::ALL[(index + 1) % Self::ALL.len()]
    }
}

impl std::fmt::Display for ShadingMethod {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.id())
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
    fn ids_round_trip_through_from_id_and_serde() {
        for &method in ShadingMethod::ALL {
            assert_eq!(ShadingMethod::from_id(method.id()), Some(method));
            let json = serde_json::to_string(&method).expect("serialises");
            assert_eq!(json, format!("\"{}\"", method.id()));
        }
        assert_eq!(ShadingMethod::from_id("bumpy"), None);
        let ids: std::collections::HashSet<_> = ShadingMethod::ALL.iter().map(|m| m.id()).collect();
        assert_eq!(ids.len(), ShadingMethod::ALL.len(), "ids are unique");
    }
}
