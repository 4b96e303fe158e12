//! The weak-observation wrappers: composition from a config, each wrapper's effect checked
//! numerically, forwarding (seed stream, rewards, `terminated`/`truncated`, state),
//! determinism and config errors.

use gpstps_core::{Action, EnvError, EnvSpec, Environment, TickContext};
use gpstps_envs::grid::{GridBeaconSpec, EAST, NORTH, SOUTH, WEST};
use gpstps_envs::wrappers::{
    DropDimsSpec, ObservationNoiseSpec, PerDimension, QuantiseSpec, SampleAndHoldSpec,
};
use gpstps_envs::{run_rule, CraneSpec, Rollout, GRASP, SCATTER};
use serde::Deserialize;

#[derive(Deserialize)]
struct Config {
    env: Box<dyn EnvSpec>,
}

fn parse(text: &str) -> Box<dyn EnvSpec> {
    toml::from_str::<Config>(text)
        .unwrap_or_else(|e| panic!("{text}: {e}"))
        .env
}

fn crane() -> Box<dyn EnvSpec> {
    Box::new(CraneSpec::setting(2))
}

/// A noiseless grid (readings are the true distances) with the bump sensor.
fn grid() -> Box<dyn EnvSpec> {
    Box::new(GridBeaconSpec {
        noise_std: 0.0,
        bump_sensor: true,
        ..GridBeaconSpec::default()
    })
}

fn ctx(starts_segment: bool, remaining: u32, segment_duration: u32) -> TickContext {
    TickContext {
        tick: 0,
        starts_segment,
        remaining,
        segment_duration,
    }
}

/// Observations of `env` over a fixed, observation-independent crane schedule
/// (grasp 2, scatter 1, repeated), alongside the steps' rewards and flags.
fn crane_trace(env: &mut dyn Environment, seed: u64, segments: usize) -> Vec<(Vec<f64>, f64)> {
    let mut out = vec![(env.reset(seed), 0.0)];
    for i in 0..segments {
        let (a, tau) = if i % 2 == 0 { (GRASP, 2) } else { (SCATTER, 1) };
        for k in 0..tau {
            let s = env
                .step(&Action::Discrete(a), &ctx(k == 0, tau - k, tau))
                .unwrap();
            let done = s.terminated || s.truncated;
            out.push((s.observation, s.reward));
            if done {
                return out;
            }
        }
    }
    out
}

#[test]
fn two_wrappers_compose_around_the_crane_from_a_config() {
    let spec = parse(
        r#"
        [env]
        type = "quantise"
        step = 0.5
        [env.inner]
        type = "observation_noise"
        std = 0.2
        [env.inner.inner]
        type = "crane"
        setting = 2
        "#,
    );
    let text = spec.describe();
    assert!(
        text.contains("quantised") && text.contains("noise") && text.contains("crane"),
        "{text}"
    );
    let mut wrapped = spec.make().unwrap();
    let mut bare = crane().make().unwrap();
    assert_eq!(wrapped.observation_dim(), 1);
    assert_eq!(wrapped.action_space(), bare.action_space());
    assert_eq!(wrapped.observation_range(), bare.observation_range());
    let mut noisy_ticks = 0;
    for seed in 0..20 {
        let w = crane_trace(wrapped.as_mut(), seed, 6);
        let b = crane_trace(bare.as_mut(), seed, 6);
        assert_eq!(w.len(), b.len());
        for ((wo, wr), (bo, br)) in w.iter().zip(&b) {
            // The crane's own noise stream is untouched: same rewards, same weights underneath.
            assert_eq!(wr, br);
            let x = wo[0];
            assert_eq!((x / 0.5).fract(), 0.0, "{x} is a multiple of 0.5");
            assert!((x - bo[0]).abs() <= 0.25 + 5.0 * 0.2, "{x} vs {}", bo[0]);
            noisy_ticks += usize::from((x - bo[0]).abs() > 0.25 + 1e-12);
        }
    }
    assert!(
        noisy_ticks > 0,
        "the noise moves some readings to another step"
    );
}

#[test]
fn observation_noise_has_the_configured_std_per_dimension() {
    let spec = ObservationNoiseSpec {
        std: PerDimension::Each(vec![0.5, 0.0]),
        inner: grid(),
    };
    let mut env = spec.make().unwrap();
    let n = 4000;
    let (mut sum, mut sum2) = (0.0, 0.0);
    for seed in 0..n {
        let obs = env.reset(seed);
        assert_eq!(obs[1], 0.0, "std 0 leaves the bump flag exact");
        let e = obs[0] - 23.0;
        sum += e;
        sum2 += e * e;
    }
    let mean = sum / n as f64;
    let std = (sum2 / n as f64 - mean * mean).sqrt();
    assert!(mean.abs() < 0.03, "mean {mean}");
    assert!((std - 0.5).abs() < 0.03, "std {std}");

    // Two stacked noise wrappers draw independent noise: std sqrt(0.3^2 + 0.4^2) = 0.5
    // (0.7 if their draws were the same).
    let stacked = ObservationNoiseSpec {
        std: PerDimension::All(0.3),
        inner: Box::new(ObservationNoiseSpec {
            std: PerDimension::All(0.4),
            inner: grid(),
        }),
    };
    let mut env = stacked.make().unwrap();
    let mut sum2 = 0.0;
    for seed in 0..n {
        let e = env.reset(seed)[0] - 23.0;
        sum2 += e * e;
    }
    let std = (sum2 / n as f64).sqrt();
    assert!((std - 0.5).abs() < 0.03, "stacked std {std}");

    // Noise after every tick too, from the episode seed.
    let spec = ObservationNoiseSpec {
        std: PerDimension::All(0.1),
        inner: grid(),
    };
    let (mut a, mut b) = (spec.make().unwrap(), spec.make().unwrap());
    let step = |env: &mut Box<dyn Environment>| {
        env.step(&Action::Discrete(SOUTH), &ctx(true, 1, 1))
            .unwrap()
            .observation
    };
    assert_eq!(a.reset(7), b.reset(7));
    let (sa, sb) = (step(&mut a), step(&mut b));
    assert_eq!(sa, sb);
    assert!((sa[0] - 22.0).abs() < 0.6 && sa[0] != 22.0, "{sa:?}");
    assert_ne!(a.reset(8), b.reset(7));
}

#[test]
fn quantise_rounds_to_the_step_per_dimension() {
    let spec = QuantiseSpec {
        step: PerDimension::Each(vec![5.0, 0.0]),
        inner: grid(),
    };
    let mut env = spec.make().unwrap();
    // 23 -> 25 (4.6 rounds to 5); the bump flag (step 0) is unchanged.
    assert_eq!(env.reset(0), vec![25.0, 0.0]);
    let mut seen = Vec::new();
    for _ in 0..6 {
        let s = env
            .step(&Action::Discrete(SOUTH), &ctx(true, 1, 1))
            .unwrap();
        seen.push(s.observation[0]);
    }
    // True distances 22..17: 22 -> 20, 21 -> 20, 20 -> 20, 19 -> 20, 18 -> 20, 17 -> 15.
    assert_eq!(seen, vec![20.0, 20.0, 20.0, 20.0, 20.0, 15.0]);
    // Halves round away from zero.
    let half = QuantiseSpec {
        step: PerDimension::All(2.0),
        inner: grid(),
    };
    let mut env = half.make().unwrap();
    assert_eq!(
        env.reset(0),
        vec![24.0, 0.0],
        "23 / 2 = 11.5 -> 12; 0 stays 0"
    );
}

#[test]
fn drop_dims_keeps_the_listed_dimensions_in_order() {
    let spec = DropDimsSpec {
        keep: vec![1, 0],
        inner: grid(),
    };
    let mut env = spec.make().unwrap();
    assert_eq!(env.observation_dim(), 2);
    assert_eq!(env.reset(0), vec![0.0, 23.0]);
    assert_eq!(
        env.observation_range(),
        Some((vec![0.0, 0.0], vec![1.0, 23.0]))
    );
    let only_bump = DropDimsSpec {
        keep: vec![1],
        inner: grid(),
    };
    let mut env = only_bump.make().unwrap();
    assert_eq!(env.observation_dim(), 1);
    assert_eq!(env.reset(0), vec![0.0]);
    let s = env.step(&Action::Discrete(WEST), &ctx(true, 1, 1)).unwrap();
    assert_eq!(s.observation, vec![1.0], "west of the start is a wall");
    assert_eq!(env.observation_range(), Some((vec![0.0], vec![1.0])));
}

#[test]
fn sample_and_hold_reports_every_k_ticks() {
    let spec = SampleAndHoldSpec {
        every: 3,
        inner: grid(),
    };
    let mut env = spec.make().unwrap();
    assert_eq!(env.reset(0), vec![23.0, 0.0]);
    let mut seen = Vec::new();
    // One segment of 4 and then segments of 1: the sensor ignores segments.
    for k in 0..4 {
        let s = env
            .step(&Action::Discrete(SOUTH), &ctx(k == 0, 4 - k, 4))
            .unwrap();
        seen.push(s.observation[0]);
    }
    for _ in 0..4 {
        let s = env
            .step(&Action::Discrete(SOUTH), &ctx(true, 1, 1))
            .unwrap();
        seen.push(s.observation[0]);
    }
    // True distances 22, 21, 20, 19, 18, 17, 16 (the corner), 16 (a bump).
    assert_eq!(seen, vec![23.0, 23.0, 20.0, 20.0, 20.0, 17.0, 17.0, 17.0]);
    // A reset restarts the schedule.
    assert_eq!(env.reset(1), vec![23.0, 0.0]);
    let s = env
        .step(&Action::Discrete(SOUTH), &ctx(true, 1, 1))
        .unwrap();
    assert_eq!(s.observation, vec![23.0, 0.0]);
    // every = 1 changes nothing.
    let every1 = SampleAndHoldSpec {
        every: 1,
        inner: grid(),
    };
    let mut env = every1.make().unwrap();
    env.reset(0);
    let s = env
        .step(&Action::Discrete(SOUTH), &ctx(true, 1, 1))
        .unwrap();
    assert_eq!(s.observation, vec![22.0, 0.0]);
}

/// Every wrapper, and a stack of all four, around `inner`.
fn all_wrappers(inner: fn() -> Box<dyn EnvSpec>) -> Vec<Box<dyn EnvSpec>> {
    vec![
        Box::new(ObservationNoiseSpec {
            std: PerDimension::All(0.3),
            inner: inner(),
        }),
        Box::new(QuantiseSpec {
            step: PerDimension::All(2.0),
            inner: inner(),
        }),
        Box::new(DropDimsSpec {
            keep: vec![0],
            inner: inner(),
        }),
        Box::new(SampleAndHoldSpec {
            every: 4,
            inner: inner(),
        }),
        Box::new(SampleAndHoldSpec {
            every: 2,
            inner: Box::new(DropDimsSpec {
                keep: vec![0],
                inner: Box::new(QuantiseSpec {
                    step: PerDimension::All(0.5),
                    inner: Box::new(ObservationNoiseSpec {
                        std: PerDimension::All(1.0),
                        inner: inner(),
                    }),
                }),
            }),
        }),
    ]
}

/// A rollout without the observations (they differ by design).
fn outcome(r: &Rollout) -> (u64, usize, usize, bool, bool) {
    (
        r.episode_return.to_bits(),
        r.ticks,
        r.decisions,
        r.terminated,
        r.truncated,
    )
}

#[test]
fn terminated_and_truncated_are_preserved_exactly() {
    // Observation-independent schedules, so the wrapped and bare episodes are the same.
    let grasp_forever = |_: &[f64]| (Action::Discrete(GRASP), 6);
    let grasp_then_scatter = || {
        let mut i = 0;
        move |_: &[f64]| {
            i += 1;
            if i % 2 == 1 {
                (Action::Discrete(GRASP), 1)
            } else {
                (Action::Discrete(SCATTER), 6)
            }
        }
    };
    let mut terminated = 0;
    for spec in all_wrappers(crane) {
        let mut wrapped = spec.make().unwrap();
        let mut bare = crane().make().unwrap();
        for seed in 0..10 {
            let w = run_rule(wrapped.as_mut(), seed, 6, 1000, grasp_forever).unwrap();
            let b = run_rule(bare.as_mut(), seed, 6, 1000, grasp_forever).unwrap();
            assert!(b.truncated && !b.terminated && b.ticks == 60, "{b:?}");
            assert_eq!(outcome(&w), outcome(&b), "{}", spec.describe());
            let w = run_rule(wrapped.as_mut(), seed, 6, 1000, grasp_then_scatter()).unwrap();
            let b = run_rule(bare.as_mut(), seed, 6, 1000, grasp_then_scatter()).unwrap();
            assert_eq!(outcome(&w), outcome(&b), "{}", spec.describe());
            terminated += usize::from(b.terminated);
        }
    }
    assert!(terminated > 0, "some schedules end in a terminal state");

    // Step by step on the grid: truncation at its tick limit, termination at the goal.
    let short = || -> Box<dyn EnvSpec> {
        Box::new(GridBeaconSpec {
            max_ticks: 30,
            ..GridBeaconSpec::default()
        })
    };
    for spec in all_wrappers(short) {
        let mut env = spec.make().unwrap();
        env.reset(0);
        let mut flags = Vec::new();
        for _ in 0..30 {
            let s = env.step(&Action::Discrete(WEST), &ctx(true, 1, 1)).unwrap();
            flags.push((s.terminated, s.truncated));
        }
        assert!(flags[..29].iter().all(|&f| f == (false, false)));
        assert_eq!(flags[29], (false, true), "{}", spec.describe());
        env.reset(0);
        let mut last = None;
        for (dir, tau) in [(SOUTH, 7u32), (EAST, 11), (NORTH, 5)] {
            for k in 0..tau {
                last = Some(env.step(&Action::Discrete(dir), &ctx(k == 0, tau - k, tau)));
            }
        }
        let last = last.unwrap().unwrap();
        assert!(last.terminated && !last.truncated, "{}", spec.describe());
    }
}

#[test]
fn same_seed_same_wrapped_episode_and_state_is_forwarded() {
    for spec in all_wrappers(crane) {
        let (mut a, mut b) = (spec.make().unwrap(), spec.make().unwrap());
        let ta = crane_trace(a.as_mut(), 5, 10);
        assert_eq!(ta, crane_trace(b.as_mut(), 5, 10), "{}", spec.describe());
        assert_eq!(ta, crane_trace(a.as_mut(), 5, 10), "reset replays");
    }
    let noisy = ObservationNoiseSpec {
        std: PerDimension::All(0.3),
        inner: crane(),
    };
    let mut env = noisy.make().unwrap();
    assert_ne!(
        crane_trace(env.as_mut(), 5, 10),
        crane_trace(env.as_mut(), 6, 10)
    );

    for spec in all_wrappers(grid) {
        let mut env = spec.make().unwrap();
        env.reset(0);
        assert_eq!(env.state(), Some(vec![1.0, 1.0]));
        env.set_state(&[8.0, 5.0]).unwrap();
        assert_eq!(env.state(), Some(vec![8.0, 5.0]));
        assert!(env.set_state(&[0.0, 0.0]).is_err());
    }
}

fn bad_field(spec: &dyn EnvSpec) -> String {
    match spec.make() {
        Err(EnvError::BadConfig { field, .. }) => field,
        Err(other) => panic!("{spec:?}: not a config error: {other}"),
        Ok(_) => panic!("{spec:?}: accepted"),
    }
}

#[test]
fn bad_fields_are_named() {
    let cases: [(&str, &str); 9] = [
        ("type = \"observation_noise\"\nstd = -0.1", "std"),
        ("type = \"observation_noise\"\nstd = [0.1, 0.2]", "std"),
        ("type = \"quantise\"\nstep = -1.0", "step"),
        ("type = \"quantise\"\nstep = [1.0, 0.0]", "step"),
        ("type = \"drop_dims\"\nkeep = []", "keep"),
        ("type = \"drop_dims\"\nkeep = [1]", "keep"),
        ("type = \"drop_dims\"\nkeep = [0, 0]", "keep"),
        ("type = \"sample_and_hold\"\nevery = 0", "every"),
        ("type = \"sample_and_hold\"\nevery = 2", "setting"),
    ];
    for (head, field) in cases {
        let setting = if field == "setting" { 3 } else { 1 };
        let text = format!("[env]\n{head}\n[env.inner]\ntype = \"crane\"\nsetting = {setting}\n");
        let spec = parse(&text);
        assert_eq!(bad_field(spec.as_ref()), field, "{text}");
    }
    let nan = ObservationNoiseSpec {
        std: PerDimension::All(f64::NAN),
        inner: crane(),
    };
    assert_eq!(bad_field(&nan), "std");
    for text in [
        "[env]\ntype = \"quantise\"\nstep = 1.0\nbogus = 2\n[env.inner]\ntype = \"crane\"\n",
        "[env]\ntype = \"quantise\"\nstep = 1.0\n",
        "[env]\ntype = \"sample_and_hold\"\nevery = 2\n[env.inner]\ntype = \"nope\"\n",
    ] {
        assert!(toml::from_str::<Config>(text).is_err(), "{text}");
    }
}

/// Every wrapper passes on a failing reset of the task inside it (a Python environment that
/// raises), rather than wrapping the infallible `reset`'s observation.
#[test]
fn wrappers_pass_on_a_failing_reset() {
    let inner = r#"inner = { type = "counter", fail_reset = true }"#;
    for wrapper in [
        format!("[env]\ntype = \"observation_noise\"\nstd = 0.1\n{inner}"),
        format!("[env]\ntype = \"quantise\"\nstep = [1.0, 1.0, 1.0, 1.0, 1.0]\n{inner}"),
        format!("[env]\ntype = \"drop_dims\"\nkeep = [0]\n{inner}"),
        format!("[env]\ntype = \"sample_and_hold\"\nevery = 2\n{inner}"),
        format!("[env]\ntype = \"decision_cost\"\ncost = 0.5\n{inner}"),
    ] {
        let mut env = parse(&wrapper).make().unwrap();
        let error = env.try_reset(3).expect_err(&wrapper);
        assert!(
            error.to_string().contains("reset(3) fails"),
            "{wrapper}: {error}"
        );
    }
}
