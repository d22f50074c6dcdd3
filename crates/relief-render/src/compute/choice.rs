//! `auto`: which shading path this adapter should take, decided by measuring both once.
//!
//! A fixed probe — one face of a procedural rock height map filling a 256² frame at 45°, drawn
//! with parallax occlusion mapping at 32 layers, the work the compute path exists for — is drawn
//! on both paths for a few frames — the compute path through each raster pass the device can run
//! (the G-buffer, and the visibility buffer where it has `PRIMITIVE_INDEX`) — and the one whose
//! GPU time (all its passes) is lowest wins, with its raster pass: which pass is faster depends on
//! how the adapter runs fragment work (on a CPU rasteriser bytes written cost little; on GPUs
//! whose pixel shaders run on a few SMs the smaller fragment stage matters), so it is measured
//! where it runs rather than fixed. Without timestamp queries nothing can be measured and the
//! forward path is kept, which says so.
//!
//! Where the compute path wins, a second probe — the same view drawn with offset limiting, a
//! method that does not march (one height fetch) — is drawn on both paths too: methods like it
//! gain nothing from compute shading and still pay its raster pass, so where this probe measures
//! forward faster they draw forward in the same frame ([`ComputeScope::Marching`]), and only the
//! marching methods take the compute path.

use relief_material::ShadingMethod;

use crate::compute::path::{Attributes, ComputeScope};
use crate::core::method::ShadingPath;

/// What a user asks for with `--path`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PathRequest {
    /// This path, whatever the adapter.
    Fixed(ShadingPath),
    /// Whichever [`choose_path`] measures faster here.
    Auto,
}

impl Default for PathRequest {
    /// The forward path: nothing to measure, the same picture everywhere.
    fn default() -> Self {
        Self::Fixed(ShadingPath::Forward)
    }
}

/// The outcome of [`PathRequest::resolve`] (`auto` measures it: `crate::renderer::choose_path`).
#[derive(Clone, Debug, PartialEq)]
pub struct PathChoice {
    /// The path to take.
    pub path: ShadingPath,
    /// On the compute path, which methods it shades (the others draw forward).
    pub scope: ComputeScope,
    /// The compute path's raster pass measured faster (`auto` only; `None`: a fixed path, whose
    /// `--attributes` stands).
    pub attributes: Option<Attributes>,
    /// The probe's median GPU time on the forward path (ms), when measured.
    pub forward_ms: Option<f64>,
    /// The probe's median GPU time on the compute path through the faster raster pass (ms), when
    /// measured.
    pub compute_ms: Option<f64>,
    /// Why, in a sentence for the overlay and `relief plan`.
    pub reason: String,
}

impl PathChoice {
    /// The raster attributes to run: those `auto` measured faster, else `asked`.
    pub fn attributes_or(&self, asked: Attributes) -> Attributes {
        self.attributes.unwrap_or(asked)
    }

    /// The path a draw of `method` takes under this choice (as
    /// [`Renderer::path_of`](crate::Renderer::path_of) decides it once the choice is set).
    pub fn path_of(&self, method: ShadingMethod) -> ShadingPath {
        self.scope.path_of(self.path, method)
    }
}

/// How a reason names a raster pass.
fn pass_name(attributes: Attributes) -> &'static str {
    match attributes {
        Attributes::GBuffer => "the G-buffer",
        Attributes::Visibility => "the visibility buffer",
    }
}

/// Narrows a compute `choice` to the marching methods where the probe of a method that does not
/// march took `forward` ms forward and `compute` ms in compute and forward was faster; says which
/// either way.
pub(crate) fn scope_by(choice: &mut PathChoice, forward: f64, compute: f64) {
    let cheap: Vec<&str> = crate::core::method::all_specs()
        .filter(|row| row.paths.contains(&ShadingPath::Compute) && !row.marches())
        .map(|row| row.method.id())
        .collect();
    let methods = cheap.join(", ");
    if forward <= compute {
        choice.scope = ComputeScope::Marching;
        choice.reason += &format!(
            "; methods that do not march ({methods}) draw forward: the offset-limiting probe took \
             {forward:.3} ms forward against {compute:.3} ms in compute"
        );
    } else {
        choice.scope = ComputeScope::Every;
        choice.reason += &format!(
            "; methods that do not march ({methods}) are computed too: the offset-limiting probe \
             took {compute:.3} ms in compute against {forward:.3} ms forward"
        );
    }
}

/// How much slower than forward the compute path's probe may be and still be chosen: within it
/// the two are a tie of the probe's noise.
pub const PATH_TIE: f64 = 0.05;

/// The choice from the probe's median times: `forward` ms, and ms on the compute path per raster
/// pass measured; `note` ends the reason (what was not measured).
pub(crate) fn decide(
    forward: Option<f64>,
    computes: &[(Attributes, f64)],
    note: &str,
) -> PathChoice {
    // Fastest first: the first is the choice, and the reason lists them in that order ("0.512 ms
    // through the visibility buffer and 0.731 ms through the G-buffer").
    let mut sorted = computes.to_vec();
    sorted.sort_by(|a, b| a.1.total_cmp(&b.1));
    let best = sorted.first().copied();
    let listed = sorted
        .iter()
        .map(|(attributes, ms)| format!("{ms:.3} ms through {}", pass_name(*attributes)))
        .collect::<Vec<_>>()
        .join(" and ");
    match (forward, best) {
        // A tie goes to compute: the probe is one open face, while a scene's forward pass also
        // pays for overdraw and for methods heavier than its 32-layer occlusion, which the
        // compute path's one shading per pixel does not.
        (Some(f), Some((attributes, c))) if c <= f * (1.0 + PATH_TIE) => PathChoice {
            path: ShadingPath::Compute,
            scope: ComputeScope::Every,
            attributes: Some(attributes),
            forward_ms: forward,
            compute_ms: Some(c),
            reason: if c < f {
                format!(
                    "compute ({attributes}): the occlusion probe took {listed} in compute against \
                     {f:.3} ms forward ({:.1}× faster){note}",
                    f / c
                )
            } else {
                format!(
                    "compute ({attributes}): the occlusion probe took {listed} in compute against \
                     {f:.3} ms forward, within {:.0} % of each other, where compute is taken{note}",
                    PATH_TIE * 100.0
                )
            },
        },
        (Some(f), Some((_, c))) => PathChoice {
            path: ShadingPath::Forward,
            scope: ComputeScope::Every,
            attributes: None,
            forward_ms: forward,
            compute_ms: Some(c),
            reason: format!(
                "forward: the occlusion probe took {f:.3} ms forward against {listed} in compute{note}"
            ),
        },
        _ => PathChoice {
            path: ShadingPath::Forward,
            scope: ComputeScope::Every,
            attributes: None,
            forward_ms: forward,
            compute_ms: best.map(|(_, c)| c),
            reason: "forward: the probe's timestamps did not come back".to_owned(),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn methods_that_do_not_march_draw_forward_where_their_probe_says_so() {
        let both = [(Attributes::Visibility, 2.0)];
        let mut choice = decide(Some(8.0), &both, "");
        assert_eq!(choice.scope, ComputeScope::Every);
        scope_by(&mut choice, 0.5, 1.5);
        assert_eq!(choice.scope, ComputeScope::Marching);
        assert!(
            choice.reason.ends_with(
                "; methods that do not march (flat, normal_mapped, parallax_offset) draw forward: \
                 the offset-limiting probe took 0.500 ms forward against 1.500 ms in compute"
            ),
            "{}",
            choice.reason
        );
        assert_eq!(choice.path_of(ShadingMethod::Flat), ShadingPath::Forward);
        assert_eq!(
            choice.path_of(ShadingMethod::ParallaxOffset),
            ShadingPath::Forward
        );
        assert_eq!(
            choice.path_of(ShadingMethod::Occlusion),
            ShadingPath::Compute
        );
        assert_eq!(choice.path_of(ShadingMethod::Cone), ShadingPath::Compute);
        // The reference never takes the compute path.
        assert_eq!(
            choice.path_of(ShadingMethod::Reference),
            ShadingPath::Forward
        );

        let mut faster = decide(Some(8.0), &both, "");
        scope_by(&mut faster, 1.5, 0.5);
        assert_eq!(faster.scope, ComputeScope::Every);
        assert!(
            faster.reason.contains("are computed too"),
            "{}",
            faster.reason
        );
        assert_eq!(faster.path_of(ShadingMethod::Flat), ShadingPath::Compute);
    }

    #[test]
    fn the_marching_methods_are_those_whose_main_loop_runs_over_the_relief() {
        let marching: Vec<&str> = crate::core::method::all_specs()
            .filter(|row| row.marches())
            .map(|row| row.method.id())
            .collect();
        assert_eq!(
            marching,
            [
                "steep",
                "occlusion",
                "relief",
                "cone",
                "cone_relief",
                "exact"
            ]
        );
        assert!(!ComputeScope::Marching.takes(ShadingMethod::NormalMapped));
        assert!(ComputeScope::Every.takes(ShadingMethod::NormalMapped));
        assert!(!ComputeScope::Every.takes(ShadingMethod::Reference));
    }

    #[test]
    fn the_fastest_path_and_raster_pass_win_and_the_reason_lists_each_time() {
        let both = [(Attributes::GBuffer, 3.0), (Attributes::Visibility, 2.0)];
        let choice = decide(Some(8.0), &both, "");
        assert_eq!(choice.path, ShadingPath::Compute);
        assert_eq!(choice.attributes, Some(Attributes::Visibility));
        assert_eq!(choice.compute_ms, Some(2.0));
        assert_eq!(
            choice.reason,
            "compute (visibility): the occlusion probe took 2.000 ms through the visibility \
             buffer and 3.000 ms through the G-buffer in compute against 8.000 ms forward (4.0× \
             faster)"
        );
        assert_eq!(
            choice.attributes_or(Attributes::GBuffer),
            Attributes::Visibility
        );

        let slower = decide(Some(1.5), &both, "");
        assert_eq!(
            (slower.path, slower.attributes),
            (ShadingPath::Forward, None)
        );
        assert_eq!(
            slower.attributes_or(Attributes::GBuffer),
            Attributes::GBuffer
        );
        assert!(
            slower.reason.starts_with("forward: the occlusion probe took 1.500 ms forward against 2.000 ms through the visibility buffer and 3.000 ms through the G-buffer"),
            "{}",
            slower.reason
        );

        // Within the probe's noise of each other, compute is taken.
        let tie = decide(Some(1.98), &both, "");
        assert_eq!(tie.path, ShadingPath::Compute, "{}", tie.reason);
        assert!(tie.reason.contains("within 5 %"), "{}", tie.reason);
        assert_eq!(decide(Some(1.85), &both, "").path, ShadingPath::Forward);

        let gbuffer_only = decide(
            Some(8.0),
            &both[..1],
            "; the visibility buffer cannot run here: no primitive_index",
        );
        assert_eq!(gbuffer_only.attributes, Some(Attributes::GBuffer));
        assert!(
            gbuffer_only
                .reason
                .ends_with("cannot run here: no primitive_index"),
            "{}",
            gbuffer_only.reason
        );

        let unmeasured = decide(None, &both, "");
        assert_eq!(
            (unmeasured.path, unmeasured.attributes),
            (ShadingPath::Forward, None)
        );
        assert!(unmeasured.reason.contains("did not come back"));
    }
}
