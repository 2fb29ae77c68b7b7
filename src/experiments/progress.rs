//! The progress display of a run on stderr (`RunOptions::progress`): simulated ticks
//! (or, for the claims report, experiments) done against the total, which the
//! definition's check computes before anything runs.

use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar, or nothing when progress is not shown. Clones share the bar, so the
/// runs of a pool can all advance it.
#[derive(Clone, Default)]
pub(crate) struct Progress(Option<ProgressBar>);

impl Progress {
    /// A bar of `total` `unit`s (e.g. "ticks") on stderr if `show`, else nothing.
    pub(crate) fn new(show: bool, total: u64, unit: &str) -> Self {
        if !show {
            return Self(None);
        }
        let p = ProgressBar::new(total);
        let template = format!(
            "{{msg}} [{{bar:30}}] {{human_pos}}/{{human_len}} {unit} ({{percent}} %, eta {{eta}})"
        );
        p.set_style(
            ProgressStyle::with_template(&template)
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        Self(Some(p))
    }

    /// `n` more done.
    pub(crate) fn inc(&self, n: u64) {
        if let Some(p) = &self.0 {
            p.inc(n);
        }
    }

    /// What is being done now.
    pub(crate) fn message(&self, what: &str) {
        if let Some(p) = &self.0 {
            p.set_message(what.to_string());
        }
    }

    /// Removes the bar (the run's table follows).
    pub(crate) fn finish(&self) {
        if let Some(p) = &self.0 {
            p.finish_and_clear();
        }
    }
}
// TEMP STUB
impl Progress {
    pub(crate) fn from_options(opts: &super::RunOptions, total: u64, unit: &str) -> Self { Self::new(opts.progress, total, unit) }
}
