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
//! A file is written to a temporary file beside it (`.<name>.tmp-<random>`, created by
//! `tempfile` and never shared between writes), then renamed over the old one: a killed
//! process leaves the old file or the new one, never half of one. Finished runs and results
//! files are also synced to disk, file and folder, around the rename; the per-iteration
//! checkpoints and logs are not (syncing them cost 3 ms each here, more than a crane
//! iteration), so a machine that loses power may lose a run's last checkpoints: a checkpoint
//! that cannot be read is then reported and that run starts again from its beginning (with
//! the same results, its streams being derived).
//!
//! A killed writer leaves its temporary file behind. Nothing here can tell whether the
//! process that made one is alive (it may run on another host of a cluster file system), so
//! a temporary file is removed only where no live process can still rename it: by a process
//! that every writer of the file it stands for excludes. A run's folder is written only by
//! the process that runs that run, which removes the folder's temporary files before it
//! resumes the run ([`RunStore::remove_temporaries`]); for the folder's other files, the
//! program that owns the folder's locks decides ([`remove_temporaries_in`],
//! [`remove_temporaries_of`]; `stps` does it under its results folder lock).
//!
//! A checkpoint and a result carry their format and a digest of their contents
//! (`run_file`), and a checkpoint must agree with the config's schedule and with the
//! iteration records it was made with ([`RunStore::checkpoint_disagreement`]): a run file
//! that is damaged, edited or of another run, or a checkpoint of an older format, is
//! reported as [`Stored::Damaged`], and the loop runs that run again (from its start: the
//! records do not hold the agent or the learner's state, and the derived streams give the
//! same run). A result of an older or newer format, and a checkpoint of a newer one, are
//! errors: this stps does not replace what another wrote.

use crate::error::ExperimentError;
use crate::learner::{Agent, LearnReport};
use crate::run::RunStatus;
use crate::run::{
    report_outcomes, CurvePoint, FitFallback, FitTally, RunFailure, RunId, RunResult,
};
use gpstps_format::FitOutcomes;
use run_file::{read_sealed, sealed_json, Older};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::ffi::{OsStr, OsString};
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

mod run_file;

pub use run_file::Stored;

/// Format version of `checkpoint.json` and `result.json`.
pub const RUN_FILE_FORMAT: u32 = 2;

/// Write `bytes` to `path` atomically: a temporary file in the same folder, synced to
/// disk, renamed over `path`, and the folder synced so that the rename survives a crash.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    write_atomic_with(path, bytes, true)
}

/// [`write_atomic`] without syncing to disk: atomic against a killed process, not
/// against a lost machine. For files rewritten every iteration.
pub fn write_atomic_unsynced(path: &Path, bytes: &[u8]) -> Result<(), ExperimentError> {
    write_atomic_with(path, bytes, false)
}

/// Marks a temporary file of [`write_atomic`]: `.<name>` + this + random characters.
const TEMPORARY_MARK: &str = ".tmp-";

fn write_atomic_with(path: &Path, bytes: &[u8], sync: bool) -> Result<(), ExperimentError> {
    let file_name = path.file_name().ok_or_else(|| {
        ExperimentError::io(
            path,
            std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file name"),
        )
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir).map_err(|e| ExperimentError::io(dir, e))?;
    let prefix = temporary_prefix(file_name);
    let mut builder = tempfile::Builder::new();
    builder.prefix(&prefix);
    // tempfile's default is 0o600; results are for others to read, as `File::create` makes them.
    #[cfg(unix)]
    builder.permissions(<fs::Permissions as std::os::unix::fs::PermissionsExt>::from_mode(0o666));
    if crate::failpoint::fails("write", &path.display()) {
        let full = std::io::Error::new(
            std::io::ErrorKind::StorageFull,
            "no space left on device (GPSTPS_FAIL_AT)",
        );
        return Err(ExperimentError::io(path, full));
    }
    let mut tmp = builder
        .tempfile_in(dir)
        .map_err(|e| ExperimentError::io(dir, e))?;
    let written = tmp.write_all(bytes).and_then(|()| {
        if sync {
            tmp.as_file().sync_data()
        } else {
            Ok(())
        }
    });
    // Named by the file being written: its temporary file is gone once `tmp` is dropped.
    written.map_err(|e| ExperimentError::io(path, e))?;
    crate::failpoint::hit("write");
    tmp.persist(path)
        .map_err(|e| ExperimentError::io(path, e.error))?;
    if sync {
        sync_folder(dir)?;
    }
    Ok(())
}

/// `.<file_name>.tmp-`: what the temporary files of writes to `file_name` start with.
fn temporary_prefix(file_name: &OsStr) -> OsString {
    let mut prefix = OsString::from(".");
    prefix.push(file_name);
    prefix.push(TEMPORARY_MARK);
    prefix
}

/// Sync a folder's entries (a rename in it) to disk. Only Unix can open a folder for that;
/// elsewhere the rename is left to the file system.
fn sync_folder(dir: &Path) -> Result<(), ExperimentError> {
    #[cfg(unix)]
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| ExperimentError::io(dir, e))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Whether a file name is that of a temporary file of [`write_atomic`].
pub fn is_temporary(file_name: &OsStr) -> bool {
    let name = file_name.to_string_lossy();
    name.starts_with('.') && name.contains(TEMPORARY_MARK)
}

/// Remove every temporary file of [`write_atomic`] in `dir` (not below it). Only for a
/// caller that knows no live process can still rename one of them (see the module docs).
pub fn remove_temporaries_in(dir: &Path) -> Result<(), ExperimentError> {
    remove_temporaries_where(dir, is_temporary)
}

/// Remove the temporary files of writes to `path` (beside it). Only for a caller that
/// knows no live process can still rename one of them (see the module docs).
pub fn remove_temporaries_of(path: &Path) -> Result<(), ExperimentError> {
    let (Some(dir), Some(file_name)) = (path.parent(), path.file_name()) else {
        return Ok(());
    };
    let prefix = temporary_prefix(file_name);
    let prefix = prefix.to_string_lossy();
    remove_temporaries_where(dir, |name| name.to_string_lossy().starts_with(&*prefix))
}

fn remove_temporaries_where(
    dir: &Path,
    matches: impl Fn(&OsStr) -> bool,
) -> Result<(), ExperimentError> {
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(ExperimentError::io(dir, e)),
    };
    for entry in entries {
        let entry = entry.map_err(|e| ExperimentError::io(dir, e))?;
        if matches(&entry.file_name()) {
            remove_file(&entry.path())?;
        }
    }
    Ok(())
}

/// Remove a file; one that is already gone is no error.
fn remove_file(path: &Path) -> Result<(), ExperimentError> {
    match fs::remove_file(path) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(ExperimentError::io(path, e)),
    }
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

/// Read and parse a JSON file without a format (an iteration record), as found.
fn read_json_stored<T: DeserializeOwned>(path: &Path) -> Result<Stored<T>, ExperimentError> {
    let bytes = match fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Stored::Missing),
        Err(e) => return Err(ExperimentError::io(path, e)),
    };
    Ok(match serde_json::from_slice(&bytes) {
        Ok(t) => Stored::Read(t),
        Err(e) => Stored::Damaged(format!("{}: malformed JSON ({e})", path.display())),
    })
}

/// Serialise `value` as pretty JSON and write it atomically (synced).
pub fn write_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<(), ExperimentError> {
    write_atomic(path, &to_json(path, value)?)
}

/// `value` as pretty JSON, as [`write_json`] writes it.
pub fn to_json<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<Vec<u8>, ExperimentError> {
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

    fn iteration_path(&self, id: &RunId, iteration: usize) -> PathBuf {
        self.run_dir(id).join(format!("iter-{iteration:05}.json"))
    }

    /// A run file that holds another run than `id` is damaged.
    fn of_run<T>(
        path: &Path,
        id: &RunId,
        stored: Stored<T>,
        run_of: impl Fn(&T) -> (&str, usize),
    ) -> Stored<T> {
        match stored {
            Stored::Read(t) => {
                let (method, seed) = run_of(&t);
                if id.method == method && id.seed == seed {
                    Stored::Read(t)
                } else {
                    Stored::Damaged(format!(
                        "{}: holds the run {method} seed {seed}, expected {id}",
                        path.display()
                    ))
                }
            }
            other => other,
        }
    }

    /// The run's checkpoint, as found (see [`Stored`]).
    pub fn read_checkpoint(&self, id: &RunId) -> Result<Stored<Checkpoint>, ExperimentError> {
        let path = self.checkpoint_path(id);
        let stored = read_sealed::<Checkpoint>(&path, Older::AreDamaged)?;
        Ok(Self::of_run(&path, id, stored, |cp| (&cp.method, cp.seed)))
    }

    /// The run's checkpoint, if it has one; a damaged one is an error naming it.
    pub fn load_checkpoint(&self, id: &RunId) -> Result<Option<Checkpoint>, ExperimentError> {
        self.read_checkpoint(id)?
            .into_option(&self.checkpoint_path(id))
    }

    /// Replace the run's checkpoint (not synced to disk, see the module docs).
    pub fn save_checkpoint(&self, cp: &Checkpoint) -> Result<(), ExperimentError> {
        let path = self.checkpoint_path(&RunId::new(&cp.method, cp.seed));
        write_atomic_unsynced(&path, &sealed_json(&path, cp, false)?)
    }

    /// Remove the run's checkpoint (one that cannot be used, so that the run starts again).
    pub fn discard_checkpoint(&self, id: &RunId) -> Result<(), ExperimentError> {
        remove_file(&self.checkpoint_path(id))
    }

    /// Why the checkpoint `cp` of the run `id` cannot be resumed, if it cannot: it must be of
    /// at most `iterations` iterations of `episodes_per_iteration` episodes, and agree with
    /// the run's iteration records (every iteration it counts has one, with its curve point;
    /// its last report and its fallbacks are theirs). The records are written before the
    /// checkpoint, so a checkpoint always has them.
    pub fn checkpoint_disagreement(
        &self,
        id: &RunId,
        cp: &Checkpoint,
        iterations: usize,
        episodes_per_iteration: usize,
    ) -> Result<Option<String>, ExperimentError> {
        let path = self.checkpoint_path(id);
        let disagrees = |why: String| Ok(Some(format!("{}: {why}", path.display())));
        let done = cp.iterations_done;
        if done > iterations {
            return disagrees(format!(
                "it counts {done} iterations done, the config has {iterations}"
            ));
        }
        if cp.curve.len() != done {
            return disagrees(format!(
                "it counts {done} iterations done and holds {} curve points",
                cp.curve.len()
            ));
        }
        for (i, p) in cp.curve.iter().enumerate() {
            if p.iteration != i || Some(p.episodes) != (i + 1).checked_mul(episodes_per_iteration) {
                return disagrees(format!(
                    "its curve point {i} says iteration {} after {} episodes",
                    p.iteration, p.episodes
                ));
            }
        }
        let mut fallbacks = Vec::new();
        let mut outcomes = FitOutcomes::default();
        let mut last_report = None;
        for (i, point) in cp.curve.iter().enumerate() {
            let record_path = self.iteration_path(id, i);
            let stored = read_json_stored::<IterationRecord>(&record_path)?;
            let record = match Self::of_run(&record_path, id, stored, |r| (&r.method, r.seed)) {
                Stored::Read(r) => r,
                Stored::Missing => {
                    return disagrees(format!(
                        "it counts iteration {i}, which has no record {}",
                        record_path.display()
                    ))
                }
                Stored::Damaged(why) => return disagrees(format!("its record {why}")),
            };
            if record.point != *point {
                return disagrees(format!(
                    "its curve point {i} differs from the record {}",
                    record_path.display()
                ));
            }
            fallbacks.extend(FitFallback::of_report(i, &record.report));
            outcomes.add(&report_outcomes(&record.report));
            last_report = Some(record.report);
        }
        if last_report != cp.last_report {
            return disagrees("its last report differs from its last iteration's record".into());
        }
        let fell_back = |policy: &str| fallbacks.iter().filter(|f| f.policy == policy).count();
        let counts = [
            ("action", cp.fits.action_fell_back),
            ("duration", cp.fits.duration_fell_back),
            ("value function", cp.fits.value_fell_back),
        ];
        if fallbacks != cp.fallbacks || counts.iter().any(|(p, n)| fell_back(p) != *n) {
            return disagrees("its fit fallbacks differ from its iteration records".into());
        }
        if outcomes != cp.fits.outcomes {
            return disagrees("its fit outcomes differ from its iteration records".into());
        }
        Ok(None)
    }

    /// The finished run, as found (see [`Stored`]).
    pub fn read_result(&self, id: &RunId) -> Result<Stored<RunResult>, ExperimentError> {
        let path = self.result_path(id);
        let older = Older::AreErrors(
            "use the stps that wrote it, or delete the file to run that run again",
        );
        let stored = match read_sealed::<StoredResult>(&path, older)? {
            Stored::Read(s) => Stored::Read(s.result),
            Stored::Missing => Stored::Missing,
            Stored::Damaged(why) => Stored::Damaged(why),
        };
        Ok(Self::of_run(&path, id, stored, |r| (&r.method, r.seed)))
    }

    /// The finished run, if it finished; a damaged result is an error naming it.
    pub fn load_result(&self, id: &RunId) -> Result<Option<RunResult>, ExperimentError> {
        self.read_result(id)?.into_option(&self.result_path(id))
    }

    /// Record the finished run, then drop its checkpoint and any earlier failure.
    pub fn save_result(&self, result: &RunResult) -> Result<(), ExperimentError> {
        let id = result.id();
        let stored = StoredResult {
            format: RUN_FILE_FORMAT,
            result: result.clone(),
        };
        let path = self.result_path(&id);
        write_atomic(&path, &sealed_json(&path, &stored, true)?)?;
        remove_file(&self.checkpoint_path(&id))?;
        remove_file(&self.failure_path(&id))
    }

    /// Remove the run's result (one that cannot be used, so that the run runs again).
    pub fn discard_result(&self, id: &RunId) -> Result<(), ExperimentError> {
        remove_file(&self.result_path(id))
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
        let path = self.iteration_path(id, point.iteration);
        let json = serde_json::to_vec(&record).map_err(|e| {
            ExperimentError::format(&path, "cannot be written as JSON", Some(Box::new(e)))
        })?;
        write_atomic_unsynced(&path, &json)
    }

    /// Where the run stands on disk. A result, checkpoint or failure that cannot be used
    /// counts as absent (the loop reports it and runs the run again); only an I/O error or
    /// a file of a newer format is an error.
    pub fn status(&self, id: &RunId) -> Result<RunStatus, ExperimentError> {
        if let Stored::Read(_) = self.read_result(id)? {
            return Ok(RunStatus::Done);
        }
        let done = match self.read_checkpoint(id)? {
            Stored::Read(cp) => cp.iterations_done,
            Stored::Missing | Stored::Damaged(_) => 0,
        };
        if let Ok(Some(f)) = self.load_failure(id) {
            return Ok(RunStatus::Failed {
                error: f.error,
                iterations_done: done,
            });
        }
        Ok(RunStatus::Incomplete {
            iterations_done: done,
        })
    }

    /// Remove the temporary files a killed writer left in the run's folder. Only the
    /// process that runs the run writes there, so the one about to run it calls this.
    pub fn remove_temporaries(&self, id: &RunId) -> Result<(), ExperimentError> {
        remove_temporaries_in(&self.run_dir(id))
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

#[cfg(test)]
mod tests {
    use super::*;

    fn names(dir: &Path) -> Vec<String> {
        let mut names: Vec<String> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn an_atomic_write_replaces_the_file_and_leaves_nothing_else() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("sub").join("a.json");
        write_atomic(&path, b"first").unwrap();
        write_atomic_unsynced(&path, b"second").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"second");
        assert_eq!(names(&dir.path().join("sub")), ["a.json"]);
        // As readable by others as a file that `File::create` makes.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.path().join("plain");
            fs::File::create(&plain).unwrap();
            let mode = |p: &Path| fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&path), mode(&plain));
        }
    }

    #[test]
    fn temporaries_are_removed_by_the_file_they_stand_for_or_all_at_once() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        for name in [
            "a.json",
            ".a.json.tmp-x1y2z3",
            ".ab.json.tmp-x1y2z3",
            ".b.json.tmp-u7v8w9",
            ".hidden",
        ] {
            fs::write(d.join(name), "").unwrap();
        }
        remove_temporaries_of(&d.join("a.json")).unwrap();
        assert_eq!(
            names(d),
            [
                ".ab.json.tmp-x1y2z3",
                ".b.json.tmp-u7v8w9",
                ".hidden",
                "a.json"
            ]
        );
        remove_temporaries_in(d).unwrap();
        assert_eq!(names(d), [".hidden", "a.json"]);
        remove_temporaries_in(&d.join("missing")).unwrap();
    }
}
