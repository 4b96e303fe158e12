//! Records the git commit the `stps` binary is built from (for results manifests), when
//! the sources are a git checkout.
//!
//! Cargo runs a build script again on every build while a file it watches is missing (and
//! then rebuilds this crate and every crate that depends on it), so the script watches
//! only files that exist, and only files that move when the checked-out commit does:
//! - `HEAD` of this worktree (a checkout; on a detached HEAD, every commit too);
//! - its reflog `logs/HEAD`, to which git appends on every commit, checkout, reset,
//!   merge and rebase in this worktree;
//! - the branch's loose ref in the repository's common folder (a worktree's refs are
//!   there), or `packed-refs` when the branch is only packed;
//! - `reftable/tables.list` in a repository that keeps its refs in reftables.

use std::path::{Path, PathBuf};
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
        .filter(|s| !s.is_empty())
}

/// The folder holding the refs of every worktree of the repository.
fn common_dir(git_dir: &Path) -> PathBuf {
    match git(&["rev-parse", "--git-common-dir"]).map(PathBuf::from) {
        Some(dir) if dir.is_absolute() => dir,
        // Relative to the current folder, where git ran.
        Some(dir) => std::env::current_dir()
            .map(|cwd| cwd.join(&dir))
            .unwrap_or(dir),
        None => git_dir.to_path_buf(),
    }
}

fn main() {
    println!("cargo:rerun-if-env-changed=GPSTPS_GIT_COMMIT");
    if let Some(git_dir) = git(&["rev-parse", "--absolute-git-dir"]).map(PathBuf::from) {
        let common = common_dir(&git_dir);
        let mut watched = vec![git_dir.join("HEAD"), git_dir.join("logs").join("HEAD")];
        if let Some(head_ref) = git(&["symbolic-ref", "-q", "HEAD"]) {
            let loose = common.join(&head_ref);
            watched.push(if loose.is_file() {
                loose
            } else {
                common.join("packed-refs")
            });
        }
        watched.push(common.join("reftable").join("tables.list"));
        for path in watched.iter().filter(|p| p.is_file()) {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    if let Some(commit) = git(&["rev-parse", "HEAD"]) {
        println!("cargo:rustc-env=GPSTPS_GIT_COMMIT={commit}");
    }
}
