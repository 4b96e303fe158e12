//! The results files of a folder's finished runs (the last step of `stps reproduce`).

use super::lock::FolderLock;
use super::run::select_runs;
use crate::diagnosis::{diagnose, findings_markdown, Finding};
use crate::provenance::{git_commit, invocation, now};
use anyhow::{bail, Result};
use gpstps_core::config::ExperimentConfig;
use gpstps_core::experiment::{error_chain, ExperimentResults, RunId};
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    read_manifest_file, write_manifest, write_results, write_summary_addendum, ManifestFile,
    Summary, MANIFEST_FILE,
};
use gpstps_core::store::{RunStore, Stored};
use std::path::Path;

/// Writes the results files of `results` into `dir` ([`write_results`]) and then adds the
/// findings of the folder's diagnosis (`stps diagnose`) to `summary.md`, behind its own text
/// (a folder that cannot be diagnosed says why there). Returns the summary and the diagnosis.
pub(crate) fn write_results_and_findings(
    dir: &Path,
    cfg: &ExperimentConfig,
    name: &str,
    results: &ExperimentResults,
) -> Result<(Summary, Result<Vec<Finding>>)> {
    let summary = write_results(dir, cfg, name, results)?;
    let (found, section) = findings(dir);
    write_summary_addendum(dir, &section)?;
    Ok((summary, found))
}

/// The diagnosis of `dir`, and the findings section it gives `summary.md`
/// ([`write_results_and_findings`]).
pub(crate) fn findings(dir: &Path) -> (Result<Vec<Finding>>, String) {
    let folders = [(String::new(), diagnose(dir))];
    let section = findings_markdown(&folders);
    let [(_, found)] = folders;
    (found, section)
}

/// The finished runs `runs` of `store`, as the loop would return them (done runs, then
/// failures, each in config order). A run that has not finished, or whose result or failure
/// cannot be used, is an error naming it and saying what to do: `remedy`'s text.
pub fn load_finished(
    cfg: &ExperimentConfig,
    runs: &[(RunId, RunStore)],
    remedy: &dyn Fn(&RunId, &RunStore) -> String,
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
        match store.read_result(id)? {
            Stored::Read(r) => results.runs.push(r),
            Stored::Damaged(why) => bail!("{why}; {}", remedy(id, store)),
            Stored::Missing => match store.load_failure(id) {
                Ok(Some(f)) => results.failures.push(f),
                Ok(None) => bail!(
                    "{id} has not finished in {}; {}",
                    store.dir().display(),
                    remedy(id, store)
                ),
                Err(e) => bail!("{}; {}", error_chain(&e), remedy(id, store)),
            },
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
    let results = load_finished(cfg, &with_store, &|_, _| {
        "run the same command again to run it".to_string()
    })?;
    let (summary, _) = write_results_and_findings(dir, cfg, &name, &results)?;
    let path = dir.join(MANIFEST_FILE);
    let selection = Selection {
        methods: methods.to_vec(),
        shard: None,
    };
    let fresh = Manifest::new(cfg, &name, selection.clone(), git_commit())?;
    let mut manifest = match read_manifest_file(&path)? {
        ManifestFile::Read(m) if m.selection == selection => Manifest {
            name: fresh.name,
            task: fresh.task,
            methods: fresh.methods,
            ..*m
        },
        _ => fresh,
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
