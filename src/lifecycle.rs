//! The experiment lifecycle behind `stps run`, `stps merge` and `stps reproduce`: a
//! results folder that knows its config, runs that resume after a kill, shards that
//! merge back into the results of one unsharded run.

use anyhow::{bail, Context, Result};
use gpstps_core::config::{first_difference, ExperimentConfig};
use gpstps_core::experiment::{
    CurvePoint, Executor, ExperimentResults, Observer, Observers, RunId, RunStatus,
};
use gpstps_core::manifest::{Invocation, Manifest, ManifestExt, Selection};
use gpstps_core::results::{
    open_results_folder, read_folder_config, read_manifest, write_manifest, write_results, Summary,
    CONFIG_FILE, MANIFEST_FILE, SHARDS_DIR,
};
use gpstps_core::shard::{self, ShardSpec};
use gpstps_core::store::{hostname, remove_stale_temporaries, RunStore};
use gpstps_core::LearnReport;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::SystemTime;

/// The git commit this program was built from, if the build knew it.
pub fn git_commit() -> Option<String> {
    option_env!("GPSTPS_GIT_COMMIT").map(str::to_string)
}

/// Now, as RFC 3339 in UTC to the second.
pub fn now() -> String {
    humantime::format_rfc3339_seconds(SystemTime::now()).to_string()
}

/// The flag that Ctrl-C (SIGINT) or SIGTERM (a cluster preempting the job) sets: runs
/// stop at their next checkpoint. A second signal ends the process at once (what was
/// checkpointed is kept).
pub fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let seen = flag.clone();
        // Without a handler (another one is installed) Ctrl-C just ends the process,
        // which loses nothing that was checkpointed.
        let _ = ctrlc::set_handler(move || {
            if seen.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\nstopping at the next checkpoint (Ctrl-C again to stop now)");
        });
        flag
    })
    .clone()
}

/// Start a rayon pool with `threads` workers (all cores when `None`).
pub fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(t) = threads {
        if t == 0 {
            bail!("--threads must be at least 1");
        }
        builder = builder.num_threads(t);
    }
    builder.build().context("starting worker threads")
}

/// A progress bar over every iteration of every run.
pub struct ProgressObserver {
    bar: ProgressBar,
}

impl ProgressObserver {
    /// A bar of `total` iterations with a label.
    pub fn new(total: u64, label: &str, quiet: bool) -> Self {
        let bar = if quiet {
            ProgressBar::hidden()
        } else {
            ProgressBar::new(total)
        };
        bar.set_style(
            ProgressStyle::with_template(
                "{prefix} [{elapsed_precise}] {wide_bar} {pos}/{len} iterations {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        bar.set_prefix(label.to_string());
        ProgressObserver { bar }
    }

    /// Finish the bar.
    pub fn finish(&self) {
        self.bar.finish();
    }
}

impl Observer for ProgressObserver {
    fn iteration(&self, method: &str, seed: usize, point: &CurvePoint, _report: &LearnReport) {
        self.bar.inc(1);
        self.bar.set_message(format!(
            "{method} seed {seed}: return {:.3}",
            point.mean_return
        ));
    }
    fn resumed(&self, _method: &str, _seed: usize, iterations_done: usize) {
        self.bar.inc(iterations_done as u64);
    }
    fn warning(&self, message: &str) {
        self.bar.suspend(|| eprintln!("warning: {message}"));
    }
}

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

fn invocation(threads: usize) -> Invocation {
    Invocation {
        command: std::env::args().collect(),
        started: now(),
        finished: None,
        threads,
        hostname: hostname(),
        outcome: "running".into(),
    }
}

/// Hold an exclusive lock beside `manifest` while the runs it describes are run, so that
/// two processes never run the same runs into one folder. The operating system releases
/// it when the process ends, however it ends.
fn lock_folder(manifest: &Path) -> Result<std::fs::File> {
    let path = manifest.with_extension("lock");
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let file =
        std::fs::File::create(&path).with_context(|| format!("creating {}", path.display()))?;
    match file.try_lock() {
        Ok(()) => Ok(file),
        Err(std::fs::TryLockError::WouldBlock) => bail!(
            "another stps is running these runs in {} (it holds {}); wait for it or stop it",
            manifest
                .parent()
                .map(|p| p.display().to_string())
                .unwrap_or_default(),
            path.display()
        ),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(e).with_context(|| format!("locking {}", path.display()))
        }
    }
}

fn manifest_path(dir: &Path, shard: Option<ShardSpec>) -> PathBuf {
    match shard {
        Some(s) => dir.join(SHARDS_DIR).join(s.file_name()),
        None => dir.join(MANIFEST_FILE),
    }
}

/// Run (or resume) the selected runs of a config in a results folder; see the module
/// docs. Ctrl-C stops every run at its next checkpoint.
pub fn run_in_folder(req: &RunRequest) -> Result<RunEnd> {
    let cfg = req.cfg;
    let name = cfg.name.clone().unwrap_or_default();
    let path = manifest_path(&req.dir, req.shard);
    let _lock = lock_folder(&path)?;
    for d in [
        req.dir.clone(),
        req.dir.join("policies"),
        req.dir.join(SHARDS_DIR),
    ] {
        remove_stale_temporaries(&d)?;
    }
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
/// already holds them), and a complete manifest.
pub fn finalize(
    dir: &Path,
    cfg: &ExperimentConfig,
    methods: &[String],
    threads: usize,
) -> Result<Summary> {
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
