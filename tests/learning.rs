//! Learning regression: GPSTPS on the paper's crane with the shipped configs.
//!
//! This runs the acceptance measurement itself (10 seeds, 1,000 episodes per seed,
//! greedy final policies on fresh episodes). The bars are set a little below the
//! figures measured (setting 1: 10 of 10 seeds at 80% of the 2.1 reference; setting 2:
//! 8 or 9 of 10 at 80% of 1.6, depending on last-bit rounding of the gradients; see
//! BENCHMARKS.md), so that a regression fails CI while a last-bit floating-point difference
//! on another CPU does not.

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver, RunResult};
use std::path::Path;
use std::sync::Arc;

fn learn(config: &str) -> Vec<RunResult> {
    gpstps::link_all();
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join(config);
    let cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(cfg.seeds, 10);
    assert!(cfg.iterations * cfg.episodes_per_iteration <= 1000);
    let results = run_experiment(&cfg, Arc::new(NoObserver)).unwrap();
    assert!(results.failures.is_empty(), "{:?}", results.failures);
    results
        .runs
        .into_iter()
        .filter(|r| r.method == "gpstps")
        .collect()
}

fn grasp_duration_at_zero(r: &RunResult) -> u32 {
    let a = r.agent.action.mode(&[0.0]).unwrap();
    assert_eq!(
        a.index(),
        Some(0),
        "seed {}: the greedy action at s = 0 is grasp",
        r.seed
    );
    r.agent.duration.mode(&[0.0], &a).unwrap()
}

fn check(config: &str, reference: f64, min_seeds: usize, grasp: std::ops::RangeInclusive<f64>) {
    let runs = learn(config);
    assert_eq!(runs.len(), 10);
    let greedy: Vec<f64> = runs.iter().map(|r| r.eval_greedy.mean_return).collect();
    let good = greedy.iter().filter(|&&g| g >= 0.8 * reference).count();
    assert!(
        good >= min_seeds,
        "{config}: {good}/10 seeds at 80% of {reference}: {greedy:?}"
    );
    let durations: Vec<u32> = runs.iter().map(grasp_duration_at_zero).collect();
    let mean = durations.iter().sum::<u32>() as f64 / durations.len() as f64;
    assert!(
        grasp.contains(&mean),
        "{config}: mean grasp duration at s = 0 is {mean} ({durations:?})"
    );
    // The scatter duration rises with the weight (docs/tasks.md: it tracks the state): in every
    // seed, and by most of a tick from s = 2.5 to 4.5 on average over seeds.
    let rises: Vec<f64> = runs
        .iter()
        .map(|r| {
            let at = |s: f64| {
                r.agent
                    .duration
                    .mean(&[s], &r.agent.action.mode(&[s]).unwrap())
                    .unwrap()
            };
            at(4.5) - at(2.5)
        })
        .collect();
    let mean_rise = rises.iter().sum::<f64>() / rises.len() as f64;
    eprintln!("{config}: scatter-duration rises from s = 2.5 to 4.5 per seed {rises:.2?}");
    assert!(
        rises.iter().all(|&d| d > 0.3) && mean_rise > 0.8,
        "{config}: scatter duration does not track the state, rises from s = 2.5 to 4.5 {rises:?}"
    );
}

#[test]
fn crane_setting1_learns() {
    check("crane-setting1.toml", 2.1, 8, 1.0..=2.0);
}

#[test]
fn crane_setting2_learns() {
    check("crane-setting2.toml", 1.6, 7, 1.3..=3.0);
}
