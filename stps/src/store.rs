//! The run store of a results folder: each (method, seed) run's checkpoint, result,
//! failure and per-iteration log under `runs/<method>-seed<k>/`, every file written
//! atomically.
//!
//! - `checkpoint.json`: the run's whole state after its last completed iteration
//!   ([`Checkpoint`]): the agent, the learner's state, the curve so far, the fit tally.
//!   The RNG streams are derived from (seed, iteration, episode), so no generator state
//!   is kept: a run resumed from its checkpoint continues bit for bit.
//! - `result.json`: the finished run ([`RunResult`]); the checkpoint is removed then.
//! - `failure.json`: the error of a run that failed ([`RunFailure`]).
//! - `iter-<i>.json`: one record per iteration (curve point and the learner's report).
//!
//! A file is written to a temporary name unique to this host, process and write, then
//! renamed over the old one: a killed process leaves the old file or the new one, never
//! half of one, and several processes (shards on a cluster file system) never share a
//! temporary file. Finished runs and results files are also synced to disk before the
//! rename; the per-iteration checkpoints and logs are not (syncing them cost 3 ms each
//! here, more than a crane iteration), so a machine that loses power may lose a run's
//! last checkpoints: a checkpoint that cannot be read is then reported and that run
//! starts again from its beginning (with the same results, its streams being derived).

use crate::error::ExperimentError;
use crate::learner::{Agent, LearnReport};
use crate::run::RunStatus;
use crate::run::{CurvePoint, FitFallback, FitTally, RunFailure, RunId, RunResult};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Format version of `checkpoint.json` and `result.json`.
pub const RUN_FILE_FORMAT: u32 = 2;

/// The name of this host (from the kernel, else `$HOSTNAME`, else `unknown`).
pub fn hostname() -> String {
    fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// Write `bytes` to `path` atomically: a temporary file in the same folder (named after
/// this host, process and write), synced to disk, then renamed over `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    write_atomic_with(path, bytes, true)
}

/// [`write_atomic`] without syncing to disk: atomic against a killed process, not
/// against a lost machine. For files rewritten every iteration.
pub fn write_atomic_unsynced(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    write_atomic_with(path, bytes, false)
}

fn write_atomic_with(path: &Path, bytes: &[u8], sync: bool) -> Result<(), ExperimentError> {
    static WRITES: AtomicU64 = AtomicU64::new(0);
    if let Some(dir) = path.parent() {
        fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    }
    let file_name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(
        ".{file_name}.tmp-{}-{}-{}",
        hostname(),
        std::process::id(),
        WRITES.fetch_add(1, Ordering::Relaxed)
    ));
    let write = || -> std::io::Result<()> {
        let mut f = fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        if sync {
            f.sync_data()?;
        }
        Ok(())
    };
    write().map_err(|e| ExperimentError::io(&tmp, e))?;
    crate::failpoint::hit("write");
    fs::rename(&tmp, path).map_err(|e| ExperimentError::io(path, e))
}

/// Remove the temporary files in `dir` (not below it) that a killed writer on this host
/// left behind: those named after this host whose process is gone. Files of other
/// hosts (shards writing into a shared folder) and of live processes are kept.
pub fn remove_stale_temporaries(dir: &Path) -> Result<(), ExperimentError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(ExperimentError::io(dir, e)),
    };
    let mark = format!(".tmp-{}-", hostname());
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.split_once(&mark).map(|(_, r)| r) else {
            continue;
        };
        let pid = rest.split('-').next().unwrap_or("");
        let alive = !pid.is_empty() && Path::new("/proc").join(pid).exists();
        if name.starts_with('.') && !alive {
            match fs::remove_file(entry.path()) {
                Ok(()) => {}
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
                Err(e) => return Err(ExperimentError::io(entry.path(), e)),
            }
        }
    }
    Ok(())
}

/// Read and parse a JSON file; `None` if it does not exist.
pub fn read_json<T: DeserializeOwned>(path: &Path) -> Result<Option<T>, ExperimentError> {
    let text = match fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| ExperimentError::format(path, "malformed JSON", Some(Box::new(e))))
}

/// Serialise `value` as pretty JSON and write it atomically (synced).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), ExperimentError> {
    write_atomic(path, &to_json(path, value)?)
}

fn to_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<Vec<u8>, ExperimentError> {
    serde_json::to_vec_pretty(value)
        .map_err(|e| ExperimentError::format(path, "cannot be written as JSON", Some(Box::new(e))))
}

/// A run's whole state after its last completed iteration.
#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// [`RUN_FILE_FORMAT`].
    pub format: u32,
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// Iterations completed (the next one to run).
    pub iterations_done: usize,
    /// The agent after the last update.
    pub agent: Agent,
    /// What the learner carries to its next update ([`crate::Learner::state`]).
    pub learner_state: serde_json::Value,
    /// The learning curve so far.
    pub curve: Vec<CurvePoint>,
    /// The last learner report.
    pub last_report: Option<LearnReport>,
    /// Fits so far.
    pub fits: FitTally,
    /// Fallbacks so far.
    pub fallbacks: Vec<FitFallback>,
}

/// `result.json`: a finished run with its format version.
#[derive(Debug, Serialize, Deserialize)]
struct StoredResult {
    format: u32,
    result: RunResult,
}

/// The run files of a results folder.
#[derive(Clone, Debug)]
pub struct RunStore {
    dir: PathBuf,
}

impl RunStore {
    /// The run store of the results folder `dir`.
    pub fn new(dir: &Path) -> Self {
        RunStore {
            dir: dir.to_path_buf(),
        }
    }

    /// The results folder.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// `runs/<method>-seed<k>/`.
    pub fn run_dir(&self, id: &RunId) -> PathBuf {
        self.dir.join("runs").join(id.file_stem())
    }

    fn checkpoint_path(&self, id: &RunId) -> PathBuf {
        self.run_dir(id).join("checkpoint.json")
    }

    fn result_path(&self, id: &RunId) -> PathBuf {
        self.run_dir(id).join("result.json")
    }

    fn failure_path(&self, id: &RunId) -> PathBuf {
        self.run_dir(id).join("failure.json")
    }

    fn check_format(path: &Path, format: u32) -> Result<(), ExperimentError> {
        if format == RUN_FILE_FORMAT {
            Ok(())
        } else {
            Err(ExperimentError::format(
                path,
                format!("format {format}; this stps reads format {RUN_FILE_FORMAT}"),
                None,
            ))
        }
    }

    fn check_id(path: &Path, id: &RunId, method: &str, seed: usize) -> Result<(), ExperimentError> {
        if id.method == method && id.seed == seed {
            Ok(())
        } else {
            Err(ExperimentError::format(
                path,
                format!("holds the run {method} seed {seed}, expected {id}"),
                None,
            ))
        }
    }

    /// The run's checkpoint, if it has one.
    pub fn load_checkpoint(&self, id: &RunId) -> Result<Option<Checkpoint>, ExperimentError> {
        let path = self.checkpoint_path(id);
        let Some(cp) = read_json::<Checkpoint>(&path)? else {
            return Ok(None);
        };
        Self::check_format(&path, cp.format)?;
        Self::check_id(&path, id, &cp.method, cp.seed)?;
        Ok(Some(cp))
    }

    /// Replace the run's checkpoint (not synced to disk, see the module docs).
    pub fn save_checkpoint(&self, cp: &Checkpoint) -> Result<(), ExperimentError> {
        let path = self.checkpoint_path(&RunId::new(&cp.method, cp.seed));
        let json = serde_json::to_vec(cp).map_err(|e| {
            ExperimentError::format(&path, "cannot be written as JSON", Some(Box::new(e)))
        })?;
        write_atomic_unsynced(&path, &json)
    }

    /// Remove the run's checkpoint (one that cannot be read, so that the run starts again).
    pub fn discard_checkpoint(&self, id: &RunId) -> Result<(), ExperimentError> {
        self.remove(&self.checkpoint_path(id))
    }

    /// The finished run, if it finished.
    pub fn load_result(&self, id: &RunId) -> Result<Option<RunResult>, ExperimentError> {
        let path = self.result_path(id);
        let Some(stored) = read_json::<StoredResult>(&path)? else {
            return Ok(None);
        };
        Self::check_format(&path, stored.format)?;
        Self::check_id(&path, id, &stored.result.method, stored.result.seed)?;
        Ok(Some(stored.result))
    }

    /// Record the finished run, then drop its checkpoint and any earlier failure.
    pub fn save_result(&self, result: &RunResult) -> Result<(), ExperimentError> {
        let id = result.id();
        let stored = StoredResult {
            format: RUN_FILE_FORMAT,
            result: result.clone(),
        };
        write_json(&self.result_path(&id), &stored)?;
        self.remove(&self.checkpoint_path(&id))?;
        self.remove(&self.failure_path(&id))
    }

    /// The run's failure, if it failed.
    pub fn load_failure(&self, id: &RunId) -> Result<Option<RunFailure>, ExperimentError> {
        read_json(&self.failure_path(id))
    }

    /// Record that the run failed (its checkpoint is kept).
    pub fn save_failure(&self, failure: &RunFailure) -> Result<(), ExperimentError> {
        write_json(&self.failure_path(&failure.id()), failure)
    }

    /// Record iteration `point.iteration` of a run.
    pub fn save_iteration(
        &self,
        id: &RunId,
        point: &CurvePoint,
        report: &LearnReport,
    ) -> Result<(), ExperimentError> {
        let record = IterationRecord {
            method: id.method.clone(),
            seed: id.seed,
            point: point.clone(),
            report: report.clone(),
        };
        let path = self
            .run_dir(id)
            .join(format!("iter-{:05}.json", point.iteration));
        let json = serde_json::to_vec(&record).map_err(|e| {
            ExperimentError::format(&path, "cannot be written as JSON", Some(Box::new(e)))
        })?;
        write_atomic_unsynced(&path, &json)
    }

    /// Where the run stands on disk.
    pub fn status(&self, id: &RunId) -> Result<RunStatus, ExperimentError> {
        if self.result_path(id).exists() {
            return Ok(RunStatus::Done);
        }
        let done = self
            .load_checkpoint(id)?
            .map(|cp| cp.iterations_done)
            .unwrap_or(0);
        if let Some(f) = self.load_failure(id)? {
            return Ok(RunStatus::Failed {
                error: f.error,
                iterations_done: done,
            });
        }
        Ok(RunStatus::Incomplete {
            iterations_done: done,
        })
    }

    /// Remove temporary files a killed writer left in the run's folder.
    pub fn remove_temporaries(&self, id: &RunId) -> Result<(), ExperimentError> {
        let dir = self.run_dir(id);
        let entries = match fs::read_dir(&dir) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
            Err(e) => return Err(ExperimentError::io(&dir, e)),
        };
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') && name.contains(".tmp-") {
                self.remove(&entry.path())?;
            }
        }
        Ok(())
    }

    fn remove(&self, path: &Path) -> Result<(), ExperimentError> {
        match fs::remove_file(path) {
            Ok(()) => Ok(()),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
            Err(e) => Err(ExperimentError::io(path, e)),
        }
    }
}

/// One iteration's record (`runs/<method>-seed<k>/iter-<i>.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct IterationRecord {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The curve point of this iteration.
    pub point: CurvePoint,
    /// What the learner reported.
    pub report: LearnReport,
}
