//! Compiling the loaded scene's pipelines before its first frame, so a method key never
//! compiles or stalls: see [`App::precompile_pipelines`].

use std::time::Instant;

use relief_render::precompile::EffectVariants;

use super::App;
use crate::components::Renderable;

impl App {
    /// Compiles every pipeline the world's objects draw with and every one a method key can
    /// switch them to (each method of the table, on each object's vertex layout, with its
    /// material's effects and with the effects in the settings, which the materials that follow
    /// the settings get on the next update), on the renderer's current shading path. Returns
    /// how many pipelines were compiled. The loaders call it last; call it again after changing
    /// the shading path or the effects.
    pub fn precompile_pipelines(&mut self) -> usize {
        let draws: Vec<_> = self
            .world
            .query::<&Renderable>()
            .iter()
            .map(|renderable| (renderable.mesh, renderable.material))
            .collect();
        let keys = self
            .renderer
            .switchable_variants(draws, EffectVariants::CurrentAnd(self.settings.effects));
        let start = Instant::now();
        let compiled = self.renderer.precompile(&self.gpu, keys.iter().copied());
        log::info!(
            "precompiled {compiled} pipelines for {} variants in {:.0} ms",
            keys.len(),
            start.elapsed().as_secs_f64() * 1e3
        );
        compiled
    }
}
