//! The locks of a results folder: they keep two processes from running the same runs into
//! it, and say which temporary files left behind by a killed writer may be removed.
//!
//! `manifest.lock` is held exclusively by a process that runs a folder's runs unsharded,
//! writes its results files ([`super::finalize`]) or merges into it, and shared by each
//! shard run into the folder, which also holds `shards/<I>-of-<N>.lock` exclusively. So a
//! folder has one writer, or only shards, each writing its own runs and its own manifest.
//! The operating system releases the locks when the process ends, however it ends.
//!
//! A temporary file (see `gpstps_core::store`) is removed only by a process that excludes
//! every writer that could still rename it:
//! - the exclusive holder removes those of the folder's own files, of `policies/` and of
//!   `shards/`;
//! - a shard removes only those of its own manifest (the other shards may be writing theirs,
//!   and `config.toml`, which each shard writes when it finds none);
//! - each run's folder is cleared by the process that runs the run, before it resumes it
//!   (only that process writes there).
//!
//! So the temporary file of a `config.toml` write that a killed shard left stays until a
//! merge or an unsharded run takes the folder.
//!
//! The shards in one folder are of one split (one N): a shard refuses a folder that holds
//! the manifest of a shard of another N, or in which one runs (holds its shard lock). Each
//! shard takes its own lock before it looks, so of two shards of different splits that
//! start together at least one sees the other.

use anyhow::{bail, Context, Result};
use gpstps_core::results::{MANIFEST_FILE, SHARDS_DIR};
use gpstps_core::shard::ShardSpec;
use gpstps_core::store::{remove_temporaries_in, remove_temporaries_of};
use std::fs::{File, OpenOptions, TryLockError};
use std::path::{Path, PathBuf};

/// The manifest of the folder `dir`, or of the shard `shard` run into it.
pub(super) fn manifest_path(dir: &Path, shard: Option<ShardSpec>) -> PathBuf {
    match shard {
        Some(s) => dir.join(SHARDS_DIR).join(s.file_name()),
        None => dir.join(MANIFEST_FILE),
    }
}

/// The locks held on a results folder, released when dropped.
pub(super) struct FolderLock {
    dir: PathBuf,
    shard: Option<ShardSpec>,
    _files: Vec<File>,
}

impl FolderLock {
    /// Lock `dir` for every run of it (`shard` is `None`) or for one shard; an error
    /// names the lock another process holds.
    pub(super) fn acquire(dir: &Path, shard: Option<ShardSpec>) -> Result<Self> {
        let folder_path = manifest_path(dir, None).with_extension("lock");
        let folder = open_lock_file(&folder_path)?;
        let mut files = Vec::new();
        match shard {
            None => {
                try_lock(&folder, &folder_path, false).map_err(|held| {
                    held.explain(format!(
                        "another stps is running in {} (it holds a lock on {}); wait for it or stop it",
                        dir.display(),
                        folder_path.display()
                    ))
                })?;
                files.push(folder);
            }
            Some(spec) => {
                try_lock(&folder, &folder_path, true).map_err(|held| {
                    held.explain(format!(
                        "another stps is running every run in {} (it holds {}); wait for it or stop it",
                        dir.display(),
                        folder_path.display()
                    ))
                })?;
                files.push(folder);
                let shard_path = manifest_path(dir, shard).with_extension("lock");
                let own = open_lock_file(&shard_path)?;
                try_lock(&own, &shard_path, false).map_err(|held| {
                    held.explain(format!(
                        "another stps is running shard {spec} in {} (it holds {}); wait for it or stop it",
                        dir.display(),
                        shard_path.display()
                    ))
                })?;
                files.push(own);
                if let Some(other) = other_split(dir, spec)? {
                    bail!(
                        "{} holds shards of {} (not of {}): {other}; the shards in one folder \
                         are of one split, so run this one with --shard I/{} or into another --out",
                        dir.display(),
                        other.count,
                        spec.count,
                        other.count
                    );
                }
            }
        }
        Ok(FolderLock {
            dir: dir.to_path_buf(),
            shard,
            _files: files,
        })
    }

    /// Lock `dir` for every run of it.
    pub(super) fn exclusive(dir: &Path) -> Result<Self> {
        Self::acquire(dir, None)
    }

    /// Remove the temporary files that killed writers left where this lock excludes every
    /// other writer (see the module docs).
    pub(super) fn remove_leftover_temporaries(&self) -> Result<()> {
        match self.shard {
            None => {
                for d in [
                    self.dir.clone(),
                    self.dir.join("policies"),
                    self.dir.join(SHARDS_DIR),
                ] {
                    remove_temporaries_in(&d)?;
                }
            }
            Some(_) => remove_temporaries_of(&manifest_path(&self.dir, self.shard))?,
        }
        Ok(())
    }
}

/// A shard of another split than `spec` found in `dir`'s `shards/` folder.
struct OtherShard {
    /// How many shards its split has.
    count: usize,
    /// What was found.
    what: String,
}

impl std::fmt::Display for OtherShard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.what)
    }
}

/// A shard of another split than `spec` in `dir`: one whose manifest is there, or one that
/// runs there (its lock is held).
fn other_split(dir: &Path, spec: ShardSpec) -> Result<Option<OtherShard>> {
    let shards = dir.join(SHARDS_DIR);
    let entries = match std::fs::read_dir(&shards) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => {
            return Err(anyhow::Error::new(e).context(format!("reading {}", shards.display())))
        }
    };
    let mut names: Vec<PathBuf> = entries.filter_map(|e| e.ok().map(|e| e.path())).collect();
    names.sort();
    for path in names {
        let Some(other) = shard_file(&path).filter(|s| s.count != spec.count) else {
            continue;
        };
        let is_lock = path.extension().is_some_and(|e| e == "lock");
        if !is_lock {
            return Ok(Some(OtherShard {
                count: other.count,
                what: format!("shard {other} ran here ({})", path.display()),
            }));
        }
        let file = open_lock_file(&path)?;
        if let Err(LockFailure::Held) = try_lock(&file, &path, true) {
            return Ok(Some(OtherShard {
                count: other.count,
                what: format!("shard {other} runs here (it holds {})", path.display()),
            }));
        }
    }
    Ok(None)
}

/// The shard whose manifest or lock `path` is (`<I>-of-<N>.json` or `.lock`).
fn shard_file(path: &Path) -> Option<ShardSpec> {
    let ext = path.extension()?;
    if ext != "json" && ext != "lock" {
        return None;
    }
    let stem = path.file_stem()?.to_str()?;
    let (index, count) = stem.split_once("-of-")?;
    format!("{index}/{count}").parse().ok()
}

/// Open (or create) a lock file, readable as well as writable: a shared lock on a network
/// file system (NFS emulates it with a read lock) needs a file open for reading.
fn open_lock_file(path: &Path) -> Result<File> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(path)
        .with_context(|| format!("creating {}", path.display()))
}

/// Take the lock on `file` without waiting. An error either says that another process
/// holds it (for the caller to explain) or is the system's error, with the path.
fn try_lock(file: &File, path: &Path, shared: bool) -> Result<(), LockFailure> {
    let taken = if shared {
        file.try_lock_shared()
    } else {
        file.try_lock()
    };
    match taken {
        Ok(()) => Ok(()),
        Err(TryLockError::WouldBlock) => Err(LockFailure::Held),
        Err(TryLockError::Error(e)) => Err(LockFailure::System(
            anyhow::Error::new(e).context(format!("locking {}", path.display())),
        )),
    }
}

/// Why a lock could not be taken.
enum LockFailure {
    /// Another process holds it.
    Held,
    /// The system refused.
    System(anyhow::Error),
}

impl LockFailure {
    /// The error to report: `held` when another process holds the lock.
    fn explain(self, held: String) -> anyhow::Error {
        match self {
            LockFailure::Held => anyhow::anyhow!(held),
            LockFailure::System(e) => e,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(index: usize, count: usize) -> ShardSpec {
        ShardSpec { index, count }
    }

    /// An empty folder of this test under the system's temporary folder.
    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("gpstps-lock-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn shards_share_a_folder_and_exclude_an_unsharded_run() {
        let dir = temp_dir("shared");
        let dir = dir.as_path();
        let one = FolderLock::acquire(dir, Some(spec(1, 2))).unwrap();
        let two = FolderLock::acquire(dir, Some(spec(2, 2))).unwrap();
        let again = FolderLock::acquire(dir, Some(spec(1, 2))).err().unwrap();
        assert!(format!("{again:#}").contains("shard 1/2"), "{again:#}");
        let whole = FolderLock::exclusive(dir).err().unwrap();
        assert!(format!("{whole:#}").contains("another stps"), "{whole:#}");
        drop((one, two));
        let whole = FolderLock::exclusive(dir).unwrap();
        let shard = FolderLock::acquire(dir, Some(spec(1, 2))).err().unwrap();
        assert!(format!("{shard:#}").contains("every run"), "{shard:#}");
        drop(whole);
    }

    #[test]
    fn a_shard_refuses_a_folder_of_another_split() {
        let dir = temp_dir("split");
        let dir = dir.as_path();
        // One that runs (holds its lock) counts.
        let running = FolderLock::acquire(dir, Some(spec(1, 3))).unwrap();
        let err = FolderLock::acquire(dir, Some(spec(1, 2))).err().unwrap();
        assert!(
            format!("{err:#}").contains("shard 1/3 runs here"),
            "{err:#}"
        );
        drop(running);
        // Its lock file alone (it ended before it wrote its manifest) does not; a shard of
        // the same split does not either.
        let one = FolderLock::acquire(dir, Some(spec(1, 2))).unwrap();
        let two = FolderLock::acquire(dir, Some(spec(2, 2))).unwrap();
        drop((one, two));
        // Its manifest does.
        std::fs::write(dir.join(SHARDS_DIR).join("2-of-3.json"), "{}").unwrap();
        let err = FolderLock::acquire(dir, Some(spec(1, 2))).err().unwrap();
        assert!(
            format!("{err:#}").contains("shard 2/3 ran here")
                && format!("{err:#}").contains("--shard I/3"),
            "{err:#}"
        );
    }

    #[test]
    fn a_shard_removes_only_its_own_manifests_temporaries() {
        let dir = temp_dir("temporaries");
        let dir = dir.as_path();
        let shards = dir.join(SHARDS_DIR);
        std::fs::create_dir_all(&shards).unwrap();
        let names = [
            ".1-of-2.json.tmp-a1b2c3",
            ".2-of-2.json.tmp-d4e5f6",
            ".config.toml.tmp-g7h8i9",
        ];
        for name in &names[..2] {
            std::fs::write(shards.join(name), "").unwrap();
        }
        std::fs::write(dir.join(names[2]), "").unwrap();
        let lock = FolderLock::acquire(dir, Some(spec(1, 2))).unwrap();
        lock.remove_leftover_temporaries().unwrap();
        assert!(!shards.join(names[0]).exists());
        assert!(shards.join(names[1]).exists());
        assert!(dir.join(names[2]).exists());
        drop(lock);
        let lock = FolderLock::exclusive(dir).unwrap();
        lock.remove_leftover_temporaries().unwrap();
        assert!(!shards.join(names[1]).exists());
        assert!(!dir.join(names[2]).exists());
    }
}
