//! The experiment lifecycle end to end, through the `stps` binary: runs killed with
//! SIGKILL at chosen and at random moments resume to results byte-identical to an
//! uninterrupted run; Ctrl-C stops at a checkpoint; a folder of another config is refused;
//! shards merge into the unsharded results; saved agents evaluate to their run's rows.

mod common;
use common::{fails, stps, stps_run, succeeds};

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("life", name)
}

/// GPSTPS with a replay buffer (learner state to checkpoint), the per-decision learner (its
/// buffer of segments and its value function to checkpoint) and a fixed duration, on the
/// crane: 3 seeds x 6 iterations.
const CONFIG: &str = r#"
seeds = 3
iterations = 6
episodes_per_iteration = 10
eval_episodes = 30
tau_max = 6
fixed_durations = [2]

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"
[methods.action]
type = "gp_binary"
[methods.action.gp]
inducing_points = 5
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }
optimiser = { max_iters = 60, lengthscale_bounds = [0.3, 2.0] }
[methods.duration]
type = "gp_duration"
input = "state_action"
[methods.duration.gp]
inducing_points = 5
noise_floor = 0.3
noise_variance = 2.0
optimiser = { max_iters = 60, lengthscale_bounds = [0.3, 2.0], variance_bounds = [1.0, 10.0] }
[methods.learner]
type = "variational"
transform = { type = "reps", epsilon = 0.8 }
replay_batches = 1

[[methods]]
name = "gpstps-advantage"
[methods.action]
type = "gp_binary"
[methods.action.gp]
inducing_points = 5
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }
optimiser = { max_iters = 60, lengthscale_bounds = [0.3, 2.0] }
[methods.duration]
type = "gp_duration"
input = "state_action"
[methods.duration.gp]
inducing_points = 5
noise_floor = 0.3
noise_variance = 2.0
optimiser = { max_iters = 60, lengthscale_bounds = [0.3, 2.0], variance_bounds = [1.0, 10.0] }
[methods.learner]
type = "advantage"
gamma = 0.95
replay_batches = 1
baseline = { inducing_points = 5, optimiser = { max_iters = 40 } }
"#;

/// The files that must be byte-identical between two results folders.
fn result_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = ["curves.csv", "eval.csv", "policy.csv", "summary.json"]
        .iter()
        .map(|f| dir.join(f))
        .collect();
    let mut agents: Vec<PathBuf> = std::fs::read_dir(dir.join("policies"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .collect();
    agents.sort();
    files.extend(agents);
    files
}

fn assert_same_results(a: &Path, b: &Path) {
    let fa = result_files(a);
    let fb = result_files(b);
    let names = |v: &[PathBuf], d: &Path| -> Vec<PathBuf> {
        v.iter()
            .map(|p| p.strip_prefix(d).unwrap().to_path_buf())
            .collect()
    };
    assert_eq!(names(&fa, a), names(&fb, b), "different files");
    for (x, y) in fa.iter().zip(&fb) {
        let bx = std::fs::read(x).unwrap();
        let by = std::fs::read(y).unwrap();
        assert!(bx == by, "{} and {} differ", x.display(), y.display());
    }
}

fn run_to_end(cfg: &Path, out: &Path, extra: &[&str]) {
    succeeds(stps_run(cfg, out).args(extra));
}

/// Start `stps run`; with `pause = Some("point:n")` it stops at that point (see the core's
/// failpoint module) and says so on stderr.
fn spawn_run(cfg: &Path, out: &Path, threads: usize, pause: Option<&str>) -> Child {
    let mut cmd = stps();
    cmd.arg("run")
        .arg(cfg)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", &threads.to_string()])
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    if let Some(p) = pause {
        cmd.env("GPSTPS_PAUSE_AT", p);
    }
    cmd.spawn().unwrap()
}

/// Wait until the child pauses (then SIGKILL it and return true) or exits (false).
fn kill_when_paused(mut child: Child) -> bool {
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
            child.kill().unwrap(); // SIGKILL
            child.wait().unwrap();
            return true;
        }
        if let Some(status) = child.try_wait().unwrap() {
            assert!(status.success(), "stps run failed before pausing");
            return false;
        }
        assert!(
            Instant::now() < deadline,
            "stps run neither paused nor ended"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
}

/// SIGKILL after `ms` milliseconds (or let it end first).
fn kill_after(mut child: Child, ms: u64) {
    std::thread::sleep(Duration::from_millis(ms));
    let _ = child.kill();
    child.wait().unwrap();
}

#[test]
fn killed_runs_resume_to_identical_results() {
    let dir = temp_dir("kill");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let reference = dir.join("reference");
    run_to_end(&cfg, &reference, &["--threads", "2"]);
    assert!(
        std::fs::read_to_string(reference.join("summary.md"))
            .unwrap()
            .contains("gpps-d2"),
        "fixed durations expanded"
    );

    let out = dir.join("killed");
    // Mid-iteration (after a batch, before its update), between a checkpoint's temporary
    // file and its rename, during evaluation, while the results files are written, and
    // then at random moments; one and two threads in turn.
    let mut paused = Vec::new();
    for (k, point) in [
        "iteration:5",
        "write:13",
        "iteration:9",
        "write:40",
        "evaluation:2",
        "results:1",
    ]
    .iter()
    .enumerate()
    {
        let child = spawn_run(&cfg, &out, 1 + k % 2, Some(point));
        paused.push((point.to_string(), kill_when_paused(child)));
    }
    assert!(
        paused.iter().filter(|(_, p)| *p).count() >= 4,
        "too few kills landed: {paused:?}"
    );
    // A killed checkpoint write leaves only a temporary file, which a resume removes.
    for ms in [40, 90, 15, 150] {
        kill_after(spawn_run(&cfg, &out, 2, None), ms);
    }
    // A checkpoint lost to a crash (truncated): reported, and its run starts again. Only an
    // unfinished run's: a kill between a result's write and its checkpoint's removal leaves
    // a finished run's checkpoint, which a resume never reads.
    let truncated = walk(&out.join("runs"))
        .into_iter()
        .find(|p| p.ends_with("checkpoint.json") && !p.with_file_name("result.json").exists());
    if let Some(p) = &truncated {
        std::fs::write(p, "{\"format\": 1, \"meth").unwrap();
    }
    let o = succeeds(stps_run(&cfg, &out).args(["--threads", "1"]));
    if truncated.is_some() {
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("checkpoint cannot be resumed") && err.contains("starts again"),
            "{err}"
        );
    }
    assert_same_results(&reference, &out);
    let leftovers: Vec<String> = walk(&out)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .map(|p| p.display().to_string())
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"complete\": true"), "{manifest}");
    assert!(
        manifest.contains("\"outcome\": \"running\""),
        "killed invocations are recorded"
    );

    // Run again: complete, nothing to do, nothing rewritten.
    let before = std::fs::metadata(out.join("eval.csv"))
        .unwrap()
        .modified()
        .unwrap();
    let o = succeeds(stps().arg("run").arg(&cfg).arg("--out").arg(&out));
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("complete, nothing to do"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    let after = std::fs::metadata(out.join("eval.csv"))
        .unwrap()
        .modified()
        .unwrap();
    assert_eq!(before, after);
}

fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    if let Ok(entries) = std::fs::read_dir(dir) {
        for e in entries.flatten() {
            let p = e.path();
            if p.is_dir() {
                out.extend(walk(&p));
            } else {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn ctrl_c_stops_at_a_checkpoint_and_says_how_to_resume() {
    let dir = temp_dir("sigint");
    let cfg = dir.join("crane.toml");
    // Long enough to be interrupted: 40 iterations.
    std::fs::write(&cfg, CONFIG.replace("iterations = 6", "iterations = 40")).unwrap();
    let out = dir.join("out");
    let child = stps()
        .arg("run")
        .arg(&cfg)
        .arg("--out")
        .arg(&out)
        .args(["--quiet", "--threads", "2"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for the first checkpoint, then send SIGINT.
    let deadline = Instant::now() + Duration::from_secs(60);
    while !walk(&out.join("runs"))
        .iter()
        .any(|p| p.ends_with("checkpoint.json"))
    {
        assert!(Instant::now() < deadline, "no checkpoint written");
        std::thread::sleep(Duration::from_millis(10));
    }
    let status = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let o = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("resume with"), "{stderr}");
    assert!(stderr.contains("--out"), "{stderr}");
    assert!(
        !out.join("eval.csv").exists(),
        "no results files for an unfinished run"
    );
    let manifest = std::fs::read_to_string(out.join("manifest.json")).unwrap();
    assert!(
        manifest.contains("\"outcome\": \"interrupted\""),
        "{manifest}"
    );
    // Resumed, it equals an uninterrupted run.
    run_to_end(&cfg, &out, &["--threads", "1"]);
    let reference = dir.join("reference");
    run_to_end(&cfg, &reference, &["--threads", "2"]);
    assert_same_results(&reference, &out);
}

#[test]
fn two_processes_never_run_one_folder() {
    let dir = temp_dir("lock");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = dir.join("out");
    let first = spawn_run(&cfg, &out, 1, Some("iteration:2"));
    // Wait until the first holds the folder (it paused after its first batches).
    let deadline = Instant::now() + Duration::from_secs(60);
    while !walk(&out.join("runs"))
        .iter()
        .any(|p| p.ends_with("checkpoint.json"))
    {
        assert!(Instant::now() < deadline, "the first run did not start");
        std::thread::sleep(Duration::from_millis(10));
    }
    let err = fails(&mut stps_run(&cfg, &out));
    assert!(err.contains("another stps is running"), "{err}");
    assert!(kill_when_paused(first));
    // Once it is gone (killed), the folder is free again.
    run_to_end(&cfg, &out, &[]);
}

#[test]
fn a_folder_of_another_config_is_refused_and_restart_discards_it() {
    let dir = temp_dir("foreign");
    let cfg = dir.join("crane.toml");
    let small = CONFIG
        .replace("iterations = 6", "iterations = 2")
        .replace("seeds = 3", "seeds = 1");
    std::fs::write(&cfg, &small).unwrap();
    let out = dir.join("out");
    run_to_end(&cfg, &out, &[]);
    let other = dir.join("other.toml");
    std::fs::write(&other, small.replace("epsilon = 0.8", "epsilon = 0.9")).unwrap();
    let err = fails(&mut stps_run(&other, &out));
    assert!(
        err.contains("`methods[0].learner.transform.epsilon` is 0.8 there and 0.9 here"),
        "{err}"
    );
    assert!(err.contains("--restart"), "{err}");
    // --seeds changes the config too.
    let err = fails(stps_run(&cfg, &out).args(["--seeds", "2"]));
    assert!(err.contains("`seeds` is 1 there and 2 here"), "{err}");
    // --restart discards the old runs (and only what stps wrote).
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    run_to_end(&other, &out, &["--restart"]);
    assert!(out.join("notes.txt").exists());
    assert!(std::fs::read_to_string(out.join("config.toml"))
        .unwrap()
        .contains("epsilon = 0.9"));
    // A folder of results without a config.toml (an older stps) is refused too.
    let old = dir.join("old");
    std::fs::create_dir_all(&old).unwrap();
    std::fs::write(old.join("curves.csv"), "method,seed\n").unwrap();
    let err = fails(&mut stps_run(&cfg, &old));
    assert!(err.contains("without a config.toml"), "{err}");
}

fn merge(out: &Path, dirs: &[&Path]) -> std::process::Command {
    let mut cmd = stps();
    cmd.arg("merge").arg(out).args(dirs);
    cmd
}

#[test]
fn shards_merge_into_the_unsharded_results() {
    let dir = temp_dir("shards");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG.replace("iterations = 6", "iterations = 3")).unwrap();
    let reference = dir.join("reference");
    run_to_end(&cfg, &reference, &[]);

    // Separate folders.
    let shard = |i: usize| dir.join(format!("shard-{i}"));
    for i in 1..=3 {
        run_to_end(&cfg, &shard(i), &["--shard", &format!("{i}/3")]);
        assert!(
            !shard(i).join("eval.csv").exists(),
            "a shard writes no results files"
        );
        assert!(shard(i).join(format!("shards/{i}-of-3.json")).exists());
    }
    let merged = dir.join("merged");
    succeeds(&mut merge(&merged, &[&shard(1), &shard(2), &shard(3)]));
    assert_same_results(&reference, &merged);
    // The shards are disjoint and every run is in exactly one (9 runs over 3 shards).
    let counts: Vec<usize> = (1..=3)
        .map(|i| std::fs::read_dir(shard(i).join("runs")).unwrap().count())
        .collect();
    assert_eq!(counts.iter().sum::<usize>(), 9, "{counts:?}");
    assert!(counts.iter().all(|&c| c >= 1), "{counts:?}");

    // One shared folder, merged in place.
    let shared = dir.join("shared");
    for i in [2, 3, 1] {
        run_to_end(&cfg, &shared, &["--shard", &format!("{i}/3")]);
    }
    succeeds(&mut merge(&shared, &[&shared]));
    assert_same_results(&reference, &shared);
    // plot and report work on a merged folder.
    succeeds(stps().arg("report").arg(&merged));

    // Errors: a missing shard, a duplicated one, shards of another config, a bad spec.
    let err = fails(&mut merge(&dir.join("m2"), &[&shard(1), &shard(3)]));
    assert!(err.contains("missing: shard 2/3"), "{err}");
    let err = fails(&mut merge(
        &dir.join("m3"),
        &[&shard(1), &shard(2), &shard(3), &shard(2)],
    ));
    assert!(err.contains("given twice"), "{err}");
    let copy = dir.join("copy-of-2");
    copy_dir(&shard(2), &copy);
    let err = fails(&mut merge(
        &dir.join("m4"),
        &[&shard(1), &shard(2), &copy, &shard(3)],
    ));
    assert!(err.contains("shard 2/3 appears twice"), "{err}");
    let other_cfg = dir.join("other.toml");
    std::fs::write(
        &other_cfg,
        CONFIG.replace("iterations = 6", "iterations = 4"),
    )
    .unwrap();
    let other = dir.join("other-1");
    run_to_end(&other_cfg, &other, &["--shard", "1/3"]);
    let err = fails(&mut merge(&dir.join("m5"), &[&other, &shard(2), &shard(3)]));
    assert!(
        err.contains("different configs") && err.contains("`iterations`"),
        "{err}"
    );
    for bad in ["4/3", "0/3", "x", "2"] {
        let err = fails(stps_run(&cfg, &dir.join("bad")).args(["--shard", bad]));
        assert!(err.contains("I/N"), "{bad}: {err}");
    }
}

fn copy_dir(from: &Path, to: &Path) {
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

/// Start `stps run --shard SHARD` into `out`, paused at `pause` (see [`spawn_run`]).
fn spawn_shard(cfg: &Path, out: &Path, shard: &str, pause: &str) -> Child {
    stps()
        .arg("run")
        .arg(cfg)
        .args(["--out"])
        .arg(out)
        .args(["--quiet", "--threads", "1", "--shard", shard])
        .env("GPSTPS_PAUSE_AT", pause)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// Wait until `child` says it paused; it keeps running (paused) afterwards.
fn wait_until_paused(child: &mut Child) {
    let stderr = child.stderr.take().unwrap();
    let mut lines = BufReader::new(stderr).lines();
    let paused = lines
        .by_ref()
        .map_while(Result::ok)
        .any(|l| l.contains("gpstps: paused at"));
    assert!(paused, "the shard ended without pausing");
    // Keep reading, so that the paused process never blocks on a full pipe.
    std::thread::spawn(move || lines.for_each(drop));
}

fn temporaries(dir: &Path) -> Vec<PathBuf> {
    walk(dir)
        .into_iter()
        .filter(|p| p.to_string_lossy().contains(".tmp-"))
        .collect()
}

#[test]
fn a_shard_keeps_the_temporary_files_of_a_live_shard_in_a_shared_folder() {
    let dir = temp_dir("live-shard");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG.replace("iterations = 6", "iterations = 2")).unwrap();
    let reference = dir.join("reference");
    run_to_end(&cfg, &reference, &[]);

    // Shard 1 writes config.toml, then pauses between its manifest's temporary file and
    // its rename.
    let shared = dir.join("shared");
    let mut first = spawn_shard(&cfg, &shared, "1/2", "write:2");
    wait_until_paused(&mut first);
    let held = temporaries(&shared);
    assert_eq!(held.len(), 1, "{held:?}");
    assert!(
        held[0].starts_with(shared.join("shards")),
        "{}",
        held[0].display()
    );

    // Shard 2 runs to the end beside it and leaves its temporary file alone.
    run_to_end(&cfg, &shared, &["--shard", "2/2"]);
    assert!(held[0].exists(), "shard 2 removed shard 1's temporary file");
    // Neither an unsharded run nor a merge may write the folder while a shard runs.
    let err = fails(&mut stps_run(&cfg, &shared));
    assert!(err.contains("another stps is running"), "{err}");
    fails(&mut merge(&shared, &[&shared]));
    assert!(!shared.join("eval.csv").exists(), "a merge wrote results");

    // Killed, shard 1 resumes (removing its own temporary file) and the merge equals the
    // unsharded run, with no temporary file left.
    first.kill().unwrap();
    first.wait().unwrap();
    run_to_end(&cfg, &shared, &["--shard", "1/2"]);
    assert!(!held[0].exists(), "shard 1 left its own temporary file");
    succeeds(&mut merge(&shared, &[&shared]));
    assert_same_results(&reference, &shared);
    assert_eq!(temporaries(&shared), Vec::<PathBuf>::new());
}
