//! A new environment written outside the workspace's crates, against the public API
//! only, learned by GPSTPS under the engine: what a researcher adding a task does.
//!
//! The task: a cart on a line must stop inside a window around 0 it cannot see; it
//! observes only a coarse, noisy sign of its position. Action 0 pushes left, 1 right,
//! one unit a tick; holding a push is cheap, deciding costs a little.
//!
//! `cargo run --release --example custom_env`

use gpstps::core::experiment::{run_experiment, ExperimentConfig, NoObserver};
use gpstps::core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Settings of the task (the `[env]` table of a config).
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct WindowTask {
    /// Half-width of the target window.
    #[serde(default = "one")]
    half_width: f64,
    /// Tick limit.
    #[serde(default = "forty")]
    max_ticks: usize,
}

fn one() -> f64 {
    1.0
}
fn forty() -> usize {
    40
}

struct Window {
    half_width: f64,
    max_ticks: usize,
    position: f64,
    ticks: usize,
    rng: rand::rngs::StdRng,
}

impl Window {
    fn observe(&mut self) -> Vec<f64> {
        // A weak sensor: the sign of the position, flipped one time in ten.
        let sign = if self.position > 0.0 { 1.0 } else { -1.0 };
        vec![if self.rng.random::<f64>() < 0.1 {
            -sign
        } else {
            sign
        }]
    }
}

impl Environment for Window {
    fn observation_dim(&self) -> usize {
        1
    }
    fn action_space(&self) -> ActionSpace {
        ActionSpace::Discrete { n: 2 }
    }
    fn reset(&mut self, seed: u64) -> Vec<f64> {
        self.rng = rand::rngs::StdRng::seed_from_u64(seed);
        self.position = if self.rng.random::<bool>() { 6.0 } else { -6.0 };
        self.ticks = 0;
        self.observe()
    }
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError> {
        let push = match action.index() {
            Some(0) => -1.0,
            Some(1) => 1.0,
            _ => {
                return Err(EnvError::BadAction {
                    action: action.to_string(),
                    message: "expected 0 or 1".into(),
                })
            }
        };
        self.position += push;
        self.ticks += 1;
        let inside = self.position.abs() <= self.half_width;
        let reward =
            -0.1 - if ctx.starts_segment { 0.2 } else { 0.0 } + if inside { 5.0 } else { 0.0 };
        Ok(Step {
            observation: self.observe(),
            reward,
            terminated: inside,
            truncated: !inside && self.ticks >= self.max_ticks,
        })
    }
}

#[typetag::serde(name = "window-example")]
impl EnvSpec for WindowTask {
    fn make(&self) -> Result<Box<dyn Environment>, EnvError> {
        if self.half_width.is_nan() || self.half_width <= 0.0 {
            return Err(EnvError::BadConfig {
                field: "half_width".into(),
                message: "must be positive".into(),
            });
        }
        Ok(Box::new(Window {
            half_width: self.half_width,
            max_ticks: self.max_ticks,
            position: 0.0,
            ticks: 0,
            rng: rand::rngs::StdRng::seed_from_u64(0),
        }))
    }
    fn describe(&self) -> String {
        format!(
            "window example: stop within {} of an unseen target",
            self.half_width
        )
    }
}

const CONFIG: &str = r#"
seeds = 4
iterations = 15
episodes_per_iteration = 20
eval_episodes = 100
tau_max = 8

[env]
type = "window-example"

[[methods]]
name = "gpstps"
action = { type = "gp_binary" }
duration = { type = "gp_duration", input = "state_action", prior_mean = 4.5, gp = { noise_floor = 0.3, noise_variance = 3.0 } }
learner = { type = "variational", transform = { type = "reps", epsilon = 0.8 }, replay_batches = 1 }

[[methods]]
name = "random"
action = { type = "uniform_action" }
duration = { type = "uniform_duration" }
learner = { type = "none" }
"#;

fn main() -> anyhow::Result<()> {
    gpstps::link_all();
    let cfg = ExperimentConfig::from_toml(CONFIG)?;
    let results = run_experiment(&cfg, Arc::new(NoObserver))?;
    println!("| method | seed | first batch | last batch | greedy |\n|---|---|---|---|---|");
    for r in &results.runs {
        println!(
            "| {} | {} | {:.2} | {:.2} | {:.2} |",
            r.method,
            r.seed,
            r.curve.first().map(|p| p.mean_return).unwrap_or(f64::NAN),
            r.curve.last().map(|p| p.mean_return).unwrap_or(f64::NAN),
            r.eval_greedy.mean_return
        );
    }
    Ok(())
}
