//! Saved agents of every shipped policy type: a JSON round trip (serde alone, no
//! `prepare`) acts exactly as the learned agent, and `stps eval` reproduces each run's
//! `eval.csv` rows; bad files and mismatched tasks get clear errors.

mod common;
use common::{fails, stps, stps_run, succeeds};

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver, RunResult};
use gpstps::core::saved::SavedAgent;
use gpstps::core::{stream_rng, Agent};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Every policy type on the task it fits: crane (gp_binary, gp_duration, nn_action,
/// nn_duration, uniform_action, uniform_duration, fixed), grid (gp_categorical) and
/// MountainCarContinuous (gp_continuous, continuous nn_action); the grid run has a non-zero
/// base seed, which `stps eval` must derive its run seed from as `stps run` did.
const CRANE: &str = r#"
seeds = 2
iterations = 2
episodes_per_iteration = 8
eval_episodes = 12
tau_max = 6
fixed_durations = [3]
[env]
type = "crane"
setting = 1
[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "variational", replay_batches = 1 }
[[methods]]
name = "nn"
action = { type = "nn_action", hidden = 8, epochs = 3 }
duration = { type = "nn_duration", input = "state_action", hidden = 8, epochs = 3 }
learner = { type = "variational" }
[[methods]]
name = "random"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

const GRID: &str = r#"
seeds = 1
base_seed = 3
iterations = 2
episodes_per_iteration = 6
eval_episodes = 5
tau_max = 6
[env]
type = "grid-beacon"
[[methods]]
name = "gpstps"
action = { type = "gp_categorical", gp = { inducing_points = 6 } }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "variational" }
"#;

const CONTINUOUS: &str = r#"
seeds = 1
iterations = 2
episodes_per_iteration = 4
eval_episodes = 3
tau_max = 10
[env]
type = "MountainCarContinuous-v0"
[[methods]]
name = "gpstps"
action = { type = "gp_continuous", gp = { inducing_points = 6, noise_floor = 0.02 } }
duration = { type = "gp_duration", input = "state_action", prior_mean = 5.0 }
learner = { type = "variational" }
[[methods]]
name = "nn"
action = { type = "nn_action", hidden = 8, epochs = 3 }
duration = { type = "fixed", duration = 4 }
learner = { type = "variational" }
"#;

fn learned(config: &str) -> (ExperimentConfig, Vec<RunResult>) {
    gpstps::link_all();
    let cfg = ExperimentConfig::from_toml(config).unwrap();
    let results = run_experiment(&cfg, Arc::new(NoObserver)).unwrap();
    assert!(results.failures.is_empty(), "{:?}", results.failures);
    (cfg, results.runs)
}

/// The agents act identically at `observations`: modes, probabilities, duration
/// moments, and samples from equal streams.
fn assert_same_behaviour(a: &Agent, b: &Agent, observations: &[Vec<f64>]) {
    for (k, obs) in observations.iter().enumerate() {
        let (ma, mb) = (a.action.mode(obs).unwrap(), b.action.mode(obs).unwrap());
        assert_eq!(ma, mb, "mode at {obs:?}");
        assert_eq!(
            a.action.probabilities(obs).unwrap(),
            b.action.probabilities(obs).unwrap()
        );
        assert_eq!(
            a.duration.mean(obs, &ma).unwrap().to_bits(),
            b.duration.mean(obs, &mb).unwrap().to_bits()
        );
        assert_eq!(
            a.duration.std(obs, &ma).unwrap().to_bits(),
            b.duration.std(obs, &mb).unwrap().to_bits()
        );
        assert_eq!(
            a.duration.mode(obs, &ma).unwrap(),
            b.duration.mode(obs, &mb).unwrap()
        );
        let (mut ra, mut rb) = (stream_rng(k as u64, &[7]), stream_rng(k as u64, &[7]));
        for _ in 0..5 {
            let sa = a.action.sample(obs, &mut ra).unwrap();
            let sb = b.action.sample(obs, &mut rb).unwrap();
            assert_eq!(sa, sb);
            assert_eq!(
                a.duration.sample(obs, &sa, &mut ra).unwrap(),
                b.duration.sample(obs, &sb, &mut rb).unwrap()
            );
        }
    }
}

fn observations(dim: usize) -> Vec<Vec<f64>> {
    (0..15)
        .map(|i| (0..dim).map(|d| 0.37 * i as f64 - 0.9 * d as f64).collect())
        .collect()
}

#[test]
fn every_policy_type_round_trips_through_json() {
    let mut types = std::collections::BTreeSet::new();
    for (config, dim) in [(CRANE, 1), (GRID, 1), (CONTINUOUS, 2)] {
        let (cfg, runs) = learned(config);
        for r in runs {
            let saved = SavedAgent::new(&cfg, &r.method, r.seed, r.agent.clone()).unwrap();
            let json = serde_json::to_string_pretty(&saved).unwrap();
            let value: serde_json::Value = serde_json::from_str(&json).unwrap();
            types.insert(
                value["agent"]["action"]["type"]
                    .as_str()
                    .unwrap()
                    .to_string(),
            );
            types.insert(
                value["agent"]["duration"]["type"]
                    .as_str()
                    .unwrap()
                    .to_string(),
            );
            // serde alone: no prepare.
            let back: SavedAgent = serde_json::from_str(&json).unwrap();
            assert_same_behaviour(&r.agent, &back.agent, &observations(dim));
            // A fixpoint: writing the loaded agent gives the same file.
            assert_eq!(serde_json::to_string_pretty(&back).unwrap(), json);
        }
    }
    let expected = [
        "fixed",
        "gp_binary",
        "gp_categorical",
        "gp_continuous",
        "gp_duration",
        "nn_action",
        "nn_duration",
        "uniform_action",
        "uniform_duration",
    ];
    assert_eq!(types.into_iter().collect::<Vec<_>>(), expected);
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("saved", name)
}

fn eval_json(policy: &Path, args: &[&str]) -> serde_json::Value {
    let o = succeeds(stps().arg("eval").arg(policy).arg("--json").args(args));
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn stps_eval_reproduces_every_eval_row() {
    let dir = temp_dir("eval");
    let mut checked = 0;
    for (name, config) in [("crane", CRANE), ("grid", GRID), ("continuous", CONTINUOUS)] {
        let cfg = dir.join(format!("{name}.toml"));
        std::fs::write(&cfg, config).unwrap();
        let out = dir.join(name);
        succeeds(&mut stps_run(&cfg, &out));
        let text = std::fs::read_to_string(out.join("eval.csv")).unwrap();
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let (method, seed, mode) = (f[0], f[1], f[2]);
            let policy = out
                .join("policies")
                .join(format!("{method}-seed{seed}.json"));
            let got = eval_json(&policy, &["--mode", mode]);
            for (i, key) in [
                (3, "mean_return"),
                (4, "std_return"),
                (6, "mean_decisions"),
                (7, "std_decisions"),
                (8, "mean_ticks"),
            ] {
                let want: f64 = f[i].parse().unwrap();
                let have = got[key].as_f64().unwrap();
                assert_eq!(want.to_bits(), have.to_bits(), "{line}: {key} {have}");
            }
            assert_eq!(got["episodes"].as_u64().unwrap().to_string(), f[5]);
            // The same with the run's config and seed named explicitly.
            let explicit = eval_json(
                &policy,
                &[
                    "--mode",
                    mode,
                    "--env",
                    cfg.to_str().unwrap(),
                    "--seed",
                    seed,
                ],
            );
            assert_eq!(explicit["mean_return"], got["mean_return"]);
            checked += 1;
        }
    }
    assert_eq!(checked, 2 * (2 * 4 + 1 + 2));
    // Fewer episodes, another seed: it evaluates them.
    let crane_policy = dir.join("crane/policies/gpstps-seed0.json");
    let got = eval_json(&crane_policy, &["--episodes", "3", "--seed", "5"]);
    assert_eq!(got["episodes"], 3);
    assert_eq!(got["seed"], 5);
    let text = succeeds(stps().arg("eval").arg(&crane_policy));
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(
        text.contains("mean_return") && text.contains("mean_decisions"),
        "{text}"
    );
}

#[test]
fn bad_policy_files_and_mismatched_tasks_are_refused() {
    let dir = temp_dir("bad");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CRANE.replace("seeds = 2", "seeds = 1")).unwrap();
    let out = dir.join("out");
    succeeds(&mut stps_run(&cfg, &out));
    let good = out.join("policies/gpstps-seed0.json");
    let text = std::fs::read_to_string(&good).unwrap();
    let refused = |file: &Path, args: &[&str], expect: &str| {
        let err = fails(stps().arg("eval").arg(file).args(args));
        assert!(err.contains(expect), "expected `{expect}` in: {err}");
        assert!(!err.contains("panicked"), "{err}");
    };
    let corrupt = dir.join("corrupt.json");
    std::fs::write(&corrupt, &text[..text.len() / 2]).unwrap();
    refused(&corrupt, &[], "not a JSON file");
    let future = dir.join("future.json");
    std::fs::write(&future, text.replacen("\"format\": 3", "\"format\": 99", 1)).unwrap();
    refused(&future, &[], "format 99; this stps reads formats 2 to 3");
    // A file of the format before settings and learned state were apart: named as such.
    let old = dir.join("format1.json");
    std::fs::write(&old, text.replacen("\"format\": 3", "\"format\": 1", 1)).unwrap();
    refused(&old, &[], "a saved agent of format 1");
    // A format that is not a number is named as it is, not as missing.
    let quoted = dir.join("quoted.json");
    std::fs::write(
        &quoted,
        text.replacen("\"format\": 3", "\"format\": \"2\"", 1),
    )
    .unwrap();
    refused(&quoted, &[], "its `format` is \"2\", not a format number");
    let kernel = dir.join("kernel.json");
    std::fs::write(
        &kernel,
        r#"{"type": "se_ard", "variance": 1.0, "lengthscales": [1.0]}"#,
    )
    .unwrap();
    refused(&kernel, &[], "not a saved agent");
    let broken = dir.join("broken.json");
    std::fs::write(&broken, text.replacen("\"gp_binary\"", "\"gp_binery\"", 1)).unwrap();
    refused(&broken, &[], "gp_binery");
    refused(
        &good,
        &["--env", "CartPole-v1"],
        "observations of length 1, the task has 4",
    );
    let other = dir.join("tau.toml");
    std::fs::write(
        &other,
        CRANE
            .replace("tau_max = 6", "tau_max = 4")
            .replace("fixed_durations = [3]", ""),
    )
    .unwrap();
    refused(
        &good,
        &["--env", other.to_str().unwrap()],
        "tau_max 6, the task has tau_max 4",
    );
    refused(&good, &["--episodes", "0"], "at least 1");
}

/// A crane agent whose GP models are all configured (every kernel set), as the files of the
/// format before data-driven models were.
const CONFIGURED: &str = r#"
seeds = 1
iterations = 2
episodes_per_iteration = 6
eval_episodes = 5
tau_max = 6
[env]
type = "crane"
setting = 1
[[methods]]
name = "gpstps"
action = { type = "gp_binary", gp = { kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] } } }
duration = { type = "gp_duration", gp = { kernel = { type = "se_ard", variance = 1.0, lengthscales = [1.0] } } }
learner = { type = "variational" }
"#;

/// Removes every `key` of the objects in `value`, at any depth.
fn strip(value: &mut serde_json::Value, key: &str) -> usize {
    match value {
        serde_json::Value::Object(map) => {
            let mut removed = usize::from(map.remove(key).is_some());
            for v in map.values_mut() {
                removed += strip(v, key);
            }
            removed
        }
        serde_json::Value::Array(items) => items.iter_mut().map(|v| strip(v, key)).sum(),
        _ => 0,
    }
}

#[test]
fn saved_agents_of_the_previous_format_still_load_and_act_the_same() {
    let dir = temp_dir("format2");
    let cfg = dir.join("configured.toml");
    std::fs::write(&cfg, CONFIGURED).unwrap();
    let out = dir.join("out");
    succeeds(&mut stps_run(&cfg, &out));
    let current = out.join("policies/gpstps-seed0.json");
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&current).unwrap()).unwrap();
    assert_eq!(value["format"], 3);
    // Format 2 had neither the targets' scale nor a data-driven model's scales.
    assert_eq!(
        strip(&mut value, "scales"),
        0,
        "configured models have no scales"
    );
    assert_eq!(strip(&mut value, "target"), 2, "one per GP model");
    value["format"] = 2.into();
    let previous = dir.join("format2.json");
    std::fs::write(&previous, serde_json::to_string_pretty(&value).unwrap()).unwrap();
    for mode in ["greedy", "stochastic"] {
        let a = eval_json(&current, &["--mode", mode]);
        let b = eval_json(&previous, &["--mode", mode]);
        assert_eq!(a["mean_return"], b["mean_return"], "{mode}");
        assert_eq!(a["mean_decisions"], b["mean_decisions"], "{mode}");
    }
}
