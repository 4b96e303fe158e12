//! `stps run` (and each pass of `stps reproduce`): run or resume the selected runs of a
//! config in a results folder.

use super::lock::{manifest_path, FolderLock};
use crate::progress::ProgressObserver;
use crate::provenance::{git_commit, invocation, now};
use crate::signals::interrupt_flag;
use crate::workers::thread_pool;
use anyhow::{bail, Result};
use gpstps_core::config::ExperimentConfig;
use gpstps_core::experiment::{Executor, ExperimentResults, Observer, Observers, RunId, RunStatus};
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    open_results_folder, read_manifest, write_manifest, write_results, Summary,
};
use gpstps_core::shard::{self, ShardSpec};
use gpstps_core::store::RunStore;
use std::path::PathBuf;
use std::sync::Arc;

/// What `stps run` (or one pass of `stps reproduce`) is asked to do.
pub struct RunRequest<'a> {
    /// The config as run (`--seeds` applied, its name set).
    pub cfg: &'a ExperimentConfig,
    /// The results folder.
    pub dir: PathBuf,
    /// `--method` (empty: every method).
    pub methods: Vec<String>,
    /// `--shard`.
    pub shard: Option<ShardSpec>,
    /// `--threads`.
    pub threads: Option<usize>,
    /// No progress bar.
    pub quiet: bool,
    /// Discard the folder's earlier runs first (`--restart`).
    pub restart: bool,
    /// Write the results files when every run is done (off for a shard, and for the
    /// passes of `stps reproduce`, which writes them once at the end).
    pub write_results: bool,
}

/// How a [`run_in_folder`] call ended.
#[derive(Debug)]
pub enum RunEnd {
    /// Every selected run finished (some may have failed); the results are written
    /// (unless not asked for).
    Finished {
        /// The runs.
        results: ExperimentResults,
        /// The summary, when the results files were written.
        summary: Option<Summary>,
    },
    /// The folder already held every selected run, finished, and its results files.
    AlreadyComplete,
    /// Stopped by Ctrl-C; these runs are incomplete.
    Interrupted(Vec<RunId>),
}

/// The runs `methods` selects (every run when empty), in config order; an unknown name is
/// an error listing the config's methods.
pub fn select_runs(cfg: &ExperimentConfig, methods: &[String]) -> Result<Vec<RunId>> {
    let known: Vec<&str> = cfg.methods.iter().map(|m| m.name.as_str()).collect();
    if let Some(missing) = methods.iter().find(|m| !known.contains(&m.as_str())) {
        bail!(
            "--method {missing}: the config has no such method (it has: {})",
            known.join(", ")
        );
    }
    Ok(cfg
        .runs()
        .into_iter()
        .filter(|id| methods.is_empty() || methods.contains(&id.method))
        .collect())
}

/// Run (or resume) the selected runs of a config in a results folder, holding the
/// folder's lock; see the module docs of [`crate::lifecycle`]. Ctrl-C stops every run at
/// its next checkpoint.
pub fn run_in_folder(req: &RunRequest) -> Result<RunEnd> {
    let cfg = req.cfg;
    let name = cfg.name.clone().unwrap_or_default();
    let path = manifest_path(&req.dir, req.shard);
    let lock = FolderLock::acquire(&req.dir, req.shard)?;
    lock.remove_leftover_temporaries()?;
    open_results_folder(&req.dir, cfg, req.restart)?;
    let mut runs = select_runs(cfg, &req.methods)?;
    if let Some(s) = req.shard {
        runs = shard::select(cfg, &runs, s)?;
    }
    let selection = Selection {
        methods: req.methods.clone(),
        shard: req.shard,
    };
    // The passes of `stps reproduce` (no results files, no shard) leave the manifest to
    // the step that writes the results.
    let keep_manifest = req.write_results || req.shard.is_some();
    let earlier = if keep_manifest {
        read_manifest(&path)?.filter(|m| m.selection == selection)
    } else {
        None
    };
    let all_done = earlier.as_ref().is_some_and(|m| {
        m.complete
            && m.runs.len() == runs.len()
            && m.runs.iter().all(|r| r.status == RunStatus::Done)
    });
    if all_done {
        return Ok(RunEnd::AlreadyComplete);
    }
    let pool = thread_pool(req.threads)?;
    let mut manifest = match earlier {
        Some(m) => m,
        None => Manifest::new(cfg, &name, selection, git_commit())?,
    };
    manifest.complete = false;
    manifest
        .invocations
        .push(invocation(pool.current_num_threads()));
    let store = RunStore::new(&req.dir);
    manifest.record_runs(&store, &runs)?;
    if keep_manifest {
        write_manifest(&path, &manifest)?;
    }

    let total = (runs.len() * cfg.iterations) as u64;
    let progress = Arc::new(ProgressObserver::new(total, &name, req.quiet));
    let observer: Arc<dyn Observer> = Arc::new(Observers(vec![progress.clone()]));
    let executor = Executor::new(cfg)
        .with_store(store.clone())
        .with_observer(observer)
        .with_stop_flag(interrupt_flag());
    let results = pool.install(|| executor.run(&runs))?;
    progress.finish();

    manifest.record_runs(&store, &runs)?;
    let last = manifest.invocations.len() - 1;
    manifest.invocations[last].finished = Some(now());
    if !results.interrupted.is_empty() {
        manifest.invocations[last].outcome = "interrupted".into();
        if keep_manifest {
            write_manifest(&path, &manifest)?;
        }
        return Ok(RunEnd::Interrupted(results.interrupted));
    }
    manifest.invocations[last].outcome = if results.failures.is_empty() {
        "complete".into()
    } else {
        "failed runs".into()
    };
    let summary = if req.write_results {
        Some(write_results(&req.dir, cfg, &name, &results)?)
    } else {
        None
    };
    manifest.complete = true;
    if keep_manifest {
        write_manifest(&path, &manifest)?;
    }
    Ok(RunEnd::Finished { results, summary })
}
