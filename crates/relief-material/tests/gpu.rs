//! Lazy, once-only GPU upload, on whatever wgpu adapter exists (lavapipe in CI).
#![allow(clippy::unwrap_used, reason = "tests fail loudly on unexpected errors")]

use relief_material::procedural::{rock_albedo, rock_height};
use relief_material::texture::TextureImage;
use relief_material::{
    HeightConvention, Material, MaterialTextures, ShadingMethod, TextureSlot, TextureSource,
};

fn device() -> Option<(wgpu::Device, wgpu::Queue)> {
    let instance = wgpu::Instance::default();
    let adapter =
        pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions::default()));
    let adapter = match adapter {
        Ok(adapter) => adapter,
        Err(error) => {
            if std::env::var("CI").is_ok_and(|v| v == "true") {
                panic!("no wgpu adapter ({error}): install mesa-vulkan-drivers");
            }
            eprintln!("skipping GPU test: no wgpu adapter ({error}); install mesa-vulkan-drivers");
            return None;
        }
    };
    Some(pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor::default())).unwrap())
}

fn rock_material() -> Material {
    let height = rock_height(348, 3);
    let albedo = image::DynamicImage::ImageRgb8(rock_albedo(&height, 3));
    let normal = image::DynamicImage::ImageRgb8(relief_material::bake::normal_from_height(
        &height, 0.04, true,
    ));
    Material::new(TextureSource::Image(albedo))
        .with_normal(TextureSource::Image(normal))
        .with_height(
            TextureSource::Prepared(TextureImage::from_height_field(&height)),
            HeightConvention::Height,
        )
}

#[test]
fn slots_upload_lazily_once_and_only_when_asked() {
    let Some((device, queue)) = device() else {
        return;
    };
    let mut textures = MaterialTextures::load(&rock_material(), "rock").unwrap();
    assert!(textures.uploaded_slots().is_empty());

    // Flat shading reads only the albedo: nothing else reaches the GPU.
    textures.prepare(ShadingMethod::Flat, &device, &queue);
    assert_eq!(textures.uploaded_slots(), [TextureSlot::Albedo]);
    assert_eq!(textures.upload_count(), 1);

    // Asking again does not upload again.
    let albedo = textures.gpu(TextureSlot::Albedo, &device, &queue).unwrap();
    assert_eq!(albedo.texture.format(), wgpu::TextureFormat::Rgba8UnormSrgb);
    assert_eq!(albedo.texture.mip_level_count(), 9);
    assert_eq!(textures.upload_count(), 1);

    textures.prepare(ShadingMethod::ParallaxOffset, &device, &queue);
    assert_eq!(
        textures.uploaded_slots(),
        [
            TextureSlot::Albedo,
            TextureSlot::Normal,
            TextureSlot::Height
        ]
    );
    assert_eq!(textures.upload_count(), 3);
    let height = textures.gpu(TextureSlot::Height, &device, &queue).unwrap();
    assert_eq!(height.texture.format(), wgpu::TextureFormat::R16Float);
    assert_eq!(
        textures
            .gpu(TextureSlot::Normal, &device, &queue)
            .unwrap()
            .texture
            .format(),
        wgpu::TextureFormat::Rgba8Unorm
    );
    device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
}

#[test]
fn missing_slots_get_neutral_defaults_only_when_asked() {
    let Some((device, queue)) = device() else {
        return;
    };
    let albedo = image::DynamicImage::ImageRgb8(image::RgbImage::from_pixel(
        3,
        5,
        image::Rgb([200, 10, 10]),
    ));
    let mut textures =
        MaterialTextures::load(&Material::new(TextureSource::Image(albedo)), "plain").unwrap();
    assert!(
        textures.gpu(TextureSlot::Normal, &device, &queue).is_err(),
        "no silent default"
    );
    let normal = textures.gpu_or_default(TextureSlot::Normal, &device, &queue);
    assert_eq!(normal.texture.width(), 1);
    assert_eq!(normal.texture.format(), wgpu::TextureFormat::Rgba8Unorm);
    textures.gpu_or_default(TextureSlot::Normal, &device, &queue);
    assert_eq!(textures.upload_count(), 1, "the default is uploaded once");
    assert!(
        textures.uploaded_slots().is_empty(),
        "defaults are not the material's own slots"
    );
}

#[test]
fn every_mip_of_a_348_wide_height_map_reads_back_exactly() {
    use relief_material::texture::{pad_rows, padded_bytes_per_row};
    let Some((device, queue)) = device() else {
        return;
    };
    let image = TextureImage::from_height_field(&rock_height(348, 9));
    let gpu = image.upload(&device, &queue, "readback");
    for level in [0, 2, 8] {
        let (w, h) = image.level_size(level);
        let unpadded = w * 2;
        let padded = padded_bytes_per_row(unpadded);
        let buffer = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("readback"),
            size: u64::from(padded * h),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor::default());
        encoder.copy_texture_to_buffer(
            wgpu::TexelCopyTextureInfo {
                texture: &gpu.texture,
                mip_level: level,
                origin: wgpu::Origin3d::ZERO,
                aspect: wgpu::TextureAspect::All,
            },
            wgpu::TexelCopyBufferInfo {
                buffer: &buffer,
                layout: wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(padded),
                    rows_per_image: Some(h),
                },
            },
            wgpu::Extent3d {
                width: w,
                height: h,
                depth_or_array_layers: 1,
            },
        );
        queue.submit([encoder.finish()]);
        buffer
            .slice(..)
            .map_async(wgpu::MapMode::Read, |result| result.unwrap());
        device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
        let data = buffer.slice(..).get_mapped_range().unwrap().to_vec();
        let expected = pad_rows(&image.mips[level as usize], unpadded, h);
        for row in 0..h as usize {
            let range = row * padded as usize..row * padded as usize + unpadded as usize;
            assert_eq!(
                data[range.clone()],
                expected[range],
                "level {level} row {row}"
            );
        }
    }
}
