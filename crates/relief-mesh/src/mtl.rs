//! MTL handling: the material loader given to `tobj`, texture-option stripping and the
//! conversion of `tobj` materials into [`MaterialDesc`].

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::text;

/// A texture named by a material.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TextureRef {
    /// The texture file, resolved relative to the folder of the MTL file that names it.
    pub path: PathBuf,
    /// Whether that file exists (checked once, at load time).
    pub exists: bool,
    /// The `-bm` bump multiplier (1.0 when absent). Only meaningful for normal/height maps: for
    /// a bump map it scales the strength of the normal map baked from it.
    pub bump_multiplier: f32,
    /// Named by `map_Bump` / `bump` rather than `norm`: a bump (height) map by the MTL
    /// specification, though many exporters write normal maps there, so whoever loads it decides
    /// by the file's content.
    pub from_bump: bool,
    /// How much the normal map's x and y are scaled before renormalising: glTF's
    /// `normalTexture.scale`; 1 for MTL maps.
    pub normal_scale: f32,
    /// The encoded image when the file embeds it (a `data:` URI or a GLB buffer view); `path`
    /// then only names it (`scene.glb#image0`) and is never opened. Decoding is the material
    /// crate's business, so the bytes stay encoded here.
    #[serde(skip)]
    pub embedded: Option<std::sync::Arc<[u8]>>,
}

impl TextureRef {
    /// A texture file at `path`, looked up now.
    pub fn file(path: PathBuf, bump_multiplier: f32, from_bump: bool) -> Self {
        let exists = path.is_file();
        TextureRef {
            path,
            exists,
            bump_multiplier,
            from_bump,
            normal_scale: 1.0,
            embedded: None,
        }
    }
}

/// Relief-mapping parameters a mesh file sets for one material (glTF `extras.relief`; MTL has
/// none). Each is `None` when the file leaves it to the settings.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct ReliefParams {
    /// Relief depth `s`.
    pub scale: Option<f32>,
    /// Bias `b`.
    pub bias: Option<f32>,
    /// The shading method's name, as the file spells it; the app checks it against the
    /// methods it knows.
    pub method: Option<String>,
}

/// The parts of an MTL material relief uses.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MaterialDesc {
    /// `newmtl` name.
    pub name: String,
    /// `Kd` (default 0.8 grey).
    pub diffuse: [f32; 3],
    /// `Ns` (default 0).
    pub shininess: f32,
    /// `map_Kd`.
    pub albedo_map: Option<TextureRef>,
    /// `norm`, else `map_Bump` / `bump` (then [`TextureRef::from_bump`] is set: the file may hold
    /// a height map).
    pub normal_map: Option<TextureRef>,
    /// `disp` / `map_disp` (glTF: `extras.relief.height`).
    pub height_map: Option<TextureRef>,
    /// The file's own relief parameters for this material.
    pub relief: ReliefParams,
}

/// Options that take exactly this many arguments.
fn option_arity(opt: &str) -> Option<(usize, usize)> {
    Some(match opt {
        "-blendu" | "-blendv" | "-boost" | "-bm" | "-clamp" | "-texres" | "-imfchan" | "-type"
        | "-colorspace" | "-cc" => (1, 1),
        "-mm" => (2, 2),
        "-o" | "-s" | "-t" => (1, 3),
        _ => return None,
    })
}

/// Splits a texture statement (what follows `map_Kd` etc.) into the file name and the bump
/// multiplier. Options (`-bm 3`, `-s 1 1 1`, `-clamp on`, ...) may come before or after the
/// file name; the file name itself may contain spaces. Backslashes become `/`.
pub(crate) fn parse_texture_spec(spec: &str) -> (String, f32) {
    // Tokens with their byte ranges.
    let mut toks: Vec<(usize, usize)> = Vec::new();
    let b = spec.as_bytes();
    let mut i = 0;
    while i < b.len() {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while i < b.len() && !b[i].is_ascii_whitespace() {
            i += 1;
        }
        if i > start {
            toks.push((start, i));
        }
    }
    let tok = |k: usize| &spec[toks[k].0..toks[k].1];
    let mut bm = 1.0f32;
    // Consumes the option at k; returns the index after its arguments.
    let consume = |k: usize, bm: &mut f32| -> usize {
        let name = tok(k);
        let Some((min, max)) = option_arity(name) else {
            return k + 1;
        };
        let mut j = k + 1;
        let mut taken = 0;
        while j < toks.len() && taken < max {
            let t = tok(j);
            let numeric = t.parse::<f32>().is_ok();
            if taken >= min && !numeric {
                break;
            }
            if name == "-bm"
                && let Ok(v) = t.parse::<f32>()
                && v.is_finite()
            {
                *bm = v;
            }
            j += 1;
            taken += 1;
        }
        j
    };
    let mut k = 0;
    while k < toks.len() && option_arity(tok(k)).is_some() {
        k = consume(k, &mut bm);
    }
    if k >= toks.len() {
        return (String::new(), bm);
    }
    let first = k;
    let mut end = toks.len();
    let mut j = first + 1;
    while j < toks.len() {
        if option_arity(tok(j)).is_some() {
            end = j;
            break;
        }
        j += 1;
    }
    let mut j = end;
    while j < toks.len() {
        j = consume(j, &mut bm);
    }
    let name = spec[toks[first].0..toks[end - 1].1].replace('\\', "/");
    (name, bm)
}

/// One MTL file the loader was asked for.
#[derive(Debug, Default)]
pub(crate) struct MtlLog {
    /// (MTL path, number of materials it contributed), in load order.
    pub loaded: Vec<(PathBuf, usize)>,
    pub warnings: Vec<String>,
    /// Libraries already read: a repeated `mtllib` line adds nothing (each library is read,
    /// and each of its textures later decoded, once per file however often it is named).
    pub seen: std::collections::HashSet<PathBuf>,
    /// How many `mtllib` lines named a library already read.
    pub repeats: usize,
    /// Every library asked for, read or not (a missing one too: a file watcher follows it).
    pub requested: Vec<PathBuf>,
}

/// The material loader handed to `tobj::load_obj_buf`: reads and normalises the MTL text.
pub(crate) fn load_mtl(base_dir: &Path, name: &Path, log: &RefCell<MtlLog>) -> tobj::MTLLoadResult {
    let path = base_dir.join(name);
    if !log.borrow().requested.contains(&path) {
        log.borrow_mut().requested.push(path.clone());
    }
    let identity = std::fs::canonicalize(&path).unwrap_or_else(|_| path.clone());
    if !log.borrow_mut().seen.insert(identity) {
        let mut log = log.borrow_mut();
        log.repeats += 1;
        log.loaded.push((path, 0));
        return Ok((Vec::new(), Default::default()));
    }
    let bytes = match relief_fs::read(&path, relief_fs::Limit::MaterialLibrary) {
        Ok(b) => b,
        Err(e) => {
            log.borrow_mut().warnings.push(format!(
                "material library {} not loaded: {e}",
                path.display()
            ));
            return Err(tobj::LoadError::OpenFileFailed);
        }
    };
    let (text, _fixes) = text::normalise_mtl(&bytes);
    match tobj::load_mtl_buf(&mut text.as_bytes()) {
        Ok((mats, map)) => {
            log.borrow_mut().loaded.push((path, mats.len()));
            Ok((mats, map))
        }
        Err(e) => {
            log.borrow_mut().warnings.push(format!(
                "material library {} not parsed: {e}",
                path.display()
            ));
            Err(e)
        }
    }
}

fn texture(dir: &Path, spec: Option<&str>, from_bump: bool) -> Option<TextureRef> {
    let (name, bm) = parse_texture_spec(spec?);
    if name.is_empty() {
        return None;
    }
    Some(TextureRef::file(dir.join(&name), bm, from_bump))
}

/// Converts `tobj`'s materials, resolving textures relative to the MTL each came from.
pub(crate) fn convert(mats: &[tobj::Material], log: &MtlLog, base_dir: &Path) -> Vec<MaterialDesc> {
    let mut dirs: Vec<PathBuf> = Vec::with_capacity(mats.len());
    for (p, n) in &log.loaded {
        let d = p
            .parent()
            .map_or_else(|| base_dir.to_path_buf(), Path::to_path_buf);
        dirs.extend(std::iter::repeat_n(d, *n));
    }
    mats.iter()
        .enumerate()
        .map(|(i, m)| {
            let dir = dirs.get(i).map_or(base_dir, PathBuf::as_path);
            let unknown = |k: &str| m.unknown_param.get(k).map(String::as_str);
            let norm = unknown("norm");
            // `norm` wins over `map_Bump` / `bump` (tobj reads all three spellings of the latter
            // into `normal_texture`).
            let (normal, from_bump) = match norm {
                Some(norm) => (Some(norm), false),
                None => (m.normal_texture.as_deref(), true),
            };
            let height = unknown("disp").or(unknown("map_disp"));
            MaterialDesc {
                name: m.name.clone(),
                diffuse: m.diffuse.unwrap_or([0.8; 3]),
                shininess: m.shininess.unwrap_or(0.0),
                albedo_map: texture(dir, m.diffuse_texture.as_deref(), false),
                normal_map: texture(dir, normal, from_bump),
                height_map: texture(dir, height, false),
                relief: ReliefParams::default(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::parse_texture_spec as p;

    #[test]
    fn texture_options_are_stripped() {
        assert_eq!(p("-bm 3 bump.jpg"), ("bump.jpg".into(), 3.0));
        assert_eq!(p("-s 1 1 1 -o 0.1 a b.png"), ("a b.png".into(), 1.0));
        assert_eq!(p("-s 0.1 0.2 specular.jpg"), ("specular.jpg".into(), 1.0));
        assert_eq!(p("-clamp on -texres 512 x.png "), ("x.png".into(), 1.0));
        assert_eq!(
            p("-imfchan r bumpmap2.jpg -bm 1.5"),
            ("bumpmap2.jpg".into(), 1.5)
        );
        assert_eq!(p("-mm 0.1 0.3 h.jpg"), ("h.jpg".into(), 1.0));
        assert_eq!(p("-type cube_top s.jpg"), ("s.jpg".into(), 1.0));
        assert_eq!(p("-blendu on diffuse.jpg"), ("diffuse.jpg".into(), 1.0));
        assert_eq!(p("bump -bm 2 bump 01.png").0, "bump");
        assert_eq!(p("-bm 2 bump 01.png"), ("bump 01.png".into(), 2.0));
        assert_eq!(p("tex\\a.png"), ("tex/a.png".into(), 1.0));
        assert_eq!(p("-bm 2").0, "");
    }
}
