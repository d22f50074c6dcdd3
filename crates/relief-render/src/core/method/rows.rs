//! The method table's rows, one constant per method, in [`ShadingMethod::ALL`] order.

use super::*;

pub(super) const FLAT: MethodSpec = MethodSpec {
    method: ShadingMethod::Flat,
    label: "(a) no bump, no parallax",
    summary: "The albedo at the pixel's UV, lit with the interpolated vertex normal: one fetch. \
              The stones are only painted on.",
    textures: ALBEDO,
    params: &[],
    default_bias: DefaultBias::HalfScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::Vertex,
    function: "flat_hit",
    family: "flat.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 0,
    main_loop: MainLoop::None,
    shadow: "soft_shadow",
    key: "1",
    effects: Effects::NONE,
};

pub(super) const NORMAL_MAPPED: MethodSpec = MethodSpec {
    method: ShadingMethod::NormalMapped,
    label: "(b) normal mapping",
    summary: "The normal map's normal through the tangent frame: light catches every stone's \
              edge, but nothing moves as the view turns (two fetches).",
    textures: ALBEDO_NORMAL,
    params: &[],
    default_bias: DefaultBias::HalfScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "flat_hit",
    family: "flat.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 0,
    main_loop: MainLoop::None,
    shadow: "soft_shadow",
    key: "2",
    effects: Effects::NONE,
};

pub(super) const PARALLAX_OFFSET: MethodSpec = MethodSpec {
    method: ShadingMethod::ParallaxOffset,
    label: "(c) normal + parallax (offset limiting)",
    summary: "One height fetch shifts the UV by (h·s + b)·v.xy, without dividing by v.z: \
              cheap and bounded, but it swims at grazing views and never occludes.",
    textures: ALL_MAPS,
    params: &[Param::Scale, Param::Bias],
    default_bias: DefaultBias::HalfScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "parallax_offset_hit",
    family: "flat.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 1,
    main_loop: MainLoop::Once,
    shadow: "soft_shadow",
    key: "3",
    effects: HEIGHT_EFFECTS,
};

pub(super) const STEEP: MethodSpec = MethodSpec {
    method: ShadingMethod::Steep,
    label: "steep parallax",
    summary: "Marches the view ray down through 8–32 layers of the relief and stops at the \
              first layer below the surface: occlusion appears, with staircase bands.",
    textures: ALL_MAPS,
    params: MARCH_PARAMS,
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "steep_hit",
    family: "march.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 1,
    main_loop: MainLoop::Layers,
    shadow: "soft_shadow",
    key: "4",
    effects: HEIGHT_EFFECTS,
};

pub(super) const OCCLUSION: MethodSpec = MethodSpec {
    method: ShadingMethod::Occlusion,
    label: "parallax occlusion mapping",
    summary: "Steep's march, then the straight line between the last two layers is \
              intersected with the surface: smooth at the same cost; thin features can \
              still fall between layers.",
    textures: ALL_MAPS,
    params: MARCH_PARAMS,
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "occlusion_hit",
    family: "march.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 1,
    main_loop: MainLoop::Layers,
    shadow: "soft_shadow",
    key: "5",
    effects: HEIGHT_EFFECTS,
};

pub(super) const RELIEF: MethodSpec = MethodSpec {
    method: ShadingMethod::Relief,
    label: "relief mapping",
    summary: "Steep's march, then a binary search between the last two layers (6 more \
              fetches): converges on the intersection the linear search bracketed.",
    textures: ALL_MAPS,
    params: &[
        Param::Scale,
        Param::Bias,
        Param::MinLayers,
        Param::MaxLayers,
        Param::RefineSteps,
    ],
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "relief_hit",
    family: "march.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 1,
    main_loop: MainLoop::Layers,
    shadow: "soft_shadow",
    key: "6",
    effects: HEIGHT_EFFECTS,
};

pub(super) const CONE: MethodSpec = MethodSpec {
    method: ShadingMethod::Cone,
    label: "cone-step mapping",
    summary: "Relaxed cone stepping: each step goes as far as the cone of space above the \
              texel allows (baked from the height map), never less than one layer, then \
              the secant between the last two points: strides over open ground.",
    textures: CONE_MAPS,
    params: &[
        Param::Scale,
        Param::Bias,
        Param::MinLayers,
        Param::MaxLayers,
        Param::ConeSteps,
    ],
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "cone_hit",
    family: "cone.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 2,
    main_loop: MainLoop::Cones,
    shadow: "soft_shadow",
    key: "8",
    effects: HEIGHT_EFFECTS,
};

pub(super) const CONE_RELIEF: MethodSpec = MethodSpec {
    method: ShadingMethod::ConeRelief,
    label: "cone stepping + binary search",
    summary: "Relaxed cone steps until the ray is inside the relief (a relaxed cone never \
              lets it pass through a wall), then relief mapping's binary search between \
              the last two points.",
    textures: CONE_MAPS,
    params: &[
        Param::Scale,
        Param::Bias,
        Param::MinLayers,
        Param::MaxLayers,
        Param::ConeSteps,
        Param::RefineSteps,
    ],
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "cone_relief_hit",
    family: "cone.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 2,
    main_loop: MainLoop::Cones,
    shadow: "soft_shadow",
    key: "9",
    effects: HEIGHT_EFFECTS,
};

pub(super) const EXACT: MethodSpec = MethodSpec {
    method: ShadingMethod::Exact,
    label: "exact tracer (max-mip)",
    summary: "Walks a pyramid of the height map's maxima, cell boundary to cell boundary, \
              climbing over open ground and descending where the ray dips, then solves the ray \
              against the bilinear patch exactly: never steps over a feature, no layers.",
    textures: PYRAMID_MAPS,
    params: &[Param::Scale, Param::Bias],
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::Surface,
    normal: NormalSource::NormalMap,
    function: "exact_hit",
    family: "exact.wgsl",
    paths: BOTH_PATHS,
    fetches_per_step: 2,
    main_loop: MainLoop::Trace,
    shadow: "exact_shadow",
    key: "0",
    effects: HEIGHT_EFFECTS,
};

pub(super) const REFERENCE: MethodSpec = MethodSpec {
    method: ShadingMethod::Reference,
    label: "true displacement (reference)",
    summary: "Every face becomes a grid with one quad per height texel, displaced along the \
              normal in the vertex stage: real geometry and real silhouettes, the truth \
              the others approximate, at millions of triangles.",
    textures: ALL_MAPS,
    params: &[Param::Scale, Param::Bias, Param::GridDensity],
    default_bias: DefaultBias::FullScale,
    vertex: VertexStage::DisplacedGrid,
    normal: NormalSource::NormalMap,
    function: "reference_hit",
    family: "reference.wgsl",
    paths: FORWARD,
    fetches_per_step: 0,
    main_loop: MainLoop::None,
    shadow: "soft_shadow",
    key: "7",
    effects: REFERENCE_EFFECTS,
};
