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

/// One method (uniformly random), one seed, a counter task of five ticks: a run of it takes
/// milliseconds.
pub const TINY: &str = r#"
seeds = 1
iterations = 1
episodes_per_iteration = 2
eval_episodes = 2
tau_max = 3

[env]
type = "counter"
truncate_after = 5

[[methods]]
name = "random"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

/// [`TINY`] with each top-level `key` set to its TOML text.
pub fn tiny_with(values: &[(&str, &str)]) -> String {
    let mut text = TINY.to_string();
    for (key, value) in values {
        let line = text
            .lines()
            .find(|l| l.starts_with(&format!("{key} =")))
            .unwrap_or_else(|| panic!("no {key} in TINY"))
            .to_string();
        text = text.replacen(&line, &format!("{key} = {value}"), 1);
    }
    text
}
