//! Learn GPSTPS on a crane config and print per-seed greedy returns and the
//! learned durations: the quick look a researcher wants while tuning.
//!
//! `cargo run --release -p gpstps-policies --example crane_tune -- experiments/crane-setting1.toml [seeds]`

use gpstps_core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use std::sync::Arc;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    gpstps_envs::link();
    gpstps_policies::link();
    let args: Vec<String> = std::env::args().collect();
    let path = args.get(1).ok_or("usage: crane_tune CONFIG [seeds]")?;
    let mut cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(path)?)?;
    if let Some(s) = args.get(2) {
        cfg.seeds = s.parse()?;
    }
    let reference = if path.contains("setting2") { 1.6 } else { 2.1 };
    let start = std::time::Instant::now();
    let results = run_experiment(&cfg, Arc::new(NoObserver))?;
    let elapsed = start.elapsed().as_secs_f64();
    for f in &results.failures {
        println!("FAILED {} seed {}: {}", f.method, f.seed, f.error);
    }
    for m in &results.methods {
        let runs: Vec<_> = results.runs.iter().filter(|r| &r.method == m).collect();
        let mut ok = 0;
        for r in &runs {
            let tau0 = r
                .agent
                .duration
                .mode(&[0.0], &r.agent.action.mode(&[0.0]).unwrap())
                .unwrap();
            let g = r.eval_greedy.mean_return;
            if g >= 0.8 * reference {
                ok += 1;
            }
            let curve: Vec<String> = r
                .curve
                .iter()
                .step_by(5)
                .map(|p| format!("{:.2}", p.mean_return))
                .collect();
            let durations: Vec<String> = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
                .iter()
                .map(|&s| {
                    let a = r.agent.action.mode(&[s]).unwrap();
                    format!(
                        "{}{}",
                        if a.index() == Some(1) { "S" } else { "G" },
                        r.agent.duration.mode(&[s], &a).unwrap()
                    )
                })
                .collect();
            println!(
                "{m} seed {}: greedy {g:.3} stochastic {:.3} tau(0) {tau0} policy@0..5 {} curve {}",
                r.seed,
                r.eval_stochastic.mean_return,
                durations.join(" "),
                curve.join(" ")
            );
        }
        if let Ok(seed) = std::env::var("DETAIL").map(|v| v.parse::<usize>().unwrap_or(0)) {
            if let Some(r) = runs.iter().find(|r| r.seed == seed) {
                for row in r.policy.iter().step_by(2) {
                    println!(
                        "  s {:.1} P(scatter) {:.2} tau mean {:.2} std {:.2}",
                        row.state,
                        row.p_action1.unwrap_or(f64::NAN),
                        row.duration_mean,
                        row.duration_std
                    );
                }
                println!("  last report {:?}", r.last_report);
            }
        }
        println!(
            "{m}: {ok}/{} seeds at >= 80% of {reference} ({:.1} s)",
            runs.len(),
            elapsed
        );
    }
    Ok(())
}
