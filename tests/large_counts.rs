//! Valid but huge counts on the command line: a run, an evaluation or a shard count that
//! cannot finish is refused up front with its estimate (nothing allocated for the count,
//! nothing written), one that would only take long goes ahead with `--yes`, thread counts
//! far above the cores are cut, and a config value TOML cannot hold is refused naming it.

mod common;
use common::{read, stps, stps_run, succeeds, tiny_with, TINY};

use gpstps::core::engine::{run_batch, run_batch_chunks, BatchSpec, EpisodeMode, BATCH_CHUNK};
use gpstps::core::experiment::{evaluate, EvalSpec, Evaluation, ExperimentConfig};
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("counts", name)
}

fn config(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// Requires `cmd` to exit with status 1 (a refusal, not an abort, a panic or a signal)
/// and returns its standard error.
fn refused(cmd: &mut std::process::Command) -> String {
    let o: Output = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{cmd:?}: {err}");
    assert!(err.starts_with("error: "), "{err}");
    err
}

#[test]
fn huge_counts_in_a_config_are_refused_with_the_memory_they_need() {
    let dir = temp_dir("config");
    for (key, value) in [
        ("iterations", "1000000000000"),
        ("seeds", "1000000000000"),
        ("episodes_per_iteration", "10000000000"),
        ("eval_episodes", "1000000000000"),
    ] {
        let cfg = config(&dir, &format!("{key}.toml"), &tiny_with(&[(key, value)]));
        let out = dir.join(format!("out-{key}"));
        let err = refused(&mut stps_run(&cfg, &out));
        assert!(
            err.contains("of memory, more than this machine's")
                && err.contains("lower seeds, iterations, episodes_per_iteration or eval_episodes"),
            "{key}: {err}"
        );
        // `--yes` does not run what cannot fit.
        let err = refused(stps_run(&cfg, &out).arg("--yes"));
        assert!(err.contains("of memory"), "{key}: {err}");
        assert!(
            !out.exists(),
            "{key}: a refused run wrote {}",
            out.display()
        );
    }
    // The same through --seeds.
    let cfg = config(&dir, "tiny.toml", TINY);
    let out = dir.join("out-seeds-flag");
    let err = refused(stps_run(&cfg, &out).args(["--seeds", "1000000000000"]));
    assert!(
        err.contains("1000000000000 runs") && err.contains("of memory"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn a_run_that_only_takes_long_needs_yes() {
    let dir = temp_dir("yes");
    // 10^11 episodes, 10^7 checkpoints; well under a gigabyte of memory.
    let text = tiny_with(&[("iterations", "10000000")]).replace(
        "episodes_per_iteration = 3",
        "episodes_per_iteration = 10000",
    );
    let cfg = config(&dir, "long.toml", &text);
    let out = dir.join("out");
    let err = refused(&mut stps_run(&cfg, &out));
    assert!(
        err.contains("take at least")
            && err.contains("more than the 24 hours")
            && err.contains("pass --yes"),
        "{err}"
    );
    assert!(!out.exists());

    // With --yes it starts: stopped once its first iteration is checkpointed.
    let mut child = stps_run(&cfg, &out)
        .args(["--yes", "--threads", "1"])
        .env("GPSTPS_PAUSE_AT", "iteration:2")
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let paused = stderr
        .lines()
        .map_while(Result::ok)
        .any(|l| l.contains("gpstps: paused at iteration 2"));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        paused,
        "the run with --yes did not reach its second iteration"
    );
    assert!(out.join("runs/random-seed0/checkpoint.json").exists());
}

#[test]
fn shard_counts_above_the_runs_are_refused() {
    let dir = temp_dir("shards");
    let cfg = config(&dir, "tiny.toml", TINY);
    let out = dir.join("out");
    for shard in ["1/1000000000000", "1/2", "2/2"] {
        let err = refused(stps_run(&cfg, &out).args(["--shard", shard]));
        assert!(err.contains("shards for 1 run"), "{shard}: {err}");
    }
    assert!(!out.exists());
    succeeds(stps_run(&cfg, &out).args(["--shard", "1/1"]));
}

#[test]
fn thread_counts_far_above_the_cores_are_cut_with_a_message() {
    let dir = temp_dir("threads");
    let cfg = config(&dir, "tiny.toml", TINY);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let started = Instant::now();
    let o = succeeds(stps_run(&cfg, &dir.join("out")).args(["--threads", "100000"]));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!(
            "--threads 100000 is far above the {cores} cores here; using {}",
            4 * cores
        )),
        "{err}"
    );
    assert!(started.elapsed() < Duration::from_secs(60));
    let manifest = read(&dir.join("out/manifest.json"));
    assert!(
        manifest.contains(&format!("\"threads\": {}", 4 * cores)),
        "{manifest}"
    );
    // A count within the cap is taken as it is, without a message.
    let o = succeeds(stps_run(&cfg, &dir.join("out2")).args(["--threads", "2"]));
    assert!(!String::from_utf8_lossy(&o.stderr).contains("warning"));
}

#[test]
fn an_integer_toml_cannot_hold_is_refused_naming_its_field_before_anything_is_written() {
    let dir = temp_dir("u64");
    let text = TINY
        .replace("type = \"counter\"\ntruncate_after = 5", "type = \"crane\"\nsetting = 1")
        .replace(
            "action = { type = \"uniform_action\" }",
            "action = { type = \"gp_binary\", gp = { optimiser = { max_iters = 18446744073709551615 } } }",
        );
    let cfg = config(&dir, "max-iters.toml", &text);
    let out = dir.join("out");
    let err = refused(&mut stps_run(&cfg, &out));
    assert!(
        err.contains("field `methods[0].action.gp.optimiser.max_iters`")
            && err.contains("18446744073709551615 is above 9223372036854775807"),
        "{err}"
    );
    assert!(!out.exists(), "the refused run left {}", out.display());
    // The largest integer TOML holds is taken.
    let ok = text.replace("18446744073709551615", "9223372036854775807");
    let parsed = ExperimentConfig::from_toml(&ok).unwrap();
    assert!(parsed
        .to_toml()
        .unwrap()
        .contains("max_iters = 9223372036854775807"));
}

#[test]
fn eval_episodes_zero_is_refused_naming_the_field() {
    let dir = temp_dir("eval0");
    let cfg = config(&dir, "eval0.toml", &tiny_with(&[("eval_episodes", "0")]));
    let err = refused(&mut stps_run(&cfg, &dir.join("out")));
    assert!(
        err.contains("field `eval_episodes`: must be at least 1"),
        "{err}"
    );
}

/// A saved agent of a tiny run, and the folder it is in.
fn saved_agent(dir: &Path) -> PathBuf {
    let cfg = config(dir, "tiny.toml", TINY);
    succeeds(&mut stps_run(&cfg, &dir.join("run")));
    dir.join("run/policies/random-seed0.json")
}

/// A copy of the saved agent `from` with `origin.eval_episodes` set to `value`.
fn with_origin_episodes(from: &Path, to: &Path, value: serde_json::Value) -> PathBuf {
    let mut agent: serde_json::Value = serde_json::from_str(&read(from)).unwrap();
    agent["origin"]["eval_episodes"] = value;
    std::fs::write(to, serde_json::to_string(&agent).unwrap()).unwrap();
    to.to_path_buf()
}

#[test]
fn huge_evaluations_are_refused_up_front() {
    let dir = temp_dir("eval");
    let agent = saved_agent(&dir);
    let err = refused(
        stps()
            .arg("eval")
            .arg(&agent)
            .args(["--episodes", "1000000000000"]),
    );
    assert!(
        err.contains("--episodes: 1000000000000")
            && err.contains("of memory, more than this machine's")
            && err.contains("lower --episodes"),
        "{err}"
    );
    let big = with_origin_episodes(&agent, &dir.join("big.json"), 1_000_000_000_000u64.into());
    let err = refused(stps().arg("eval").arg(&big));
    assert!(
        err.contains("the agent's origin.eval_episodes: 1000000000000")
            && err.contains("of memory"),
        "{err}"
    );
    // An explicit --episodes evaluates it.
    succeeds(stps().arg("eval").arg(&big).args(["--episodes", "3"]));

    let zero = with_origin_episodes(&agent, &dir.join("zero.json"), 0.into());
    let err = refused(stps().arg("eval").arg(&zero));
    assert!(
        err.contains("`origin.eval_episodes` is 0; it must be at least 1"),
        "{err}"
    );
}

#[test]
fn evaluation_in_chunks_equals_the_evaluation_of_the_whole_batch() {
    gpstps::link_all();
    let cfg = ExperimentConfig::from_toml(TINY).unwrap();
    let task = cfg.task().unwrap();
    let agent = cfg.build_agent(&cfg.methods[0], &task).unwrap();
    // Two whole chunks and part of a third.
    let episodes = 2 * BATCH_CHUNK + 37;
    for mode in [EpisodeMode::Stochastic, EpisodeMode::Greedy] {
        let spec = EvalSpec {
            run_seed: 7,
            mode,
            episodes,
            tau_max: cfg.tau_max,
            max_ticks: cfg.max_ticks,
        };
        let chunked = evaluate(cfg.env.as_ref(), &agent, &spec).unwrap();
        let purpose = match mode {
            EpisodeMode::Stochastic => gpstps::core::rng::purpose::EVAL_STOCHASTIC,
            EpisodeMode::Greedy => gpstps::core::rng::purpose::EVAL_GREEDY,
        };
        let batch = BatchSpec {
            seed: 7,
            iteration: u64::MAX,
            purpose,
            episodes,
            tau_max: cfg.tau_max,
            max_ticks: cfg.max_ticks,
            mode,
            episodes_per_start: 1,
        };
        let whole = run_batch(cfg.env.as_ref(), &agent, &batch).unwrap();
        let expected = Evaluation::of(&whole);
        assert_eq!(chunked, expected, "{mode:?}");
        for (a, b) in [
            (chunked.mean_return, expected.mean_return),
            (chunked.std_return, expected.std_return),
            (chunked.mean_decisions, expected.mean_decisions),
            (chunked.std_decisions, expected.std_decisions),
            (chunked.mean_ticks, expected.mean_ticks),
        ] {
            assert_eq!(a.to_bits(), b.to_bits());
        }
        // The chunks come in order and hold at most BATCH_CHUNK episodes each.
        let mut sizes = Vec::new();
        let mut seeds = Vec::new();
        run_batch_chunks(cfg.env.as_ref(), &agent, &batch, |chunk| {
            sizes.push(chunk.len());
            seeds.extend(chunk.iter().map(|e| e.reset_seed));
        })
        .unwrap();
        assert_eq!(sizes, [BATCH_CHUNK, BATCH_CHUNK, 37]);
        let whole_seeds: Vec<u64> = whole.iter().map(|e| e.reset_seed).collect();
        assert_eq!(seeds, whole_seeds);
    }
}
