//! Random command lines against `stps run`, `eval` and `tradeoff`: huge counts,
//! non-finite and malformed numbers, thread counts far above the cores. Whatever the
//! arguments, `stps` exits with 0, 1 (a refusal or a failed run) or 2 (a usage error),
//! never with a panic (101), an abort (134) or a signal, and quickly; what it refuses as
//! too large for the machine or as a bad cost leaves no folder behind. (`tests/slurm.rs`
//! holds the same for `stps slurm`, with the scripts' shell lines.)
//!
//! Fixed seed, few cases: a few seconds of test time in CI.

mod common;
use common::{stps, succeeds, tiny_with, TINY};

use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

fn config() -> ProptestConfig {
    ProptestConfig {
        cases: 20,
        rng_seed: RngSeed::Fixed(0x6770_7374_7073),
        failure_persistence: None,
        ..ProptestConfig::default()
    }
}

/// A fresh folder for one case.
fn case_dir(suite: &str) -> PathBuf {
    static CASE: AtomicUsize = AtomicUsize::new(0);
    let n = CASE.fetch_add(1, Ordering::Relaxed);
    common::temp_dir_in("fuzz", &format!("{suite}-{n}"))
}

/// Runs `cmd`, requires a clean exit (0, 1 or 2, within a minute, no panic or failed
/// allocation on its standard error) and returns its output.
fn clean_exit(cmd: &mut Command) -> Result<Output, TestCaseError> {
    let started = Instant::now();
    let o = cmd
        .output()
        .map_err(|e| TestCaseError::fail(format!("{cmd:?}: {e}")))?;
    let err = String::from_utf8_lossy(&o.stderr);
    prop_assert!(
        matches!(o.status.code(), Some(0..=2)),
        "{cmd:?} exited with {:?}: {err}",
        o.status
    );
    prop_assert!(
        !err.contains("panicked") && !err.contains("memory allocation"),
        "{cmd:?}: {err}"
    );
    prop_assert!(
        started.elapsed() < Duration::from_secs(60),
        "{cmd:?} took {:?}",
        started.elapsed()
    );
    Ok(o)
}

/// A count as a user might write it in a config: mostly small or huge (so that most
/// configs reach the checks of their size), sometimes zero, negative, above what an
/// integer holds, a float, not finite or a string. No value between 10 and 10^12: those
/// could make a valid run that takes minutes.
fn count_text() -> impl Strategy<Value = String> {
    let pick =
        |values: &[&'static str]| prop::sample::select(values.to_vec()).prop_map(String::from);
    prop_oneof![
        4 => pick(&["1", "2", "3"]),
        3 => pick(&["1000000000000", "10000000000000000", "9223372036854775807", "18446744073709551615"]),
        1 => pick(&["0", "-1", "18446744073709551616", "1e12", "1.5", "nan", "inf", "\"3\""]),
    ]
}

/// A count as a user might type it on the command line (mostly valid, as [`count_text`]).
fn count_arg() -> impl Strategy<Value = String> {
    let pick =
        |values: &[&'static str]| prop::sample::select(values.to_vec()).prop_map(String::from);
    prop_oneof![
        3 => pick(&["1", "3"]),
        2 => pick(&["1000000000000", "18446744073709551615"]),
        1 => pick(&["0", "-1", "18446744073709551616", "1e3", "nan", "", " 2"]),
    ]
}

fn thread_arg() -> impl Strategy<Value = Option<String>> {
    let pick =
        |values: &[&'static str]| prop::sample::select(values.to_vec()).prop_map(String::from);
    prop::option::of(prop_oneof![
        3 => pick(&["1", "2", "100000", "18446744073709551615"]),
        1 => pick(&["0", "-1", "x"]),
    ])
}

/// A refusal for the machine (memory or time) writes nothing.
fn refused_for_the_machine(err: &str) -> bool {
    err.contains("of memory, more than this machine's") || err.contains("pass --yes")
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn run_with_random_counts_exits_cleanly(
        iterations in count_text(),
        episodes in count_text(),
        eval in count_text(),
        seeds in count_text(),
        seeds_flag in prop::option::of(count_arg()),
        threads in thread_arg(),
        yes in any::<bool>(),
    ) {
        let dir = case_dir("run");
        let cfg = dir.join("c.toml");
        let text = tiny_with(&[
            ("iterations", &iterations),
            ("episodes_per_iteration", &episodes),
            ("eval_episodes", &eval),
            ("seeds", &seeds),
        ]);
        std::fs::write(&cfg, text).unwrap();
        let out = dir.join("out");
        let mut cmd = stps();
        cmd.arg("run").arg(&cfg).arg("--out").arg(&out).arg("--quiet");
        if let Some(s) = &seeds_flag {
            cmd.arg(format!("--seeds={s}"));
        }
        if let Some(t) = &threads {
            cmd.arg(format!("--threads={t}"));
        }
        if yes {
            cmd.arg("--yes");
        }
        let o = clean_exit(&mut cmd)?;
        let err = String::from_utf8_lossy(&o.stderr);
        if refused_for_the_machine(&err) {
            prop_assert!(!out.exists(), "{err}");
        }
    }

    #[test]
    fn eval_with_random_counts_exits_cleanly(
        episodes in prop::option::of(count_arg()),
        origin_episodes in origin_count(),
        origin_ticks in origin_count(),
        threads in thread_arg(),
    ) {
        let dir = case_dir("eval");
        let mut agent: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(saved_agent()).unwrap()).unwrap();
        agent["origin"]["eval_episodes"] = origin_episodes;
        agent["origin"]["max_ticks"] = origin_ticks;
        let file = dir.join("agent.json");
        std::fs::write(&file, agent.to_string()).unwrap();
        let mut cmd = stps();
        cmd.arg("eval").arg(&file);
        if let Some(e) = &episodes {
            cmd.arg(format!("--episodes={e}"));
        }
        if let Some(t) = &threads {
            cmd.arg(format!("--threads={t}"));
        }
        clean_exit(&mut cmd)?;
    }

    #[test]
    fn tradeoff_with_random_costs_exits_cleanly(
        costs in prop::collection::vec(cost_text(), 1..=3),
    ) {
        let dir = case_dir("tradeoff");
        let cfg = dir.join("c.toml");
        std::fs::write(&cfg, TINY).unwrap();
        let out = dir.join("study");
        let joined = costs.join(",");
        let o = clean_exit(
            stps()
                .arg("tradeoff")
                .arg(&cfg)
                .arg(format!("--costs={joined}"))
                .arg("--out")
                .arg(&out)
                .arg("--quiet")
                .current_dir(&dir),
        )?;
        let valid = |c: &str| {
            c.parse::<f64>()
                .is_ok_and(|v| v.is_finite() && v > 0.0 && format!("cost-{v}").len() <= 255)
        };
        if !costs.iter().all(|c| valid(c)) {
            prop_assert!(!o.status.success(), "--costs={joined} was taken");
            prop_assert!(!out.exists(), "--costs={joined}: the refused study wrote its folder");
        }
    }
}

/// A value for a count of a saved agent's origin (JSON).
fn origin_count() -> impl Strategy<Value = serde_json::Value> {
    prop::sample::select(vec![
        serde_json::json!(0),
        serde_json::json!(1),
        serde_json::json!(3),
        serde_json::json!(1_000_000_000_000u64),
        serde_json::json!(u64::MAX),
        serde_json::json!(-1),
        serde_json::json!(1.5),
        serde_json::json!("3"),
        serde_json::Value::Null,
    ])
}

/// A decision cost as typed: valid, too long for a folder name, not finite, not positive,
/// not a number.
fn cost_text() -> impl Strategy<Value = String> {
    prop::sample::select(vec![
        "0.5", "1e308", "1e250", "1e-320", "inf", "-inf", "nan", "NaN", "-1", "0", "-0", "1e999",
        "0x10", "", "abc", "2", "-1e-300",
    ])
    .prop_map(String::from)
}

/// A saved agent of a tiny run, made once for every case.
fn saved_agent() -> &'static Path {
    static AGENT: OnceLock<PathBuf> = OnceLock::new();
    AGENT.get_or_init(|| {
        let dir = common::temp_dir_in("fuzz", "agent");
        let cfg = dir.join("tiny.toml");
        std::fs::write(&cfg, TINY).unwrap();
        succeeds(&mut common::stps_run(&cfg, &dir.join("run")));
        dir.join("run/policies/random-seed0.json")
    })
}
