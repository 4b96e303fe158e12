//! Results folders to damage, shared by the tests of damaged folders: a tiny config (the
//! crane, GPSTPS and a fixed duration, 2 seeds of 3 iterations: a run of it takes a fraction
//! of a second), its clean folder, a folder killed mid-run and the files to compare.
// Each test file uses the part it needs.
#![allow(dead_code)]

use crate::common::{stps, stps_run, succeeds};
use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

/// The tiny config: 4 runs (2 methods x 2 seeds) of 3 iterations, with a 1-D state (so a
/// `policy.csv`), a learner with state to checkpoint (the replay buffer) and a fixed duration.
pub const TINY: &str = r#"
seeds = 2
iterations = 3
episodes_per_iteration = 4
eval_episodes = 4
tau_max = 4
fixed_durations = [2]

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"
[methods.action]
type = "gp_binary"
[methods.action.gp]
inducing_points = 3
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }
optimiser = { max_iters = 10 }
[methods.duration]
type = "gp_duration"
input = "state_action"
[methods.duration.gp]
inducing_points = 3
optimiser = { max_iters = 10 }
[methods.learner]
type = "variational"
transform = { type = "reps", epsilon = 0.8 }
replay_batches = 1
"#;

/// The runs of [`TINY`], by their folder names under `runs/`.
pub const RUNS: [&str; 4] = [
    "gpstps-seed0",
    "gpstps-seed1",
    "gpps-d2-seed0",
    "gpps-d2-seed1",
];

/// Write [`TINY`] into `dir` and return its path.
pub fn tiny_config(dir: &Path) -> PathBuf {
    let path = dir.join("tiny.toml");
    std::fs::write(&path, TINY).unwrap();
    path
}

/// A clean, uninterrupted run of `cfg` into `out`.
pub fn clean_run(cfg: &Path, out: &Path) {
    succeeds(stps_run(cfg, out).args(["--threads", "2"]));
}

/// A run of `cfg` into `out` on one thread (so what it leaves is the same every time),
/// SIGKILLed when it reaches the pause point `pause` (`iteration:5`: the fifth batch).
pub fn killed_run(cfg: &Path, out: &Path, pause: &str) {
    let child = stps()
        .arg("run")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", "1"])
        .env("GPSTPS_PAUSE_AT", pause)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    kill_when_paused(child);
}

/// Wait until `child` says it paused, then SIGKILL it; the test fails if it ends first.
pub fn kill_when_paused(mut child: Child) {
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("gpstps: paused at") {
                let _ = tx.send(());
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        if rx.try_recv().is_ok() {
            child.kill().unwrap();
            child.wait().unwrap();
            return;
        }
        assert!(
            child.try_wait().unwrap().is_none(),
            "stps ended before it paused"
        );
        assert!(Instant::now() < deadline, "stps neither paused nor ended");
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// Every file below `dir`, by its path relative to `dir`, sorted.
pub fn all_files(dir: &Path) -> Vec<PathBuf> {
    fn walk(root: &Path, dir: &Path, out: &mut Vec<PathBuf>) {
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(root, &p, out);
                } else {
                    out.push(p.strip_prefix(root).unwrap().to_path_buf());
                }
            }
        }
    }
    let mut out = Vec::new();
    walk(dir, dir, &mut out);
    out.sort();
    out
}

/// What a clean run's folder holds and a repaired one must hold byte for byte: the results
/// files, the saved agents, and every file of each run but those of `except` (run folder
/// names). The manifest, which records each invocation, and lock files are left out.
pub fn run_outputs(dir: &Path, except: &[String]) -> BTreeMap<PathBuf, Vec<u8>> {
    all_files(dir)
        .into_iter()
        .filter(|p| {
            let s = p.to_string_lossy();
            let run_excepted = p.starts_with("runs")
                && p.components()
                    .nth(1)
                    .is_some_and(|c| except.iter().any(|e| c.as_os_str() == e.as_str()));
            !run_excepted
                && !s.ends_with(".lock")
                && (matches!(
                    s.as_ref(),
                    "curves.csv" | "eval.csv" | "policy.csv" | "summary.json" | "summary.md"
                ) || p.starts_with("policies")
                    || p.starts_with("runs"))
        })
        .map(|p| {
            let bytes = std::fs::read(dir.join(&p)).unwrap();
            (p, bytes)
        })
        .collect()
}

/// The parts of a manifest that its config and runs determine.
pub fn manifest_facts(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    let m: serde_json::Value = serde_json::from_str(&text).unwrap();
    serde_json::json!({
        "format": m["format"],
        "name": m["name"],
        "task": m["task"],
        "methods": m["methods"],
        "selection": m["selection"],
        "complete": m["complete"],
        "runs": m["runs"],
    })
}

/// Fail unless `dir` holds the same outputs as the clean folder `reference` (see
/// [`run_outputs`]), naming the first file that differs. With runs `except`ed, `summary.md`
/// is compared without the findings at its end, which come from those runs' records.
pub fn assert_same_outputs(reference: &Path, dir: &Path, except: &[String]) {
    let want = run_outputs(reference, except);
    let got = run_outputs(dir, except);
    let names = |m: &BTreeMap<PathBuf, Vec<u8>>| m.keys().cloned().collect::<Vec<_>>();
    assert_eq!(
        names(&got),
        names(&want),
        "{} holds other files",
        dir.display()
    );
    let own = gpstps::core::results::summary_without_addendum;
    for (p, bytes) in &want {
        let same = if !except.is_empty() && p.as_os_str() == "summary.md" {
            own(&got[p]) == own(bytes)
        } else {
            got[p] == *bytes
        };
        assert!(
            same,
            "{} differs from the clean run's",
            dir.join(p).display()
        );
    }
}

/// Copy the folder `from` to `to` (which must not exist).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap().flatten() {
        let p = e.path();
        let target = to.join(e.file_name());
        if p.is_dir() {
            copy_dir(&p, &target);
        } else {
            std::fs::copy(&p, &target).unwrap();
        }
    }
}
