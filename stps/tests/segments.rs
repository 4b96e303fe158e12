//! `run_segment` against the engine: an episode driven segment by segment with the decisions
//! of an engine episode has that episode's ticks (the counter task echoes every tick context
//! it is given), return, flags and final observation; durations outside the range and starts
//! beyond the limit are refused.

use gpstps_core::engine::{run_episode, run_segment, EpisodeMode};
use gpstps_core::simple::{CounterTask, UniformActionSpec, UniformDurationSpec};
use gpstps_core::{
    stream_rng, Agent, DurationSpec, EngineError, EnvSpec, Episode, PolicySpec, TaskInfo,
};

fn counter(terminate_after: usize, truncate_after: usize) -> CounterTask {
    CounterTask {
        terminate_after,
        truncate_after,
        nan_at: None,
        fail_reset: false,
        actions: 3,
    }
}

fn random_agent(tau_max: u32) -> Agent {
    let task = TaskInfo {
        observation_dim: 5,
        action_space: gpstps_core::ActionSpace::Discrete { n: 3 },
        tau_max,
        seed: 0,
    };
    Agent {
        action: UniformActionSpec::default().build(&task).unwrap(),
        duration: UniformDurationSpec::default().build(&task).unwrap(),
    }
}

/// Replay `episode`'s decisions through `run_segment`.
fn replay(spec: &CounterTask, episode: &Episode, tau_max: u32, max_ticks: usize) -> Episode {
    let mut env = spec.make().unwrap();
    let mut observation = env.reset(episode.reset_seed);
    let mut replayed = Episode {
        ticks: Vec::new(),
        decisions: episode.decisions.clone(),
        episode_return: 0.0,
        terminated: false,
        truncated: false,
        final_observation: Vec::new(),
        reset_seed: episode.reset_seed,
    };
    for decision in &episode.decisions {
        assert_eq!(decision.tick, replayed.ticks.len());
        assert_eq!(decision.observation, observation);
        let segment = run_segment(
            env.as_mut(),
            observation,
            &decision.action,
            decision.duration,
            tau_max,
            decision.tick,
            max_ticks,
            7,
        )
        .unwrap();
        replayed.episode_return += segment.reward;
        replayed.ticks.extend(segment.ticks);
        replayed.terminated = segment.terminated;
        replayed.truncated = segment.truncated;
        observation = segment.observation;
    }
    replayed.final_observation = observation;
    replayed
}

#[test]
fn segments_replay_engine_episodes() {
    // Episodes that end by termination, by the task's truncation, by `max_ticks`, and
    // mid-segment in each case.
    for (terminate_after, truncate_after, max_ticks) in [
        (23, 0, 100),
        (0, 17, 100),
        (0, 0, 31),
        (40, 40, 40),
        (5, 0, 100),
    ] {
        let spec = counter(terminate_after, truncate_after);
        for tau_max in [1, 4] {
            let agent = random_agent(tau_max);
            for i in 0..20u64 {
                let mut env = spec.make().unwrap();
                let mut rng = stream_rng(11, &[i]);
                let episode = run_episode(
                    env.as_mut(),
                    &agent,
                    tau_max,
                    max_ticks,
                    EpisodeMode::Stochastic,
                    &mut rng,
                    0,
                )
                .unwrap();
                assert!(episode.terminated || episode.truncated);
                let replayed = replay(&spec, &episode, tau_max, max_ticks);
                assert_eq!(replayed, episode, "episode {i}, tau_max {tau_max}");
            }
        }
    }
}

#[test]
fn bad_segments_are_refused() {
    let spec = counter(0, 0);
    let mut env = spec.make().unwrap();
    let observation = env.reset(0);
    let action = gpstps_core::Action::Discrete(1);
    for duration in [0, 5] {
        let err = run_segment(
            env.as_mut(),
            observation.clone(),
            &action,
            duration,
            4,
            3,
            10,
            2,
        )
        .unwrap_err();
        assert!(
            matches!(
                err,
                EngineError::Policy {
                    episode: 2,
                    tick: 3,
                    ..
                }
            ),
            "{err}"
        );
        assert!(err.to_string().contains("outside 1..=4"), "{err}");
    }
    let err = run_segment(env.as_mut(), observation, &action, 2, 4, 10, 10, 2).unwrap_err();
    assert!(matches!(err, EngineError::Config(_)), "{err}");
}

/// A reset that fails (as a Python environment's raising) is the episode's error, at tick 0,
/// with the environment's message.
#[test]
fn a_failed_reset_is_the_episodes_error() {
    let spec = CounterTask {
        fail_reset: true,
        ..counter(0, 10)
    };
    let mut env = spec.make().unwrap();
    let agent = random_agent(3);
    let mut rng = stream_rng(1, &[2]);
    let error = run_episode(
        env.as_mut(),
        &agent,
        3,
        10,
        EpisodeMode::Stochastic,
        &mut rng,
        7,
    )
    .expect_err("the reset fails");
    match &error {
        EngineError::Env {
            episode: 7,
            tick: 0,
            source,
        } => assert!(
            source.to_string().contains("fails (fail_reset = true)"),
            "{source}"
        ),
        other => panic!("not the environment's error: {other:?}"),
    }
}
