//! The progress bar of `stps run` and `stps reproduce`.

use gpstps_core::experiment::{CurvePoint, Observer};
use gpstps_core::LearnReport;
use indicatif::{ProgressBar, ProgressStyle};

/// A progress bar over every iteration of every run.
pub struct ProgressObserver {
    bar: ProgressBar,
}

impl ProgressObserver {
    /// A bar of `total` iterations with a label.
    pub fn new(total: u64, label: &str, quiet: bool) -> Self {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(total)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(label.to_string());
        ProgressObserver { bar }
    }

    /// Finish the bar.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl Observer for ProgressObserver {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, _report: &LearnReport) {
        self.bar.inc(1);
        self.bar.set_message(format!(
            "{method} seed {seed}: return {:.3}",
            point.mean_return
        ));
    }
    fn resumed(&self, _method: &str, _seed: usize, iterations_done: usize) {
        self.bar.inc(iterations_done as u64);
    }
    fn warning(&self, message: &str) {
        self.bar.suspend(|| eprintln!("warning: {message}"));
    }
}
