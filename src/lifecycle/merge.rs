//! `stps merge`: join the folders of shards into one results folder.

use super::finish::load_finished;
use super::lock::FolderLock;
use super::run::select_runs;
use crate::provenance::{git_commit, invocation, now};
use anyhow::{bail, Context, Result};
use gpstps_core::config::{first_difference, ExperimentConfig};
use gpstps_core::experiment::RunId;
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    open_results_folder, read_folder_config, read_manifest, write_manifest, write_results, Summary,
    CONFIG_FILE, MANIFEST_FILE, SHARDS_DIR,
};
use gpstps_core::shard::{self, ShardSpec};
use gpstps_core::store::RunStore;
use std::path::{Path, PathBuf};

/// A shard found by `stps merge`: its manifest and the folder holding its runs.
struct FoundShard {
    dir: PathBuf,
    manifest: Manifest,
}

/// `stps merge OUT DIR...`: join shard folders (or one shared folder holding several
/// shards) into the results folder `out`, byte-identical to the unsharded run. Refuses
/// shards of different configs, duplicated or missing shards, and unfinished runs, naming
/// them.
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<Summary> {
    if dirs.is_empty() {
        bail!("stps merge needs at least one shard folder");
    }
    // One config for all.
    let mut reference: Option<(PathBuf, toml::Value)> = None;
    for d in dirs {
        let value = read_folder_config(d)?.with_context(|| {
            format!(
                "{} has no {CONFIG_FILE}: it is not a folder of `stps run --shard`",
                d.display()
            )
        })?;
        match &reference {
            None => reference = Some((d.clone(), value)),
            Some((first, there)) => {
                if let Some(diff) = first_difference(there, &value) {
                    bail!(
                        "{} and {} hold shards of different configs: `{}` is {} in the first and {} in the second",
                        first.display(),
                        d.display(),
                        diff.field,
                        diff.left,
                        diff.right
                    );
                }
            }
        }
    }
    let (first_dir, _) = reference.context("no config")?;
    let text = std::fs::read_to_string(first_dir.join(CONFIG_FILE))
        .with_context(|| format!("reading {}", first_dir.join(CONFIG_FILE).display()))?;
    let cfg = ExperimentConfig::from_toml(&text)
        .with_context(|| format!("in {}", first_dir.join(CONFIG_FILE).display()))?;

    // Every shard manifest, once.
    let mut found: Vec<FoundShard> = Vec::new();
    let mut seen_dirs: Vec<PathBuf> = Vec::new();
    for d in dirs {
        let canonical = d.canonicalize().unwrap_or_else(|_| d.clone());
        if seen_dirs.contains(&canonical) {
            bail!("{} is given twice", d.display());
        }
        seen_dirs.push(canonical);
        let shards_dir = d.join(SHARDS_DIR);
        let mut paths: Vec<PathBuf> = match std::fs::read_dir(&shards_dir) {
            Ok(entries) => entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.extension().is_some_and(|e| e == "json"))
                .collect(),
            Err(_) => Vec::new(),
        };
        paths.sort();
        if paths.is_empty() {
            bail!(
                "{} holds no shard (no {SHARDS_DIR}/<I>-of-<N>.json): was it made by `stps run --shard I/N`?",
                d.display()
            );
        }
        for p in paths {
            let manifest = read_manifest(&p)?.context("vanished")?;
            if manifest.selection.shard.is_none() {
                bail!("{}: not a shard manifest", p.display());
            }
            found.push(FoundShard {
                dir: d.clone(),
                manifest,
            });
        }
    }
    let count = found[0].manifest.selection.shard.map_or(0, |s| s.count);
    let methods = found[0].manifest.selection.methods.clone();
    for f in &found {
        let spec = f
            .manifest
            .selection
            .shard
            .unwrap_or(ShardSpec { index: 0, count: 0 });
        if spec.count != count {
            bail!(
                "shards of different splits: {} holds shard {spec}, {} holds one of {count}",
                f.dir.display(),
                found[0].dir.display()
            );
        }
        if f.manifest.selection.methods != methods {
            bail!(
                "{} ran shard {spec} with --method {:?}, {} with {:?}",
                f.dir.display(),
                f.manifest.selection.methods,
                found[0].dir.display(),
                methods
            );
        }
    }
    let mut owner: Vec<Option<&FoundShard>> = vec![None; count];
    for f in &found {
        let spec = f
            .manifest
            .selection
            .shard
            .unwrap_or(ShardSpec { index: 0, count: 0 });
        if let Some(other) = owner[spec.index - 1] {
            bail!(
                "shard {spec} appears twice: in {} and in {}",
                other.dir.display(),
                f.dir.display()
            );
        }
        owner[spec.index - 1] = Some(f);
    }
    let runs = select_runs(&cfg, &methods)?;
    let assignment = shard::assign(&cfg, &runs, count)?;
    let missing: Vec<String> = (1..=count)
        .filter(|i| owner[i - 1].is_none())
        .map(|i| {
            let held: Vec<String> = runs
                .iter()
                .zip(&assignment)
                .filter(|(_, s)| **s == i)
                .map(|(id, _)| id.to_string())
                .collect();
            format!("shard {i}/{count} (runs: {})", held.join(", "))
        })
        .collect();
    if !missing.is_empty() {
        bail!("missing: {}", missing.join("; "));
    }
    let with_store: Vec<(RunId, RunStore)> = runs
        .iter()
        .zip(&assignment)
        .map(|(id, s)| {
            let dir = &owner[s - 1].map(|f| f.dir.clone()).unwrap_or_default();
            (id.clone(), RunStore::new(dir))
        })
        .collect();
    let method_args: String = methods.iter().map(|m| format!(" --method {m}")).collect();
    let results = load_finished(&cfg, &with_store, &|id, store| {
        let s = assignment[runs.iter().position(|r| r == id).unwrap_or(0)];
        format!(
            "{id} of shard {s}/{count} has not finished in {}; resume it with: stps run {}{method_args} --shard {s}/{count} --out {}",
            store.dir().display(),
            store.dir().join(CONFIG_FILE).display(),
            store.dir().display()
        )
    })?;

    // The merged folder.
    let lock = FolderLock::exclusive(out)?;
    lock.remove_leftover_temporaries()?;
    open_results_folder(out, &cfg, false)?;
    let out_store = RunStore::new(out);
    let out_canonical = out.canonicalize().unwrap_or_else(|_| out.to_path_buf());
    for (id, store) in &with_store {
        let same = store.dir().canonicalize().ok() == Some(out_canonical.clone());
        if same {
            continue;
        }
        if let Some(r) = store.load_result(id)? {
            out_store.save_result(&r)?;
        } else if let Some(f) = store.load_failure(id)? {
            out_store.save_failure(&f)?;
        }
    }
    let name = cfg.name.clone().unwrap_or_default();
    let summary = write_results(out, &cfg, &name, &results)?;
    let path = out.join(MANIFEST_FILE);
    let selection = Selection {
        methods: methods.clone(),
        shard: None,
    };
    let mut manifest = match read_manifest(&path)?.filter(|m| m.selection == selection) {
        Some(m) => m,
        None => Manifest::new(&cfg, &name, selection, git_commit())?,
    };
    let mut inv = invocation(1);
    inv.finished = Some(now());
    inv.outcome = "merged".into();
    manifest.invocations.push(inv);
    manifest.merged_from = found
        .iter()
        .filter_map(|f| {
            f.manifest
                .selection
                .shard
                .map(|s| (f.dir.display().to_string(), s))
        })
        .collect();
    manifest.merged_from.sort_by_key(|(_, s)| s.index);
    // The run records of the merged folder come from the shards' folders.
    let mut records = Vec::new();
    for (id, store) in &with_store {
        let mut m = Manifest::new(&cfg, &name, Selection::default(), None)?;
        m.record_runs(store, std::slice::from_ref(id))?;
        records.extend(m.runs);
    }
    manifest.runs = records;
    manifest.complete = true;
    write_manifest(&path, &manifest)?;
    Ok(summary)
}
