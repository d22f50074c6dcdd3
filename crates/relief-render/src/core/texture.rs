//! GPU textures: the formats material images upload to, and the upload itself. The images and
//! their mip chains are built on the CPU by `relief-material`, which knows nothing of wgpu.

use std::borrow::Cow;
use std::collections::HashMap;
use std::hash::{Hash, Hasher};
use std::sync::{Arc, Weak};

use relief_material::{MaterialTextures, TexelFormat, TextureImage, TextureSlot};

use super::pyramid::PyramidBuilder;

/// The sampler every material texture is read with: repeat addressing (tiling UVs) and
/// trilinear filtering. The stability harness and the fetch calibration use it too, so they
/// filter as the frame does.
pub fn material_sampler(device: &wgpu::Device) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some("material sampler"),
        address_mode_u: wgpu::AddressMode::Repeat,
        address_mode_v: wgpu::AddressMode::Repeat,
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        mipmap_filter: wgpu::MipmapFilterMode::Linear,
        ..Default::default()
    })
}

/// The wgpu format a texel format uploads to. 16-bit heights are `R16Float`: filterable in core
/// WebGPU, unlike the native-only `R16Unorm`; it keeps 11 significant bits.
pub fn wgpu_format(format: TexelFormat) -> wgpu::TextureFormat {
    match format {
        TexelFormat::Rgba8UnormSrgb => wgpu::TextureFormat::Rgba8UnormSrgb,
        TexelFormat::Rgba8Unorm => wgpu::TextureFormat::Rgba8Unorm,
        TexelFormat::R16Float => wgpu::TextureFormat::R16Float,
        TexelFormat::R32Float => wgpu::TextureFormat::R32Float,
        TexelFormat::Rgba16Float => wgpu::TextureFormat::Rgba16Float,
    }
}

/// Rounds a row length in bytes up to [`wgpu::COPY_BYTES_PER_ROW_ALIGNMENT`] (256).
pub fn padded_bytes_per_row(unpadded: u32) -> u32 {
    let align = wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    unpadded.div_ceil(align) * align
}

/// Copies `rows` rows of `unpadded` bytes each into rows of [`padded_bytes_per_row`] bytes.
///
/// Borrows `data` unchanged when the rows are already aligned.
pub fn pad_rows(data: &[u8], unpadded: u32, rows: u32) -> Cow<'_, [u8]> {
    let padded = padded_bytes_per_row(unpadded);
    if padded == unpadded {
        return Cow::Borrowed(data);
    }
    let mut out = vec![0u8; padded as usize * rows as usize];
    for (src, dst) in data
        .chunks_exact(unpadded as usize)
        .zip(out.chunks_exact_mut(padded as usize))
    {
        dst[..src.len()].copy_from_slice(src);
    }
    Cow::Owned(out)
}

/// A texture uploaded to the GPU: the texture with every mip level, and a view of all of them.
#[derive(Debug)]
pub struct GpuTexture {
    /// The texture.
    pub texture: wgpu::Texture,
    /// A view of the whole mip chain.
    pub view: wgpu::TextureView,
}

/// Uploads every mip level to a new texture (usage `TEXTURE_BINDING | COPY_DST | COPY_SRC`;
/// `COPY_SRC` lets tests and tools read the texture back).
///
/// Rows are padded to [`wgpu::COPY_BYTES_PER_ROW_ALIGNMENT`]; `write_texture` would accept
/// tight rows, but the padded layout is the one buffer copies require, so a staging path can
/// reuse it.
pub fn upload(
    image: &TextureImage,
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    label: &str,
) -> GpuTexture {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d {
            width: image.width,
            height: image.height,
            depth_or_array_layers: 1,
        },
        mip_level_count: image.mip_level_count(),
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu_format(image.format),
        usage: wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_DST
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    for (level, data) in image.mips.iter().enumerate() {
        let level = level as u32;
        let (w, h) = image.level_size(level);
        let unpadded = w * image.format.bytes_per_texel();
        let bytes = pad_rows(data, unpadded, h);
        queue.write_texture(
            wgpu::TexelCopyTextureInfo {
                texture: &texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            &bytes,
            wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded_bytes_per_row(unpadded)),
                rows_per_image: Some(h),
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
    }
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some(label),
        ..Default::default()
    });
    GpuTexture { texture, view }
}

/// A material's textures on the GPU: each own image uploaded at most once, on the first request
/// for its slot, and a 1×1 neutral texture ([`TextureImage::neutral`]) for slots the material
/// lacks, also uploaded once. Slots nobody asks for are never uploaded.
#[derive(Debug, Default)]
pub struct GpuTextures {
    own: [Option<Arc<GpuTexture>>; SLOTS],
    defaults: [Option<Arc<GpuTexture>>; SLOTS],
    uploads: usize,
    /// Slots whose own image is larger than the device takes (said once, drawn neutral).
    too_large: [bool; SLOTS],
}

const SLOTS: usize = TextureSlot::ALL.len();

/// The renderer's register of uploaded images by content, so materials whose images are the
/// same (two scene objects with the same maps, an MTL naming one file for several materials,
/// every material's neutral defaults) share one GPU texture instead of uploading copies.
///
/// It holds weak references: a texture lives as long as a material uses it.
#[derive(Debug, Default)]
pub struct TextureShare {
    by_content: HashMap<Fingerprint, Weak<GpuTexture>>,
    /// The height pyramid's kernels, compiled on the first pyramid.
    pyramid: Option<PyramidBuilder>,
}

/// What identifies an image's GPU texture: its slot, size, format and a hash of every mip level.
type Fingerprint = (TextureSlot, u32, u32, TexelFormat, u64);

fn fingerprint(slot: TextureSlot, image: &TextureImage) -> Fingerprint {
    let mut hasher = std::hash::DefaultHasher::new();
    for level in &image.mips {
        level.hash(&mut hasher);
    }
    (
        slot,
        image.width,
        image.height,
        image.format,
        hasher.finish(),
    )
}

impl TextureShare {
    /// The GPU texture of `image` in `slot`, and whether it had to be uploaded now.
    fn get_or_upload(
        &mut self,
        slot: TextureSlot,
        image: &TextureImage,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        label: &str,
    ) -> (Arc<GpuTexture>, bool) {
        let key = fingerprint(slot, image);
        if let Some(texture) = self.by_content.get(&key).and_then(Weak::upgrade) {
            return (texture, false);
        }
        // Forget the textures no material holds any more before adding one.
        self.by_content
            .retain(|_, texture| texture.strong_count() > 0);
        let texture = Arc::new(upload(image, device, queue, label));
        self.by_content.insert(key, Arc::downgrade(&texture));
        (texture, true)
    }

    /// The height pyramid of `heights` (its image, for the content key, and its GPU texture),
    /// built on the GPU the first time these heights need one.
    fn get_or_build_pyramid(
        &mut self,
        image: &TextureImage,
        heights: &GpuTexture,
        (device, queue): (&wgpu::Device, &wgpu::Queue),
        label: &str,
    ) -> (Arc<GpuTexture>, bool) {
        let key = fingerprint(TextureSlot::Pyramid, image);
        if let Some(texture) = self.by_content.get(&key).and_then(Weak::upgrade) {
            return (texture, false);
        }
        self.by_content
            .retain(|_, texture| texture.strong_count() > 0);
        let texture = if device.adapter_info().backend == wgpu::Backend::Gl {
            // GL's texture views of a mip range do not isolate the level a kernel writes from
            // those it reads (the levels above 0 come out wrong): there the CPU build is
            // uploaded instead.
            let cpu = relief_material::pyramid::build(
                &image
                    .height_field(0)
                    .unwrap_or_else(|| relief_material::HeightField::new(1, 1, vec![0.0])),
            );
            upload(&cpu, device, queue, label)
        } else {
            let builder = self
                .pyramid
                .get_or_insert_with(|| PyramidBuilder::new(device));
            let texture = builder.build(device, queue, &heights.texture, label);
            let view = texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some(label),
                ..Default::default()
            });
            GpuTexture { texture, view }
        };
        let texture = Arc::new(texture);
        self.by_content.insert(key, Arc::downgrade(&texture));
        (texture, true)
    }

    /// Whether two materials' textures are one GPU texture.
    pub(crate) fn same(a: &GpuTextures, b: &GpuTextures, slot: TextureSlot) -> bool {
        match (&a.own[slot.index()], &b.own[slot.index()]) {
            (Some(a), Some(b)) => Arc::ptr_eq(a, b),
            _ => false,
        }
    }
}

impl GpuTextures {
    /// The GPU texture of `slot`: the material's own image, or the neutral default (white albedo,
    /// flat normal, height 0). A neutral height of 0 with a non-zero bias still shifts UVs by
    /// `b·v.xy`; height methods are meant for materials that have a height map.
    ///
    /// An image some other material already uploaded (the same content in the same slot) is
    /// shared through `share`, not uploaded again; only real uploads count.
    pub fn get(
        &mut self,
        textures: &MaterialTextures,
        slot: TextureSlot,
        (device, queue): (&wgpu::Device, &wgpu::Queue),
        share: &mut TextureShare,
    ) -> &GpuTexture {
        if slot == TextureSlot::Pyramid {
            return self.pyramid(textures, (device, queue), share);
        }
        let i = slot.index();
        let label = textures.label();
        let uploads = &mut self.uploads;
        let limit = device.limits().max_texture_dimension_2d;
        // An image past the device's limit would fail validation (a panic in wgpu): that map
        // costs only itself, drawn as the slot's neutral texture, and says so once.
        let image = textures.image(slot).filter(|image| {
            let fits = image.width <= limit && image.height <= limit;
            if !fits && !self.too_large[i] {
                self.too_large[i] = true;
                log::warn!(
                    "material {label}: its {slot:?} map is {}×{} texels, beyond this device's limit of {limit}; it is drawn without it",
                    image.width,
                    image.height
                );
            }
            fits
        });
        if let Some(image) = image {
            return self.own[i].get_or_insert_with(|| {
                let (texture, uploaded) =
                    share.get_or_upload(slot, image, device, queue, &format!("{label} {slot:?}"));
                *uploads += usize::from(uploaded);
                texture
            });
        }
        self.defaults[i].get_or_insert_with(|| {
            let (texture, uploaded) = share.get_or_upload(
                slot,
                &TextureImage::neutral(slot),
                device,
                queue,
                &format!("default {slot:?}"),
            );
            *uploads += usize::from(uploaded);
            texture
        })
    }

    /// The pyramid slot: built on the GPU from the material's uploaded heights (uploading them
    /// first where no method asked for them yet), or the neutral pyramid of height 0 where the
    /// material has none or its heights were too large for the device.
    fn pyramid(
        &mut self,
        textures: &MaterialTextures,
        gpu: (&wgpu::Device, &wgpu::Queue),
        share: &mut TextureShare,
    ) -> &GpuTexture {
        let i = TextureSlot::Pyramid.index();
        let height = TextureSlot::Height;
        if self.own[i].is_none() && textures.has(height) {
            self.get(textures, height, gpu, share);
            let heights = self.own[height.index()].clone();
            if let (Some(heights), Some(image)) = (heights, textures.image(height)) {
                let label = format!("{} Pyramid", textures.label());
                let (texture, built) = share.get_or_build_pyramid(image, &heights, gpu, &label);
                self.uploads += usize::from(built);
                self.own[i] = Some(texture);
            }
        }
        if let Some(texture) = &self.own[i] {
            return texture;
        }
        let uploads = &mut self.uploads;
        self.defaults[i].get_or_insert_with(|| {
            let (texture, uploaded) = share.get_or_upload(
                TextureSlot::Pyramid,
                &TextureImage::neutral(TextureSlot::Pyramid),
                gpu.0,
                gpu.1,
                "default Pyramid",
            );
            *uploads += usize::from(uploaded);
            texture
        })
    }

    /// The slots whose own image is on the GPU, in slot order (neutral defaults not included).
    pub fn uploaded_slots(&self) -> Vec<TextureSlot> {
        TextureSlot::ALL
            .into_iter()
            .filter(|slot| self.own[slot.index()].is_some())
            .collect()
    }

    /// How many textures (own images and neutral defaults) have been uploaded in total.
    pub fn upload_count(&self) -> usize {
        self.uploads
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn row_padding_for_a_348_wide_r16_image() {
        let unpadded = 348 * TexelFormat::R16Float.bytes_per_texel();
        assert_eq!(unpadded, 696);
        assert_eq!(padded_bytes_per_row(unpadded), 768);
        assert_eq!(padded_bytes_per_row(256), 256);
        assert_eq!(padded_bytes_per_row(1), 256);
        let data: Vec<u8> = (0..696 * 3).map(|i| (i % 251) as u8).collect();
        let padded = pad_rows(&data, 696, 3);
        assert_eq!(padded.len(), 768 * 3);
        for row in 0..3 {
            assert_eq!(
                &padded[row * 768..row * 768 + 696],
                &data[row * 696..(row + 1) * 696]
            );
            assert!(
                padded[row * 768 + 696..(row + 1) * 768]
                    .iter()
                    .all(|&b| b == 0)
            );
        }
        let aligned = vec![7u8; 512];
        assert!(matches!(pad_rows(&aligned, 256, 2), Cow::Borrowed(_)));
    }

    pub(crate) fn device() -> Option<(wgpu::Device, wgpu::Queue)> {
        let instance = wgpu::Instance::default();
        let adapter =
            pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()));
        let adapter = match adapter {
            Ok(adapter) => adapter,
            Err(error) => {
                assert!(
                    !std::env::var("CI").is_ok_and(|v| v == "true"),
                    "no wgpu adapter ({error}): CI must install mesa-vulkan-drivers"
                );
                eprintln!("SKIPPED: no wgpu adapter ({error}); install mesa-vulkan-drivers");
                return None;
            }
        };
        pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).ok()
    }

    fn rock_textures() -> MaterialTextures {
        use relief_material::procedural::{rock_albedo, rock_height};
        let height = rock_height(348, 3);
        let albedo = image::DynamicImage::ImageRgb8(rock_albedo(&height, 3));
        let normal = image::DynamicImage::ImageRgb8(relief_material::bake::normal_from_height(
            &height, 0.04, true,
        ));
        MaterialTextures::from_images(
            "rock",
            [
                Some(TextureImage::albedo_from_image(&albedo)),
                TextureImage::normal_from_image(&normal).ok(),
                Some(TextureImage::from_height_field(&height)),
            ],
        )
    }

    #[test]
    fn slots_upload_lazily_once_and_only_when_asked() {
        let Some((device, queue)) = device() else {
            return;
        };
        let textures = rock_textures();
        let mut gpu = GpuTextures::default();
        let mut share = TextureShare::default();
        assert!(gpu.uploaded_slots().is_empty());
        let albedo = gpu.get(
            &textures,
            TextureSlot::Albedo,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(albedo.texture.format(), wgpu::TextureFormat::Rgba8UnormSrgb);
        assert_eq!(albedo.texture.mip_level_count(), 9);
        gpu.get(
            &textures,
            TextureSlot::Albedo,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(gpu.uploaded_slots(), [TextureSlot::Albedo]);
        assert_eq!(gpu.upload_count(), 1, "asking again does not upload again");
        let height = gpu.get(
            &textures,
            TextureSlot::Height,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(height.texture.format(), wgpu::TextureFormat::R16Float);
        assert_eq!(gpu.upload_count(), 2);
    }

    #[test]
    fn missing_slots_get_a_neutral_default_uploaded_once() {
        let Some((device, queue)) = device() else {
            return;
        };
        let albedo = image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
            3,
            5,
            image::Rgb([200, 10, 10]),
        ));
        let textures = MaterialTextures::from_images(
            "plain",
            [Some(TextureImage::albedo_from_image(&albedo)), None, None],
        );
        let mut gpu = GpuTextures::default();
        let mut share = TextureShare::default();
        let normal = gpu.get(
            &textures,
            TextureSlot::Normal,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(normal.texture.width(), 1);
        assert_eq!(normal.texture.format(), wgpu::TextureFormat::Rgba8Unorm);
        gpu.get(
            &textures,
            TextureSlot::Normal,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(gpu.upload_count(), 1, "the default is uploaded once");
        assert!(
            gpu.uploaded_slots().is_empty(),
            "defaults are not the material's own slots"
        );
    }

    #[test]
    fn two_materials_with_the_same_image_share_one_upload() {
        let Some((device, queue)) = device() else {
            return;
        };
        let mut share = TextureShare::default();
        let (mut first, mut second) = (GpuTextures::default(), GpuTextures::default());
        let textures = rock_textures();
        first.get(
            &textures,
            TextureSlot::Height,
            (&device, &queue),
            &mut share,
        );
        second.get(
            &textures,
            TextureSlot::Height,
            (&device, &queue),
            &mut share,
        );
        assert_eq!((first.upload_count(), second.upload_count()), (1, 0));
        assert!(TextureShare::same(&first, &second, TextureSlot::Height));
        // A different image in the same slot is its own texture.
        let other = MaterialTextures::from_images(
            "other",
            [
                None,
                None,
                Some(TextureImage::from_height_field(
                    &relief_material::HeightField::new(4, 4, vec![0.25; 16]),
                )),
            ],
        );
        let mut third = GpuTextures::default();
        third.get(&other, TextureSlot::Height, (&device, &queue), &mut share);
        assert_eq!(third.upload_count(), 1);
        assert!(!TextureShare::same(&first, &third, TextureSlot::Height));
        // Dropping every holder frees the texture: the next request uploads again.
        drop((first, second));
        let mut fourth = GpuTextures::default();
        fourth.get(
            &textures,
            TextureSlot::Height,
            (&device, &queue),
            &mut share,
        );
        assert_eq!(fourth.upload_count(), 1);
    }

    #[test]
    fn the_pyramid_is_built_on_the_gpu_as_the_cpu_builds_it_level_by_level() {
        let Some((device, queue)) = device() else {
            return;
        };
        // Not a power of two, not square, values that are not dyadic.
        let data = (0..45 * 19u32)
            .map(|i| ((i.wrapping_mul(2_654_435_761) >> 12) % 1000) as f32 / 999.0)
            .collect();
        let image =
            TextureImage::from_height_field(&relief_material::HeightField::new(45, 19, data));
        let field = image.height_field(0).expect("R16Float");
        let textures = MaterialTextures::from_images("p", [None, None, Some(image)]);
        let mut gpu = GpuTextures::default();
        let mut share = TextureShare::default();
        let pyramid = &gpu
            .get(
                &textures,
                TextureSlot::Pyramid,
                (&device, &queue),
                &mut share,
            )
            .texture;
        let expected = relief_material::pyramid::build_levels(&field);
        assert_eq!(pyramid.mip_level_count() as usize, expected.len());
        assert_eq!((pyramid.width(), pyramid.height()), (64, 32));
        for (level, cells) in expected.iter().enumerate() {
            let read = crate::core::pyramid::read_level(&device, &queue, pyramid, level as u32)
                .expect("read back");
            assert_eq!(&read, cells, "level {level}");
        }
        // The heights it was built from were uploaded for it; nothing else was.
        assert_eq!(
            gpu.uploaded_slots(),
            [TextureSlot::Height, TextureSlot::Pyramid]
        );
        assert!(!textures.cone_derived());
    }
}
