//! The budget of the measuring commands that draw generated fields many frames over (`relief
//! bench-scene`, `relief soak`): with the reference among their methods every reference cube is
//! millions of triangles a frame, so such a run is refused, before any work, when the triangles
//! it would draw in all exceed a budget — instead of running for hours.

use relief_material::ShadingMethod;
use relief_render::method::{VertexStage, spec};

/// Reference sub-triangles a run may draw in all: about 16 s on lavapipe, which draws some
/// 16 M a second. `RELIEF_MAX_REFERENCE_TRIANGLES` overrides it.
pub const MAX_REFERENCE_TRIANGLES: u64 = 1 << 28;

/// One reference cube of the generated fields: 12 triangles, each a grid of 1024² steps on the
/// bundled 1024² rock at grid density 1.
const CUBE_TRIANGLES: u64 = 12 * 1024 * 1024;

fn budget() -> u64 {
    std::env::var("RELIEF_MAX_REFERENCE_TRIANGLES")
        .ok()
        .and_then(|value| value.parse().ok())
        .unwrap_or(MAX_REFERENCE_TRIANGLES)
}

/// The reference cubes of a field of `objects` cubes whose methods cycle through `methods`.
fn reference_cubes(objects: u64, methods: &[ShadingMethod]) -> u64 {
    let is_reference = |m: &&ShadingMethod| spec(**m).vertex == VertexStage::DisplacedGrid;
    let cycle = methods.len().max(1) as u64;
    let references = methods.iter().filter(is_reference).count() as u64;
    // Cube i draws methods[i % cycle]: whole cycles, then the first methods of one more.
    let rest = methods
        .iter()
        .take((objects % cycle) as usize)
        .filter(is_reference)
        .count() as u64;
    (objects / cycle) * references + rest
}

/// Refuses a run of `runs` — each `(frames, objects)`, a field drawn that many frames — over
/// `methods` whose reference triangles (each frame's capped by the renderer's frame budget)
/// exceed the budget.
pub fn check(command: &str, runs: &[(u64, u64)], methods: &[ShadingMethod]) -> anyhow::Result<()> {
    let per_frame = |objects: u64| {
        reference_cubes(objects, methods)
            .saturating_mul(CUBE_TRIANGLES)
            .min(relief_render::names::SCENE_REFERENCE_TRIANGLE_BUDGET)
    };
    let total = runs
        .iter()
        .map(|&(frames, objects)| frames.saturating_mul(per_frame(objects)))
        .fold(0u64, u64::saturating_add);
    let limit = budget();
    anyhow::ensure!(
        total <= limit,
        "{command}: with the reference among --methods this run would draw about {total} reference \
         triangles, above the budget of {limit} (RELIEF_MAX_REFERENCE_TRIANGLES changes it); use \
         fewer --frames or --objects, or leave the reference out"
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_reference_counts_and_a_long_run_is_refused() {
        let mixed = [ShadingMethod::Occlusion, ShadingMethod::Reference];
        assert_eq!(reference_cubes(5, &mixed), 2);
        assert_eq!(reference_cubes(5, &[ShadingMethod::Occlusion]), 0);
        assert!(check("soak", &[(10_000, 1000)], &[ShadingMethod::Occlusion]).is_ok());
        let error = check("soak", &[(10_000, 18)], &mixed).expect_err("hours of triangles");
        assert!(
            error.to_string().contains("RELIEF_MAX_REFERENCE_TRIANGLES"),
            "{error}"
        );
        assert!(check("soak", &[(10, 1)], &[ShadingMethod::Reference]).is_ok());
    }
}
