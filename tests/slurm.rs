//! `stps slurm` on a real single-node Slurm cluster: the job array of shards and the
//! dependent merge job give results byte-identical to the unsharded run, and a shard that
//! is requeued while it runs resumes from its checkpoints.
//!
//! The cluster is Debian's `slurm-wlm` and `munge` on this machine, installed (as root)
//! by `scripts/slurm/install.sh` and started by `scripts/slurm/start.sh`; the test stops
//! the daemons it started. If Slurm cannot be installed or started the test fails: it
//! never passes by skipping.

mod common;
use common::{stps, stps_run, succeeds};

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn script(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scripts/slurm")
        .join(name)
}

fn state_dir() -> PathBuf {
    std::env::var("GPSTPS_SLURM_STATE")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from("/run/gpstps-slurm"))
}

fn sh(cmd: &mut Command, what: &str) -> String {
    let o = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run: {e}"));
    assert!(
        o.status.success(),
        "{what} failed ({}):\n{}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Stops the daemons at the end of the test if the test started them.
struct Cluster {
    started_here: bool,
}

impl Cluster {
    fn up() -> Cluster {
        sh(
            Command::new("bash").arg(script("install.sh")),
            "scripts/slurm/install.sh",
        );
        let already = state_dir().join("started").exists();
        sh(
            Command::new("bash").arg(script("start.sh")),
            "scripts/slurm/start.sh",
        );
        Cluster {
            started_here: !already,
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.started_here {
            let _ = Command::new("bash").arg(script("stop.sh")).status();
        }
    }
}

const CONFIG: &str = r#"
seeds = 3
iterations = 12
episodes_per_iteration = 12
eval_episodes = 30
tau_max = 6
fixed_durations = [1]

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"
action = { type = "gp_binary", gp = { kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] } } }
duration = { type = "gp_duration", input = "state_action", gp = { noise_floor = 0.3, noise_variance = 2.0 } }
learner = { type = "variational", replay_batches = 1 }
"#;

fn in_queue(ids: &[&str]) -> bool {
    let out = Command::new("squeue")
        .args(["-h", "-o", "%i", "-j", &ids.join(",")])
        .output()
        .expect("squeue");
    !String::from_utf8_lossy(&out.stdout).trim().is_empty()
}

#[test]
fn slurm_array_of_shards_merges_into_the_unsharded_results() {
    let started = Instant::now();
    let _cluster = Cluster::up();
    let dir = std::env::temp_dir().join(format!("gpstps-slurm-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("sweep.toml");
    std::fs::write(&cfg, CONFIG).unwrap();

    let reference = dir.join("reference");
    succeeds(&mut stps_run(&cfg, &reference));

    let out = dir.join("sweep");
    let text = sh(
        stps()
            .arg("slurm")
            .arg(&cfg)
            .args(["--shards", "3", "--submit", "--out"])
            .arg(&out)
            // A shard takes well under a second, too short to be caught running: every
            // shard stops at the first iteration of its second run (after its first run's
            // checkpoints), as if preempted there. Its requeued attempt resumes and has
            // fewer than 13 iterations left, so it runs to the end.
            .env("GPSTPS_PAUSE_AT", "iteration:13"),
        "stps slurm --submit",
    );
    let line = text
        .lines()
        .find(|l| l.starts_with("submitted"))
        .unwrap_or_else(|| panic!("no job ids in: {text}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    let array = words[4];
    let merge = words[words.len() - 1];
    let script = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=1-3"), "{script}");
    assert!(script.contains("#SBATCH --requeue"), "{script}");

    // Preempt each shard while it is held (the node runs two at a time, so the third starts
    // when one is requeued): Slurm requeues it (SIGTERM, then SIGKILL after KillWait, as the
    // pause never reaches a checkpoint) and it resumes.
    let paused = |i: usize| {
        std::fs::read_to_string(out.join(format!("slurm/logs/shard-{i}.out")))
            .is_ok_and(|log| log.contains("gpstps: paused at iteration 13"))
    };
    let deadline = Instant::now() + Duration::from_secs(300);
    let mut requeued = [false; 3];
    while requeued.contains(&false) {
        assert!(
            Instant::now() < deadline && in_queue(&[array]),
            "not every shard reached its pause point (requeued: {requeued:?})"
        );
        for i in 1..=3 {
            if !requeued[i - 1] && paused(i) {
                succeeds(Command::new("scontrol").args(["requeue", &format!("{array}_{i}")]));
                requeued[i - 1] = true;
            }
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let deadline = Instant::now() + Duration::from_secs(600);
    while in_queue(&[array, merge]) {
        assert!(Instant::now() < deadline, "the Slurm jobs did not finish");
        std::thread::sleep(Duration::from_millis(500));
    }
    let merge_log = std::fs::read_to_string(out.join("slurm/logs/merge.out")).unwrap_or_default();
    assert!(
        out.join("manifest.json").exists(),
        "the merge job wrote no results; its log:\n{merge_log}"
    );
    for f in ["curves.csv", "eval.csv", "policy.csv", "summary.json"] {
        let a = std::fs::read(reference.join(f)).unwrap();
        let b = std::fs::read(out.join(f)).unwrap();
        assert!(a == b, "{f} differs from the unsharded run");
    }
    let mut agents: Vec<_> = std::fs::read_dir(reference.join("policies"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    agents.sort();
    assert_eq!(agents.len(), 6);
    for a in agents {
        let x = std::fs::read(reference.join("policies").join(&a)).unwrap();
        let y = std::fs::read(out.join("policies").join(&a)).unwrap();
        assert!(x == y, "{a:?} differs");
    }
    for i in 1..=3 {
        let manifest = out.join(format!("slurm/shard-{i}/shards/{i}-of-3.json"));
        let manifest = std::fs::read_to_string(manifest).unwrap();
        let invocations = manifest.matches("\"started\"").count();
        assert!(invocations >= 2, "requeued shard {i} ran once: {manifest}");
    }
    eprintln!(
        "slurm test: {:.1} s (3 shards requeued)",
        started.elapsed().as_secs_f64()
    );
}
