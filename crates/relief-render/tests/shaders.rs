//! Every shader variant parses and validates with naga, without a GPU, and each fragment entry
//! point reads exactly the textures its shading method declares.

use std::collections::BTreeSet;

use relief_material::{ShadingMethod, TextureSlot, VariantKey};
use relief_render::shader::{bundled_surface_shader, load_shader, validate_surface};
use relief_render::variant::{texture_binding, variant_shader};

const MATERIAL_GROUP: u32 = 2;

#[test]
fn every_variant_names_entry_points_that_exist_with_the_right_stage() {
    validate_surface(&bundled_surface_shader())
        .expect("the bundled shader has every variant's entry points");
    let mut renamed = bundled_surface_shader();
    renamed.text = renamed
        .text
        .replace("fn vs_position_normal_uv(", "fn vs_renamed(");
    let error = validate_surface(&renamed)
        .expect_err("a missing entry point is caught before wgpu")
        .to_string();
    assert!(
        error.contains("vs_position_normal_uv") && error.contains("surface.wgsl"),
        "{error}"
    );
}

#[test]
fn each_fragment_entry_reads_exactly_its_methods_textures() {
    let source = bundled_surface_shader();
    let module = naga::front::wgsl::parse_str(&source.text).expect("parses");
    let info = naga::valid::Validator::new(
        naga::valid::ValidationFlags::all(),
        naga::valid::Capabilities::all(),
    )
    .validate(&module)
    .expect("validates");
    for &method in ShadingMethod::ALL {
        let entry = variant_shader(VariantKey::new(method, true)).fragment_entry;
        let index = module
            .entry_points
            .iter()
            .position(|e| e.name == entry)
            .expect("entry exists");
        let function_info = info.get_entry_point(index);
        let used: BTreeSet<u32> = module
            .global_variables
            .iter()
            .filter(|(handle, _)| !function_info[*handle].is_empty())
            .filter_map(|(_, variable)| variable.binding.as_ref())
            .filter(|binding| binding.group == MATERIAL_GROUP)
            .map(|binding| binding.binding)
            .filter(|&binding| binding >= texture_binding(TextureSlot::Albedo))
            .collect();
        let declared: BTreeSet<u32> = method
            .texture_slots()
            .iter()
            .map(|&slot| texture_binding(slot))
            .collect();
        assert_eq!(
            used,
            declared,
            "{entry} reads texture bindings {used:?}, but {} declares {declared:?}",
            method.id()
        );
    }
}

#[test]
fn a_broken_shader_file_is_reported_with_its_name_and_line() {
    let dir = std::env::temp_dir().join(format!("relief-shader-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    let path = dir.join("broken.wgsl");
    let mut text = bundled_surface_shader().text;
    let broken_line = text.lines().count() + 2;
    text.push_str("\nfn half_written(input: VertexOutput {\n");
    std::fs::write(&path, text).expect("write shader");
    let error = load_shader(&path)
        .expect_err("a syntax error must be reported")
        .to_string();
    assert!(
        error.contains(&format!("broken.wgsl:{broken_line}:")),
        "the message names the file: {error}"
    );
    assert!(
        error.contains("expected"),
        "the message says what is wrong: {error}"
    );
    let missing = load_shader(&dir.join("absent.wgsl"))
        .expect_err("a missing file must be reported")
        .to_string();
    assert!(missing.contains("absent.wgsl"), "{missing}");
    let _ = std::fs::remove_dir_all(&dir);
}
