//! The experiment lifecycle behind `stps run`, `stps merge` and `stps reproduce`: a
//! results folder that knows its config, runs that resume after a kill, shards that
//! merge back into the results of one unsharded run.
//!
//! - [`run_in_folder`] runs (or resumes) the selected runs of a config in a folder;
//! - [`finalize`] writes the results files of a folder's finished runs;
//! - [`merge`] joins the folders of shards into one results folder.
//!
//! Each holds the folder's lock while it writes (see the `lock` module): one process at a
//! time writes a folder, or several shards do, each its own runs. The lock also decides
//! which temporary files left by a killed writer are removed: those that no live process
//! can still rename. What a folder holds is verified, not trusted: a folder whose manifest
//! says it is complete is checked on disk (the `verify` module), and the core's loop runs
//! again a run whose checkpoint or result cannot be used.

mod finish;
mod lock;
mod merge;
mod run;
mod verify;

pub use finish::{finalize, load_finished};
pub use merge::merge;
pub use run::{check_methods, run_in_folder, select_runs, RunEnd, RunRequest};

/// The parts of a run that have modules of their own, reachable from here too.
pub use crate::{
    progress::ProgressObserver,
    provenance::{git_commit, now},
    signals::interrupt_flag,
    workers::thread_pool,
};
