//! `stps sweep` and `--set` end to end, through the `stps` binary: a 2 x 2 grid equals four
//! separate `stps run --set` byte for byte; a sweep killed mid-point resumes to the same
//! results; a sweep sharded over 2 equals the unsharded one; points that cannot run are all
//! reported before anything runs; a bad `--set` is named like a bad config field.

mod common;
use common::{fails, read, stps, stps_run, succeeds};

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("sweep", name)
}

/// GPSTPS and a fixed duration on the crane: 3 seeds x 2 iterations of 6 episodes.
const CONFIG: &str = r#"
seeds = 3
iterations = 2
episodes_per_iteration = 6
eval_episodes = 10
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
inducing_points = 4
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }
optimiser = { max_iters = 20, lengthscale_bounds = [0.3, 2.0] }
[methods.duration]
type = "gp_duration"
input = "state_action"
[methods.duration.gp]
inducing_points = 4
noise_floor = 0.3
noise_variance = 2.0
optimiser = { max_iters = 20, lengthscale_bounds = [0.3, 2.0], variance_bounds = [1.0, 10.0] }
[methods.learner]
type = "variational"
transform = { type = "reps", epsilon = 0.8 }
replay_batches = 1
"#;

/// A 2 x 2 grid over epsilon and replay, the base point at epsilon 0.8 without replay.
const SWEEP: &str = r#"
config = "base.toml"
goal = 1.0
base = { "methods.gpstps.learner.transform.epsilon" = 0.8, "methods.gpstps.learner.replay_batches" = 0 }

[[axes]]
type = "grid"
values = { "methods.gpstps.learner.transform.epsilon" = [0.5, 0.8], "methods.gpstps.learner.replay_batches" = [0, 1] }
"#;

/// The points of [`SWEEP`] in order (keys in name order, the last fastest).
const POINTS: [(&str, &str, &str); 4] = [
    ("p00", "0.5", "0"),
    ("p01", "0.8", "0"),
    ("p02", "0.5", "1"),
    ("p03", "0.8", "1"),
];

fn write_inputs(dir: &Path, sweep: &str) -> PathBuf {
    std::fs::write(dir.join("base.toml"), CONFIG).unwrap();
    let path = dir.join("grid.toml");
    std::fs::write(&path, sweep).unwrap();
    path
}

fn sweep_cmd(sweep: &Path, out: &Path) -> std::process::Command {
    let mut cmd = stps();
    cmd.arg("sweep")
        .arg(sweep)
        .arg("--out")
        .arg(out)
        .args(["--quiet", "--threads", "2"]);
    cmd
}

/// The files of a results folder that must be byte-identical (all but the manifest, whose
/// invocations hold times).
fn result_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = [
        "config.toml",
        "curves.csv",
        "eval.csv",
        "policy.csv",
        "summary.json",
        "summary.md",
    ]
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
    let (fa, fb) = (result_files(a), result_files(b));
    for (x, y) in fa.iter().zip(&fb) {
        assert_eq!(x.strip_prefix(a).unwrap(), y.strip_prefix(b).unwrap());
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} and {} differ",
            x.display(),
            y.display()
        );
    }
    assert_eq!(fa.len(), fb.len());
}

/// `sweep.csv` without its wall-time column (which a killed and resumed sweep changes).
fn table_without_times(dir: &Path) -> String {
    let text = read(&dir.join("sweep.csv"));
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_seconds").unwrap();
    let mut reader = csv_rows(&text);
    for row in &mut reader {
        row.remove(wall);
    }
    format!("{reader:?}")
}

fn csv_rows(text: &str) -> Vec<Vec<String>> {
    // Values with commas are quoted: split respecting quotes.
    text.lines()
        .map(|line| {
            let mut cells = Vec::new();
            let (mut cell, mut quoted) = (String::new(), false);
            for c in line.chars() {
                match c {
                    '"' => quoted = !quoted,
                    ',' if !quoted => cells.push(std::mem::take(&mut cell)),
                    c => cell.push(c),
                }
            }
            cells.push(cell);
            cells
        })
        .collect()
}

#[test]
fn a_grid_equals_separate_runs_and_its_table_is_written() {
    let dir = temp_dir("grid");
    let sweep = write_inputs(&dir, SWEEP);
    let out = dir.join("out");
    succeeds(&mut sweep_cmd(&sweep, &out));
    for (name, epsilon, replay) in POINTS {
        let alone = dir.join(format!("alone-{name}"));
        succeeds(
            stps_run(&dir.join("base.toml"), &alone)
                .args(["--threads", "1", "--set"])
                .arg(format!(
                    "methods.gpstps.learner.transform.epsilon={epsilon}"
                ))
                .arg("--set")
                .arg(format!("methods.gpstps.learner.replay_batches={replay}")),
        );
        assert_same_results(&out.join(name), &alone);
        // The folder's config is the config as changed.
        let config = read(&alone.join("config.toml"));
        assert!(config.contains(&format!("epsilon = {epsilon}")), "{config}");
        assert!(
            config.contains(&format!("replay_batches = {replay}")),
            "{config}"
        );
        // The point's manifest records the `stps run` command that makes it.
        let manifest = read(&out.join(name).join("manifest.json"));
        assert!(
            manifest.contains(&format!(
                "\"methods.gpstps.learner.transform.epsilon={epsilon}\""
            )) && manifest.contains("\"run\""),
            "{manifest}"
        );
    }
    // The points differ (the sweep varies something).
    assert_ne!(
        read(&out.join("p00/eval.csv")),
        read(&out.join("p03/eval.csv"))
    );
    let table = read(&out.join("sweep.md"));
    assert!(table.contains("base point p01"), "{table}");
    assert!(table.contains("Holm"), "{table}");
    assert!(table.contains("| seeds ≥ 1 |"), "{table}");
    // A figure per swept key, linked from the table.
    for key in [
        "methods-gpstps-learner-transform-epsilon",
        "methods-gpstps-learner-replay_batches",
    ] {
        for ext in ["png", "svg"] {
            let f = out.join(format!("figures/sweep-{key}.{ext}"));
            assert!(
                std::fs::metadata(&f).is_ok_and(|m| m.len() > 1000),
                "{}",
                f.display()
            );
        }
        assert!(
            table.contains(&format!("(figures/sweep-{key}.png)")),
            "{table}"
        );
    }
    // 4 points x 2 methods, with the base point's rows marked.
    let rows = csv_rows(&read(&out.join("sweep.csv")));
    assert_eq!(rows.len(), 1 + 8);
    let header = &rows[0];
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    assert_eq!(rows[1][col("point")], "p00");
    assert_eq!(
        rows[1][col("methods.gpstps.learner.transform.epsilon")],
        "0.5"
    );
    assert_eq!(rows[1][col("method")], "gpstps");
    assert_eq!(rows[1][col("seeds")], "3");
    assert_eq!(rows[3][col("p_vs_base")], "", "the base point has no test");
    // The table's numbers are the folders': the greedy mean of p00's gpstps.
    let eval = read(&out.join("p00/eval.csv"));
    let greedy: Vec<f64> = csv_rows(&eval)
        .iter()
        .filter(|r| r[0] == "gpstps" && r[2] == "greedy")
        .map(|r| r[3].parse().unwrap())
        .collect();
    assert_eq!(greedy.len(), 3);
    let mean: f64 = greedy.iter().sum::<f64>() / 3.0;
    let table_mean: f64 = rows[1][col("greedy_mean")].parse().unwrap();
    assert!((mean - table_mean).abs() < 1e-12, "{mean} {table_mean}");
    // The fit counts are the summary's: p00's gpstps fits, at max_iters and evaluations.
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("p00/summary.json"))).unwrap();
    let outcomes = &summary["methods"]
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["method"] == "gpstps")
        .unwrap()["fit_outcomes"];
    let count = |key: &str| outcomes[key].as_u64().unwrap();
    let fits = count("converged") + count("max_iters") + count("line_search");
    assert!(fits > 0, "{outcomes}");
    assert_eq!(rows[1][col("fits")], fits.to_string());
    assert_eq!(
        rows[1][col("fits_at_max_iters")],
        count("max_iters").to_string()
    );
    assert_eq!(
        rows[1][col("fit_evaluations")],
        count("evaluations").to_string()
    );
    assert!(
        table.contains(&format!(" {} of {fits} |", count("max_iters"))),
        "{table}"
    );
    // A finished sweep run again does nothing and writes the same table.
    let before = table_without_times(&out);
    succeeds(&mut sweep_cmd(&sweep, &out));
    assert_eq!(before, table_without_times(&out));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Start a sweep that pauses at `pause` and SIGKILL it there.
fn kill_sweep_at(sweep: &Path, out: &Path, pause: &str) {
    let mut child = sweep_cmd(sweep, out)
        .env("GPSTPS_PAUSE_AT", pause)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("gpstps: paused at") {
                let _ = tx.send(());
            }
        }
    });
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        if rx.try_recv().is_ok() {
            child.kill().unwrap();
            child.wait().unwrap();
            return;
        }
        if let Some(status) = child.try_wait().unwrap() {
            panic!("the sweep ended ({status}) before it paused at {pause}");
        }
        assert!(Instant::now() < deadline, "no pause at {pause}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_sweep_resumes_and_shards_equal_the_whole() {
    let dir = temp_dir("kill");
    let sweep = write_inputs(&dir, SWEEP);
    let whole = dir.join("whole");
    succeeds(&mut sweep_cmd(&sweep, &whole));

    // Killed in the third point's learning (12 iterations per point), then while the
    // second of its results files is written, and resumed.
    let killed = dir.join("killed");
    kill_sweep_at(&sweep, &killed, "iteration:30");
    assert!(!killed.join("p02/summary.json").exists());
    assert!(killed.join("p01/summary.json").exists());
    kill_sweep_at(&sweep, &killed, "results:2");
    succeeds(&mut sweep_cmd(&sweep, &killed));
    for (name, _, _) in POINTS {
        assert_same_results(&whole.join(name), &killed.join(name));
    }
    assert_eq!(table_without_times(&whole), table_without_times(&killed));

    // Two shards into the same folders, then the unsharded sweep writes the table.
    let sharded = dir.join("sharded");
    for shard in ["1/2", "2/2"] {
        succeeds(sweep_cmd(&sweep, &sharded).args(["--shard", shard]));
    }
    assert!(!sharded.join("sweep.csv").exists());
    succeeds(&mut sweep_cmd(&sweep, &sharded));
    for (name, _, _) in POINTS {
        assert_same_results(&whole.join(name), &sharded.join(name));
    }
    assert_eq!(table_without_times(&whole), table_without_times(&sharded));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn points_that_cannot_run_are_reported_before_anything_runs() {
    let dir = temp_dir("invalid");
    let sweep = write_inputs(
        &dir,
        r#"
config = "base.toml"
[[axes]]
type = "grid"
values = { iterations = [2, 0], "methods.gpstps.learner.transform.epsilonn" = [0.5] }
"#,
    );
    let out = dir.join("out");
    let e = fails(&mut sweep_cmd(&sweep, &out));
    // Both points fail on the mistyped key, the second on its iterations too (the first
    // error of each is reported); nothing is written.
    assert!(e.contains("2 of the 2 points"), "{e}");
    assert!(
        e.contains(
            "point p00 (--set iterations=2 --set methods.gpstps.learner.transform.epsilonn=0.5)"
        ),
        "{e}"
    );
    assert!(
        e.contains("field `methods[0].learner.transform.epsilonn`: unknown field `epsilonn`"),
        "{e}"
    );
    assert!(!out.exists());
    // A bad base point and a bad axis are named in the sweep file.
    let bad = write_inputs(
        &dir,
        "config = \"base.toml\"\nbase = { iterations = 3 }\n[[axes]]\ntype = \"grid\"\nvalues = { iterations = [1, 2] }\n",
    );
    let e = fails(&mut sweep_cmd(&bad, &out));
    assert!(e.contains("field `base`: no point has these values"), "{e}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_set_arguments_are_named_like_config_fields() {
    let dir = temp_dir("set");
    std::fs::write(dir.join("base.toml"), CONFIG).unwrap();
    let out = dir.join("out");
    let base = dir.join("base.toml");
    let e = fails(
        stps_run(&base, &out).args(["--set", "methods.gpstps.learner.transform.epsilonn=0.5"]),
    );
    assert!(
        e.contains("field `methods[0].learner.transform.epsilonn`: unknown field `epsilonn`, expected `epsilon`")
            && e.contains("(set by `--set methods.gpstps.learner.transform.epsilonn=0.5`)"),
        "{e}"
    );
    let e = fails(stps_run(&base, &out).args(["--set", "methods.gpstsp.learner.replay_batches=2"]));
    assert!(e.contains("did you mean `gpstps`?"), "{e}");
    let e = fails(stps_run(&base, &out).args(["--set", "iterations"]));
    assert!(e.contains("expected KEY=VALUE"), "{e}");
    let e = fails(stps_run(&base, &out).args(["--set", "eval_episodes=0"]));
    assert!(
        e.contains("field `eval_episodes`: must be at least 1 (set by"),
        "{e}"
    );
    assert!(!out.exists());
    // `stps slurm` writes the config as changed for its shards.
    succeeds(
        stps()
            .arg("slurm")
            .arg(&base)
            .args([
                "--shards",
                "2",
                "--set",
                "iterations=3",
                "--set",
                "env.setting=1",
            ])
            .arg("--out")
            .arg(&out),
    );
    let config = read(&out.join("slurm/config.toml"));
    assert!(
        config.contains("iterations = 3\n") && config.contains("setting = 1\n"),
        "{config}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_sweeps_are_valid() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/sweeps");
    for (file, points) in [
        ("crane-setting2-epsilon.toml", 18),
        ("crane-setting2-schedules.toml", 15),
        ("crane-setting2-replay.toml", 12),
    ] {
        let o = succeeds(stps().arg("sweep").arg(root.join(file)).arg("--dry-run"));
        let text = String::from_utf8(o.stdout).unwrap();
        assert!(
            text.contains(&format!(
                "{points} points, {} runs; every point's config is valid",
                points * 20
            )),
            "{file}: {text}"
        );
        assert_eq!(text.matches("(base)").count(), 1, "{text}");
    }
}

#[test]
fn pooled_points_share_a_row() {
    let dir = temp_dir("pool");
    let sweep = write_inputs(
        &dir,
        r#"
config = "base.toml"
pool = ["base_seed"]
base = { "methods.gpstps.learner.transform.epsilon" = 0.8 }
[[axes]]
type = "grid"
values = { "methods.gpstps.learner.transform.epsilon" = [0.5, 0.8] }
[[axes]]
type = "grid"
values = { base_seed = [0, 1] }
"#,
    );
    let out = dir.join("out");
    succeeds(&mut sweep_cmd(&sweep, &out));
    let rows = csv_rows(&read(&out.join("sweep.csv")));
    // 2 rows of 2 methods, each of both base seeds' 3 seeds.
    assert_eq!(rows.len(), 1 + 4, "{rows:?}");
    let col = |name: &str| rows[0].iter().position(|h| h == name).unwrap();
    assert!(!rows[0].contains(&"base_seed".to_string()));
    assert_eq!(rows[1][col("point")], "p00+p01");
    assert_eq!(rows[3][col("point")], "p02+p03");
    assert_eq!(rows[1][col("seeds")], "6");
    // The row's mean is over both folders' seeds.
    let greedy: Vec<f64> = ["p00", "p01"]
        .iter()
        .flat_map(|p| {
            csv_rows(&read(&out.join(p).join("eval.csv")))
                .into_iter()
                .filter(|r| r[0] == "gpstps" && r[2] == "greedy")
                .map(|r| r[3].parse::<f64>().unwrap())
                .collect::<Vec<_>>()
        })
        .collect();
    assert_eq!(greedy.len(), 6);
    let mean = greedy.iter().sum::<f64>() / 6.0;
    let table: f64 = rows[1][col("greedy_mean")].parse().unwrap();
    assert!(
        (mean - table).abs() < 1e-12 * mean.abs().max(1.0),
        "{mean} {table}"
    );
    let md = read(&out.join("sweep.md"));
    assert!(md.contains("base point p02+p03"), "{md}");
    assert!(
        md.contains("pools the points that differ only in `base_seed`"),
        "{md}"
    );
    // A pooled key that is not swept is named.
    let bad = write_inputs(
        &dir,
        "config = \"base.toml\"\npool = [\"seeds\"]\n[[axes]]\ntype = \"grid\"\nvalues = { iterations = [1] }\n",
    );
    let e = fails(&mut sweep_cmd(&bad, &dir.join("other")));
    assert!(
        e.contains("field `pool[0]`: `seeds` is not a swept key"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn slurm_scripts_of_a_sweep_run_its_shards_and_table() {
    let dir = temp_dir("slurm");
    let sweep = write_inputs(&dir, SWEEP);
    let whole = dir.join("whole");
    succeeds(&mut sweep_cmd(&sweep, &whole));
    let out = dir.join("cluster");
    succeeds(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "2", "--threads", "2"])
            .arg("--out")
            .arg(&out),
    );
    // The scripts run as Slurm would run them: each array task, then the merge job.
    let run = out.join("slurm/run.sbatch");
    for task in ["1", "2"] {
        succeeds(
            std::process::Command::new("bash")
                .arg(&run)
                .env("SLURM_ARRAY_TASK_ID", task),
        );
    }
    assert!(!out.join("sweep.csv").exists());
    succeeds(std::process::Command::new("bash").arg(out.join("slurm/merge.sbatch")));
    for (name, _, _) in POINTS {
        assert_same_results(&whole.join(name), &out.join(name));
    }
    assert_eq!(table_without_times(&whole), table_without_times(&out));
    // A sweep names its own settings.
    let e = fails(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "2", "--seeds", "3"])
            .arg("--out")
            .arg(&out),
    );
    assert!(e.contains("is a sweep file"), "{e}");
    let e = fails(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "7"])
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("point p00 has 6 runs, fewer than the shards"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `stps slurm SWEEP.toml` checks one shard's time before it writes a script, as for a config:
/// a sweep whose shards would each run for more than a day is refused unless `--yes`.
#[test]
fn slurm_refuses_a_sweep_whose_shards_would_take_days() {
    let dir = temp_dir("slurm-days");
    let huge = SWEEP.replace(
        "goal = 1.0",
        "goal = 1.0\nseeds = 100000\nset = [\"iterations=10000\"]",
    );
    let sweep = write_inputs(&dir, &huge);
    let out = dir.join("cluster");
    let e = fails(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "2"])
            .arg("--out")
            .arg(&out),
    );
    assert!(
        e.contains("4 points, 400000 runs in each shard") && e.contains("pass --yes"),
        "{e}"
    );
    assert!(!out.join("slurm/run.sbatch").exists());
    succeeds(
        stps()
            .arg("slurm")
            .arg(&sweep)
            .args(["--shards", "2", "--yes"])
            .arg("--out")
            .arg(&out),
    );
    assert!(read(&out.join("slurm/run.sbatch")).contains("--yes"));
    let _ = std::fs::remove_dir_all(&dir);
}
