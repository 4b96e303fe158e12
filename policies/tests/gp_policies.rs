//! The GP policies against what they promise: learned mappings, sampling ranges,
//! prior behaviour before any fit, zero weights, save/load, config errors.

use gpstps_core::rng::stream_rng;
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, DurationSpec, Policy,
    PolicySpec, TaskInfo,
};
use gpstps_policies::{GpBinarySpec, GpContinuousSpec, GpDurationSpec};
use ndarray::Array2;

fn task(action_space: ActionSpace) -> TaskInfo {
    TaskInfo {
        observation_dim: 1,
        action_space,
        tau_max: 6,
        seed: 0,
    }
}

fn binary_task() -> TaskInfo {
    task(ActionSpace::Discrete { n: 2 })
}

/// Decisions on states 0..6: action 1 iff s > 2.5 with weight 3, the opposite choice with weight 0.2,
/// and duration round(s) + 1 (clipped) for the good rows.
fn data() -> DecisionData {
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut durations = Vec::new();
    let mut weights = Vec::new();
    for i in 0..61 {
        let s = i as f64 * 0.1;
        let good = usize::from(s > 2.5);
        for (a, w) in [(good, 3.0), (1 - good, 0.2)] {
            obs.push(s);
            actions.push(Action::Discrete(a));
            durations.push(if a == good {
                ((s.round() as u32) + 1).min(6)
            } else {
                6
            });
            weights.push(w);
        }
    }
    DecisionData {
        observations: Array2::from_shape_vec((obs.len(), 1), obs).unwrap(),
        actions,
        durations,
        weights,
        duration_draws: Vec::new(),
    }
}

#[test]
fn untrained_policies_follow_their_priors() {
    let a = GpBinarySpec::default().build(&binary_task()).unwrap();
    assert_eq!(a.probabilities(&[3.0]).unwrap(), Some(vec![0.5, 0.5]));
    let d = GpDurationSpec::default().build(&binary_task()).unwrap();
    assert_eq!(d.mean(&[1.0], &Action::Discrete(0)).unwrap(), 3.5);
    let mut rng = stream_rng(1, &[]);
    let mut seen = [0usize; 7];
    for _ in 0..2000 {
        let tau = d.sample(&[1.0], &Action::Discrete(0), &mut rng).unwrap();
        assert!((1..=6).contains(&tau));
        seen[tau as usize] += 1;
    }
    assert!(
        seen[1..].iter().all(|&c| c > 50),
        "the untrained policy explores every duration: {seen:?}"
    );
}

#[test]
fn binary_policy_learns_the_weighted_action() {
    let mut a = GpBinarySpec::default().build(&binary_task()).unwrap();
    let report = a.fit(&data()).unwrap();
    assert!(report.objective.is_some_and(f64::is_finite), "{report:?}");
    for (s, want) in [(0.5, 0), (1.5, 0), (3.5, 1), (5.5, 1)] {
        assert_eq!(
            a.mode(&[s]).unwrap(),
            Action::Discrete(want),
            "s = {s}: {:?}",
            a.probabilities(&[s]).unwrap()
        );
    }
    let p = a.probabilities(&[5.0]).unwrap().unwrap();
    assert!(p[1] > 0.8 && (p[0] + p[1] - 1.0).abs() < 1e-12);
    let mut rng = stream_rng(2, &[]);
    let ones = (0..1000)
        .filter(|_| a.sample(&[5.0], &mut rng).unwrap() == Action::Discrete(1))
        .count();
    assert!((ones as f64 / 1000.0 - p[1]).abs() < 0.05);
}

#[test]
fn duration_policy_learns_the_weighted_duration() {
    let mut d = GpDurationSpec::default().build(&binary_task()).unwrap();
    d.fit(&data()).unwrap();
    for s in [1.0, 2.0, 3.0, 4.0] {
        let want = (s as u32 + 1) as f64;
        let got = d.mean(&[s], &Action::Discrete(0)).unwrap();
        assert!(
            (got - want).abs() < 0.5,
            "s = {s}: mean {got}, want about {want}"
        );
    }
    assert!(d.std(&[2.0], &Action::Discrete(0)).unwrap() > 0.0);
}

#[test]
fn state_action_duration_separates_actions() {
    let mut d = GpDurationSpec {
        input: DurationInput::StateAction,
        ..GpDurationSpec::default()
    }
    .build(&binary_task())
    .unwrap();
    // Action 0 always lasts 1, action 1 always lasts 5, at every state.
    let n = 40;
    let obs: Vec<f64> = (0..n).map(|i| (i / 2) as f64 * 0.3).collect();
    let actions: Vec<Action> = (0..n).map(|i| Action::Discrete(i % 2)).collect();
    let durations: Vec<u32> = (0..n).map(|i| if i % 2 == 0 { 1 } else { 5 }).collect();
    let data = DecisionData {
        observations: Array2::from_shape_vec((n, 1), obs).unwrap(),
        actions,
        durations,
        weights: vec![1.0; n],
        duration_draws: Vec::new(),
    };
    d.fit(&data).unwrap();
    assert_eq!(d.mode(&[2.0], &Action::Discrete(0)).unwrap(), 1);
    assert_eq!(d.mode(&[2.0], &Action::Discrete(1)).unwrap(), 5);
}

#[test]
fn zero_weight_rows_change_nothing() {
    let mut with = data();
    with.observations = ndarray::concatenate![
        ndarray::Axis(0),
        with.observations,
        Array2::from_elem((3, 1), 9.0)
    ];
    with.actions.extend(vec![Action::Discrete(0); 3]);
    with.durations.extend([1; 3]);
    with.weights.extend([0.0; 3]);
    let mut a1 = GpBinarySpec::default().build(&binary_task()).unwrap();
    let mut a2 = GpBinarySpec::default().build(&binary_task()).unwrap();
    a1.fit(&data()).unwrap();
    a2.fit(&with).unwrap();
    for s in [0.0, 2.0, 4.0, 8.0] {
        assert_eq!(
            a1.probabilities(&[s]).unwrap(),
            a2.probabilities(&[s]).unwrap()
        );
    }
}

#[test]
fn saved_policies_predict_identically() {
    let mut a: Box<dyn Policy> = GpBinarySpec::default().build(&binary_task()).unwrap();
    let mut d: Box<dyn DurationPolicy> = GpDurationSpec::default().build(&binary_task()).unwrap();
    a.fit(&data()).unwrap();
    d.fit(&data()).unwrap();
    let a2: Box<dyn Policy> = serde_json::from_str(&serde_json::to_string(&a).unwrap()).unwrap();
    let d2: Box<dyn DurationPolicy> =
        serde_json::from_str(&serde_json::to_string(&d).unwrap()).unwrap();
    for s in [0.0, 1.3, 2.7, 4.1, 7.0] {
        assert_eq!(
            a.probabilities(&[s]).unwrap(),
            a2.probabilities(&[s]).unwrap()
        );
        let act = Action::Discrete(1);
        assert_eq!(d.mean(&[s], &act).unwrap(), d2.mean(&[s], &act).unwrap());
        assert_eq!(d.std(&[s], &act).unwrap(), d2.std(&[s], &act).unwrap());
        let (mut r1, mut r2) = (stream_rng(9, &[]), stream_rng(9, &[]));
        assert_eq!(
            d.sample(&[s], &act, &mut r1).unwrap(),
            d2.sample(&[s], &act, &mut r2).unwrap()
        );
    }
    // A saved GP refuses an input of another length.
    assert!(d2.mean(&[1.0, 2.0], &Action::Discrete(1)).is_err());
}

#[test]
fn continuous_policy_learns_and_clips() {
    let bounds = task(ActionSpace::Continuous {
        low: vec![-2.0],
        high: vec![2.0],
    });
    let spec: GpContinuousSpec = serde_json::from_str("{}").unwrap();
    let mut p = spec.build(&bounds).unwrap();
    let n = 30;
    let obs: Vec<f64> = (0..n).map(|i| i as f64 * 0.2).collect();
    let actions: Vec<Action> = obs
        .iter()
        .map(|s| Action::Continuous(vec![0.5 * s - 1.0]))
        .collect();
    let data = DecisionData {
        observations: Array2::from_shape_vec((n, 1), obs).unwrap(),
        actions,
        durations: vec![1; n],
        weights: vec![1.0; n],
        duration_draws: Vec::new(),
    };
    p.fit(&data).unwrap();
    match p.mode(&[2.0]).unwrap() {
        Action::Continuous(v) => assert!((v[0] - 0.0).abs() < 0.2, "{v:?}"),
        other => panic!("{other:?}"),
    }
    let mut rng = stream_rng(3, &[]);
    for s in [0.0, 3.0, 40.0] {
        match p.sample(&[s], &mut rng).unwrap() {
            Action::Continuous(v) => assert!((-2.0..=2.0).contains(&v[0])),
            other => panic!("{other:?}"),
        }
    }
    assert!(
        spec.build(&binary_task()).is_err(),
        "a continuous policy refuses discrete actions"
    );
}

#[test]
fn bad_settings_are_named() {
    let cases: [(&str, &str); 5] = [
        (r#"{"gp": {"inducing_points": 0}}"#, "inducing_points"),
        (r#"{"gp": {"noise_variance": -1.0}}"#, "noise_variance"),
        (
            r#"{"gp": {"noise_variance": 0.1, "noise_floor": 0.5}}"#,
            "noise_variance",
        ),
        (r#"{"min_probability": 0.7}"#, "min_probability"),
        (
            r#"{"gp": {"optimiser": {"lengthscale_bounds": [2.0, 1.0]}}}"#,
            "lengthscale_bounds",
        ),
    ];
    for (json, field) in cases {
        let spec: GpBinarySpec = serde_json::from_str(json).unwrap();
        let err = spec.build(&binary_task()).unwrap_err().to_string();
        assert!(err.contains(field), "{json}: {err}");
    }
    assert!(serde_json::from_str::<GpBinarySpec>(r#"{"gp": {"bogus": 1}}"#).is_err());
    assert!(
        GpBinarySpec::default()
            .build(&task(ActionSpace::Discrete { n: 3 }))
            .is_err(),
        "gp_binary needs two actions"
    );
}

/// `sample_draw` makes the same draws as `sample`, and each draw rounds and clips to its
/// duration.
#[test]
fn duration_draws_are_what_sample_rounds() {
    let d = GpDurationSpec::default().build(&binary_task()).unwrap();
    let a = Action::Discrete(0);
    let (mut r1, mut r2) = (stream_rng(4, &[]), stream_rng(4, &[]));
    let mut clipped = 0;
    for _ in 0..500 {
        let tau = d.sample(&[1.0], &a, &mut r1).unwrap();
        let (tau2, draw) = d.sample_draw(&[1.0], &a, 0.0, &mut r2).unwrap();
        let draw = draw.expect("gp_duration draws a real value");
        assert_eq!(tau, tau2);
        assert_eq!(gpstps_core::policy::round_duration(draw, 6), tau);
        clipped += usize::from(!(0.5..6.5).contains(&draw));
    }
    assert!(clipped > 0, "some draws fall outside 1..6 and are clipped");
}

/// Equal weights on draws around 1: fitted to the taken durations (each at least 1) the mean
/// lands on their average, well above 1; fitted to the draws, on theirs. Each against the
/// weighted average it should reproduce, computed here directly.
#[test]
fn fitting_the_draws_keeps_the_mean_the_policy_drew() {
    use gpstps_policies::DurationTarget;
    use rand_distr::{Distribution, StandardNormal};
    let n = 600;
    let mut rng = stream_rng(5, &[]);
    let obs: Vec<f64> = (0..n).map(|i| (i % 60) as f64 * 0.1).collect();
    let draws: Vec<f64> = (0..n)
        .map(|_| {
            let z: f64 = StandardNormal.sample(&mut rng);
            1.0 + 1.5 * z
        })
        .collect();
    let durations: Vec<u32> = draws
        .iter()
        .map(|&y| gpstps_core::policy::round_duration(y, 6))
        .collect();
    let data = DecisionData {
        observations: Array2::from_shape_vec((n, 1), obs).unwrap(),
        actions: vec![Action::Discrete(0); n],
        durations: durations.clone(),
        duration_draws: draws.iter().copied().map(Some).collect(),
        weights: vec![1.0; n],
    };
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let taken = mean(&durations.iter().map(|&t| f64::from(t)).collect::<Vec<_>>());
    let drawn = mean(&draws);
    assert!(taken - drawn > 0.5, "taken {taken}, drawn {drawn}");
    for (fit_to, want) in [
        (DurationTarget::Durations, taken),
        (DurationTarget::Draws, drawn),
    ] {
        let mut d = GpDurationSpec {
            fit_to,
            ..GpDurationSpec::default()
        }
        .build(&binary_task())
        .unwrap();
        d.fit(&data).unwrap();
        for s in [1.0, 3.0, 5.0] {
            let got = d.mean(&[s], &Action::Discrete(0)).unwrap();
            assert!(
                (got - want).abs() < 0.15,
                "{fit_to:?} at s = {s}: mean {got}, want about {want}"
            );
        }
    }
}

/// Decisions without draws (records written before draws were kept) are fitted on their
/// durations: the same model as `fit_to = "durations"`.
#[test]
fn decisions_without_draws_fit_their_durations() {
    use gpstps_policies::DurationTarget;
    let mut by_durations = GpDurationSpec::default().build(&binary_task()).unwrap();
    let mut by_draws = GpDurationSpec {
        fit_to: DurationTarget::Draws,
        ..GpDurationSpec::default()
    }
    .build(&binary_task())
    .unwrap();
    let data = data();
    by_durations.fit(&data).unwrap();
    by_draws.fit(&data).unwrap();
    for s in [0.5, 2.5, 4.5] {
        let a = Action::Discrete(1);
        assert_eq!(
            by_durations.mean(&[s], &a).unwrap().to_bits(),
            by_draws.mean(&[s], &a).unwrap().to_bits()
        );
    }
}

/// A uniform action policy and `duration` on a counter task (5 observations, 3 actions,
/// `tau_max` 4): one episode of 80 ticks from stream `(seed, [i])`.
struct CounterRun {
    agent: gpstps_core::Agent,
}

impl CounterRun {
    const TAU_MAX: u32 = 4;

    fn new(duration: GpDurationSpec) -> Self {
        use gpstps_core::simple::UniformActionSpec;
        let task = TaskInfo {
            observation_dim: 5,
            action_space: ActionSpace::Discrete { n: 3 },
            tau_max: Self::TAU_MAX,
            seed: 0,
        };
        CounterRun {
            agent: gpstps_core::Agent {
                action: UniformActionSpec::default().build(&task).unwrap(),
                duration: duration.build(&task).unwrap(),
            },
        }
    }

    fn episode(
        &self,
        mode: gpstps_core::engine::EpisodeMode,
        seed: u64,
        i: u64,
    ) -> gpstps_core::Episode {
        use gpstps_core::EnvSpec;
        let spec = gpstps_core::simple::CounterTask {
            terminate_after: 0,
            truncate_after: 0,
            nan_at: None,
            fail_reset: false,
            actions: 3,
        };
        let mut env = spec.make().unwrap();
        let mut rng = stream_rng(seed, &[i]);
        gpstps_core::engine::run_episode(
            env.as_mut(),
            &self.agent,
            Self::TAU_MAX,
            80,
            mode,
            &mut rng,
            0,
        )
        .unwrap()
    }
}

/// The engine keeps each stochastic decision's draw, and none for greedy decisions.
#[test]
fn the_engine_records_duration_draws() {
    use gpstps_core::engine::EpisodeMode;
    let run = CounterRun::new(GpDurationSpec::default());
    for (mode, drawn) in [
        (EpisodeMode::Stochastic, true),
        (EpisodeMode::Greedy, false),
    ] {
        let episode = run.episode(mode, 6, 0);
        assert!(!episode.decisions.is_empty());
        for d in &episode.decisions {
            match d.duration_draw {
                Some(y) => {
                    assert!(drawn, "a greedy decision keeps no draw");
                    assert_eq!(
                        gpstps_core::policy::round_duration(y, CounterRun::TAU_MAX),
                        d.duration
                    );
                }
                None => assert!(!drawn, "a stochastic decision keeps its draw"),
            }
        }
    }
}

/// `episode_spread`: one offset per stochastic episode, added to every draw of it. The
/// episodes' mean draws spread by about `episode_spread` around the policy's mean; without
/// it, by the per-decision noise averaged over an episode's decisions.
#[test]
fn episode_offsets_move_a_whole_episode() {
    use gpstps_core::engine::EpisodeMode;
    let spread_of_episode_means = |episode_spread: f64| {
        let run = CounterRun::new(GpDurationSpec {
            episode_spread,
            ..GpDurationSpec::default()
        });
        let means: Vec<f64> = (0..300u64)
            .map(|i| {
                let e = run.episode(EpisodeMode::Stochastic, 7, i);
                let offsets: Vec<f64> = e
                    .decisions
                    .iter()
                    .map(|d| {
                        d.duration_draw.unwrap()
                            - run.agent.duration.mean(&d.observation, &d.action).unwrap()
                    })
                    .collect();
                offsets.iter().sum::<f64>() / offsets.len() as f64
            })
            .collect();
        let m = means.iter().sum::<f64>() / means.len() as f64;
        (means.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (means.len() - 1) as f64).sqrt()
    };
    let with = spread_of_episode_means(3.0);
    let without = spread_of_episode_means(0.0);
    assert!((2.5..3.5).contains(&with), "with a spread of 3: {with}");
    assert!(without < 0.6, "without: {without}");
}

#[test]
fn a_negative_episode_spread_is_named() {
    let err = GpDurationSpec {
        episode_spread: -1.0,
        ..GpDurationSpec::default()
    }
    .build(&binary_task())
    .expect_err("refused")
    .to_string();
    assert!(err.contains("episode_spread"), "{err}");
}
