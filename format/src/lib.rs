//! The results folder of gpstps as one typed format: what `stps run` writes (with this
//! crate) and what `gpstps-analysis` reads back (with this crate), so that every file
//! name, CSV column and JSON field is defined once.
//!
//! - [`files`]: the names of the files and folders of a results folder;
//! - [`rows`]: the rows of `curves.csv`, `eval.csv`, `policy.csv`, `policy-slice.csv` and
//!   `tradeoff.csv`, each column named once by its field, and the CSV reader (which refuses
//!   numbers that are not finite) and writer;
//! - [`task`]: the task facts that figures and reports need ([`TaskFacts`], [`ActionSpace`]);
//! - [`run`]: a run's name and where it stands ([`RunId`], [`RunStatus`], [`RunFailure`]);
//! - [`manifest`]: `manifest.json` ([`Manifest`]), with each method's [`MethodRole`], and
//!   the reading of older manifest formats;
//! - [`summary`]: `summary.json` ([`Summary`]);
//! - [`stats`]: the one [`mean_std`] of the workspace.
//!
//! docs/results.md describes the format file by file.

#![warn(missing_docs)]

pub mod error;
pub mod files;
pub mod fits;
pub mod json;
pub mod manifest;
mod number;
pub mod rows;
pub mod run;
pub mod stats;
pub mod summary;
pub mod task;

pub use error::FormatError;
pub use fits::{BoundHits, FitOutcomes, FitStop, SideCounts};
pub use manifest::{
    Invocation, Manifest, MethodFacts, MethodRole, RunRecord, Selection, ShardSpec, StoredManifest,
    MANIFEST_FORMAT, OLDEST_MANIFEST_FORMAT,
};
pub use rows::{
    CurveRow, EvalMode, EvalRow, PolicyRow, PolicySliceRow, ResultsRow, SliceChoice, TradeoffRow,
};
pub use run::{RunFailure, RunId, RunStatus};
pub use stats::{mean_std, mean_variance};
pub use summary::{MethodSummary, Spread, Summary};
pub use task::{ActionSpace, TaskFacts};
