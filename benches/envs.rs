//! Step rate of every shipped environment, one thread: random actions drawn beforehand,
//! a reset at termination or after 200 steps (Gymnasium's side of `scripts/peers/` does the
//! same with `env.unwrapped`). The criterion throughput is steps per second.
//!
//! `cargo bench --bench envs`

mod common;

use common::Lcg;
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gpstps_core::{Action, ActionSpace, EnvSpec, TickContext};
use std::time::Duration;

/// Steps per measured iteration.
const STEPS: usize = 10_000;
/// Longest episode before a reset.
const EPISODE: usize = 200;

/// Every environment a config can name, with default settings.
pub const ENVS: [&str; 8] = [
    "CartPole-v1",
    "Pendulum-v1",
    "MountainCarContinuous-v0",
    "MountainCar-v0",
    "Acrobot-v1",
    "crane",
    "crane-bucket",
    "grid-beacon",
];

fn spec(name: &str) -> Box<dyn EnvSpec> {
    gpstps_envs::link();
    let text = if name == "crane" {
        r#"{"type": "crane", "setting": 1}"#.to_string()
    } else {
        format!(r#"{{"type": "{name}"}}"#)
    };
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn actions(space: &ActionSpace, n: usize, rng: &mut Lcg) -> Vec<Action> {
    (0..n)
        .map(|_| match space {
            ActionSpace::Discrete { n } => {
                Action::Discrete(((rng.next() * *n as f64) as usize).min(n - 1))
            }
            ActionSpace::Continuous { low, high } => Action::Continuous(
                low.iter()
                    .zip(high)
                    .map(|(&l, &h)| rng.uniform(l, h))
                    .collect(),
            ),
        })
        .collect()
}

fn step_rates(c: &mut Criterion) {
    let mut group = c.benchmark_group("env_steps");
    group.throughput(Throughput::Elements(STEPS as u64));
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(3));
    for name in ENVS {
        let mut env = spec(name).make().unwrap();
        let acts = actions(&env.action_space(), STEPS, &mut Lcg::new(3));
        let mut episode = 0u64;
        group.bench_function(name, |b| {
            b.iter(|| {
                env.reset(episode);
                let mut t = 0;
                for a in &acts {
                    let ctx = TickContext {
                        tick: t,
                        starts_segment: true,
                        remaining: 1,
                        segment_duration: 1,
                    };
                    let step = env.step(a, &ctx).unwrap();
                    t += 1;
                    if step.terminated || step.truncated || t >= EPISODE {
                        episode += 1;
                        env.reset(episode);
                        t = 0;
                    }
                }
            })
        });
    }
    group.finish();
}

criterion_group!(benches, step_rates);
criterion_main!(benches);
