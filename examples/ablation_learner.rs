//! The paper's learner against per-decision credit, on every task of the goals table: the
//! first method of each shipped config (its fixed durations left out), once with the
//! `variational` learner and once with `advantage` (each with the settings below, whichever
//! the config ships), the rest of the config unchanged.
//! Prints greedy and stochastic returns, seeds at the goal, decisions per episode and wall
//! time, then paired t-tests (same seeds) between the learners.
//!
//! `cargo run --release --example ablation_learner`
//! (`SEEDS=N` changes the seed count, `TASKS=pendulum,cartpole` picks tasks.)

use anyhow::{Context, Result};
use gpstps::analysis::paired_t_test;
use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use gpstps::core::stats::mean_std;
use std::sync::Arc;
use std::time::Instant;
use toml::Value;

struct Task {
    key: &'static str,
    label: &'static str,
    config: &'static str,
    /// Greedy return a seed must reach.
    goal: f64,
    /// Learning iterations (the goal's episode budget), if not the config's.
    iterations: Option<i64>,
    /// The advantage learner's discount per tick.
    gamma: f64,
    /// Extra settings of the variational learner (beside REPS 0.8 and one replayed batch).
    variational_extra: &'static str,
}

const TASKS: [Task; 5] = [
    Task {
        key: "pendulum",
        label: "Pendulum-v1",
        config: include_str!("../experiments/pendulum.toml"),
        goal: -400.0,
        iterations: None,
        gamma: 0.95,
        variational_extra: "group_by_start = true\n",
    },
    Task {
        key: "cartpole",
        label: "CartPole-v1",
        config: include_str!("../experiments/cartpole.toml"),
        goal: 500.0,
        iterations: None,
        gamma: 0.98,
        variational_extra: "",
    },
    Task {
        key: "cartpole-weak",
        label: "CartPole-v1, weak",
        config: include_str!("../experiments/cartpole-weak.toml"),
        goal: 475.0,
        iterations: None,
        gamma: 0.98,
        variational_extra: "",
    },
    Task {
        key: "mountaincar",
        label: "MountainCarContinuous-v0",
        config: include_str!("../experiments/mountaincar-continuous.toml"),
        goal: 90.0,
        iterations: None,
        gamma: 1.0,
        variational_extra: "",
    },
    Task {
        key: "crane-setting2",
        label: "crane setting 2",
        config: include_str!("../experiments/crane-setting2.toml"),
        goal: 1.44,
        iterations: None,
        gamma: 1.0,
        variational_extra: "",
    },
];

/// The config's first method alone, with `learner` as its learner.
fn variant(task: &Task, learner: Value, seeds: usize) -> Result<ExperimentConfig> {
    let mut value: Value = toml::from_str(task.config).context(task.key)?;
    let table = value.as_table_mut().context("a config is a table")?;
    table.remove("fixed_durations");
    if let Some(n) = task.iterations {
        table.insert("iterations".into(), Value::Integer(n));
    }
    let methods = table
        .get_mut("methods")
        .and_then(Value::as_array_mut)
        .context("the config has methods")?;
    methods.truncate(1);
    methods[0]
        .as_table_mut()
        .context("a method is a table")?
        .insert("learner".into(), learner);
    let mut cfg = ExperimentConfig::from_toml(&toml::to_string(&value)?)?;
    cfg.seeds = seeds;
    Ok(cfg)
}

fn variational(task: &Task) -> Value {
    toml::from_str(&format!(
        "type = \"variational\"\ntransform = {{ type = \"reps\", epsilon = 0.8 }}\nreplay_batches = 1\n{}",
        task.variational_extra
    ))
    .expect("a valid learner table")
}

fn advantage(task: &Task) -> Value {
    toml::from_str(&format!(
        "type = \"advantage\"\ngamma = {:?}\ntransform = {{ type = \"reps\", epsilon = 0.8 }}\nreplay_batches = 1\n",
        task.gamma
    ))
    .expect("a valid learner table")
}

fn main() -> Result<()> {
    gpstps::link_all();
    let seeds = std::env::var("SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let chosen: Option<Vec<String>> = std::env::var("TASKS")
        .ok()
        .map(|s| s.split(',').map(str::to_string).collect());
    println!("# Learners: episode returns (variational) against per-decision credit (advantage)\n");
    println!("{seeds} seeds, greedy and stochastic final returns (mean ± std over seeds).\n");
    println!("| task | learner | greedy | stochastic | seeds at goal | decisions per episode | wall time |");
    println!("|---|---|---:|---:|---:|---:|---:|");
    let mut tests = Vec::new();
    for task in TASKS
        .iter()
        .filter(|t| chosen.as_ref().is_none_or(|c| c.iter().any(|k| k == t.key)))
    {
        let mut greedy_by_learner = Vec::new();
        for (name, learner) in [
            ("variational", variational(task)),
            ("advantage", advantage(task)),
        ] {
            let cfg = variant(task, learner, seeds)?;
            let started = Instant::now();
            let results = run_experiment(&cfg, Arc::new(NoObserver))?;
            let seconds = started.elapsed().as_secs_f64();
            let greedy: Vec<f64> = results
                .runs
                .iter()
                .map(|r| r.eval_greedy.mean_return)
                .collect();
            let stochastic: Vec<f64> = results
                .runs
                .iter()
                .map(|r| r.eval_stochastic.mean_return)
                .collect();
            let decisions: Vec<f64> = results
                .runs
                .iter()
                .map(|r| r.eval_greedy.mean_decisions)
                .collect();
            let at_goal = greedy.iter().filter(|&&g| g >= task.goal).count();
            let (g, gs) = mean_std(&greedy);
            let (s, ss) = mean_std(&stochastic);
            let (d, ds) = mean_std(&decisions);
            println!(
                "| {} | {name} | {g:.3} ± {gs:.3} | {s:.3} ± {ss:.3} | {at_goal}/{} (>= {}) | {d:.1} ± {ds:.1} | {seconds:.0} s |",
                task.label,
                greedy.len(),
                task.goal
            );
            greedy_by_learner.push(greedy);
        }
        tests.push((
            task.label,
            paired_t_test(&greedy_by_learner[1], &greedy_by_learner[0]),
        ));
    }
    println!("\nPaired t-tests, greedy return, advantage minus variational (same seeds):\n");
    println!("| task | mean difference | t | df | p |");
    println!("|---|---:|---:|---:|---:|");
    for (label, t) in tests {
        match t {
            Some(t) => println!(
                "| {label} | {:+.3} | {:.2} | {:.0} | {:.2e} |",
                t.mean_diff, t.t, t.df, t.p_value
            ),
            None => println!("| {label} | (fewer than two paired seeds) | | | |"),
        }
    }
    Ok(())
}
