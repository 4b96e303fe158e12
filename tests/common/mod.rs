//! Helpers shared by the integration tests that drive the `stps` binary.
// Each test file uses the part it needs.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `stps` binary built for these tests.
pub fn stps() -> Command {
    Command::new(env!("CARGO_BIN_EXE_stps"))
}

/// `stps run CONFIG --out OUT --quiet`, to which a test may add arguments.
pub fn stps_run(config: &Path, out: &Path) -> Command {
    let mut cmd = stps();
    cmd.arg("run")
        .arg(config)
        .arg("--out")
        .arg(out)
        .arg("--quiet");
    cmd
}

/// Runs `cmd` and returns its output; the test fails, showing the command's standard error,
/// unless it succeeds.
pub fn succeeds(cmd: &mut Command) -> Output {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    assert!(
        o.status.success(),
        "{cmd:?} failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

/// Runs `cmd`, requires it to fail, and returns its standard error.
pub fn fails(cmd: &mut Command) -> String {
    let o = cmd.output().unwrap_or_else(|e| panic!("{cmd:?}: {e}"));
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(!o.status.success(), "{cmd:?} succeeded: {err}");
    err
}

/// An empty folder `gpstps-<suite>-<name>-<pid>` under the system's temporary folder.
pub fn temp_dir_in(suite: &str, name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("gpstps-{suite}-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A text file's contents; a missing file fails the test naming it.
pub fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}
