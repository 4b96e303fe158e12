//! The results files of a folder's finished runs (the last step of `stps reproduce`).

use super::lock::FolderLock;
use super::run::select_runs;
use crate::provenance::{git_commit, invocation, now};
use anyhow::{bail, Result};
use gpstps_core::config::ExperimentConfig;
use gpstps_core::experiment::{ExperimentResults, RunId};
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{read_manifest, write_manifest, write_results, Summary, MANIFEST_FILE};
use gpstps_core::store::RunStore;
use std::path::Path;

/// The finished runs `runs` of `store`, as the loop would return them (done runs, then
/// failures, each in config order); an unfinished run is an error naming it.
pub fn load_finished(
    cfg: &ExperimentConfig,
    runs: &[(RunId, RunStore)],
    unfinished_hint: &dyn Fn(&RunId, &RunStore) -> String,
) -> Result<ExperimentResults> {
    let mut results = ExperimentResults::default();
    for m in &cfg.methods {
        if runs.iter().any(|(id, _)| id.method == m.name) {
            results.methods.push(m.name.clone());
        }
    }
    let mut ordered: Vec<&(RunId, RunStore)> = runs.iter().collect();
    ordered.sort_by_key(|(id, _)| (cfg.method_index(&id.method), id.seed));
    for (id, store) in ordered {
        if let Some(r) = store.load_result(id)? {
            results.runs.push(r);
        } else if let Some(f) = store.load_failure(id)? {
            results.failures.push(f);
        } else {
            bail!("{}", unfinished_hint(id, store));
        }
    }
    Ok(results)
}

/// Write the results files of the finished `runs` of `cfg` into `dir` (its runs folder
/// already holds them), and a complete manifest, holding the folder's lock.
pub fn finalize(
    dir: &Path,
    cfg: &ExperimentConfig,
    methods: &[String],
    threads: usize,
) -> Result<Summary> {
    let lock = FolderLock::exclusive(dir)?;
    lock.remove_leftover_temporaries()?;
    let name = cfg.name.clone().unwrap_or_default();
    let runs = select_runs(cfg, methods)?;
    let store = RunStore::new(dir);
    let with_store: Vec<(RunId, RunStore)> =
        runs.iter().map(|id| (id.clone(), store.clone())).collect();
    let results = load_finished(cfg, &with_store, &|id, _| {
        format!("{id} has not finished in {}", dir.display())
    })?;
    let summary = write_results(dir, cfg, &name, &results)?;
    let path = dir.join(MANIFEST_FILE);
    let selection = Selection {
        methods: methods.to_vec(),
        shard: None,
    };
    let mut manifest = match read_manifest(&path)?.filter(|m| m.selection == selection) {
        Some(m) => m,
        None => Manifest::new(cfg, &name, selection, git_commit())?,
    };
    let mut inv = invocation(threads);
    inv.finished = Some(now());
    inv.outcome = if results.failures.is_empty() {
        "complete".into()
    } else {
        "failed runs".into()
    };
    manifest.invocations.push(inv);
    manifest.record_runs(&store, &runs)?;
    manifest.complete = true;
    write_manifest(&path, &manifest)?;
    Ok(summary)
}
