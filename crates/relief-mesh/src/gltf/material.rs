//! glTF materials as [`MaterialDesc`]s: `baseColorTexture` is the albedo, `normalTexture` the
//! normal map with its `scale`, `extras.relief.height` the height map with the relief
//! parameters beside it. Textures the material model has no slot for (occlusion,
//! metallic-roughness, emissive) are named in the report as ignored. relief has one UV set, so
//! a `KHR_texture_transform` is baked into the UVs of the primitives using the material.

use std::path::Path;
use std::sync::Arc;

use super::accessor::Buffers;
use super::uri::{self, Resolved};
use crate::{MaterialDesc, MeshError, ReliefParams, TextureRef};

/// The largest relief depth or bias `extras.relief` accepts: the shaders' bound on `s`.
const MAX_RELIEF: f64 = 1000.0;

/// A `KHR_texture_transform`: `uv' = T · R · S · uv` in glTF UV space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct UvTransform {
    pub offset: [f32; 2],
    pub rotation: f32,
    pub scale: [f32; 2],
}

/// The transform that changes nothing.
const IDENTITY: UvTransform = UvTransform {
    offset: [0.0, 0.0],
    rotation: 0.0,
    scale: [1.0, 1.0],
};

impl UvTransform {
    /// The transformed glTF UV (the extension's matrix, column-major: rotation columns
    /// `(cos, sin)` and `(−sin, cos)`).
    pub fn apply(&self, uv: [f32; 2]) -> [f32; 2] {
        let (s, c) = self.rotation.sin_cos();
        let (x, y) = (uv[0] * self.scale[0], uv[1] * self.scale[1]);
        [
            c * x - s * y + self.offset[0],
            s * x + c * y + self.offset[1],
        ]
    }
}

/// The file's materials, in file order, each with the UV transform its primitives get.
pub(crate) struct Materials {
    pub descs: Vec<MaterialDesc>,
    pub uv_transforms: Vec<Option<UvTransform>>,
    pub warnings: Vec<String>,
}

/// A material's name as messages show it.
fn material_name(material: &gltf::Material<'_>) -> String {
    match (material.name(), material.index()) {
        (Some(name), _) if !name.is_empty() => name.to_owned(),
        (_, Some(index)) => format!("#{index}"),
        _ => "default".to_owned(),
    }
}

/// One glTF image as a texture: a file inside the glTF file's folder, or embedded bytes.
fn image_ref(buffers: &Buffers<'_>, image: &gltf::Image<'_>) -> Result<TextureRef, MeshError> {
    let path = buffers.path;
    let what = format!("image {}", image.index());
    let embedded = |bytes: Arc<[u8]>| {
        let name = path
            .file_name()
            .map_or_else(String::new, |n| n.to_string_lossy().into_owned());
        let mut texture = TextureRef::file(
            path.with_file_name(format!("{name}#image{}", image.index())),
            1.0,
            false,
        );
        texture.exists = true;
        texture.embedded = Some(bytes);
        texture
    };
    match image.source() {
        gltf::image::Source::Uri { uri, .. } => match uri::resolve(path, &what, uri)? {
            Resolved::Bytes(bytes) => Ok(embedded(bytes.into())),
            Resolved::File(file) => Ok(TextureRef::file(file, 1.0, false)),
        },
        gltf::image::Source::View { view, .. } => {
            let bytes = buffers.data.get(view.buffer().index()).and_then(|data| {
                data.get(view.offset()..view.offset().checked_add(view.length())?)
            });
            match bytes {
                Some(bytes) => Ok(embedded(bytes.into())),
                None => Err(MeshError::GltfData {
                    path: path.to_owned(),
                    what,
                    problem: format!(
                        "buffer view {} reaches past the end of buffer {}",
                        view.index(),
                        view.buffer().index()
                    ),
                }),
            }
        }
    }
}

/// The material's `extras.relief`: its height texture index and parameters, type-checked.
fn relief_extras(
    path: &Path,
    material: &gltf::Material<'_>,
    texture_count: usize,
) -> Result<Option<(usize, ReliefParams)>, MeshError> {
    let fail = |problem: String| MeshError::GltfMaterial {
        path: path.to_owned(),
        material: material_name(material),
        problem,
    };
    let Some(raw) = material.extras() else {
        return Ok(None);
    };
    let extras: serde_json::Value =
        serde_json::from_str(raw.get()).map_err(|e| fail(format!("extras are not JSON: {e}")))?;
    let Some(relief) = extras.get("relief") else {
        return Ok(None);
    };
    let Some(relief) = relief.as_object() else {
        return Err(fail(format!("must be an object, not {relief}")));
    };
    let mut params = ReliefParams::default();
    let mut height = None;
    for (key, value) in relief {
        let number = |name: &str| match value.as_f64() {
            Some(v) if v.is_finite() && v.abs() <= MAX_RELIEF => Ok(v as f32),
            _ => Err(fail(format!(
                "{name} must be a number from -{MAX_RELIEF} to {MAX_RELIEF}, not {value}"
            ))),
        };
        match key.as_str() {
            "height" => match value.as_u64() {
                Some(index) if (index as usize) < texture_count => height = Some(index as usize),
                _ => {
                    return Err(fail(format!(
                        "height must be a texture index from 0 to {}, not {value}",
                        texture_count.saturating_sub(1)
                    )));
                }
            },
            "scale" => params.scale = Some(number("scale")?),
            "bias" => params.bias = Some(number("bias")?),
            "method" => match value.as_str() {
                Some(name) => params.method = Some(name.to_owned()),
                None => return Err(fail(format!("method must be a string, not {value}"))),
            },
            other => {
                return Err(fail(format!(
                    "unknown key \"{other}\" (known: height, scale, bias, method)"
                )));
            }
        }
    }
    match height {
        Some(index) => Ok(Some((index, params))),
        None => Err(fail("needs `height`, a texture index".into())),
    }
}

/// A normal texture's `KHR_texture_transform` (the crate parses it for `textureInfo` only),
/// with the texture coordinate set it reads.
fn normal_transform(info: &gltf::material::NormalTexture<'_>) -> (Option<UvTransform>, u32) {
    let Some(value) = info.extension_value("KHR_texture_transform") else {
        return (None, info.tex_coord());
    };
    let pair = |key: &str, default: f32| {
        let get = |k: usize| {
            value
                .get(key)
                .and_then(|v| v.get(k))
                .and_then(serde_json::Value::as_f64)
                .map_or(default, |v| v as f32)
        };
        [get(0), get(1)]
    };
    let rotation = value
        .get("rotation")
        .and_then(serde_json::Value::as_f64)
        .map_or(0.0, |v| v as f32);
    let set = value
        .get("texCoord")
        .and_then(serde_json::Value::as_u64)
        .map_or(info.tex_coord(), |v| v as u32);
    let uv = UvTransform {
        offset: pair("offset", 0.0),
        rotation,
        scale: pair("scale", 1.0),
    };
    (Some(uv), set)
}

/// A `textureInfo`'s UV transform, with the texture coordinate set it reads.
fn info_transform(info: &gltf::texture::Info<'_>) -> (Option<UvTransform>, u32) {
    let transform = info.texture_transform();
    let set = transform
        .as_ref()
        .and_then(|t| t.tex_coord())
        .unwrap_or(info.tex_coord());
    let uv = transform.map(|t| UvTransform {
        offset: t.offset(),
        rotation: t.rotation(),
        scale: t.scale(),
    });
    (uv, set)
}

fn linear_to_srgb(v: f32) -> f32 {
    let v = if v.is_finite() {
        v.clamp(0.0, 1.0)
    } else {
        1.0
    };
    if v <= 0.003_130_8 {
        v * 12.92
    } else {
        1.055 * v.powf(1.0 / 2.4) - 0.055
    }
}

/// One material converted, its UV transform and what the report says about it.
fn convert_one(
    buffers: &Buffers<'_>,
    document: &gltf::Document,
    material: &gltf::Material<'_>,
    warnings: &mut Vec<String>,
) -> Result<(MaterialDesc, Option<UvTransform>), MeshError> {
    let name = material_name(material);
    let pbr = material.pbr_metallic_roughness();
    let texture = |texture: gltf::Texture<'_>| image_ref(buffers, &texture.source());
    let mut sets = Vec::new();
    let mut transforms = Vec::new();
    let albedo_map = match pbr.base_color_texture() {
        Some(info) => {
            let (uv, set) = info_transform(&info);
            transforms.push(uv);
            sets.push(("baseColorTexture", set));
            Some(texture(info.texture())?)
        }
        None => None,
    };
    let normal_map = match material.normal_texture() {
        Some(info) => {
            let (uv, set) = normal_transform(&info);
            transforms.push(uv);
            sets.push(("normalTexture", set));
            let mut map = texture(info.texture())?;
            map.normal_scale = if info.scale().is_finite() {
                info.scale()
            } else {
                1.0
            };
            Some(map)
        }
        None => None,
    };
    let (height_map, relief) =
        match relief_extras(buffers.path, material, document.textures().len())? {
            Some((index, params)) => {
                let height = document.textures().nth(index).map(texture).transpose()?;
                (height, params)
            }
            None => (None, ReliefParams::default()),
        };
    for (slot, set) in sets {
        if set != 0 {
            warnings.push(format!(
                "material '{name}': {slot} reads TEXCOORD_{set}; relief reads set 0 only, so it is drawn with set 0"
            ));
        }
    }
    let mut ignored = Vec::new();
    if material.occlusion_texture().is_some() {
        ignored.push("occlusionTexture (the material model has no occlusion slot)");
    }
    if pbr.metallic_roughness_texture().is_some() {
        ignored.push("metallicRoughnessTexture");
    }
    if material.emissive_texture().is_some() {
        ignored.push("emissiveTexture");
    }
    if !ignored.is_empty() {
        warnings.push(format!(
            "material '{name}': ignored: {}",
            ignored.join(", ")
        ));
    }
    let uv = transforms.first().copied().flatten();
    if transforms
        .iter()
        .any(|t| t.unwrap_or(IDENTITY) != uv.unwrap_or(IDENTITY))
    {
        warnings.push(format!(
            "material '{name}': its textures have different KHR_texture_transforms; relief has one UV set, so all use the {}'s",
            if albedo_map.is_some() { "baseColorTexture" } else { "normalTexture" }
        ));
    }
    let [r, g, b, _] = pbr.base_color_factor();
    let roughness = pbr.roughness_factor().clamp(0.0, 1.0);
    let desc = MaterialDesc {
        name: name.clone(),
        diffuse: [r, g, b].map(linear_to_srgb),
        // The Blinn-Phong exponent of a roughness (0 at roughness 1, as an MTL without `Ns`).
        shininess: (2.0 / roughness.powi(4).max(1e-3) - 2.0).min(1000.0),
        albedo_map,
        normal_map,
        height_map,
        relief,
    };
    Ok((desc, uv))
}

/// Every material of the document converted, in file order.
pub(crate) fn convert(
    buffers: &Buffers<'_>,
    document: &gltf::Document,
) -> Result<Materials, MeshError> {
    let mut out = Materials {
        descs: Vec::new(),
        uv_transforms: Vec::new(),
        warnings: Vec::new(),
    };
    for material in document.materials() {
        let (desc, uv) = convert_one(buffers, document, &material, &mut out.warnings)?;
        out.descs.push(desc);
        out.uv_transforms.push(uv);
    }
    Ok(out)
}
