//! `stps slurm` on a real single-node Slurm cluster: the job array of shards and the
//! dependent merge job give results byte-identical to the unsharded run, and a shard that
//! is requeued while it runs resumes from its checkpoints; a sweep's job array and merge
//! give every point's results and the table of the unsharded sweep.
//!
//! The cluster is Debian's `slurm-wlm` and `munge` on this machine, installed (as root)
//! by `scripts/slurm/install.sh` and started by `scripts/slurm/start.sh`; the test stops
//! the daemons it started. If Slurm cannot be installed or started the test fails: it
//! never passes by skipping.

mod common;
use common::{stps, stps_run, succeeds, tiny_with};

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// A config of 2 runs for the script tests (which write scripts, never run them).
fn two_runs() -> String {
    tiny_with(&[("seeds", "2")])
}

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
    let (array, merge) = job_ids(&text);
    let (array, merge) = (array.as_str(), merge.as_str());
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
    wait_for(&[array, merge]);
    let merge_log = std::fs::read_to_string(out.join("slurm/logs/merge.out")).unwrap_or_default();
    assert!(
        out.join("manifest.json").exists(),
        "the merge job wrote no results; its log:\n{merge_log}"
    );
    assert_eq!(assert_same_results(&reference, &out), 6);
    for i in 1..=3 {
        let manifest = out.join(format!("slurm/shard-{i}/shards/{i}-of-3.json"));
        let manifest = std::fs::read_to_string(manifest).unwrap();
        let invocations = manifest.matches("\"started\"").count();
        assert!(invocations >= 2, "requeued shard {i} ran once: {manifest}");
    }
    let config_done = started.elapsed().as_secs_f64();
    sweep_on_the_cluster(&dir, &cfg);
    eprintln!(
        "slurm test: {config_done:.1} s for the config (3 shards requeued), {:.1} s in all \
         with the sweep",
        started.elapsed().as_secs_f64()
    );
}

/// The array job's and the merge job's ids from `stps slurm --submit`'s output.
fn job_ids(text: &str) -> (String, String) {
    let line = text
        .lines()
        .find(|l| l.starts_with("submitted"))
        .unwrap_or_else(|| panic!("no job ids in: {text}"));
    let words: Vec<&str> = line.split_whitespace().collect();
    (words[4].to_string(), words[words.len() - 1].to_string())
}

/// Wait until Slurm's queue holds none of `ids`.
fn wait_for(ids: &[&str]) {
    let deadline = Instant::now() + Duration::from_secs(600);
    while in_queue(ids) {
        assert!(Instant::now() < deadline, "the Slurm jobs did not finish");
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// Assert that the results files and saved agents of `out` are those of `reference`, byte
/// for byte; returns how many agents there are.
fn assert_same_results(reference: &Path, out: &Path) -> usize {
    for f in ["curves.csv", "eval.csv", "policy.csv", "summary.json"] {
        let a = std::fs::read(reference.join(f)).unwrap();
        let b =
            std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{}: {e}", out.join(f).display()));
        assert!(
            a == b,
            "{} differs from {}",
            out.join(f).display(),
            reference.join(f).display()
        );
    }
    let mut agents: Vec<_> = std::fs::read_dir(reference.join("policies"))
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    agents.sort();
    for a in &agents {
        let x = std::fs::read(reference.join("policies").join(a)).unwrap();
        let y = std::fs::read(out.join("policies").join(a)).unwrap();
        assert!(x == y, "{a:?} of {} differs", out.display());
    }
    agents.len()
}

/// `sweep.csv` without its wall-time column (the shards' runs take other times).
fn sweep_table_without_times(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("sweep.csv"))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join("sweep.csv").display()));
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    let wall = header.iter().position(|h| h == "wall_seconds").unwrap();
    reader
        .records()
        .map(|r| {
            let mut row: Vec<String> = r.unwrap().iter().map(String::from).collect();
            row.remove(wall);
            row
        })
        .collect()
}

/// A sweep of 2 points over the base `config` on the cluster (`stps slurm SWEEP.toml`): one
/// job array over the points' shards, then the merge job that writes every point's results
/// and the table, all as the unsharded `stps sweep` writes them.
fn sweep_on_the_cluster(dir: &Path, config: &Path) {
    let sweep = dir.join("grid.toml");
    std::fs::write(
        &sweep,
        format!(
            "config = {:?}\nseeds = 2\nset = [\"iterations=3\", \"eval_episodes=10\"]\n\
             [[axes]]\ntype = \"grid\"\nvalues = {{ \"methods.gpstps.learner.replay_batches\" = [0, 1] }}\n",
            config.file_name().unwrap().to_str().unwrap()
        ),
    )
    .unwrap();
    let reference = dir.join("sweep-reference");
    succeeds(
        stps()
            .arg("sweep")
            .arg(&sweep)
            .args(["--quiet", "--out"])
            .arg(&reference),
    );
    let out = dir.join("sweep-cluster");
    let text = sh(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "2", "--submit", "--out"])
            .arg(&out),
        "stps slurm SWEEP --submit",
    );
    let (array, merge) = job_ids(&text);
    wait_for(&[&array, &merge]);
    let merge_log = std::fs::read_to_string(out.join("slurm/logs/merge.out")).unwrap_or_default();
    assert!(
        out.join("sweep.csv").exists(),
        "the merge job wrote no sweep table; its log:\n{merge_log}"
    );
    for point in ["p00", "p01"] {
        // 2 seeds of gpstps and of the fixed duration.
        assert_eq!(
            assert_same_results(&reference.join(point), &out.join(point)),
            4
        );
    }
    assert_eq!(
        sweep_table_without_times(&reference),
        sweep_table_without_times(&out)
    );
}

// The scripts and the submit line, without a cluster: text that reaches a shell is refused
// unless it is one `#SBATCH` option, and paths are quoted so that they run nothing.

fn scripts_dir(name: &str) -> (PathBuf, PathBuf) {
    let dir = common::temp_dir_in("slurm-scripts", name);
    let cfg = dir.join("two.toml");
    std::fs::write(&cfg, two_runs()).unwrap();
    (dir, cfg)
}

fn slurm(cfg: &Path, out: &Path) -> Command {
    let mut cmd = stps();
    cmd.arg("slurm").arg(cfg).arg("--out").arg(out);
    cmd
}

/// The lines of a script that its shell runs (every line but the comments and `#SBATCH`).
fn shell_lines(script: &str) -> Vec<&str> {
    script.lines().filter(|l| !l.starts_with('#')).collect()
}

/// The words the shell passes to `stps` on the `exec` line of `script` (run by bash with
/// `printf` in place of the program, in `cwd`, as array task `task`).
fn exec_words(script: &str, cwd: &Path, task: usize) -> Vec<String> {
    let exec = shell_lines(script)
        .into_iter()
        .find(|l| l.starts_with("exec "))
        .expect("an exec line");
    let program = env!("CARGO_BIN_EXE_stps");
    let args = exec
        .strip_prefix(&format!("exec {program} "))
        .unwrap_or_else(|| panic!("the exec line does not run {program}: {exec}"));
    let o = Command::new("bash")
        .arg("-c")
        .arg(format!("i={task}; printf '%s\\0' {args}"))
        .current_dir(cwd)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o.stdout
        .split(|&b| b == 0)
        .filter(|w| !w.is_empty())
        .map(|w| String::from_utf8(w.to_vec()).unwrap())
        .collect()
}

#[test]
fn an_sbatch_arg_that_is_not_one_option_is_refused_and_nothing_is_written() {
    let (dir, cfg) = scripts_dir("args");
    let out = dir.join("out");
    for bad in [
        "--time=1:00\necho INJECTED",
        "--time=1:00\recho INJECTED",
        "--time=1:00 --mem=1G",
        "--time 1:00",
        "-p long",
        "partition=long",
        "--",
        "--=x",
        "--time=",
        "--Time=1:00",
        "--time=1:00\u{b}",
    ] {
        let err = common::fails(
            slurm(&cfg, &out)
                .args(["--shards", "2"])
                .arg(format!("--sbatch-arg={bad}")),
        );
        assert!(err.contains("--sbatch-arg `"), "{bad:?}: {err}");
        assert!(
            !out.exists(),
            "{bad:?}: a refused call wrote {}",
            out.display()
        );
    }
    let good = [
        "--time=1:00",
        "--partition=long",
        "--exclusive",
        "--mail-type=END,FAIL",
    ];
    let mut cmd = slurm(&cfg, &out);
    cmd.args(["--shards", "2"]);
    for g in good {
        cmd.arg(format!("--sbatch-arg={g}"));
    }
    succeeds(&mut cmd);
    for script in ["run.sbatch", "merge.sbatch"] {
        let text = std::fs::read_to_string(out.join("slurm").join(script)).unwrap();
        for g in good {
            assert!(
                text.contains(&format!("\n#SBATCH {g}\n")),
                "{script}: {text}"
            );
        }
    }
}

#[test]
fn more_shards_than_runs_are_refused() {
    let (dir, cfg) = scripts_dir("shards");
    let out = dir.join("out");
    for shards in ["3", "1000000", "18446744073709551615"] {
        let err = common::fails(slurm(&cfg, &out).args(["--shards", shards]));
        assert!(
            err.contains(&format!("{shards} shards for 2 runs")),
            "{shards}: {err}"
        );
    }
    assert!(!out.exists());
    succeeds(slurm(&cfg, &out).args(["--shards", "2"]));
    let script = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=1-2\n"), "{script}");
}

#[test]
fn paths_with_shell_text_are_quoted_in_the_scripts_and_the_submit_line() {
    let (dir, cfg) = scripts_dir("quoting");
    let out = dir.join("out/we'ird $(touch pwned) `touch pwned2` dir");
    let text = sh(
        slurm(&cfg, &out).args(["--shards", "2"]),
        "stps slurm with a quoted --out",
    );
    let slurm_dir = out.join("slurm");
    let run = std::fs::read_to_string(slurm_dir.join("run.sbatch")).unwrap();
    let merge = std::fs::read_to_string(slurm_dir.join("merge.sbatch")).unwrap();

    // Each script runs its generated lines only, and the words they pass are the paths.
    assert_eq!(shell_lines(&run).len(), 3, "{run}");
    assert_eq!(shell_lines(&merge).len(), 2, "{merge}");
    let words = exec_words(&run, &dir, 2);
    let shard_dir = slurm_dir.join("shard-2");
    let config = slurm_dir.join("config.toml");
    let expected = [
        "run",
        config.to_str().unwrap(),
        "--shard",
        "2/2",
        "--out",
        shard_dir.to_str().unwrap(),
        "--threads",
        "1",
        "--quiet",
    ];
    assert_eq!(words, expected);
    let words = exec_words(&merge, &dir, 1);
    assert_eq!(words[0], "merge");
    assert_eq!(words[1], out.to_str().unwrap());
    assert_eq!(words.len(), 4);

    // The submit line, pasted into a shell with a stand-in sbatch, submits those scripts.
    let line = text
        .lines()
        .find_map(|l| l.strip_prefix("submit with: "))
        .unwrap_or_else(|| panic!("no submit line in: {text}"));
    let bin = dir.join("bin");
    std::fs::create_dir_all(&bin).unwrap();
    let fake = bin.join("sbatch");
    std::fs::write(
        &fake,
        "#!/bin/sh\nprintf '%s\\n' \"$@\" >> \"$SBATCH_LOG\"\necho 42\n",
    )
    .unwrap();
    sh(
        Command::new("chmod").arg("+x").arg(&fake),
        "chmod the stand-in sbatch",
    );
    let log = dir.join("sbatch.log");
    let path = format!("{}:{}", bin.display(), std::env::var("PATH").unwrap());
    sh(
        Command::new("bash")
            .arg("-c")
            .arg(line)
            .current_dir(&dir)
            .env("PATH", path)
            .env("SBATCH_LOG", &log),
        "the pasted submit line",
    );
    let calls = std::fs::read_to_string(&log).unwrap();
    let expected = format!(
        "--parsable\n{}\n--dependency=afterok:42\n{}\n",
        slurm_dir.join("run.sbatch").display(),
        slurm_dir.join("merge.sbatch").display()
    );
    assert_eq!(calls, expected);
    for name in ["pwned", "pwned2"] {
        assert!(
            !dir.join(name).exists(),
            "the quoting let `touch {name}` run"
        );
    }
}

#[test]
fn names_and_paths_that_would_break_an_sbatch_line_are_refused_or_replaced() {
    let (dir, cfg) = scripts_dir("names");
    // A newline in --out would end an #SBATCH line.
    let err = common::fails(slurm(&cfg, &dir.join("a\necho INJECTED")).args(["--shards", "1"]));
    assert!(err.contains("control character"), "{err}");
    // The job name keeps letters, digits, `-`, `_` and `.` of the experiment's name.
    let named = dir.join("named.toml");
    std::fs::write(&named, format!("name = \"a b;$(x)\"\n{}", two_runs())).unwrap();
    let out = dir.join("out");
    succeeds(slurm(&named, &out).args(["--shards", "1"]));
    let run = std::fs::read_to_string(out.join("slurm/run.sbatch")).unwrap();
    assert!(run.contains("#SBATCH --job-name=stps-a-b---x-\n"), "{run}");
}

/// Text a hostile or careless argument holds: option text, shell metacharacters, and
/// (when `control`) whitespace and control characters. No NUL: an argument cannot hold one.
fn hostile_text(control: bool) -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let mut pieces = vec![
        "a",
        "z",
        "0",
        "9",
        ":",
        "=",
        ",",
        "-",
        "--",
        ";",
        "|",
        "&",
        "$",
        "$(touch pwned)",
        "`touch pwned`",
        "(",
        ")",
        "'",
        "\"",
        "\\",
        "#",
        "*",
        "é",
        "~",
        "!",
        "{",
        "}",
        "<",
        ">",
    ];
    if control {
        pieces.extend([" ", "\n", "\r", "\t", "\u{b}", "\u{1b}"]);
    }
    prop::collection::vec(prop::sample::select(pieces), 1..6).prop_map(|p| p.concat())
}

/// An `--sbatch-arg`: mostly one option with a value of shell metacharacters, sometimes
/// anything.
fn sbatch_arg() -> impl proptest::strategy::Strategy<Value = String> {
    use proptest::prelude::*;
    let name = prop::sample::select(vec!["time", "partition", "mail-type", "x", "mem-per-cpu"]);
    prop_oneof![
        3 => (name.clone(), hostile_text(false)).prop_map(|(n, v)| format!("--{n}={v}")),
        1 => name.prop_map(|n| format!("--{n}")),
        2 => (
            prop::sample::select(vec!["--time=", "-p ", "", "--", "--Time="]),
            hostile_text(true)
        )
            .prop_map(|(p, v)| format!("{p}{v}")),
    ]
}

proptest::proptest! {
    #![proptest_config(proptest::test_runner::Config {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6770_7374_7073),
        failure_persistence: None,
        ..proptest::test_runner::Config::default()
    })]

    /// Random `--sbatch-arg`s, `--out` folders, experiment names, shard and thread counts:
    /// `stps slurm` exits cleanly, and the scripts it writes hold the generated shell lines
    /// only, with the words the generated command line means.
    #[test]
    fn slurm_scripts_hold_only_the_generated_shell_lines(
        args in proptest::collection::vec(sbatch_arg(), 0..3),
        out_name in proptest::prop_oneof![4 => hostile_text(false), 1 => hostile_text(true)],
        name in proptest::option::of(proptest::prop_oneof![3 => hostile_text(false), 1 => hostile_text(true)]),
        shards in proptest::prop_oneof![
            4 => proptest::sample::select(vec!["1", "2"]),
            1 => proptest::sample::select(vec!["0", "3", "1000000", "18446744073709551615", "-1", "x"]),
        ],
        threads in proptest::option::of(proptest::sample::select(vec!["1", "3", "0", "100000"])),
    ) {
        use proptest::prelude::*;
        let dir = common::temp_dir_in("slurm-fuzz", "case");
        let cfg = dir.join("two.toml");
        let header = match &name {
            Some(n) => format!("name = {}\n", toml::Value::String(n.clone())),
            None => String::new(),
        };
        std::fs::write(&cfg, format!("{header}{}", two_runs())).unwrap();
        let out = dir.join(format!("o{}", out_name.replace('/', "-")));
        let mut cmd = slurm(&cfg, &out);
        cmd.arg(format!("--shards={shards}")).current_dir(&dir);
        for a in &args {
            cmd.arg(format!("--sbatch-arg={a}"));
        }
        if let Some(t) = threads {
            cmd.arg(format!("--threads={t}"));
        }
        let o = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        prop_assert!(matches!(o.status.code(), Some(0..=2)), "{cmd:?}: {:?} {err}", o.status);
        prop_assert!(!err.contains("panicked"), "{err}");
        let slurm_dir = out.join("slurm");
        if !o.status.success() {
            prop_assert!(!slurm_dir.exists(), "a refused call wrote {}: {err}", slurm_dir.display());
            return Ok(());
        }
        let run = std::fs::read_to_string(slurm_dir.join("run.sbatch")).unwrap();
        let merge = std::fs::read_to_string(slurm_dir.join("merge.sbatch")).unwrap();
        for (script, lines) in [(&run, 3), (&merge, 2)] {
            prop_assert_eq!(shell_lines(script).len(), lines, "{}", script);
            for a in &args {
                prop_assert!(script.contains(&format!("\n#SBATCH {a}\n")), "{a:?} missing: {script}");
            }
        }
        let n: usize = shards.parse().unwrap();
        let threads = threads.unwrap_or("1");
        let words = exec_words(&run, &dir, n);
        let config = slurm_dir.join("config.toml");
        let shard_dir = slurm_dir.join(format!("shard-{n}"));
        let shard = format!("{n}/{n}");
        let expected = [
            "run",
            config.to_str().unwrap(),
            "--shard",
            &shard,
            "--out",
            shard_dir.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
        ];
        prop_assert_eq!(words, expected);
        let words = exec_words(&merge, &dir, 1);
        prop_assert_eq!(&words[1], out.to_str().unwrap());
        prop_assert_eq!(words.len(), 2 + n);
        prop_assert!(!dir.join("pwned").exists(), "a script ran `touch pwned`");
    }
}
