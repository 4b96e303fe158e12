//! Learn the methods of a `grid-beacon` config and print, per method and seed, the final
//! greedy and stochastic returns and the greedy policy at every integer beacon reading
//! (direction `N`/`E`/`S`/`W` and duration): the quick look used to tune
//! `experiments/grid-beacon.toml`.
//!
//! `cargo run --release --example grid_tune -- experiments/grid-beacon.toml [seeds] [method-prefix]`

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    gpstps::link_all();
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: grid_tune CONFIG [seeds] [method-prefix]")?;
    let mut cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(path)?)?;
    if let Some(s) = args.get(2) {
        cfg.seeds = s.parse()?;
    }
    if let Some(prefix) = args.get(3) {
        cfg.methods.retain(|m| m.name.starts_with(prefix.as_str()));
    }
    let start = std::time::Instant::now();
    let results = run_experiment(&cfg, Arc::new(NoObserver))?;
    println!("{:.1} s", start.elapsed().as_secs_f64());
    for f in &results.failures {
        println!("FAILED {} seed {}: {}", f.method, f.seed, f.error);
    }
    for m in &results.methods {
        let runs: Vec<_> = results.runs.iter().filter(|r| &r.method == m).collect();
        let greedy: Vec<f64> = runs.iter().map(|r| r.eval_greedy.mean_return).collect();
        for r in &runs {
            let policy: Vec<String> = (0..=24)
                .map(|d| {
                    let obs = [f64::from(d)];
                    let a = r.agent.action.mode(&obs).unwrap();
                    let dir = ["N", "E", "S", "W"][a.index().unwrap_or(0).min(3)];
                    format!("{d}{dir}{}", r.agent.duration.mode(&obs, &a).unwrap())
                })
                .collect();
            let curve: Vec<String> = r
                .curve
                .iter()
                .step_by(5)
                .map(|p| format!("{:.1}", p.mean_return))
                .collect();
            println!(
                "{m} seed {}: greedy {:.2} (std {:.1}) stochastic {:.2} | {} | curve {}",
                r.seed,
                r.eval_greedy.mean_return,
                r.eval_greedy.std_return,
                r.eval_stochastic.mean_return,
                policy.join(" "),
                curve.join(" ")
            );
        }
        let n = greedy.len() as f64;
        let mean = greedy.iter().sum::<f64>() / n;
        let sd =
            (greedy.iter().map(|g| (g - mean).powi(2)).sum::<f64>() / (n - 1.0).max(1.0)).sqrt();
        println!(
            "{m}: greedy {mean:.3} ± {sd:.3} over {} seeds",
            greedy.len()
        );
    }
    Ok(())
}
