//! The method table: one row per [`ShadingMethod`], from which pipelines, bind-group layouts,
//! the shader glue, the overlay, key-map defaults, `--help` and the docs tables are generated.
//!
//! Adding a method is one enum line in `relief-material`, one row in `rows.rs` and its arm in
//! [`spec`] (the exhaustive `match` does not compile without it), one WGSL function in its
//! family file, and its tests
//! (golden image, probe checks); `tests/shaders.rs` fails when the function is missing.

mod rows;

use relief_material::{Effects, ParallaxParams, ShadingMethod, TextureSlot};

/// Which vertex stage draws a method's geometry.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum VertexStage {
    /// The mesh as it is: the face is flat, the method fakes the relief per pixel.
    Surface,
    /// Every triangle as a displaced grid (plus seam strips at split edges): real geometry.
    DisplacedGrid,
}

/// Which shading path a method runs on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ShadingPath {
    /// A fragment shader per pixel of the raster pass.
    Forward,
    /// A thin raster pass writes a G-buffer; a compute pass runs the method per pixel
    /// (`relief_render::compute_path`).
    Compute,
}

impl ShadingPath {
    /// Stable id for flags and reports.
    pub fn id(self) -> &'static str {
        match self {
            Self::Forward => "forward",
            Self::Compute => "compute",
        }
    }
}

/// What a method's main loop runs over, which sets how many iterations it may take.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum MainLoop {
    /// No loop and no height fetch (flat, normal mapping, the reference's vertex stage).
    None,
    /// One pass of one fetch (offset limiting), counted as one step.
    Once,
    /// The linear search's layers (`max(min_layers, max_layers) + 1` at most).
    Layers,
    /// Cone steps (`cone_steps` at most).
    Cones,
    /// The exact tracer's traversal of the height pyramid (`MAX_TRACE_STEPS` at most; a ray
    /// takes about two per cell of the height map it crosses).
    Trace,
}

/// Where a method's shading normal comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NormalSource {
    /// The interpolated vertex normal.
    Vertex,
    /// The normal map, read at the method's UV through the tangent frame.
    NormalMap,
}

/// The default of the bias `b` when a material leaves it unset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DefaultBias {
    /// `b = −s/2`: the tutorial's centred offset limiting.
    HalfScale,
    /// `b = −s`: the face is the top of the relief, the deepest point `s` below it.
    FullScale,
}

impl DefaultBias {
    /// The bias for scale `s`.
    pub fn bias(self, scale: f32) -> f32 {
        match self {
            Self::HalfScale => -scale / 2.0,
            Self::FullScale => -scale,
        }
    }
}

/// A user-facing parameter of a method (an overlay slider, a scene key, a probe flag).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Param {
    /// `s`, the relief depth in UV units.
    Scale,
    /// `b`, the height of `h = 0`.
    Bias,
    /// Layers at a frontal view.
    MinLayers,
    /// Layers at the most grazing view.
    MaxLayers,
    /// Binary refinement steps.
    RefineSteps,
    /// Reference grid quads per height texel.
    GridDensity,
    /// Cone steps.
    ConeSteps,
}

impl Param {
    /// Short name as shown in the overlay and docs.
    pub fn name(self) -> &'static str {
        match self {
            Self::Scale => "scale s",
            Self::Bias => "bias b",
            Self::MinLayers => "min layers",
            Self::MaxLayers => "max layers",
            Self::RefineSteps => "refine steps",
            Self::GridDensity => "grid quads per texel",
            Self::ConeSteps => "cone steps",
        }
    }
}

/// One row of the method table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodSpec {
    /// The method this row describes.
    pub method: ShadingMethod,
    /// Name for overlays and docs.
    pub label: &'static str,
    /// What it does, what it costs and where it fails, in a sentence or two for students.
    pub summary: &'static str,
    /// The textures it samples; nothing else is uploaded or bound for it.
    pub textures: &'static [TextureSlot],
    /// The parameters it reads (its uniform block carries all of them; these are shown).
    pub params: &'static [Param],
    /// Its bias when the material leaves `b` unset.
    pub default_bias: DefaultBias,
    /// Which vertex stage draws its geometry.
    pub vertex: VertexStage,
    /// Where its shading normal comes from.
    pub normal: NormalSource,
    /// Its WGSL function `fn NAME(s: Surface) -> Hit`.
    pub function: &'static str,
    /// The WGSL family file that defines the function.
    pub family: &'static str,
    /// The shading paths it runs on.
    pub paths: &'static [ShadingPath],
    /// Texture fetches per iteration of its main loop (a layer of the linear search reads the
    /// height once; a cone step reads the height and the cone ratio), or of its one pass where it
    /// has no loop (offset limiting: one height fetch, counted as one step). A test counts the
    /// fetches in the loop of the WGSL function. What a pixel fetches in all:
    /// [`MethodSpec::fetches_for_steps`].
    pub fetches_per_step: u32,
    /// What its main loop runs over.
    pub main_loop: MainLoop,
    /// Its soft self-shadow's WGSL function, `fn NAME(s: Surface, hit: Hit) -> f32` (1 lit, 0
    /// in shadow), called where `self_shadow` is on for a surface-stage method: the march
    /// towards the light (`soft_shadow` in `shaders/effects.wgsl`) or the exact tracer's walk
    /// (`exact_shadow`).
    pub shadow: &'static str,
    /// Its default key in the key map.
    pub key: &'static str,
    /// The per-material effects it can run; others a material asks for are ignored (and said).
    pub effects: Effects,
}

const ALBEDO: &[TextureSlot] = &[TextureSlot::Albedo];
const ALBEDO_NORMAL: &[TextureSlot] = &[TextureSlot::Albedo, TextureSlot::Normal];
const ALL_MAPS: &[TextureSlot] = &[
    TextureSlot::Albedo,
    TextureSlot::Normal,
    TextureSlot::Height,
];
const MARCH_PARAMS: &[Param] = &[
    Param::Scale,
    Param::Bias,
    Param::MinLayers,
    Param::MaxLayers,
];
const CONE_MAPS: &[TextureSlot] = &[
    TextureSlot::Albedo,
    TextureSlot::Normal,
    TextureSlot::Height,
    TextureSlot::Cone,
];
const PYRAMID_MAPS: &[TextureSlot] = &[
    TextureSlot::Albedo,
    TextureSlot::Normal,
    TextureSlot::Height,
    TextureSlot::Pyramid,
];
const FORWARD: &[ShadingPath] = &[ShadingPath::Forward];
/// Per-pixel methods run on either path.
const BOTH_PATHS: &[ShadingPath] = &[ShadingPath::Forward, ShadingPath::Compute];
/// Methods that find a hit point below the face: every effect applies.
const HEIGHT_EFFECTS: Effects = Effects::ALL;
/// The reference has real silhouettes and depth; only its shadows need a pass of their own.
const REFERENCE_EFFECTS: Effects = Effects {
    self_shadow: true,
    ..Effects::NONE
};

/// Height fetches per refinement (binary-search) step of relief mapping and cone + binary
/// search.
pub const REFINE_FETCHES: u32 = 1;

/// Height fetches per step of the soft self-shadow's march towards the light (`effects.wgsl`).
pub const SHADOW_FETCHES_PER_STEP: u32 = 1;

/// The row of `method`: each is a constant in [`rows`], one per method, so the table reads as rows
/// and the exhaustive `match` still fails to compile for a method without one.
pub fn spec(method: ShadingMethod) -> &'static MethodSpec {
    use rows::*;
    match method {
        ShadingMethod::Flat => &FLAT,
        ShadingMethod::NormalMapped => &NORMAL_MAPPED,
        ShadingMethod::ParallaxOffset => &PARALLAX_OFFSET,
        ShadingMethod::Steep => &STEEP,
        ShadingMethod::Occlusion => &OCCLUSION,
        ShadingMethod::Relief => &RELIEF,
        ShadingMethod::Cone => &CONE,
        ShadingMethod::ConeRelief => &CONE_RELIEF,
        ShadingMethod::Exact => &EXACT,
        ShadingMethod::Reference => &REFERENCE,
    }
}

/// Every row, in [`ShadingMethod::ALL`] order.
pub fn all_specs() -> impl Iterator<Item = &'static MethodSpec> {
    ShadingMethod::ALL.iter().map(|&method| spec(method))
}

impl MethodSpec {
    /// Whether the method needs a per-vertex tangent frame.
    pub fn needs_tangents(&self) -> bool {
        self.textures.contains(&TextureSlot::Normal)
    }

    /// The bias this method uses with `params`.
    pub fn bias(&self, params: &ParallaxParams) -> f32 {
        params
            .bias
            .unwrap_or_else(|| self.default_bias.bias(params.scale))
    }

    /// The texture fetches of one pixel's shading after the method found its hit: the albedo,
    /// and the normal map where the row's normal comes from it.
    pub fn shading_fetches(&self) -> u32 {
        1 + u32::from(self.normal == NormalSource::NormalMap)
    }

    /// Whether its main loop marches: runs a number of steps its parameters set (layers or cone
    /// steps), the per-pixel work the compute path exists for. Methods that do not march fetch a
    /// fixed one to three texels a pixel; `--path auto` measures whether they gain from compute
    /// shading separately ([`crate::compute::path::ComputeScope`]).
    pub fn marches(&self) -> bool {
        matches!(
            self.main_loop,
            MainLoop::Layers | MainLoop::Cones | MainLoop::Trace
        )
    }

    /// The refinement steps (one height fetch each, [`REFINE_FETCHES`]) a pixel of this method
    /// runs with `params`: `refine_steps` (at most the shader's bound) where the row shows it.
    pub fn refine_steps(&self, params: &ParallaxParams) -> u32 {
        if self.params.contains(&Param::RefineSteps) {
            params.refine_steps.min(crate::names::MAX_REFINE_STEPS)
        } else {
            0
        }
    }

    /// The fetches of the soft self-shadow when `effects` turn it on for this method (the
    /// reference's shadow is a shadow-map lookup instead): one surface height at the hit, then
    /// [`SHADOW_FETCHES_PER_STEP`] per shadow step.
    pub fn shadow_fetches(&self, params: &ParallaxParams, effects: Effects) -> u32 {
        // The exact tracer's shadow walks the pyramid as its hit does: its fetches follow the
        // ray, not a setting, and are not counted here.
        if self.main_loop == MainLoop::Trace {
            0
        } else if effects.self_shadow
            && self.effects.self_shadow
            && self.vertex == VertexStage::Surface
        {
            1 + SHADOW_FETCHES_PER_STEP
                * params.shadow_steps.clamp(1, crate::names::MAX_SHADOW_STEPS)
        } else {
            0
        }
    }

    /// The texture fetches of one pixel whose hit took `steps` iterations as the shader counts
    /// them (the `Steps` output: main-loop iterations plus refinements), with `params` and
    /// `effects`. Linear in `steps`, so the mean of a frame's counts gives the mean fetches.
    ///
    /// Exact where loops leave early (GPUs); where they run to their bound (`early_exit` off,
    /// lavapipe) see [`fetches_at_loop_bound`](Self::fetches_at_loop_bound). A cone +
    /// binary-search pixel whose march ran out of steps counts no refinements although its
    /// refinement loop still runs, so it is undercounted by `refine_steps` fetches.
    pub fn fetches_for_steps(&self, steps: f64, params: &ParallaxParams, effects: Effects) -> f64 {
        let refine = f64::from(self.refine_steps(params));
        let loop_steps = (steps - refine).max(0.0);
        f64::from(self.shading_fetches() + self.shadow_fetches(params, effects))
            + loop_steps * f64::from(self.fetches_per_step)
            + refine * f64::from(REFINE_FETCHES)
    }

    /// The main loop's iterations when it never leaves early (`early_exit` off, as on
    /// lavapipe): the linear search runs `max(min_layers, max_layers) + 1` layers, the cone march
    /// `cone_steps`; offset limiting fetches once; methods without fetches 0.
    pub fn loop_bound(&self, params: &ParallaxParams) -> u32 {
        match self.main_loop {
            MainLoop::None => 0,
            MainLoop::Once => 1,
            MainLoop::Cones => params.cone_steps.clamp(1, crate::names::MAX_CONE_STEPS),
            MainLoop::Layers => {
                let bound = |n: u32| n.clamp(1, crate::names::MAX_LAYERS);
                bound(params.max_layers).max(bound(params.min_layers)) + 1
            }
            MainLoop::Trace => crate::names::MAX_TRACE_STEPS,
        }
    }

    /// Whether its main loop leaves at its hit even where the others run to their bound
    /// (`early_exit` off): the exact tracer's, whose fetches lavapipe takes in divergent loops.
    pub fn always_leaves_early(&self) -> bool {
        self.main_loop == MainLoop::Trace
    }

    /// The texture fetches of one pixel when every loop runs to its bound.
    pub fn fetches_at_loop_bound(&self, params: &ParallaxParams, effects: Effects) -> f64 {
        let steps = self.loop_bound(params) + self.refine_steps(params);
        self.fetches_for_steps(f64::from(steps), params, effects)
    }

    /// Whether finding its hit moves the UV away from the pixel's: every method that reads the
    /// height to find it does (offset limiting once, the marches along the view ray); the others
    /// shade at the pixel's UV, and the reference moves geometry instead.
    pub fn offsets_uv(&self) -> bool {
        self.fetches_per_step > 0
    }

    /// Whether the method reads `slot` in the vertex stage (the reference reads heights there).
    pub fn samples_in_vertex_stage(&self, slot: TextureSlot) -> bool {
        self.vertex == VertexStage::DisplacedGrid && slot == TextureSlot::Height
    }
}

/// The method table as a Markdown table (README and docs embed it; a test keeps them current).
pub fn markdown_table() -> String {
    let mut text = String::from(
        "| key | id | method | samples | parameters | WGSL | what it does |\n|---|---|---|---|---|---|---|\n",
    );
    for row in all_specs() {
        let textures: Vec<String> = row
            .textures
            .iter()
            .map(|slot| format!("{slot:?}").to_lowercase())
            .collect();
        let params: Vec<&str> = row.params.iter().map(|param| param.name()).collect();
        text.push_str(&format!(
            "| `{}` | `{}` | {} | {} | {} | `{}` in `shaders/{}` | {} |\n",
            row.key,
            row.method.id(),
            row.label,
            textures.join(", "),
            if params.is_empty() {
                "—".to_owned()
            } else {
                params.join(", ")
            },
            row.function,
            row.family,
            row.summary.split_whitespace().collect::<Vec<_>>().join(" "),
        ));
    }
    text
}

/// One line per method for `--help` texts: `id  label`.
pub fn help_lines() -> String {
    all_specs()
        .map(|row| format!("{:<16} {}", row.method.id(), row.label))
        .collect::<Vec<_>>()
        .join("\n")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_variant_has_its_own_row_and_key() {
        let mut keys = std::collections::HashSet::new();
        for &method in ShadingMethod::ALL {
            let row = spec(method);
            assert_eq!(
                row.method, method,
                "{method} points at another method's row"
            );
            assert!(keys.insert(row.key), "{method}: key {} is taken", row.key);
            assert!(!row.label.is_empty() && !row.summary.is_empty());
            assert!(row.textures.contains(&TextureSlot::Albedo));
        }
    }

    /// The shader library's functions by name, with comments removed: `name → body` (the text
    /// between the braces).
    fn wgsl_functions() -> std::collections::HashMap<String, String> {
        let library = crate::core::shader::ShaderLibrary::bundled();
        let mut functions = std::collections::HashMap::new();
        for file in &library.files {
            let text: String = file
                .text
                .lines()
                .map(|line| line.split("//").next().unwrap_or(""))
                .collect::<Vec<_>>()
                .join("\n");
            let mut rest = text.as_str();
            while let Some(at) = rest.find("fn ") {
                let after = &rest[at + 3..];
                let name: String = after
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                let Some(open) = after.find('{') else { break };
                let body = braced(&after[open..]);
                functions.insert(name, body.to_owned());
                rest = &after[open + body.len()..];
            }
        }
        functions
    }

    /// The text inside the braces `text` starts with.
    fn braced(text: &str) -> &str {
        let mut depth = 0;
        for (index, c) in text.char_indices() {
            match c {
                '{' => depth += 1,
                '}' => {
                    depth -= 1;
                    if depth == 0 {
                        return &text[1..index];
                    }
                }
                _ => {}
            }
        }
        text
    }

    /// Names of the library functions `body` calls, in order.
    fn calls<'a>(
        body: &str,
        functions: &'a std::collections::HashMap<String, String>,
    ) -> Vec<(usize, &'a str)> {
        let mut found = Vec::new();
        let bytes = body.as_bytes();
        let mut start = None;
        for (index, &b) in bytes.iter().enumerate() {
            let ident = b.is_ascii_alphanumeric() || b == b'_';
            match (ident, start) {
                (true, None) => start = Some(index),
                (false, Some(from)) => {
                    if b == b'('
                        && let Some((name, _)) = functions.get_key_value(&body[from..index])
                    {
                        found.push((from, name.as_str()));
                    }
                    start = None;
                }
                _ => {}
            }
        }
        found
    }

    /// Texture fetches written in `body` and in the library functions it calls.
    fn fetches_in(body: &str, functions: &std::collections::HashMap<String, String>) -> u32 {
        let own = body.matches("textureSample").count()
            + body.matches("textureLoad(").count()
            + body.matches("textureGather(").count();
        own as u32
            + calls(body, functions)
                .iter()
                .map(|(_, name)| fetches_in(&functions[*name], functions))
                .sum::<u32>()
    }

    /// The body of the first loop `function` runs, directly or in a function it calls first.
    fn first_loop<'a>(
        function: &str,
        functions: &'a std::collections::HashMap<String, String>,
    ) -> Option<&'a str> {
        let body = functions.get(function)?.as_str();
        let direct = body.find("for (");
        let called = calls(body, functions)
            .into_iter()
            .find_map(|(at, name)| first_loop(name, functions).map(|found| (at, found)));
        match (direct, called) {
            (Some(at), Some((call_at, found))) if call_at < at => Some(found),
            (Some(at), _) => Some(braced(&body[at + body[at..].find('{')?..])),
            (None, Some((_, found))) => Some(found),
            (None, None) => None,
        }
    }

    #[test]
    fn fetches_per_step_match_the_loops_in_the_shaders() {
        let functions = wgsl_functions();
        for row in all_specs() {
            let method = row.method;
            assert!(
                functions.contains_key(row.function),
                "{method}: {} not found",
                row.function
            );
            match first_loop(row.function, &functions) {
                Some(body) => assert_eq!(
                    fetches_in(body, &functions),
                    row.fetches_per_step,
                    "{method}: fetches in the first loop of {}",
                    row.function
                ),
                None => assert_eq!(
                    fetches_in(&functions[row.function], &functions),
                    row.fetches_per_step,
                    "{method}: {} has no loop; its fetches are its one step",
                    row.function
                ),
            }
            // The refinement loop is the method function's own loop, after the search.
            let own = &functions[row.function];
            let refine_loop = own
                .find("for (")
                .map(|at| braced(&own[at + own[at..].find('{').expect("loop body")..]));
            if row.params.contains(&Param::RefineSteps) {
                let body = refine_loop.expect("a refinement loop");
                assert_eq!(fetches_in(body, &functions), REFINE_FETCHES, "{method}");
            } else if let Some(body) = refine_loop {
                // A method without refinements whose own loop is its search.
                assert_eq!(
                    fetches_in(body, &functions),
                    row.fetches_per_step,
                    "{method}"
                );
            }
        }
        let shadow = &functions["soft_shadow"];
        let shadow_loop = first_loop("soft_shadow", &functions).expect("the shadow march");
        assert_eq!(fetches_in(shadow_loop, &functions), SHADOW_FETCHES_PER_STEP);
        let params = ParallaxParams::default();
        let effects = Effects {
            self_shadow: true,
            ..Effects::NONE
        };
        assert_eq!(
            fetches_in(shadow, &functions),
            spec(ShadingMethod::Occlusion).shadow_fetches(&params, effects)
                - SHADOW_FETCHES_PER_STEP * (params.shadow_steps - 1),
            "one height fetch before the march, one per step"
        );
    }

    #[test]
    fn fetches_per_pixel_follow_the_step_counts() {
        let params = ParallaxParams::default();
        let none = Effects::NONE;
        // Occlusion: albedo + normal + one height per layer.
        let occlusion = spec(ShadingMethod::Occlusion);
        assert_eq!(occlusion.fetches_for_steps(10.0, &params, none), 12.0);
        assert_eq!(
            occlusion.fetches_at_loop_bound(&params, none),
            f64::from(2 + params.max_layers.max(params.min_layers) + 1)
        );
        // Relief: the refinements are in the count and cost one fetch each.
        let relief = spec(ShadingMethod::Relief);
        let refine = f64::from(params.refine_steps);
        assert_eq!(
            relief.fetches_for_steps(10.0 + refine, &params, none),
            12.0 + refine
        );
        // Cone: two fetches a step.
        let cone = spec(ShadingMethod::Cone);
        assert_eq!(cone.fetches_for_steps(5.0, &params, none), 12.0);
        assert_eq!(
            cone.fetches_at_loop_bound(&params, none),
            f64::from(2 + 2 * params.cone_steps)
        );
        // Flat: the albedo only; the self-shadow adds nothing where the row does not run it.
        let flat = spec(ShadingMethod::Flat);
        let shadowed = Effects {
            self_shadow: true,
            ..Effects::NONE
        };
        assert_eq!(flat.fetches_for_steps(0.0, &params, shadowed), 1.0);
        assert_eq!(
            occlusion.fetches_for_steps(10.0, &params, shadowed),
            12.0 + 1.0 + f64::from(params.shadow_steps)
        );
    }

    #[test]
    fn marching_methods_default_to_the_top_of_the_relief() {
        let params = ParallaxParams::default();
        assert_eq!(spec(ShadingMethod::Steep).bias(&params), -params.scale);
        assert_eq!(
            spec(ShadingMethod::ParallaxOffset).bias(&params),
            -params.scale / 2.0
        );
        let set = ParallaxParams::with_scale_bias(0.1, 0.02);
        assert_eq!(spec(ShadingMethod::Relief).bias(&set), 0.02);
        assert!(markdown_table().contains("`occlusion_hit` in `shaders/march.wgsl`"));
    }
}

/// Why a draw's method could not run on its mesh and material.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FallbackReason {
    /// The mesh has no usable tangent frame (every method but flat shading needs one).
    NoTangents,
    /// The material has no height map, which the method marches or displaces.
    NoHeightMap,
    /// The material has no normal map, which the method's lighting reads.
    NoNormalMap,
}

impl std::fmt::Display for FallbackReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::NoTangents => "the mesh has no usable tangent frame",
            Self::NoHeightMap => "the material has no height map",
            Self::NoNormalMap => "the material has no normal map",
        })
    }
}

/// A method a draw asked for, the one it was drawn with instead, and why.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Fallback {
    /// Asked for.
    pub requested: ShadingMethod,
    /// Drawn.
    pub used: ShadingMethod,
    /// Why.
    pub why: FallbackReason,
}

/// The method a material with the maps `has` reports can run in place of `method`: `method`
/// itself when it has the map that defines it — the height map for a row that samples heights
/// (the cone map derives from it), the normal map for a row whose only detail is the normal map
/// — else the best of normal mapping and flat shading it can run, with the missing map as the
/// reason. Other maps have neutral defaults that leave the method meaningful (parallax over a
/// flat normal still moves the texture), so they do not make it fall back.
pub fn runnable(
    method: ShadingMethod,
    has: impl Fn(TextureSlot) -> bool,
) -> (ShadingMethod, Option<FallbackReason>) {
    let missing = |method: ShadingMethod| {
        let textures = spec(method).textures;
        if textures.contains(&TextureSlot::Height) {
            (!has(TextureSlot::Height)).then_some(FallbackReason::NoHeightMap)
        } else if textures.contains(&TextureSlot::Normal) {
            (!has(TextureSlot::Normal)).then_some(FallbackReason::NoNormalMap)
        } else {
            None
        }
    };
    let Some(why) = missing(method) else {
        return (method, None);
    };
    let used = [ShadingMethod::NormalMapped, ShadingMethod::Flat]
        .into_iter()
        .find(|candidate| missing(*candidate).is_none())
        .unwrap_or(ShadingMethod::Flat);
    (used, Some(why))
}
