//! `stps tradeoff`: the config as it is and its self-triggered methods under a decision cost,
//! one table and figure of task return against decisions; the cost is added back exactly
//! (checked against an evaluation of the priced agent on the task without the cost), and a
//! finished study re-run does nothing new.

mod common;
use common::{fails, read, stps, succeeds};

use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir_in("tradeoff", name)
}

const CONFIG: &str = r#"
seeds = 2
iterations = 3
episodes_per_iteration = 10
eval_episodes = 12
tau_max = 6
fixed_durations = [1, 3]

[env]
type = "crane"
setting = 2

[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "variational" }

[[methods]]
name = "gpstps-advantage"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action" }
learner = { type = "advantage", gamma = 0.95, baseline = { inducing_points = 5 } }
"#;

/// The greedy row of `method` seed `seed` in `eval.csv`: (mean return, mean decisions).
fn greedy_row(dir: &Path, method: &str, seed: u64) -> (f64, f64) {
    let text = read(&dir.join("eval.csv"));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells[col("method")] == method
            && cells[col("seed")] == seed.to_string()
            && cells[col("mode")] == "greedy"
        {
            return (
                cells[col("mean_return")].parse().unwrap(),
                cells[col("mean_decisions")].parse().unwrap(),
            );
        }
    }
    panic!(
        "no greedy row for {method} seed {seed} in {}",
        dir.display()
    );
}

#[test]
fn tradeoff_prices_decisions_and_adds_the_cost_back() {
    let dir = temp_dir("study");
    let cfg = dir.join("crane.toml");
    std::fs::write(&cfg, CONFIG).unwrap();
    let out = dir.join("study");
    let run = || {
        succeeds(
            stps()
                .args([
                    "tradeoff",
                    cfg.to_str().unwrap(),
                    "--costs",
                    "0.05",
                    "--quiet",
                ])
                .arg("--out")
                .arg(&out),
        )
    };
    run();

    // The priced folder runs the self-triggered methods only, inside the wrapper.
    let priced = out.join("cost-0.05");
    let priced_cfg = read(&priced.join("config.toml"));
    assert!(priced_cfg.contains("decision_cost"), "{priced_cfg}");
    assert!(!priced_cfg.contains("gpps-d"), "{priced_cfg}");
    let table = read(&out.join("tradeoff.md"));
    for row in [
        "| gpps-d1 | 0 | 2 |",
        "| gpps-d3 | 0 | 2 |",
        "| gpstps | 0 | 2 |",
        "| gpstps-advantage | 0 | 2 |",
        "| gpstps | 0.05 | 2 |",
        "| gpstps-advantage | 0.05 | 2 |",
    ] {
        assert!(table.contains(row), "missing {row:?} in\n{table}");
    }
    for f in ["tradeoff.csv", "tradeoff.png", "tradeoff.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }

    // R_task = R_cost + c * decisions: the priced agent evaluated on the task without the
    // cost (same seeds, so the same episodes) gives the corrected return.
    let (priced_return, decisions) = greedy_row(&priced, "gpstps", 1);
    assert!(decisions > 0.0);
    let o = succeeds(
        stps()
            .arg("eval")
            .arg(priced.join("policies/gpstps-seed1.json"))
            .args(["--env", cfg.to_str().unwrap(), "--mode", "greedy", "--json"]),
    );
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let task_return = report["mean_return"].as_f64().unwrap();
    assert_eq!(report["mean_decisions"].as_f64().unwrap(), decisions);
    let corrected = priced_return + 0.05 * decisions;
    assert!(
        (task_return - corrected).abs() <= 1e-9 * task_return.abs().max(1.0),
        "task return {task_return}, corrected {corrected}"
    );
    let csv = read(&out.join("tradeoff.csv"));
    let row = format!("gpstps,0.05,1,{decisions},{corrected}");
    assert!(csv.contains(&row), "missing {row} in\n{csv}");

    // Finished: a second invocation runs nothing and writes the same table.
    let before = read(&out.join("tradeoff.csv"));
    run();
    assert_eq!(read(&out.join("tradeoff.csv")), before);

    let err = fails(
        stps()
            .args(["tradeoff", cfg.to_str().unwrap(), "--costs=-1", "--quiet"])
            .arg("--out")
            .arg(dir.join("bad")),
    );
    assert!(err.contains("--costs: -1"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}
