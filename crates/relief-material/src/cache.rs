//! Decoding each texture file once per scene, however many materials name it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use crate::texture::{
    BumpMaps, TextureImage, load_albedo, load_bump, load_height_map, load_normal_map,
};
use crate::{HeightConvention, MaterialError, TextureSlot};

/// Decoded textures by file, slot and height convention: a scene whose 50 materials share one
/// albedo decodes it once. Failures are not cached (each is reported where it happens).
#[derive(Debug, Default)]
pub struct TextureCache {
    images: HashMap<(PathBuf, TextureSlot, bool), TextureImage>,
    /// `map_Bump` files by file and the bits of the bake strength (the baked normals depend on it).
    bumps: HashMap<(PathBuf, u32), BumpMaps>,
    decoded: usize,
}

impl TextureCache {
    /// An empty cache.
    pub fn new() -> Self {
        Self::default()
    }

    /// The image of `path` for `slot`, decoded on the first request only.
    pub fn load(
        &mut self,
        slot: TextureSlot,
        path: &Path,
        convention: HeightConvention,
    ) -> Result<TextureImage, MaterialError> {
        let identity = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned());
        let key = (identity, slot, convention == HeightConvention::Depth);
        if let Some(image) = self.images.get(&key) {
            return Ok(image.clone());
        }
        let image = match slot {
            TextureSlot::Albedo => load_albedo(path)?,
            TextureSlot::Normal => load_normal_map(path)?,
            TextureSlot::Height => load_height_map(path, convention)?,
            // `path` is the height map the cones are derived from (cached beside it).
            TextureSlot::Cone => {
                let (map, _) = crate::cone::cone_map_for(path, convention, true)?;
                TextureImage::from_cone_ratios(map.width, map.height, &map.ratio)
            }
            TextureSlot::Pyramid => {
                let heights = load_height_map(path, convention)?;
                match heights.height_field(0) {
                    Some(field) => crate::pyramid::build(&field),
                    None => TextureImage::neutral(TextureSlot::Pyramid),
                }
            }
        };
        self.decoded += 1;
        self.images.insert(key, image.clone());
        Ok(image)
    }

    /// The textures of an MTL `map_Bump` / `bump` file (see [`load_bump`]), decoded on the first
    /// request for this file and `strength` only.
    pub fn load_bump(&mut self, path: &Path, strength: f32) -> Result<BumpMaps, MaterialError> {
        let identity = std::fs::canonicalize(path).unwrap_or_else(|_| path.to_owned());
        let key = (identity, strength.to_bits());
        if let Some(maps) = self.bumps.get(&key) {
            return Ok(maps.clone());
        }
        let maps = load_bump(path, strength)?;
        self.decoded += 1;
        self.bumps.insert(key, maps.clone());
        Ok(maps)
    }

    /// How many files were decoded.
    pub fn decoded(&self) -> usize {
        self.decoded
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_named_by_many_materials_is_decoded_once() {
        let dir = tempfile::tempdir().expect("temp dir");
        let path = dir.path().join("albedo.png");
        image::RgbImage::from_pixel(4, 4, image::Rgb([1, 2, 3]))
            .save(&path)
            .expect("write");
        let mut cache = TextureCache::new();
        for _ in 0..50 {
            let image = cache
                .load(TextureSlot::Albedo, &path, HeightConvention::Height)
                .expect("decodes");
            assert_eq!((image.width, image.height), (4, 4));
        }
        // Through another spelling of the same file, too.
        cache
            .load(
                TextureSlot::Albedo,
                &dir.path().join("./albedo.png"),
                HeightConvention::Height,
            )
            .expect("decodes");
        assert_eq!(cache.decoded(), 1);
        cache
            .load(TextureSlot::Height, &path, HeightConvention::Height)
            .expect("the same file as a height map is another texture");
        assert_eq!(cache.decoded(), 2);
    }
}
