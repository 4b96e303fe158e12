//! A (method, seed) run: its name, where it stands in a results folder, and how it failed.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A (method, seed) run, by the method's name and the seed index.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct RunId {
    /// The method's name.
    pub method: String,
    /// Seed index (0..seeds).
    pub seed: usize,
}

impl RunId {
    /// The run of `method` on seed index `seed`.
    pub fn new(method: &str, seed: usize) -> Self {
        RunId {
            method: method.to_string(),
            seed,
        }
    }

    /// Its name in file names: `<method>-seed<k>`.
    pub fn file_stem(&self) -> String {
        format!("{}-seed{}", self.method, self.seed)
    }
}

impl fmt::Display for RunId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} seed {}", self.method, self.seed)
    }
}

/// A run that failed, kept so that the others are still written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunFailure {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The error, printed with its causes.
    pub error: String,
    /// Iterations completed before it failed (0 when the file does not say).
    #[serde(default)]
    pub iterations_done: usize,
}

impl RunFailure {
    /// Its (method, seed).
    pub fn id(&self) -> RunId {
        RunId::new(&self.method, self.seed)
    }
}

/// Where a run stands in a results folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum RunStatus {
    /// Finished: learned, evaluated and recorded.
    Done,
    /// Failed with this error after some iterations (a resume tries it again).
    Failed {
        /// The error, printed with its causes.
        error: String,
        /// Iterations completed (checkpointed) before it failed.
        iterations_done: usize,
    },
    /// Not finished: this many iterations are checkpointed (0: not started).
    Incomplete {
        /// Iterations completed.
        iterations_done: usize,
    },
}
