//! The load progress bar of `relief render`, `relief plan` and `relief inspect`: an `indicatif`
//! bar on stderr when stderr is a terminal, nothing otherwise (so piped output and tests' stderr
//! stay clean).

use std::io::IsTerminal as _;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Steps of the bar (the fraction is shown to 0.1 %).
const STEPS: u64 = 1000;

/// A progress bar for one file load.
pub struct LoadBar {
    bar: ProgressBar,
}

impl LoadBar {
    /// A bar on stderr, hidden when stderr is not a terminal.
    pub fn new() -> Self {
        let target = if std::io::stderr().is_terminal() {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(Some(STEPS), target);
        bar.set_style(
            ProgressStyle::with_template("{bar:30} {percent:>3}% {wide_msg} {elapsed}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Self { bar }
    }

    /// Shows a load's report: the whole load's fraction on the bar, the stage beside it
    /// ("parsing model.obj 45 %").
    pub fn report(&self, progress: &relief_app::load::LoadProgress) {
        self.show(progress.overall, &progress.to_string());
    }

    /// Shows `overall` (0 to 1) on the bar with `message` beside it.
    pub fn show(&self, overall: f32, message: &str) {
        self.bar
            .set_position((overall.clamp(0.0, 1.0) * STEPS as f32) as u64);
        self.bar.set_message(message.to_owned());
    }
}

impl Default for LoadBar {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for LoadBar {
    /// The bar goes once the load ends, however it ends: the command's own output follows.
    fn drop(&mut self) {
        self.bar.finish_and_clear();
    }
}
