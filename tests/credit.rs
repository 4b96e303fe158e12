//! Learning regression of the per-decision credit learner (`advantage`): the shipped
//! MountainCarContinuous config's GPSTPS (1,000 episodes per seed) reaches the goal in every
//! seed of a few. BENCHMARKS.md has the 10-seed figures (10 / 10 at 98.6 ± 0.3).

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use std::path::Path;
use std::sync::Arc;

#[test]
fn advantage_learner_drives_the_mountain_car_to_the_goal() {
    gpstps::link_all();
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("experiments/mountaincar-continuous.toml");
    let mut cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(cfg.iterations * cfg.episodes_per_iteration, 1000);
    cfg.methods.truncate(1);
    assert_eq!(cfg.methods[0].name, "gpstps");
    let learner = serde_json::to_value(&cfg.methods[0].learner).unwrap();
    assert_eq!(learner["type"], "advantage");
    cfg.seeds = 4;
    let results = run_experiment(&cfg, Arc::new(NoObserver)).unwrap();
    assert!(results.failures.is_empty(), "{:?}", results.failures);
    let greedy: Vec<f64> = results
        .runs
        .iter()
        .map(|r| r.eval_greedy.mean_return)
        .collect();
    assert_eq!(greedy.len(), 4);
    assert!(
        greedy.iter().all(|&g| g >= 90.0),
        "greedy returns {greedy:?}, goal 90"
    );
    for r in &results.runs {
        assert!(r.fits.value_fitted > 0, "the value function was fitted");
        assert_eq!(r.fits.fell_back(), 0, "{:?}", r.fallbacks);
    }
}
