//! End-to-end tests of the `stps` command line: configs in, results folders out.

mod common;
use common::{fails, read, stps, stps_run, succeeds};

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("cli", name)
}

const SMALL: &str = r#"
seeds = 2
iterations = 3
episodes_per_iteration = 8
eval_episodes = 10
tau_max = 6

[env]
type = "crane"
setting = 1

[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state" }
learner = { type = "variational" }

[[methods]]
name = "random"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn run_writes_the_results_layout() {
    let dir = temp_dir("layout");
    let cfg = write(&dir, "small.toml", SMALL);
    let out = dir.join("out");
    succeeds(stps_run(&cfg, &out).args(["--threads", "2"]));
    let curves = read(&out.join("curves.csv"));
    let mut lines = curves.lines();
    assert_eq!(
        lines.next(),
        Some("method,seed,iteration,episodes,mean_return,mean_decisions,mean_ticks")
    );
    assert_eq!(lines.count(), 2 * 2 * 3);
    assert!(curves.contains("gpstps,1,2,24,"));
    let eval = read(&out.join("eval.csv"));
    assert!(eval.starts_with(
        "method,seed,mode,mean_return,std_return,episodes,mean_decisions,std_decisions,mean_ticks\n"
    ));
    assert_eq!(eval.lines().count(), 1 + 2 * 2 * 2);
    assert!(eval.contains(",greedy,") && eval.contains(",stochastic,"));
    let policy = read(&out.join("policy.csv"));
    assert!(policy.starts_with("method,seed,state,p_action1,duration_mean,duration_std\n"));
    assert_eq!(policy.lines().count(), 1 + 2 * 2 * 81);
    for m in ["gpstps", "random"] {
        for s in 0..2 {
            let p = out.join("policies").join(format!("{m}-seed{s}.json"));
            let saved: gpstps::core::saved::SavedAgent =
                serde_json::from_str(&read(&p)).expect("a saved policy loads again");
            assert_eq!((saved.method.as_str(), saved.seed), (m, s));
            assert_eq!(saved.task.tau_max, 6);
            let run = out.join("runs").join(format!("{m}-seed{s}"));
            assert!(run.join("iter-00002.json").exists());
            assert!(run.join("result.json").exists());
            assert!(
                !run.join("checkpoint.json").exists(),
                "a finished run drops its checkpoint"
            );
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&read(&out.join("summary.json"))).unwrap();
    assert_eq!(summary["methods"][0]["method"], "gpstps");
    assert_eq!(summary["methods"][0]["runs"], 2);
    assert!(read(&out.join("summary.md")).contains("| gpstps | 2 |"));
    // The folder describes itself.
    let config = read(&out.join("config.toml"));
    assert!(config.contains("name = \"small\"") && config.contains("eval_episodes = 10"));
    let manifest: serde_json::Value =
        serde_json::from_str(&read(&out.join("manifest.json"))).unwrap();
    assert_eq!(manifest["complete"], true);
    assert_eq!(manifest["task"]["action_names"][1], "scatter");
    assert_eq!(manifest["runs"].as_array().unwrap().len(), 4);
    assert_eq!(manifest["runs"][0]["status"], "done");
    let inv = &manifest["invocations"][0];
    assert_eq!(inv["threads"], 2);
    assert!(
        inv["command"][1] == "run" && inv["hostname"].is_string() && inv["finished"].is_string()
    );
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let dir = temp_dir("threads");
    let cfg = write(&dir, "small.toml", SMALL);
    let run = |threads: &str| {
        let out = dir.join(format!("out{threads}"));
        succeeds(stps_run(&cfg, &out).args(["--threads", threads]));
        (
            read(&out.join("curves.csv")),
            read(&out.join("eval.csv")),
            read(&out.join("policy.csv")),
        )
    };
    assert_eq!(run("1"), run("2"));
}

#[test]
fn method_option_runs_only_the_named_methods_with_the_same_results() {
    let dir = temp_dir("method");
    let cfg = write(&dir, "small.toml", SMALL);
    let run = |out: &Path, extra: &[&str]| {
        let mut args = vec![
            "run",
            cfg.to_str().unwrap(),
            "--quiet",
            "--out",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let mut cmd = stps();
        cmd.args(&args);
        cmd
    };
    let all = dir.join("all");
    succeeds(&mut run(&all, &[]));
    let only = dir.join("only");
    succeeds(&mut run(&only, &["--method", "gpstps"]));
    let rows = |p: &Path, method: &str| -> Vec<String> {
        read(&p.join("eval.csv"))
            .lines()
            .filter(|l| l.starts_with(&format!("{method},")))
            .map(String::from)
            .collect()
    };
    assert_eq!(rows(&only, "gpstps"), rows(&all, "gpstps"));
    assert!(rows(&only, "random").is_empty());
    let err = fails(&mut run(&dir.join("bad"), &["--method", "gpstsp"]));
    assert!(
        err.contains("gpstsp") && err.contains("gpstps, random"),
        "{err}"
    );
}

#[test]
fn bad_fields_are_named() {
    let dir = temp_dir("bad");
    let cases = [
        (SMALL.replace("iterations = 3", "iterations = 3\nbogus = 1"), "bogus"),
        (SMALL.replace("setting = 1", "setting = 7"), "setting"),
        (SMALL.replace(r#"learner = { type = "variational" }"#, r#"learner = { type = "variational", transform = { type = "reps", epsilon = -1.0 } }"#), "epsilon"),
        (SMALL.replace(r#"action = { type = "gp_binary" }"#, r#"action = { type = "gp_binary", gp = { inducing_points = 0 } }"#), "inducing_points"),
        (SMALL.replace(r#"type = "gp_binary""#, r#"type = "gp_bianry""#), "gp_bianry"),
        (SMALL.replace("episodes_per_iteration = 8", "episodes_per_iteration = \"eight\""), "episodes_per_iteration"),
    ];
    for (i, (text, field)) in cases.iter().enumerate() {
        let cfg = write(&dir, &format!("bad{i}.toml"), text);
        let err = fails(stps().args([
            "run",
            cfg.to_str().unwrap(),
            "--quiet",
            "--out",
            dir.join("o").to_str().unwrap(),
        ]));
        assert!(
            err.contains(field),
            "case {i}: error does not name `{field}`: {err}"
        );
        assert!(!err.contains("panicked"), "case {i} panicked: {err}");
    }
    let err = fails(stps().args(["run", dir.join("missing.toml").to_str().unwrap()]));
    assert!(err.contains("missing.toml"), "{err}");
}

#[test]
fn gp_command_prints_bound_gradients_and_predictions() {
    let dir = temp_dir("gp");
    let json = r#"{
        "X": [[0.0], [1.0], [2.0], [3.5]], "y": [0.1, 0.9, 2.1, 2.9], "w": [1.0, 0.5, 2.0, 1.0],
        "Z": [[0.5], [2.5]], "kernel_variance": 1.3, "lengthscales": [1.1], "noise_variance": 0.2,
        "mean": 0.3, "jitter": 1e-6, "Xtest": [[1.5], [4.0]]
    }"#;
    let file = write(&dir, "gp.json", json);
    let output = succeeds(stps().args(["gp", file.to_str().unwrap()]));
    let v: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let direct = gpstps::policies::evaluate_json(json).unwrap();
    assert_eq!(v["bound"], direct["bound"]);
    assert!(v["bound"].as_f64().unwrap().is_finite());
    assert_eq!(v["grad"]["Z"].as_array().unwrap().len(), 2);
    assert_eq!(v["grad"]["lengthscales"].as_array().unwrap().len(), 1);
    for k in ["kernel_variance", "noise_variance", "mean"] {
        assert!(v["grad"][k].as_f64().unwrap().is_finite(), "{k}");
    }
    assert_eq!(v["predict"]["mean"].as_array().unwrap().len(), 2);
    assert_eq!(v["predict"]["var_f"].as_array().unwrap().len(), 2);
    let bad = write(
        &dir,
        "bad.json",
        &json.replace("\"w\": [1.0, 0.5, 2.0, 1.0]", "\"w\": [1.0, 0.5, 2.0]"),
    );
    assert!(fails(stps().args(["gp", bad.to_str().unwrap()])).contains('w'));
}

#[test]
fn shipped_configs_parse() {
    gpstps::link_all();
    for entry in
        std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments")).unwrap()
    {
        let p = entry.unwrap().path();
        if p.extension().is_some_and(|e| e == "toml") {
            let cfg =
                gpstps::cli::load_config(&p).unwrap_or_else(|e| panic!("{}: {e:#}", p.display()));
            // The canonical form (a results folder's config.toml) parses back to itself.
            let text = cfg.to_toml().unwrap();
            let again = gpstps::core::experiment::ExperimentConfig::from_toml(&text)
                .unwrap_or_else(|e| panic!("{}: canonical form: {e}\n{text}", p.display()));
            assert_eq!(again.to_toml().unwrap(), text, "{}", p.display());
        }
    }
}

/// `stps reproduce --quick --quiet --out OUT`.
fn reproduce_quick(out: &Path) -> std::process::Command {
    let mut cmd = stps();
    cmd.args(["reproduce", "--quick", "--quiet", "--out"])
        .arg(out);
    cmd
}

#[test]
fn reproduce_quick_writes_study_figures_and_report() {
    let dir = temp_dir("reproduce");
    let out = dir.join("paper-sim");
    // Killed during the GP pass of setting 1, the study resumes (its folders are
    // `stps run` folders: resumption itself is checked in tests/lifecycle.rs).
    let mut killed = reproduce_quick(&out)
        .env("GPSTPS_PAUSE_AT", "iteration:100")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    {
        use std::io::BufRead;
        let stderr = killed.stderr.take().unwrap();
        let line = std::io::BufReader::new(stderr)
            .lines()
            .map_while(Result::ok)
            .find(|l| l.contains("paused at"));
        assert!(line.is_some(), "reproduce did not reach its pause point");
        killed.kill().unwrap();
        killed.wait().unwrap();
    }
    assert!(!out.join("setting1").join("eval.csv").exists());
    succeeds(&mut reproduce_quick(&out));
    let methods = [
        "gpstps",
        "gpps-d1",
        "gpps-d6",
        "nn-stps-h10",
        "nn-stps-h100",
        "nn-stps-h300",
    ];
    for setting in ["setting1", "setting2"] {
        let d = out.join(setting);
        let curves = read(&d.join("curves.csv"));
        for m in methods {
            assert!(
                curves.contains(&format!("\n{m},2,7,")),
                "{setting}: {m} missing from curves.csv"
            );
        }
        for f in [
            "curves-fixed-duration",
            "curves-nn",
            "action-policy",
            "duration-policy",
        ] {
            for ext in ["png", "svg"] {
                let p = d.join("figures").join(format!("{f}.{ext}"));
                assert!(
                    std::fs::metadata(&p)
                        .map(|m| m.len() > 1000)
                        .unwrap_or(false),
                    "{}",
                    p.display()
                );
            }
        }
    }
    let report = read(&out.join("report.md"));
    for needle in [
        "Paired t-test",
        "gpps-d3",
        "nn-stps-h100",
        "setting1/figures/curves-nn.png",
        "Duration at s = 0 per seed",
    ] {
        assert!(report.contains(needle), "report lacks `{needle}`");
    }
    let timings: serde_json::Value =
        serde_json::from_str(&read(&out.join("timings.json"))).unwrap();
    assert_eq!(timings["quick"], true);
    // A finished study, run again, reuses every run.
    let eval = read(&out.join("setting2").join("eval.csv"));
    let started = std::time::Instant::now();
    succeeds(&mut reproduce_quick(&out));
    assert_eq!(read(&out.join("setting2").join("eval.csv")), eval);
    assert!(started.elapsed().as_secs() < 30, "the runs were redone");
    // plot and report redo the figures and the report without re-running anything.
    let figure = out
        .join("setting2")
        .join("figures")
        .join("duration-policy.png");
    std::fs::remove_file(&figure).unwrap();
    std::fs::remove_file(out.join("report.md")).unwrap();
    succeeds(stps().args(["plot", out.to_str().unwrap()]));
    assert!(figure.exists());
    succeeds(stps().args(["report", out.to_str().unwrap()]));
    assert!(read(&out.join("report.md")).contains("gpps-d3"));
    let e = fails(stps().args(["report", out.to_str().unwrap(), "--threshold", "1"]));
    assert!(e.contains("--threshold needs one results folder"), "{e}");
    fails(stps().args(["plot", dir.join("nothing").to_str().unwrap()]));
}

#[test]
fn envs_lists_registered_tasks() {
    let output = succeeds(stps().arg("envs"));
    let text = String::from_utf8_lossy(&output.stdout);
    let crane = text
        .lines()
        .find(|l| l.starts_with("  crane "))
        .expect("crane is listed");
    assert!(crane.contains("waste-crane"), "{crane}");
    assert!(text.lines().any(|l| l.starts_with("  counter ")));
    // Wrappers have no default settings: their line says what they do and what they need.
    let hold = text
        .lines()
        .find(|l| l.starts_with("  sample_and_hold "))
        .expect("sample_and_hold is listed");
    assert!(
        hold.contains("wrapper: a slow sensor") && hold.contains("settings: every"),
        "{hold}"
    );
    assert!(!text.contains("needs settings"), "{text}");
}

#[test]
fn rollout_replays_actions_from_a_state() {
    let dir = temp_dir("rollout");
    // Scatter from a weight of 2.5 for three one-tick segments: the bucket empties on the
    // third, which ends the episode (terminated) and pays R = r_tau * sum r_a.
    let actions = write(&dir, "actions.json", "[1, 1, 1, 1, 1]");
    let output = succeeds(stps().args([
        "rollout",
        "crane",
        "--init-state",
        "2.5,0",
        "--actions",
        actions.to_str().unwrap(),
    ]));
    let ticks: Vec<serde_json::Value> = String::from_utf8_lossy(&output.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(ticks.len(), 3, "stops at termination");
    let obs: Vec<f64> = ticks
        .iter()
        .map(|t| t["obs"][0].as_f64().unwrap())
        .collect();
    assert_eq!(obs, vec![1.5, 0.5, 0.0]);
    assert_eq!(ticks[2]["terminated"], true);
    assert_eq!(ticks[2]["truncated"], false);
    // r_a per one-tick scatter: min(s0, 1) - 1.5 |s0 - 1| for s0 = 2.5, 1.5, 0.5; u = 15 s.
    let sum_ra = (1.0 - 1.5 * 1.5) + (1.0 - 1.5 * 0.5) + (0.5 - 1.5 * 0.5);
    let r_tau = (-0.004f64 * (15.0f64 - 30.0).powi(2)).exp();
    assert!((ticks[2]["reward"].as_f64().unwrap() - r_tau * sum_ra).abs() < 1e-12);
    assert_eq!(ticks[0]["reward"], 0.0);
    let bad = write(&dir, "bad.json", "[0, 7]");
    let err = fails(stps().args(["rollout", "crane", "--actions", bad.to_str().unwrap()]));
    assert!(err.contains("action 1"), "{err}");
}

#[test]
fn readme_config_parses() {
    gpstps::link_all();
    let readme = read(&Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"));
    let block = readme
        .split("```toml\n")
        .skip(1)
        .filter_map(|b| b.split("```").next())
        .find(|b| b.contains("[[methods]]"))
        .expect("README has a TOML config");
    gpstps::core::experiment::ExperimentConfig::from_toml(block).unwrap();
}

#[test]
fn eval_names_the_agents_run_and_the_evaluation_seed() {
    let dir = temp_dir("eval-label");
    // Untrained uniform agents are all alike, so the agent of seed 2 evaluated with seed 7
    // must reproduce the row of seed 7, and only the label tells the agent's run apart.
    let cfg = write(
        &dir,
        "random.toml",
        r#"
seeds = 8
iterations = 1
episodes_per_iteration = 2
eval_episodes = 20
tau_max = 6

[env]
type = "crane"
setting = 1

[[methods]]
name = "random"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#,
    );
    let out = dir.join("out");
    succeeds(&mut stps_run(&cfg, &out));
    let row = |seed: usize| -> Vec<String> {
        read(&out.join("eval.csv"))
            .lines()
            .map(|l| l.split(',').map(str::to_string).collect::<Vec<_>>())
            .find(|f| f[0] == "random" && f[1] == seed.to_string() && f[2] == "stochastic")
            .unwrap_or_else(|| panic!("no eval.csv row for seed {seed}"))
    };
    assert_ne!(
        row(2)[3],
        row(7)[3],
        "seeds 2 and 7 draw different episodes"
    );
    let agent = out.join("policies/random-seed2.json");
    let agent = agent.to_str().unwrap();
    let args = ["eval", agent, "--seed", "7", "--mode", "stochastic"];
    let json = succeeds(stps().args(args).arg("--json"));
    let report: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    assert_eq!(report["agent_seed"], 2);
    assert_eq!(report["seed"], 7);
    let mean_return: f64 = row(7)[3].parse().unwrap();
    assert_eq!(
        report["mean_return"].as_f64().unwrap().to_bits(),
        mean_return.to_bits()
    );
    let text = succeeds(stps().args(args));
    let label = String::from_utf8_lossy(&text.stdout);
    let label = label.lines().next().unwrap_or_default();
    assert!(label.contains("(learned by random seed 2)"), "{label}");
    assert!(label.ends_with("episodes of evaluation seed 7"), "{label}");
    assert!(!label.contains("random seed 7"), "{label}");
}

#[test]
fn rollout_refuses_values_that_are_not_finite() {
    let dir = temp_dir("rollout-finite");
    let discrete = write(&dir, "discrete.json", "[0, 0, 0]");
    let continuous = write(&dir, "continuous.json", "[0.0, 0.0, 0.0]");
    // Pendulum's observation is (cos theta, sin theta, the clipped speed), always finite:
    // only its reward (minus the squared speed) can overflow.
    for (env, state, actions, field) in [
        ("CartPole-v1", "1e308,1e308,1e308,1e308", &discrete, "`obs["),
        (
            "Pendulum-v1",
            "1e308,1e308",
            &continuous,
            "`reward` is -inf",
        ),
        (
            "MountainCarContinuous-v0",
            "1e308,1e308",
            &continuous,
            "`obs[",
        ),
        ("Acrobot-v1", "1e308,1e308,1e308,1e308", &discrete, "`obs["),
    ] {
        let output = stps()
            .args(["rollout", env, "--init-state", state, "--actions"])
            .arg(actions)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&output.stderr);
        assert!(!output.status.success(), "{env}: {err}");
        assert!(
            err.contains(&format!("`{env}` at tick 0: {field}"))
                && err.contains("not a finite number"),
            "{env}: {err}"
        );
        assert!(output.stdout.is_empty(), "{env}: no tick printed");
    }
    // The same tasks from ordinary states still replay.
    let output = succeeds(
        stps()
            .args(["rollout", "CartPole-v1", "--init-state", "0,0,0.01,0"])
            .arg("--actions")
            .arg(&discrete),
    );
    assert_eq!(String::from_utf8_lossy(&output.stdout).lines().count(), 3);
}
