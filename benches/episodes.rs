//! Whole self-triggered episodes with fitted GP policies (M = 20 for both the action and the
//! duration policy), one thread: Pendulum-v1 (`gp_continuous`, 200 ticks) and CartPole-v1
//! (`gp_binary`). The policies are fitted once, on 20 random episodes with unit weights.
//!
//! `cargo bench --bench episodes`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gpstps_core::episode::decision_data;
use gpstps_core::{
    run_episode, stream_rng, Agent, DurationSpec, EnvSpec, EpisodeMode, PolicySpec, TaskInfo,
};
use std::time::Duration;

const TAU_MAX: u32 = 4;

fn agent(task: &str, action: &str) -> (Box<dyn EnvSpec>, Agent) {
    gpstps_envs::link();
    gpstps_policies::link();
    let spec: Box<dyn EnvSpec> =
        serde_json::from_str(&format!(r#"{{"type": "{task}"}}"#)).expect("env spec");
    let action: Box<dyn PolicySpec> = toml::from_str(action).expect("action policy");
    let duration: Box<dyn DurationSpec> = toml::from_str(
        r#"type = "gp_duration"
input = "state"
prior_mean = 2.0
[gp]
inducing_points = 20
noise_floor = 0.2
kernel = { type = "se_ard", variance = 1.0, lengthscales = [1.0] }"#,
    )
    .expect("duration policy");
    let env = spec.make().expect("env");
    let task_info = TaskInfo {
        observation_dim: env.observation_dim(),
        action_space: env.action_space(),
        tau_max: TAU_MAX,
        seed: 0,
    };
    let mut agent = Agent {
        action: action.build(&task_info).expect("action policy"),
        duration: duration.build(&task_info).expect("duration policy"),
    };
    // Fit on random (prior) episodes.
    let mut rng = stream_rng(1, &[1]);
    let mut env = spec.make().expect("env");
    let episodes: Vec<_> = (0..20)
        .map(|i| {
            run_episode(
                env.as_mut(),
                &agent,
                TAU_MAX,
                10_000,
                EpisodeMode::Stochastic,
                &mut rng,
                i,
            )
            .expect("episode")
        })
        .collect();
    let refs: Vec<_> = episodes.iter().collect();
    let data = decision_data(&refs, &vec![1.0; refs.len()]);
    agent.action.fit(&data).expect("fit action");
    agent.duration.fit(&data).expect("fit duration");
    (spec, agent)
}

fn episodes(c: &mut Criterion) {
    let mut group = c.benchmark_group("episode");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(4));
    let cases = [
        (
            "Pendulum-v1",
            r#"type = "gp_continuous"
[gp]
inducing_points = 20
noise_variance = 2.0
noise_floor = 0.05
kernel = { type = "se_ard", variance = 4.0, lengthscales = [1.0] }"#,
        ),
        (
            "CartPole-v1",
            r#"type = "gp_binary"
prior_mean = 0.5
[gp]
inducing_points = 20
noise_variance = 0.25
kernel = { type = "se_ard", variance = 0.25, lengthscales = [1.0] }"#,
        ),
    ];
    for (task, action) in cases {
        let (spec, agent) = agent(task, action);
        let mut env = spec.make().expect("env");
        let mut rng = stream_rng(2, &[2]);
        // Ticks per episode, for the throughput.
        let probe = run_episode(
            env.as_mut(),
            &agent,
            TAU_MAX,
            10_000,
            EpisodeMode::Stochastic,
            &mut rng,
            0,
        )
        .expect("episode");
        group.throughput(Throughput::Elements(probe.ticks.len() as u64));
        let mut i = 0;
        group.bench_function(format!("{task}_M20"), |b| {
            b.iter(|| {
                i += 1;
                run_episode(
                    env.as_mut(),
                    &agent,
                    TAU_MAX,
                    10_000,
                    EpisodeMode::Stochastic,
                    &mut rng,
                    i,
                )
                .expect("episode")
            })
        });
    }
    group.finish();
}

criterion_group!(benches, episodes);
criterion_main!(benches);
