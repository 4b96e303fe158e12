//! Learning regression on the weakly observed grid maze: `experiments/grid-beacon.toml`,
//! reduced to what a test can afford.
//!
//! The full measurement (10 seeds, GPSTPS against every fixed duration 1..6, paired t-test;
//! BENCHMARKS.md, "Grid") takes about 10 minutes on two cores, and even 3 seeds of GPSTPS and one
//! fixed duration over a minute in the test profile. Here: the shipped config's schedule and
//! settings unchanged, seed 0 only, GPSTPS against the best fixed duration (`gpps-d4`,
//! 13.2 to 13.5 in the seeds of the full run, the other fixed durations at most 11.1, against
//! 15.8 to 16.5 for GPSTPS). The test fails if GPSTPS does not beat `gpps-d4` on the seed,
//! if its greedy return is not above 14.5 (above every fixed duration's best seed), or if its
//! greedy policy loses the structure the task rewards (the right direction in each corridor
//! and a hold that counts down to the first corner).

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver, RunResult};
use gpstps::core::Action;
use std::path::Path;
use std::sync::Arc;

const NORTH: usize = 0;
const EAST: usize = 1;
const SOUTH: usize = 2;

fn config() -> ExperimentConfig {
    gpstps::link_all();
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("experiments")
        .join("grid-beacon.toml");
    ExperimentConfig::from_toml(&std::fs::read_to_string(path).unwrap()).unwrap()
}

#[test]
fn the_config_compares_gpstps_with_every_fixed_duration_within_2000_episodes() {
    let cfg = config();
    assert_eq!(cfg.seeds, 10);
    assert!(cfg.iterations * cfg.episodes_per_iteration <= 2000);
    let names: Vec<&str> = cfg.methods.iter().map(|m| m.name.as_str()).collect();
    let mut want = vec!["gpstps".to_string()];
    want.extend((1..=cfg.tau_max).map(|d| format!("gpps-d{d}")));
    assert_eq!(names, want);
}

fn greedy(r: &RunResult, reading: f64) -> (usize, u32) {
    let obs = [reading];
    let a: Action = r.agent.action.mode(&obs).unwrap();
    (a.index().unwrap(), r.agent.duration.mode(&obs, &a).unwrap())
}

#[test]
fn gpstps_beats_the_best_fixed_duration_on_grid_beacon() {
    let mut cfg = config();
    cfg.seeds = 1;
    cfg.methods
        .retain(|m| m.name == "gpstps" || m.name == "gpps-d4");
    let results = run_experiment(&cfg, Arc::new(NoObserver)).unwrap();
    assert!(results.failures.is_empty(), "{:?}", results.failures);
    let runs = |method: &str| -> Vec<&RunResult> {
        let mut v: Vec<_> = results.runs.iter().filter(|r| r.method == method).collect();
        v.sort_by_key(|r| r.seed);
        v
    };
    let (learned, fixed) = (runs("gpstps"), runs("gpps-d4"));
    assert_eq!((learned.len(), fixed.len()), (1, 1));
    let g: Vec<f64> = learned.iter().map(|r| r.eval_greedy.mean_return).collect();
    let f: Vec<f64> = fixed.iter().map(|r| r.eval_greedy.mean_return).collect();
    for (a, b) in g.iter().zip(&f) {
        assert!(a > b, "gpstps {g:?} vs gpps-d4 {f:?}");
    }
    assert!(g.iter().all(|&r| r > 14.5), "gpstps greedy {g:?}");

    for r in &learned {
        let seed = r.seed;
        for d in 18..=23 {
            assert_eq!(greedy(r, f64::from(d)).0, SOUTH, "seed {seed}, reading {d}");
        }
        for d in [8, 9, 10, 11, 12, 15, 16] {
            assert_eq!(greedy(r, f64::from(d)).0, EAST, "seed {seed}, reading {d}");
        }
        for d in [4, 5] {
            assert_eq!(greedy(r, f64::from(d)).0, NORTH, "seed {seed}, reading {d}");
        }
        // In the first corridor the hold is the number of cells left to the corner.
        let holds: Vec<u32> = (17..=20).map(|d| greedy(r, f64::from(d)).1).collect();
        assert_eq!(
            holds,
            vec![1, 2, 3, 4],
            "seed {seed}: holds at readings 17..20"
        );
    }
}
