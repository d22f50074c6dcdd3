//! The shader library, without a GPU: every method's composition parses and validates with
//! naga, each entry point reads exactly the textures its method's row declares, the uniform
//! structs' WGSL layout equals Rust's, every method function is callable from a compute entry
//! point (which also proves no loop uses implicit-derivative sampling), and a broken file is
//! reported with its name and line.

use std::collections::BTreeSet;
use std::path::Path;

use relief_material::{Effects, ShadingMethod, TextureSlot};
use relief_render::compute_path::ShadedFormat;
use relief_render::method::{VertexStage, spec};
use relief_render::shader::{ENTRY_POINTS, ShaderLibrary};
use relief_render::variant::{DrawPart, VariantKey, texture_binding, vertex_entry};

const MATERIAL_GROUP: u32 = 2;

fn validated(method: ShadingMethod) -> (naga::Module, naga::valid::ModuleInfo) {
    let composed = ShaderLibrary::bundled().compose(method);
    let module = composed
        .validate()
        .unwrap_or_else(|error| panic!("{}: {error}", method.id()));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("validates");
    (module, info)
}

fn textures_used(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    entry: &str,
) -> BTreeSet<u32> {
    bindings_used(module, info, entry)
        .into_iter()
        .filter(|&(group, _, _)| group == MATERIAL_GROUP)
        .map(|(_, binding, _)| binding)
        .filter(|&binding| TextureSlot::ALL.map(texture_binding).contains(&binding))
        .collect()
}

#[test]
fn every_method_composes_validates_and_has_every_entry_point() {
    ShaderLibrary::bundled()
        .validate_all()
        .expect("the bundled library composes for every method");
    for &method in ShadingMethod::ALL {
        let (module, _) = validated(method);
        for (name, stage, _) in ENTRY_POINTS {
            assert!(
                module
                    .entry_points
                    .iter()
                    .any(|e| e.name == name && e.stage == stage),
                "{}: no {stage:?} entry {name}",
                method.id()
            );
        }
    }
}

#[test]
fn each_method_reads_exactly_the_textures_its_row_declares() {
    for &method in ShadingMethod::ALL {
        let row = spec(method);
        let (module, info) = validated(method);
        let key = VariantKey::new(method, true);
        let mut used = textures_used(&module, &info, "fs_shade");
        for &part in key.parts() {
            let vertex = textures_used(&module, &info, vertex_entry(key, part));
            for &binding in &vertex {
                let slot = TextureSlot::ALL
                    .into_iter()
                    .find(|&slot| texture_binding(slot) == binding)
                    .expect("a texture binding");
                assert!(
                    row.samples_in_vertex_stage(slot),
                    "{}: the vertex stage reads {slot:?}, but the row does not say so",
                    method.id()
                );
            }
            used.extend(vertex);
        }
        let declared: BTreeSet<u32> = row
            .textures
            .iter()
            .map(|&slot| texture_binding(slot))
            .collect();
        assert_eq!(
            used,
            declared,
            "{} reads {used:?} but declares {declared:?}",
            method.id()
        );
        assert_eq!(
            key.parts().contains(&DrawPart::Grid),
            row.vertex == VertexStage::DisplacedGrid
        );
    }
}

#[test]
fn uniform_structs_in_wgsl_have_rusts_layout() {
    let (module, _) = validated(ShadingMethod::Relief);
    for layout in relief_render::uniforms::layouts() {
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, ty)| ty.name.as_deref() == Some(layout.name))
            .unwrap_or_else(|| panic!("struct {} is not in the composed module", layout.name));
        let naga::TypeInner::Struct { members, span } = &ty.inner else {
            panic!("{} is not a struct", layout.name);
        };
        let wgsl: Vec<(String, u32)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
            .collect();
        let rust: Vec<(String, u32)> = layout
            .fields
            .iter()
            .map(|f| (f.name.to_owned(), f.offset as u32))
            .collect();
        assert_eq!(wgsl, rust, "{}: member offsets differ", layout.name);
        assert_eq!(*span as usize, layout.size, "{}: size differs", layout.name);
    }
}

/// A compute entry point over the same functions: what the stability harness and the compute
/// shading path will build on. naga refuses it if any method samples with implicit derivatives.
const COMPUTE_ENTRY: &str = "
@group(3) @binding(7) var<storage, read_write> results: array<vec4<f32>>;

@compute @workgroup_size(8, 8)
fn cs_march(@builtin(global_invocation_id) id: vec3<u32>) {
    let uv = vec2<f32>(f32(id.x), f32(id.y)) / 64.0;
    let tbn = TangentFrame(vec3<f32>(1.0, 0.0, 0.0), vec3<f32>(0.0, 1.0, 0.0), vec3<f32>(0.0, 0.0, 1.0));
    let s = Surface(uv, vec2<f32>(1.0 / 64.0, 0.0), vec2<f32>(0.0, 1.0 / 64.0), tbn, normalize(vec3<f32>(0.5, 0.2, 0.8)), vec3<f32>(0.0), 0.0);
    let hit = method_hit(s);
    let light = method_light(s, hit);
    results[id.y * 64u + id.x] = vec4<f32>(hit.uv, hit.z + light, select(0.0, f32(hit.steps), method_keep(s, hit)));
}
";

#[test]
fn every_method_function_is_callable_from_a_compute_entry_point() {
    let library = ShaderLibrary::bundled();
    let variants = ShadingMethod::ALL.iter().flat_map(|&method| {
        [Effects::NONE, Effects::ALL.masked(spec(method).effects)].map(|effects| (method, effects))
    });
    for (method, effects) in variants {
        let mut composed = library.compose_functions_with(method, effects);
        ShaderLibrary::append(
            &mut composed,
            Path::new("compute test entry"),
            COMPUTE_ENTRY,
        );
        composed
            .validate()
            .unwrap_or_else(|error| panic!("{}: not callable from compute: {error}", method.id()));
    }
    // The check has teeth: an implicit-derivative fetch in a method function is refused.
    let mut broken = ShaderLibrary::bundled();
    let march = broken.file_mut("march.wgsl").expect("march.wgsl");
    let fetch =
        "let h = textureSampleLevel(height_map, material_sampler, entry_uv + z * uv_per_z, lod).r;";
    assert!(
        march.text.contains(fetch),
        "the march's fetch changed: update this test"
    );
    march.text = march.text.replace(
        fetch,
        "let h = textureSample(height_map, material_sampler, entry_uv + z * uv_per_z).r;",
    );
    let mut composed = broken.compose_functions(ShadingMethod::Steep);
    ShaderLibrary::append(
        &mut composed,
        Path::new("compute test entry"),
        COMPUTE_ENTRY,
    );
    assert!(
        composed.validate().is_err(),
        "textureSample in a loop must not pass"
    );
}

#[test]
fn a_missing_method_function_or_entry_point_is_caught_before_wgpu() {
    let mut library = ShaderLibrary::bundled();
    let march = library.file_mut("march.wgsl").expect("march.wgsl");
    march.text = march
        .text
        .replace("fn occlusion_hit(", "fn occlusion_renamed(");
    let error = library
        .validate_all()
        .expect_err("glue calls a missing function")
        .to_string();
    assert!(error.contains("occlusion_hit"), "{error}");

    let mut library = ShaderLibrary::bundled();
    let vertex = library.file_mut("vertex.wgsl").expect("vertex.wgsl");
    vertex.text = vertex.text.replace("fn vs_seam(", "fn vs_renamed(");
    let error = library
        .validate_all()
        .expect_err("a missing entry point")
        .to_string();
    assert!(error.contains("vs_seam"), "{error}");
}

#[test]
fn a_broken_shader_file_is_reported_with_its_name_and_line() {
    let dir = std::env::temp_dir().join(format!("relief-shader-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    for file in ShaderLibrary::bundled().files {
        let name = file.path.file_name().expect("a file name");
        let mut text = file.text.clone();
        if name == "march.wgsl" {
            text.push_str("\nfn half_written(s: Surface {\n");
        }
        std::fs::write(dir.join(name), text).expect("write shader");
    }
    let broken_line = ShaderLibrary::bundled()
        .file_mut("march.wgsl")
        .map(|file| file.text.lines().count() + 2)
        .expect("march.wgsl");
    let error = ShaderLibrary::load(&dir)
        .expect_err("a syntax error must be reported")
        .to_string();
    assert!(
        error.contains(&format!("march.wgsl:{broken_line}:")),
        "the message names the file and line: {error}"
    );
    assert!(
        error.contains("expected"),
        "the message says what is wrong: {error}"
    );
    std::fs::remove_file(dir.join("flat.wgsl")).expect("remove");
    let missing = ShaderLibrary::load(&dir)
        .expect_err("a missing file must be reported")
        .to_string();
    assert!(missing.contains("flat.wgsl"), "{missing}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The functions `name`'s body calls directly.
fn callees(module: &naga::Module, name: &str) -> Vec<String> {
    let (_, function) = module
        .functions
        .iter()
        .find(|(_, f)| f.name.as_deref() == Some(name))
        .unwrap_or_else(|| panic!("no function {name}"));
    fn walk(block: &naga::Block, module: &naga::Module, out: &mut Vec<String>) {
        for statement in block.iter() {
            match statement {
                naga::Statement::Call { function, .. } => {
                    out.push(module.functions[*function].name.clone().unwrap_or_default());
                }
                naga::Statement::Block(inner) => walk(inner, module, out),
                naga::Statement::If { accept, reject, .. } => {
                    walk(accept, module, out);
                    walk(reject, module, out);
                }
                naga::Statement::Loop {
                    body, continuing, ..
                } => {
                    walk(body, module, out);
                    walk(continuing, module, out);
                }
                _ => {}
            }
        }
    }
    let mut out = Vec::new();
    walk(&function.body, module, &mut out);
    out
}

#[test]
fn an_effect_runs_only_in_variants_whose_material_turned_it_on() {
    let library = ShaderLibrary::bundled();
    for &method in ShadingMethod::ALL {
        let allowed = spec(method).effects;
        let plain = library
            .compose_with(method, Effects::NONE)
            .validate()
            .expect("validates");
        assert!(
            callees(&plain, "method_light").is_empty(),
            "{method}: light runs code without shadows"
        );
        assert!(
            callees(&plain, "method_keep").is_empty(),
            "{method}: keep runs code without silhouettes"
        );
        let all = library
            .compose_with(method, Effects::ALL.masked(allowed))
            .validate()
            .expect("validates");
        if allowed.self_shadow {
            let expected = match spec(method).vertex {
                VertexStage::Surface => spec(method).shadow,
                VertexStage::DisplacedGrid => "shadow_map_visibility",
            };
            assert_eq!(callees(&all, "method_light"), [expected], "{method}");
        }
        if allowed.silhouette {
            assert_eq!(
                callees(&all, "method_keep"),
                ["inside_silhouette"],
                "{method}"
            );
        }
    }
    // Methods without a hit below the face have no effects to run.
    assert!(spec(ShadingMethod::Flat).effects.is_none());
    assert_eq!(
        VariantKey::new(ShadingMethod::Flat, true)
            .with_effects(Effects::ALL)
            .effects,
        Effects::NONE
    );
}

#[test]
fn the_compute_paths_module_validates_and_its_parameters_have_rusts_layout() {
    let library = ShaderLibrary::bundled();
    for &method in ShadingMethod::ALL {
        if !spec(method)
            .paths
            .contains(&relief_render::method::ShadingPath::Compute)
        {
            continue;
        }
        for shaded in ShadedFormat::ALL {
            library
                .compose_compute(method, Effects::NONE, shaded)
                .validate()
                .unwrap_or_else(|error| panic!("{method} storing {shaded:?}: {error}"));
        }
        let module = library
            .compose_compute(method, Effects::NONE, ShadedFormat::Rgba8)
            .validate()
            .unwrap_or_else(|error| panic!("{method}: {error}"));
        assert!(
            module
                .entry_points
                .iter()
                .any(|e| e.name == "cs_shade" && e.stage == naga::ShaderStage::Compute),
            "{method}: no cs_shade"
        );
        for entry in ["cs_tiles", "cs_tile_args"] {
            assert!(
                module
                    .entry_points
                    .iter()
                    .any(|e| e.name == entry && e.stage == naga::ShaderStage::Compute),
                "{method}: no {entry}"
            );
        }
        let (_, draw) = module
            .types
            .iter()
            .find(|(_, ty)| ty.name.as_deref() == Some("ComputeDraw"))
            .expect("ComputeDraw");
        let naga::TypeInner::Struct { members, span } = &draw.inner else {
            panic!("ComputeDraw is not a struct");
        };
        let offsets: Vec<(String, u32)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset))
            .collect();
        let rust = [
            (
                "rect".to_owned(),
                std::mem::offset_of!(relief_render::compute_tiles::ComputeDraw, rect) as u32,
            ),
            (
                "tiles".to_owned(),
                std::mem::offset_of!(relief_render::compute_tiles::ComputeDraw, tiles) as u32,
            ),
        ];
        assert_eq!(offsets, rust, "ComputeDraw's layout differs from Rust's");
        assert_eq!(
            *span as usize,
            std::mem::size_of::<relief_render::compute_tiles::ComputeDraw>()
        );
        let (_, ty) = module
            .types
            .iter()
            .find(|(_, ty)| ty.name.as_deref() == Some("ComputeShade"))
            .expect("ComputeShade");
        let naga::TypeInner::Struct { members, .. } = &ty.inner else {
            panic!("ComputeShade is not a struct");
        };
        let wgsl: Vec<(String, usize)> = members
            .iter()
            .map(|m| (m.name.clone().unwrap_or_default(), m.offset as usize))
            .collect();
        let rust: Vec<(String, usize)> = relief_render::compute_path::COMPUTE_SHADE_FIELDS
            .iter()
            .map(|(name, offset)| ((*name).to_owned(), *offset))
            .collect();
        assert_eq!(wgsl, rust, "ComputeShade's layout differs from Rust's");
    }
}

/// The (group, binding) pairs entry point `entry` of `module` uses, with whether each is a
/// storage buffer.
fn bindings_used(
    module: &naga::Module,
    info: &naga::valid::ModuleInfo,
    entry: &str,
) -> BTreeSet<(u32, u32, bool)> {
    let index = module
        .entry_points
        .iter()
        .position(|e| e.name == entry)
        .unwrap_or_else(|| panic!("no entry point {entry}"));
    let function_info = info.get_entry_point(index);
    module
        .global_variables
        .iter()
        .filter(|(handle, _)| !function_info[*handle].is_empty())
        .filter_map(|(_, variable)| {
            let binding = variable.binding.as_ref()?;
            let storage = matches!(variable.space, naga::AddressSpace::Storage { .. });
            Some((binding.group, binding.binding, storage))
        })
        .collect()
}

/// The visibility buffer: its raster module (`enable primitive_index;` first) validates with the
/// surface vertex stages and `fs_visibility`, which reads nothing but the object block; every
/// compute composition's `cs_shade_visibility` validates, binds exactly its layout's group 3
/// (the visibility target, the output, the parameters, the tile lists, the mesh) and the object
/// slots, and binds the storage buffers the renderer asks the device for
/// (`VISIBILITY_STORAGE_BUFFERS`).
#[test]
fn the_visibility_buffers_entry_points_validate_within_their_storage_buffers() {
    let library = ShaderLibrary::bundled();
    let raster = library.compose_visibility_raster();
    assert!(raster.text.starts_with("enable primitive_index;"));
    let module = raster
        .validate()
        .unwrap_or_else(|error| panic!("visibility raster: {error}"));
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("validates");
    for (name, stage) in [
        ("vs_surface", naga::ShaderStage::Vertex),
        ("vs_surface_tangent", naga::ShaderStage::Vertex),
        ("fs_visibility", naga::ShaderStage::Fragment),
    ] {
        assert!(
            module
                .entry_points
                .iter()
                .any(|e| e.name == name && e.stage == stage),
            "visibility raster: no {stage:?} entry {name}"
        );
    }
    // The object block (group 1, binding 0) and nothing else: no texture, no storage.
    assert_eq!(
        bindings_used(&module, &info, "fs_visibility"),
        BTreeSet::from([(1, 0, false)])
    );
    // The normal modules do not have it (a device without PRIMITIVE_INDEX rejects the builtin).
    assert!(
        !library
            .compose(ShadingMethod::Flat)
            .text
            .contains("primitive_index"),
        "the forward modules must not read primitive_index"
    );
    for &method in ShadingMethod::ALL {
        if !spec(method)
            .paths
            .contains(&relief_render::method::ShadingPath::Compute)
        {
            continue;
        }
        for effects in [Effects::NONE, Effects::ALL.masked(spec(method).effects)] {
            let effects = Effects {
                depth_offset: false,
                ..effects
            };
            let module = library
                .compose_compute(method, effects, ShadedFormat::Float)
                .validate()
                .unwrap_or_else(|error| panic!("{method}: {error}"));
            let info = naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::all(),
            )
            .validate(&module)
            .expect("validates");
            let used = bindings_used(&module, &info, "cs_shade_visibility");
            let group3: BTreeSet<u32> = used
                .iter()
                .filter(|(group, _, _)| *group == 3)
                .map(|(_, binding, _)| *binding)
                .collect();
            assert_eq!(
                group3,
                BTreeSet::from([4, 6, 9, 10, 11, 14, 15]),
                "{method}: cs_shade_visibility's group 3 differs from visibility_layout"
            );
            // Each pixel's transform comes from the object slots (one dispatch per batch).
            assert!(
                used.contains(&(1, 1, true)),
                "{method}: cs_shade_visibility does not read the object slots: {used:?}"
            );
            let storage = used.iter().filter(|(_, _, storage)| *storage).count();
            assert_eq!(
                storage,
                relief_render::compute_path::VISIBILITY_STORAGE_BUFFERS as usize,
                "{method}: cs_shade_visibility binds {storage} storage buffers: {used:?}"
            );
        }
    }
}
