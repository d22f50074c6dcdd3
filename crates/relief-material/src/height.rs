//! Height fields on the CPU: the single-channel data behind height maps, the baker and the
//! procedural assets.

use image::{DynamicImage, ImageBuffer, Luma};
use serde::{Deserialize, Serialize};

/// How the grey levels of a single-channel image relate to surface height.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HeightConvention {
    /// White is high, black is low. This crate's own convention.
    #[default]
    Height,
    /// White is deep (low), black is high: `height = 1 − depth`. Bevy's `cube_depth.png` is one.
    Depth,
}

impl HeightConvention {
    /// Converts a stored grey level in `0..=1` to a height in `0..=1` (white = high).
    pub fn to_height(self, stored: f32) -> f32 {
        match self {
            Self::Height => stored,
            Self::Depth => 1.0 - stored,
        }
    }
}

/// A rectangular grid of heights, row-major, row 0 at the top of the image; values in `0..=1`,
/// 1 = high.
#[derive(Clone, Debug, PartialEq)]
pub struct HeightField {
    /// Width in texels.
    pub width: u32,
    /// Height in texels (number of rows).
    pub height: u32,
    /// `width * height` heights, row-major from the top-left texel.
    pub data: Vec<f32>,
}

impl HeightField {
    /// Wraps `data` as a `width × height` field.
    ///
    /// # Panics
    /// If `data.len() != width * height`.
    pub fn new(width: u32, height: u32, data: Vec<f32>) -> Self {
        assert_eq!(
            data.len(),
            width as usize * height as usize,
            "height field size mismatch"
        );
        Self {
            width,
            height,
            data,
        }
    }

    /// Builds a field by evaluating `f(x, y)` at every texel.
    pub fn from_fn(width: u32, height: u32, mut f: impl FnMut(u32, u32) -> f32) -> Self {
        let mut data = Vec::with_capacity(width as usize * height as usize);
        for y in 0..height {
            for x in 0..width {
                data.push(f(x, y));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// Reads a field from any decoded image, keeping 16-bit precision where the image has it.
    ///
    /// Greyscale images are used as they are; colour images are converted to luminance.
    pub fn from_image(image: &DynamicImage, convention: HeightConvention) -> Self {
        let luma = image.to_luma32f();
        let (width, height) = luma.dimensions();
        let data = luma
            .into_raw()
            .into_iter()
            .map(|v| convention.to_height(v.clamp(0.0, 1.0)))
            .collect();
        Self {
            width,
            height,
            data,
        }
    }

    /// The height at texel `(x, y)`.
    ///
    /// # Panics
    /// If the texel is outside the field.
    pub fn get(&self, x: u32, y: u32) -> f32 {
        assert!(
            x < self.width && y < self.height,
            "texel ({x}, {y}) outside the field"
        );
        self.data[y as usize * self.width as usize + x as usize]
    }

    /// The height at texel `(x, y)`, wrapping (tileable) or clamping coordinates outside the field.
    pub fn sample(&self, x: i64, y: i64, wrap: bool) -> f32 {
        let (w, h) = (i64::from(self.width), i64::from(self.height));
        let (x, y) = if wrap {
            (x.rem_euclid(w), y.rem_euclid(h))
        } else {
            (x.clamp(0, w - 1), y.clamp(0, h - 1))
        };
        self.data[(y * w + x) as usize]
    }

    /// The smallest and largest heights.
    pub fn range(&self) -> (f32, f32) {
        self.data
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    }

    /// Stretches the values linearly so they span exactly `0..=1` (a constant field becomes 0).
    pub fn normalize(&mut self) {
        let (lo, hi) = self.range();
        let span = hi - lo;
        for v in &mut self.data {
            *v = if span > 0.0 { (*v - lo) / span } else { 0.0 };
        }
    }

    /// Turns a height field into a depth field or back: `v → 1 − v`.
    pub fn invert(&mut self) {
        for v in &mut self.data {
            *v = 1.0 - *v;
        }
    }

    /// Encodes the field as a 16-bit greyscale image (white = high), for saving as PNG.
    pub fn to_luma16(&self) -> ImageBuffer<Luma<u16>, Vec<u16>> {
        let raw = self
            .data
            .iter()
            .map(|&v| (v.clamp(0.0, 1.0) * 65535.0).round() as u16)
            .collect();
        // The buffer has exactly width * height samples, so this cannot fail.
        ImageBuffer::from_raw(self.width, self.height, raw)
            .unwrap_or_else(|| ImageBuffer::new(self.width, self.height))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn depth_convention_inverts() {
        let image =
            DynamicImage::ImageLuma8(ImageBuffer::from_raw(2, 1, vec![0u8, 255]).expect("2x1"));
        let height = HeightField::from_image(&image, HeightConvention::Height);
        let depth = HeightField::from_image(&image, HeightConvention::Depth);
        assert_eq!(height.data, vec![0.0, 1.0]);
        assert_eq!(depth.data, vec![1.0, 0.0]);
    }

    #[test]
    fn sampling_wraps_or_clamps() {
        let field = HeightField::from_fn(3, 2, |x, y| (x + 10 * y) as f32);
        assert_eq!(field.sample(-1, 0, true), 2.0);
        assert_eq!(field.sample(-1, 0, false), 0.0);
        assert_eq!(field.sample(3, 2, true), 0.0);
        assert_eq!(field.sample(3, 2, false), 12.0);
    }
}
