//! `stps merge`: join the folders of shards into one results folder.

use super::finish::{load_finished, write_results_and_findings};
use super::lock::FolderLock;
use super::run::select_runs;
use crate::provenance::{git_commit, invocation, now};
use anyhow::{bail, Context, Result};
use gpstps_core::config::{first_difference, ExperimentConfig};
use gpstps_core::experiment::{error_chain, RunId};
use gpstps_core::manifest::{Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    open_results_folder, read_folder_config, read_manifest_file, write_manifest, ManifestFile,
    Summary, CONFIG_FILE, MANIFEST_FILE, SHARDS_DIR,
};
use gpstps_core::shard::{self, ShardSpec};
use gpstps_core::store::RunStore;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// A shard found by `stps merge`: which one, the folder holding its runs, and the methods
/// it ran.
struct FoundShard {
    spec: ShardSpec,
    dir: PathBuf,
    methods: Vec<String>,
}

/// `stps merge OUT DIR...`: join shard folders (or one shared folder holding several
/// shards) into the results folder `out`, byte-identical to the unsharded run. Refuses
/// shards of different configs or splits, duplicated or missing shards, unfinished or
/// damaged runs and an `out` of another config, naming them and what to do.
pub fn merge(out: &Path, dirs: &[PathBuf]) -> Result<Summary> {
    if dirs.is_empty() {
        bail!("stps merge needs at least one shard folder");
    }
    let cfg = one_config(dirs)?;
    let found = shard_manifests(dirs)?;
    let count = found[0].spec.count;
    let methods = found[0].methods.clone();
    for f in &found {
        if f.spec.count != count {
            bail!(
                "shards of different splits: {} holds shard {}, {} holds shard {}; merge the \
                 shards of one split: name only their folders, or in a shared folder remove the \
                 manifests of the other split ({SHARDS_DIR}/<I>-of-<N>.json: the runs stay, and \
                 serve either split)",
                found[0].dir.display(),
                found[0].spec,
                f.dir.display(),
                f.spec
            );
        }
        if f.methods != methods {
            bail!(
                "{} ran shard {} with --method {:?}, {} with {:?}",
                f.dir.display(),
                f.spec,
                f.methods,
                found[0].dir.display(),
                methods
            );
        }
    }
    let mut owner: BTreeMap<usize, &FoundShard> = BTreeMap::new();
    for f in &found {
        if let Some(other) = owner.insert(f.spec.index, f) {
            bail!(
                "shard {} appears twice: in {} and in {}",
                f.spec,
                other.dir.display(),
                f.dir.display()
            );
        }
    }
    let runs = select_runs(&cfg, &methods)?;
    let assignment = shard::assign(&cfg, &runs, count)?;
    // A shard that holds no run is not needed.
    let mut missing: BTreeMap<usize, Vec<String>> = BTreeMap::new();
    for (id, s) in runs.iter().zip(&assignment) {
        if !owner.contains_key(s) {
            missing.entry(*s).or_default().push(id.to_string());
        }
    }
    if !missing.is_empty() {
        let listed: Vec<String> = missing
            .iter()
            .map(|(i, held)| format!("shard {i}/{count} (runs: {})", held.join(", ")))
            .collect();
        let method_args: String = methods.iter().map(|m| format!(" --method {m}")).collect();
        bail!(
            "missing: {}; run each with: stps run {}{method_args} --shard I/{count} --out {}",
            listed.join("; "),
            dirs[0].join(CONFIG_FILE).display(),
            dirs[0].display()
        );
    }
    let with_store: Vec<(RunId, RunStore)> = runs
        .iter()
        .zip(&assignment)
        .map(|(id, s)| (id.clone(), RunStore::new(&owner[s].dir)))
        .collect();
    let method_args: String = methods.iter().map(|m| format!(" --method {m}")).collect();
    let results = load_finished(&cfg, &with_store, &|id, store| {
        let s = runs
            .iter()
            .position(|r| r == id)
            .map_or(0, |i| assignment[i]);
        format!(
            "resume shard {s}/{count} with: stps run {}{method_args} --shard {s}/{count} --out {}",
            store.dir().join(CONFIG_FILE).display(),
            store.dir().display()
        )
    })?;

    // The merged folder.
    refuse_foreign_out(out, &cfg)?;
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
    let (summary, _) = write_results_and_findings(out, &cfg, &name, &results)?;
    let path = out.join(MANIFEST_FILE);
    let selection = Selection {
        methods: methods.clone(),
        shard: None,
    };
    let fresh = Manifest::new(&cfg, &name, selection.clone(), git_commit())?;
    let mut manifest = match read_manifest_file(&path)? {
        ManifestFile::Read(m) if m.selection == selection => Manifest {
            name: fresh.name,
            task: fresh.task,
            methods: fresh.methods,
            ..*m
        },
        _ => fresh,
    };
    let mut inv = invocation(1);
    inv.finished = Some(now());
    inv.outcome = "merged".into();
    manifest.invocations.push(inv);
    manifest.merged_from = owner
        .values()
        .map(|f| (f.dir.display().to_string(), f.spec))
        .collect();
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

/// The config of the folders `dirs`, which must all exist and hold the same one.
fn one_config(dirs: &[PathBuf]) -> Result<ExperimentConfig> {
    let mut reference: Option<(&PathBuf, toml::Value)> = None;
    for d in dirs {
        if !d.is_dir() {
            bail!("{}: no such folder", d.display());
        }
        let value = read_folder_config(d)?.with_context(|| {
            format!(
                "{} has no {CONFIG_FILE}: it is not a folder of `stps run --shard`",
                d.display()
            )
        })?;
        match &reference {
            None => reference = Some((d, value)),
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
    let path = first_dir.join(CONFIG_FILE);
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    ExperimentConfig::from_toml(&text).with_context(|| format!("in {}", path.display()))
}

/// Every shard manifest (`shards/<I>-of-<N>.json`) of the folders `dirs`, each folder once.
fn shard_manifests(dirs: &[PathBuf]) -> Result<Vec<FoundShard>> {
    let mut found: Vec<FoundShard> = Vec::new();
    let mut seen_dirs: Vec<PathBuf> = Vec::new();
    for d in dirs {
        let canonical = d.canonicalize().unwrap_or_else(|_| d.clone());
        if seen_dirs.contains(&canonical) {
            bail!("{} is given twice", d.display());
        }
        seen_dirs.push(canonical);
        let shards_dir = d.join(SHARDS_DIR);
        let mut paths: Vec<(ShardSpec, PathBuf)> = match std::fs::read_dir(&shards_dir) {
            Ok(entries) => entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter_map(|p| Some((manifest_shard(&p)?, p)))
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
        for (spec, p) in paths {
            let again = || {
                format!(
                    "run the shard again to write it anew: stps run {} --shard {spec} --out {}",
                    d.join(CONFIG_FILE).display(),
                    d.display()
                )
            };
            let manifest = match read_manifest_file(&p)? {
                ManifestFile::Read(m) => *m,
                ManifestFile::Missing => continue,
                ManifestFile::Damaged(e) => bail!("{}; {}", error_chain(&e), again()),
            };
            if manifest.selection.shard != Some(spec) {
                bail!(
                    "{} is not the manifest of shard {spec} (it says {}); {}",
                    p.display(),
                    manifest
                        .selection
                        .shard
                        .map_or("no shard".to_string(), |s| format!("shard {s}")),
                    again()
                );
            }
            found.push(FoundShard {
                spec,
                dir: d.clone(),
                methods: manifest.selection.methods,
            });
        }
    }
    if found.is_empty() {
        bail!("no shard manifest could be read");
    }
    Ok(found)
}

/// The shard whose manifest `path` is (`<I>-of-<N>.json`), if it is one.
fn manifest_shard(path: &Path) -> Option<ShardSpec> {
    if path.extension()? != "json" {
        return None;
    }
    let (index, count) = path.file_stem()?.to_str()?.split_once("-of-")?;
    format!("{index}/{count}").parse().ok()
}

/// Refuse to merge into `out` when it holds runs of another config than `cfg`, or results
/// without a config: merge writes into an empty folder, or one of the same config.
fn refuse_foreign_out(out: &Path, cfg: &ExperimentConfig) -> Result<()> {
    match read_folder_config(out)? {
        Some(there) => {
            if let Some(d) = first_difference(&there, &cfg.to_toml_value()?) {
                bail!(
                    "{} holds runs of a different config: `{}` is {} there and {} in the \
                     shards; merge into another folder (or an empty one)",
                    out.display(),
                    d.field,
                    d.left,
                    d.right
                );
            }
        }
        None => {
            let files = gpstps_core::format::files::CURVES;
            let runs = gpstps_core::format::files::RUNS_DIR;
            if out.join(files).exists() || out.join(runs).exists() {
                bail!(
                    "{} holds results without a {CONFIG_FILE}; merge into another folder (or an \
                     empty one)",
                    out.display()
                );
            }
        }
    }
    Ok(())
}
