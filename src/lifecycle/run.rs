//! `stps run` (and each pass of `stps reproduce`): run or resume the selected runs of a
//! config in a results folder.

use super::finish::write_results_and_findings;
use super::lock::{manifest_path, FolderLock};
use super::verify;
use crate::diagnosis::Finding;
use crate::progress::ProgressObserver;
use crate::provenance::{git_commit, invocation, now};
use crate::signals::interrupt_flag;
use crate::workers::thread_pool;
use anyhow::{bail, Result};
use gpstps_core::config::ExperimentConfig;
use gpstps_core::experiment::{
    error_chain, Executor, ExperimentResults, Observer, Observers, RunId,
};
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    discard_results, open_results_folder, read_manifest_file, write_manifest, ManifestFile, Summary,
};
use gpstps_core::shard::{self, ShardSpec};
use gpstps_core::store::RunStore;
use std::path::{Path, PathBuf};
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
    /// The command line the manifest records for this invocation (default: this
    /// process's). A point of `stps sweep` records the `stps run` command that makes the
    /// same folder, with the point's `--set` overrides.
    pub command: Option<Vec<String>>,
    /// A bar shared with other calls (a sweep's, over all its points); `None`: a bar of this
    /// call's own, over its runs.
    pub progress: Option<Arc<ProgressObserver>>,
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
        /// The folder's diagnosis (`stps diagnose`), whose findings end `summary.md`, when
        /// the results files were written.
        findings: Option<Result<Vec<Finding>>>,
    },
    /// The folder already held every selected run, finished, and its results files, as
    /// checked on disk.
    AlreadyComplete,
    /// Stopped by Ctrl-C; these runs are incomplete.
    Interrupted(Vec<RunId>),
}

/// The runs `methods` selects (every run when empty), in config order; an unknown name is
/// an error listing the config's methods.
pub fn select_runs(cfg: &ExperimentConfig, methods: &[String]) -> Result<Vec<RunId>> {
    check_methods(cfg, methods)?;
    Ok(cfg
        .runs()
        .into_iter()
        .filter(|id| methods.is_empty() || methods.contains(&id.method))
        .collect())
}

/// Every name of `methods` (`--method`) is a method of `cfg`.
pub fn check_methods(cfg: &ExperimentConfig, methods: &[String]) -> Result<()> {
    let known: Vec<&str> = cfg.methods.iter().map(|m| m.name.as_str()).collect();
    if let Some(missing) = methods.iter().find(|m| !known.contains(&m.as_str())) {
        bail!(
            "--method {missing}: the config has no such method (it has: {})",
            known.join(", ")
        );
    }
    Ok(())
}

/// Run (or resume) the selected runs of a config in a results folder, holding the
/// folder's lock; see the module docs of [`crate::lifecycle`]. Ctrl-C stops every run at
/// its next checkpoint.
///
/// Everything that can be refused (the methods, the shard, the threads, the config's task)
/// is checked before the folder is touched, so a refused run leaves nothing behind. A
/// folder whose manifest says it is complete is checked on disk (`verify`), and what is
/// missing or damaged is made again. An error after the folder is opened (a full disk) is
/// recorded as the invocation's outcome, where the manifest can still be written.
pub fn run_in_folder(req: &RunRequest) -> Result<RunEnd> {
    let cfg = req.cfg;
    let name = cfg.name.clone().unwrap_or_default();
    cfg.validate()?;
    let mut runs = select_runs(cfg, &req.methods)?;
    if let Some(s) = req.shard {
        runs = shard::select(cfg, &runs, s)?;
    }
    let pool = thread_pool(req.threads)?;
    let selection = Selection {
        methods: req.methods.clone(),
        shard: req.shard,
    };
    // Builds the config's task too: a config whose task cannot be built is refused here.
    let fresh = Manifest::new(cfg, &name, selection.clone(), git_commit())?;

    let path = manifest_path(&req.dir, req.shard);
    if req.restart && req.shard.is_some() {
        // --restart discards every run of the folder, the other shards' too: only while no
        // other process runs there.
        let alone = FolderLock::exclusive(&req.dir)?;
        alone.remove_leftover_temporaries()?;
        discard_results(&req.dir)?;
    }
    let lock = FolderLock::acquire(&req.dir, req.shard)?;
    lock.remove_leftover_temporaries()?;
    open_results_folder(&req.dir, cfg, req.restart && req.shard.is_none())?;
    let store = RunStore::new(&req.dir);
    // The passes of `stps reproduce` (no results files, no shard) leave the manifest to
    // the step that writes the results.
    let keep_manifest = req.write_results || req.shard.is_some();
    let earlier = if keep_manifest {
        match read_manifest_file(&path)? {
            ManifestFile::Read(m) => Some(*m).filter(|m| m.selection == selection),
            ManifestFile::Missing => None,
            ManifestFile::Damaged(e) => {
                warn(&format!(
                    "{}; it is written again from the runs (its record of earlier \
                     invocations is lost)",
                    error_chain(&e)
                ));
                None
            }
        }
    } else {
        None
    };
    if let Some(m) = earlier
        .as_ref()
        .filter(|m| verify::claims_complete(m, &runs))
    {
        let verdict = verify::check(&req.dir, cfg, &runs, &store, m, &fresh, req.write_results)?;
        if verdict.complete {
            return Ok(RunEnd::AlreadyComplete);
        }
        for note in verdict.notes {
            warn(&format!("{} was complete, but {note}", req.dir.display()));
        }
    }
    let mut manifest = match earlier {
        // What the config determines is taken from it, whatever the file said.
        Some(m) => Manifest {
            name: fresh.name,
            task: fresh.task,
            methods: fresh.methods,
            ..m
        },
        None => fresh,
    };
    manifest.complete = false;
    let mut this = invocation(pool.current_num_threads());
    if let Some(command) = &req.command {
        this.command = command.clone();
    }
    manifest.invocations.push(this);
    let total = (runs.len() as u64).saturating_mul(cfg.iterations as u64);
    let progress = match &req.progress {
        Some(shared) => shared.clone(),
        None => Arc::new(ProgressObserver::new(total, &name, req.quiet)),
    };
    let job = Job {
        req,
        runs: &runs,
        store: &store,
        path: &path,
        keep_manifest,
        progress,
    };
    let ended = job.run(&pool, &mut manifest);
    match ended {
        Ok(end) => Ok(end),
        Err(e) => {
            if keep_manifest {
                // Best effort: on a full disk this write fails too, and `e` is what counts.
                let _ = manifest.record_runs(&store, &runs);
                let last = manifest.invocations.len() - 1;
                manifest.invocations[last].finished = Some(now());
                manifest.invocations[last].outcome = format!("error: {}", error_chain(e.as_ref()));
                manifest.complete = false;
                let _ = write_manifest(&path, &manifest);
            }
            Err(e)
        }
    }
}

/// Tell the user something that does not stop the run (before the progress bar starts).
fn warn(message: &str) {
    eprintln!("warning: {message}");
}

/// The runs of one [`run_in_folder`] call, once the folder is open.
struct Job<'a> {
    req: &'a RunRequest<'a>,
    runs: &'a [RunId],
    store: &'a RunStore,
    path: &'a Path,
    keep_manifest: bool,
    progress: Arc<ProgressObserver>,
}

impl Job<'_> {
    /// Run the runs on `pool`, recording in `manifest` where they stand; an error leaves
    /// the manifest to the caller.
    fn run(&self, pool: &rayon::ThreadPool, manifest: &mut Manifest) -> Result<RunEnd> {
        let cfg = self.req.cfg;
        let name = cfg.name.clone().unwrap_or_default();
        manifest.record_runs(self.store, self.runs)?;
        if self.keep_manifest {
            write_manifest(self.path, manifest)?;
        }
        let observer: Arc<dyn Observer> = Arc::new(Observers(vec![self.progress.clone()]));
        let executor = Executor::new(cfg)
            .with_store(self.store.clone())
            .with_observer(observer)
            .with_stop_flag(interrupt_flag());
        let results = pool.install(|| executor.run(self.runs))?;
        if self.req.progress.is_none() {
            self.progress.finish();
        }

        manifest.record_runs(self.store, self.runs)?;
        let last = manifest.invocations.len() - 1;
        manifest.invocations[last].finished = Some(now());
        if !results.interrupted.is_empty() {
            manifest.invocations[last].outcome = "interrupted".into();
            if self.keep_manifest {
                write_manifest(self.path, manifest)?;
            }
            return Ok(RunEnd::Interrupted(results.interrupted));
        }
        manifest.invocations[last].outcome = if results.failures.is_empty() {
            "complete".into()
        } else {
            "failed runs".into()
        };
        let (summary, findings) = if self.req.write_results {
            let (summary, findings) =
                write_results_and_findings(&self.req.dir, cfg, &name, &results)?;
            (Some(summary), Some(findings))
        } else {
            (None, None)
        };
        manifest.complete = true;
        if self.keep_manifest {
            write_manifest(self.path, manifest)?;
        }
        Ok(RunEnd::Finished {
            results,
            summary,
            findings,
        })
    }
}
