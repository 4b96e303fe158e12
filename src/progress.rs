//! The progress bars of `stps run`, `stps reproduce` and `stps sweep`.

use gpstps_core::experiment::{CurvePoint, Observer};
use gpstps_core::LearnReport;
use indicatif::{ProgressBar, ProgressStyle};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// A progress bar over every iteration of every run: of one results folder, or of every
/// point of a sweep (then with the point under way and the runs done).
pub struct ProgressObserver {
    bar: ProgressBar,
    sweep: Option<SweepProgress>,
}

/// What a sweep's bar counts besides iterations.
struct SweepProgress {
    points: usize,
    runs: u64,
    runs_done: AtomicU64,
    /// The point under way: its index and name.
    point: Mutex<(usize, String)>,
    /// A line per finished run (`--verbose`).
    verbose: bool,
    /// The last batch's mean return of each run under way, for its line.
    last_return: Mutex<HashMap<(String, usize), f64>>,
}

fn bar(total: u64, label: &str, quiet: bool, template: &str) -> ProgressBar {
    let bar = if quiet {
        ProgressBar::hidden()
    } else {
        ProgressBar::new(total)
    };
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix(label.to_string());
    bar
}

impl ProgressObserver {
    /// A bar of `total` iterations with a label.
    pub fn new(total: u64, label: &str, quiet: bool) -> Self {
        ProgressObserver {
            bar: bar(
                total,
                label,
                quiet,
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations (eta {eta}) {msg}",
            ),
            sweep: None,
        }
    }

    /// One bar for a whole sweep: `iterations` over its `points` and `runs`. With `verbose`
    /// each finished run prints a line (its point, method, seed and last batch's return).
    pub fn for_sweep(
        iterations: u64,
        points: usize,
        runs: u64,
        label: &str,
        quiet: bool,
        verbose: bool,
    ) -> Self {
        ProgressObserver {
            bar: bar(
                iterations,
                label,
                quiet,
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations (eta {eta})\n  {msg}",
            ),
            sweep: Some(SweepProgress {
                points,
                runs,
                runs_done: AtomicU64::new(0),
                point: Mutex::new((0, String::new())),
                verbose,
                last_return: Mutex::new(HashMap::new()),
            }),
        }
    }

    /// A sweep's point `index` (from 0) named `name` starts.
    pub fn start_point(&self, index: usize, name: &str) {
        if let Some(s) = &self.sweep {
            *s.point.lock().unwrap_or_else(|p| p.into_inner()) = (index, name.to_string());
            self.bar.set_message(self.sweep_message(None));
        }
    }

    /// A sweep's point was found complete: its `runs` runs of `iterations` each count as
    /// done.
    pub fn point_complete(&self, runs: u64, iterations: u64) {
        if let Some(s) = &self.sweep {
            s.runs_done.fetch_add(runs, Ordering::SeqCst);
            self.bar.inc(runs.saturating_mul(iterations));
            self.bar.set_message(self.sweep_message(None));
        }
    }

    /// The sweep's message: the point under way and the runs done, then `latest`.
    fn sweep_message(&self, latest: Option<String>) -> String {
        let Some(s) = &self.sweep else {
            return latest.unwrap_or_default();
        };
        let (index, name) = s.point.lock().unwrap_or_else(|p| p.into_inner()).clone();
        let mut text = format!(
            "point {name} ({} of {}), runs done {} of {}",
            index + 1,
            s.points,
            s.runs_done.load(Ordering::SeqCst),
            s.runs
        );
        if let Some(latest) = latest {
            text.push_str(": ");
            text.push_str(&latest);
        }
        text
    }

    /// The bar's message (what a terminal shows under the bar).
    pub fn message(&self) -> String {
        self.bar.message()
    }

    /// Iterations counted so far.
    pub fn position(&self) -> u64 {
        self.bar.position()
    }

    /// Run `f` with the bar hidden, so that what it prints is not drawn over.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        self.bar.suspend(f)
    }

    /// Finish the bar.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl Observer for ProgressObserver {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, _report: &LearnReport) {
        self.bar.inc(1);
        let latest = format!("{method} seed {seed}: return {:.3}", point.mean_return);
        if let Some(s) = &self.sweep {
            s.last_return
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert((method.to_string(), seed), point.mean_return);
        }
        self.bar.set_message(self.sweep_message(Some(latest)));
    }
    fn resumed(&self, _method: &str, _seed: usize, iterations_done: usize) {
        self.bar.inc(iterations_done as u64);
    }
    fn run_finished(&self, method: &str, seed: usize) {
        let Some(s) = &self.sweep else {
            return;
        };
        s.runs_done.fetch_add(1, Ordering::SeqCst);
        let last = s
            .last_return
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .remove(&(method.to_string(), seed));
        if s.verbose {
            let (_, name) = s.point.lock().unwrap_or_else(|p| p.into_inner()).clone();
            let last = match last {
                Some(r) => format!(", last batch's return {r:.3}"),
                None => String::new(),
            };
            self.bar
                .suspend(|| eprintln!("point {name}: {method} seed {seed} done{last}"));
        }
        self.bar.set_message(self.sweep_message(None));
    }
    fn warning(&self, message: &str) {
        self.bar.suspend(|| eprintln!("warning: {message}"));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(mean_return: f64) -> CurvePoint {
        CurvePoint {
            iteration: 1,
            episodes: 10,
            mean_return,
            mean_decisions: 4.0,
            mean_ticks: 20.0,
        }
    }

    #[test]
    fn a_sweeps_bar_counts_points_runs_and_iterations() {
        let bar = ProgressObserver::for_sweep(5 * 4, 2, 4, "sweep", true, false);
        bar.start_point(0, "p00");
        assert_eq!(bar.message(), "point p00 (1 of 2), runs done 0 of 4");
        bar.resumed("gpstps", 0, 3);
        bar.iteration("gpstps", 0, &point(1.25), &LearnReport::default());
        bar.iteration("gpstps", 0, &point(1.5), &LearnReport::default());
        assert_eq!(
            bar.message(),
            "point p00 (1 of 2), runs done 0 of 4: gpstps seed 0: return 1.500"
        );
        bar.run_finished("gpstps", 0);
        assert_eq!(bar.message(), "point p00 (1 of 2), runs done 1 of 4");
        assert_eq!(bar.position(), 5);
        // A point found complete counts all its runs and iterations at once.
        bar.start_point(1, "p01");
        bar.point_complete(3, 5);
        assert_eq!(bar.message(), "point p01 (2 of 2), runs done 4 of 4");
        assert_eq!(bar.position(), 20);
    }

    #[test]
    fn a_runs_bar_shows_the_latest_iteration() {
        let bar = ProgressObserver::new(10, "run", true);
        bar.iteration("gpps-d1", 2, &point(-3.0), &LearnReport::default());
        assert_eq!(bar.message(), "gpps-d1 seed 2: return -3.000");
        // Sweep-only calls change nothing on a run's bar.
        bar.start_point(0, "p00");
        bar.point_complete(1, 10);
        bar.run_finished("gpps-d1", 2);
        assert_eq!(bar.position(), 1);
        assert_eq!(bar.message(), "gpps-d1 seed 2: return -3.000");
    }
}
