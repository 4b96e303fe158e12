//! Figures and reports from `gpstps` results folders, without re-running anything.
//!
//! A results folder (written by `stps run`) holds `curves.csv`, `eval.csv`, `policy.csv`
//! (1-D tasks) or `policy-slice.csv` (tasks of several inputs), `summary.json` and
//! `manifest.json`, read through the results format ([`gpstps_format`]), which refuses a
//! number that is not finite. [`plot_dir`] draws the learning curves (return and decisions
//! per episode) of the reference method against each group of methods and the reference's
//! learned action and duration policies (lines over the state of a 1-D task, heatmaps over a
//! slice through two inputs otherwise; PNG and SVG, into `DIR/figures/`, each file written
//! atomically); [`report_dir`] writes a one-page Markdown
//! report `DIR/report.md` (final returns and decisions per episode, paired and Welch t-tests,
//! learned durations, failed runs, figures); [`report_study`] writes one page covering
//! several settings; [`write_tradeoff`] puts methods trained under several decision costs on
//! one axis of return against decisions. [`FigureOptions`] sets the reference method and the
//! method groups (its default groups like the paper study, `gpstps` against `gpps-*` and
//! `nn-*`); action names, the duration limit and the states come from the folder's task
//! ([`task`]) unless the options override them, and which methods are fixed durations from
//! their roles in the manifest ([`manifest`]).
//!
//! The modules read in one direction: [`data`] and [`manifest`] read a folder; [`task`],
//! [`finals`], [`durations`] and [`slices`] compute from it; [`plot`] (with its heatmaps),
//! [`report`] and [`tradeoff`] draw and write, through one atomic writer.
//!
//! Text is drawn with a shipped font (DejaVu Sans, `assets/`), so no system font library is
//! needed.

#![warn(missing_docs)]

pub mod aggregate;
pub mod data;
pub mod durations;
pub mod efficiency;
pub mod error;
pub mod finals;
mod heatmap;
pub mod manifest;
pub mod options;
mod output;
pub mod plot;
pub mod report;
pub mod slices;
pub mod stats;
mod style;
pub mod sweep;
pub mod task;
pub mod tradeoff;

pub use aggregate::{Bootstrap, Interval};
pub use data::{load_results, EvalMode, Results, RunCounts};
pub use durations::{learned_durations, LearnedDurations, StateDurations};
pub use efficiency::{episodes_to_threshold, EpisodesToThreshold};
pub use error::AnalysisError;
pub use finals::{compare_to_reference, final_returns, Comparison, FinalReturns, ReturnStats};
pub use options::{FigureOptions, MethodGroup};
pub use plot::{plot_dir, plot_results};
pub use report::{report_dir, report_study};
pub use stats::{paired_t_test, welch_t_test, TTest};
pub use task::ResolvedTask;
pub use tradeoff::{tradeoff_points, write_tradeoff, CostFolder, TradeoffPoint};
