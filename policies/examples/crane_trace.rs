//! Trace the greedy return of GPSTPS at every iteration of a few seeds
//! (diagnostics for tuning the learner).
//!
//! `cargo run --release -p gpstps-policies --example crane_trace -- CONFIG [seeds]`

use gpstps_core::engine::{run_batch, BatchSpec, EpisodeMode};
use gpstps_core::episode::mean_return;
use gpstps_core::experiment::ExperimentConfig;
use gpstps_core::rng::purpose;
use gpstps_core::TaskInfo;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    gpstps_envs::link();
    gpstps_policies::link();
    let args: Vec<String> = std::env::args().collect();
    let cfg = ExperimentConfig::from_toml(&std::fs::read_to_string(&args[1])?)?;
    let seeds: usize = args.get(2).map(|s| s.parse()).transpose()?.unwrap_or(5);
    let task = cfg.task()?;
    for seed in 0..seeds {
        let m = &cfg.methods[0];
        let run_seed = cfg.run_seed(seed);
        let task = TaskInfo {
            seed: run_seed,
            ..task.clone()
        };
        let mut agent = cfg.build_agent(m, &task)?;
        let mut learner = cfg.build_learner(m, &task)?;
        let mut line = Vec::new();
        for it in 0..cfg.iterations {
            let spec = BatchSpec {
                seed: run_seed,
                iteration: it as u64,
                purpose: purpose::TRAIN,
                episodes: cfg.episodes_per_iteration,
                tau_max: 6,
                max_ticks: 1000,
                mode: EpisodeMode::Stochastic,
                episodes_per_start: cfg.episodes_per_start,
            };
            let batch = run_batch(cfg.env.as_ref(), &agent, &spec)?;
            learner.update(&mut agent, &batch, it)?;
            if it % 2 == 1 {
                let spec = BatchSpec {
                    seed: run_seed,
                    iteration: 999_999,
                    purpose: purpose::EVAL_GREEDY,
                    episodes: 300,
                    tau_max: 6,
                    max_ticks: 1000,
                    mode: EpisodeMode::Greedy,
                    episodes_per_start: 1,
                };
                line.push(format!(
                    "{:.2}",
                    mean_return(&run_batch(cfg.env.as_ref(), &agent, &spec)?)
                ));
            }
        }
        println!("seed {seed}: {}", line.join(" "));
    }
    Ok(())
}
