//! Whether a folder whose manifest calls it complete holds what a complete folder must:
//! every selected run's result, whole (its digest checked), a manifest that matches the
//! config and the runs, and results files equal to those the runs' results give (the
//! findings at the end of `summary.md` equal to a fresh diagnosis of the folder). The
//! manifest alone is not trusted: a file deleted, truncated or edited since is found here,
//! and `stps run` then redoes only what is missing.

use anyhow::Result;
use gpstps_core::config::ExperimentConfig;
use gpstps_core::experiment::{ExperimentResults, RunId, RunResult, RunStatus};
use gpstps_core::format::files;
use gpstps_core::manifest::{run_record, Manifest};
use gpstps_core::results::{split_summary, stale_results_files};
use gpstps_core::store::{RunStore, Stored};
use std::path::Path;

/// What [`check`] found.
pub(super) struct Verdict {
    /// Nothing is to be done.
    pub complete: bool,
    /// What is wrong and what is done about it, for the user. A damaged result is left
    /// out: the loop reports it when it runs the run again.
    pub notes: Vec<String>,
}

/// Whether `manifest` claims that every one of `runs` is done and the folder complete.
pub(super) fn claims_complete(manifest: &Manifest, runs: &[RunId]) -> bool {
    manifest.complete
        && manifest.runs.len() == runs.len()
        && manifest.runs.iter().all(|r| r.status == RunStatus::Done)
}

/// Check the folder `dir` (its run store `store`), whose `manifest` claims that its `runs`
/// of `cfg` are done, against what it must hold: `fresh` is the manifest the config gives,
/// and with `results_files` the folder must hold the results files too.
pub(super) fn check(
    dir: &Path,
    cfg: &ExperimentConfig,
    runs: &[RunId],
    store: &RunStore,
    manifest: &Manifest,
    fresh: &Manifest,
    results_files: bool,
) -> Result<Verdict> {
    let mut notes = Vec::new();
    let mut complete = true;
    let mut found: Vec<RunResult> = Vec::new();
    for id in runs {
        match store.read_result(id)? {
            Stored::Read(r) => found.push(r),
            Stored::Missing => {
                complete = false;
                notes.push(format!("{id} has no result: it runs again"));
            }
            Stored::Damaged(_) => complete = false,
        }
    }
    if !complete {
        return Ok(Verdict { complete, notes });
    }
    let records: Vec<_> = found.iter().map(run_record).collect();
    if manifest.name != fresh.name
        || manifest.task != fresh.task
        || manifest.methods != fresh.methods
        || manifest.runs != records
    {
        complete = false;
        notes.push("its manifest does not match its config and runs: it is written again".into());
    }
    if results_files {
        let name = cfg.name.clone().unwrap_or_default();
        let results = in_loop_order(cfg, found);
        for (path, what) in stale_results_files(dir, cfg, &name, &results)? {
            complete = false;
            notes.push(format!(
                "{} {what}: the results files are written again from the runs",
                path.display()
            ));
        }
        if complete {
            let path = dir.join(files::SUMMARY_MARKDOWN);
            let text = std::fs::read(&path)?;
            if split_summary(&text).1 != Some(super::finish::findings(dir).1.as_bytes()) {
                complete = false;
                notes.push(format!(
                    "{}'s findings differ from the runs' records: the results files are \
                     written again from the runs",
                    path.display()
                ));
            }
        }
    }
    Ok(Verdict { complete, notes })
}

/// Finished runs as the loop returns them: methods in config order, runs by method (in
/// config order) then seed.
fn in_loop_order(cfg: &ExperimentConfig, mut runs: Vec<RunResult>) -> ExperimentResults {
    runs.sort_by_key(|r| (cfg.method_index(&r.method), r.seed));
    let methods = cfg
        .methods
        .iter()
        .filter(|m| runs.iter().any(|r| r.method == m.name))
        .map(|m| m.name.clone())
        .collect();
    ExperimentResults {
        methods,
        runs,
        ..ExperimentResults::default()
    }
}
