//! The classic-control ports against trajectories recorded from Gymnasium 1.4
//! (`tests/fixtures/classic/*.json`, written by `scripts/gymnasium_fixtures.py`), plus
//! seeding, initial-state ranges, time limits, action checks and config handling.
//!
//! Tolerances: states Gymnasium keeps in float64 to `1e-9` (absolute, or relative above 1);
//! float32 quantities (all observations, MountainCarContinuous's state) within one float32
//! ulp after casting to f32; constant rewards exactly, state-dependent rewards (Pendulum) to
//! `1e-12`; terminated and truncated at the same steps. The ports reproduce the fixtures
//! bit for bit on glibc; the tolerances only leave room for another C library's `sin`,
//! `cos` and `pow`.

use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, TickContext};
use gpstps_envs::classic::{
    acrobot, cartpole, mountain_car, mountain_car_continuous, pendulum, Acrobot, AcrobotSpec,
    CartPole, CartPoleSpec, MountainCar, MountainCarContinuous, MountainCarContinuousSpec,
    MountainCarSpec, Pendulum, PendulumSpec,
};
use serde::Deserialize;
use std::f64::consts::PI;

// --- fixtures ---------------------------------------------------------------------------------

#[derive(Debug, Deserialize)]
struct Fixture {
    env_id: String,
    max_episode_steps: usize,
    gymnasium_version: String,
    runs: Vec<Run>,
}

#[derive(Debug, Deserialize)]
struct Run {
    name: String,
    seed: u64,
    initial_state: Vec<f64>,
    initial_observation: Vec<f64>,
    actions: Vec<Action>,
    states: Vec<Vec<f64>>,
    observations: Vec<Vec<f64>>,
    rewards: Vec<f64>,
    terminated: Vec<bool>,
    truncated: Vec<bool>,
    #[serde(default)]
    after_end: Vec<AfterEnd>,
}

/// A step Gymnasium took after the episode had terminated.
#[derive(Debug, Deserialize)]
struct AfterEnd {
    action: Action,
    reward: f64,
    terminated: bool,
}

fn fixture(text: &str) -> Fixture {
    let f: Fixture = serde_json::from_str(text).expect("fixture parses");
    assert!(
        f.gymnasium_version.starts_with("1."),
        "{}",
        f.gymnasium_version
    );
    for run in &f.runs {
        let n = run.actions.len();
        assert!(n > 0, "{}: empty run", run.name);
        for (what, len) in [
            ("states", run.states.len()),
            ("observations", run.observations.len()),
            ("rewards", run.rewards.len()),
            ("terminated", run.terminated.len()),
            ("truncated", run.truncated.len()),
        ] {
            assert_eq!(len, n, "{} seed {}: {what}", run.name, run.seed);
        }
    }
    f
}

/// How a recorded quantity is compared.
#[derive(Clone, Copy, Debug)]
enum Precision {
    /// Gymnasium keeps it in float64: to 1e-9, absolute or relative.
    F64,
    /// Gymnasium keeps it in float32: within one float32 ulp after the cast.
    F32,
}

/// Largest deviations seen while replaying, for the report printed by the tests.
#[derive(Debug, Default)]
struct Deviation {
    state: f64,
    reward: f64,
    observation_ulps: u32,
    steps: usize,
}

fn ulps_f32(a: f64, b: f64) -> u32 {
    let (a, b) = (a as f32, b as f32);
    if a == b {
        return 0;
    }
    if a.is_sign_negative() != b.is_sign_negative() {
        return u32::MAX;
    }
    a.to_bits().abs_diff(b.to_bits())
}

fn check_vector(ours: &[f64], theirs: &[f64], precision: Precision, what: &str) -> f64 {
    assert_eq!(ours.len(), theirs.len(), "{what}: length");
    let mut worst = 0.0_f64;
    for (i, (&a, &b)) in ours.iter().zip(theirs).enumerate() {
        match precision {
            Precision::F64 => {
                let err = (a - b).abs();
                assert!(
                    err <= 1e-9 * b.abs().max(1.0),
                    "{what}[{i}]: ours {a:e}, Gymnasium {b:e}"
                );
                worst = worst.max(err);
            }
            Precision::F32 => {
                let ulps = ulps_f32(a, b);
                assert!(
                    ulps <= 1,
                    "{what}[{i}]: ours {a:e}, Gymnasium {b:e} ({ulps} f32 ulps)"
                );
                worst = worst.max(f64::from(ulps));
            }
        }
    }
    worst
}

fn ctx(tick: usize) -> TickContext {
    TickContext {
        tick,
        starts_segment: true,
        remaining: 1,
        segment_duration: 1,
    }
}

/// Replay every run of `fixture` on `env`: set the initial state, step the actions, compare.
/// `observation` gives the observation of the current state (checked against the reset's).
fn replay<E: Environment>(
    env: &mut E,
    fixture: &Fixture,
    state_precision: Precision,
    exact_rewards: bool,
    observation: fn(&E) -> Vec<f64>,
) -> Deviation {
    let mut dev = Deviation::default();
    for run in &fixture.runs {
        let label = format!("{} {} seed {}", fixture.env_id, run.name, run.seed);
        env.reset(run.seed);
        env.set_state(&run.initial_state).expect("set_state");
        assert_eq!(env.state().expect("state"), run.initial_state, "{label}");
        check_vector(
            &observation(env),
            &run.initial_observation,
            Precision::F32,
            &format!("{label}: initial observation"),
        );
        for (k, action) in run.actions.iter().enumerate() {
            let at = format!("{label}, step {k}");
            let step = env
                .step(action, &ctx(k))
                .unwrap_or_else(|e| panic!("{at}: {e}"));
            let state = env.state().expect("state");
            dev.state = dev.state.max(check_vector(
                &state,
                &run.states[k],
                state_precision,
                &format!("{at}: state"),
            ));
            let ulps = check_vector(
                &step.observation,
                &run.observations[k],
                Precision::F32,
                &format!("{at}: observation"),
            );
            dev.observation_ulps = dev.observation_ulps.max(ulps as u32);
            let expected = run.rewards[k];
            if exact_rewards {
                assert_eq!(step.reward, expected, "{at}: reward");
            } else {
                assert!(
                    (step.reward - expected).abs() <= 1e-12 * expected.abs().max(1.0),
                    "{at}: reward ours {:e}, Gymnasium {expected:e}",
                    step.reward
                );
            }
            dev.reward = dev.reward.max((step.reward - expected).abs());
            assert_eq!(step.terminated, run.terminated[k], "{at}: terminated");
            assert_eq!(step.truncated, run.truncated[k], "{at}: truncated");
            dev.steps += 1;
        }
        let last = run.actions.len() - 1;
        if run.terminated[last] || run.truncated[last] {
            // Gymnasium would go on (see `after_end`); the port refuses.
            let next = run
                .after_end
                .first()
                .map_or(&run.actions[last], |s| &s.action);
            match env.step(next, &ctx(last + 1)) {
                Err(EnvError::Other(message)) => {
                    assert!(message.contains("reset"), "{label}: {message}")
                }
                other => panic!("{label}: a step after the end must fail, got {other:?}"),
            }
        }
    }
    eprintln!("{}: {dev:?}", fixture.env_id);
    dev
}

const CARTPOLE: &str = include_str!("fixtures/classic/cartpole.json");
const PENDULUM: &str = include_str!("fixtures/classic/pendulum.json");
const MOUNTAIN_CAR: &str = include_str!("fixtures/classic/mountain_car.json");
const MOUNTAIN_CAR_CONTINUOUS: &str = include_str!("fixtures/classic/mountain_car_continuous.json");
const ACROBOT: &str = include_str!("fixtures/classic/acrobot.json");

#[test]
fn cartpole_replays_gymnasium() {
    let f = fixture(CARTPOLE);
    assert_eq!(f.env_id, cartpole::ID);
    assert_eq!(f.max_episode_steps, cartpole::MAX_EPISODE_STEPS);
    let mut env = CartPoleSpec::default().build().unwrap();
    replay(&mut env, &f, Precision::F64, true, CartPole::observation);
    // The fixture covers early termination and the time limit.
    assert!(f
        .runs
        .iter()
        .any(|r| r.terminated.last() == Some(&true) && r.actions.len() < 50));
    assert!(f
        .runs
        .iter()
        .any(|r| r.truncated.last() == Some(&true) && r.actions.len() == 500));
    // What Gymnasium does after termination (the port refuses such steps): it goes on
    // integrating, still terminated, and pays 0.0.
    let after: Vec<_> = f.runs.iter().flat_map(|r| &r.after_end).collect();
    assert!(!after.is_empty());
    assert!(
        after.iter().all(|s| s.terminated && s.reward == 0.0),
        "{after:?}"
    );
}

#[test]
fn cartpole_sutton_barto_reward() {
    let f = fixture(CARTPOLE);
    let spec = CartPoleSpec {
        sutton_barto_reward: true,
        ..CartPoleSpec::default()
    };
    let mut env = spec.build().unwrap();
    let run = f
        .runs
        .iter()
        .find(|r| r.terminated.last() == Some(&true))
        .unwrap();
    env.reset(0);
    env.set_state(&run.initial_state).unwrap();
    for (k, action) in run.actions.iter().enumerate() {
        let step = env.step(action, &ctx(k)).unwrap();
        let expected = if run.terminated[k] { -1.0 } else { 0.0 };
        assert_eq!(step.reward, expected, "step {k}");
    }
}

#[test]
fn pendulum_replays_gymnasium() {
    let f = fixture(PENDULUM);
    assert_eq!(f.env_id, pendulum::ID);
    assert_eq!(f.max_episode_steps, pendulum::MAX_EPISODE_STEPS);
    let mut env = PendulumSpec::default().build().unwrap();
    replay(&mut env, &f, Precision::F64, false, Pendulum::observation);
    // Clipping is exercised: actions beyond the torque bounds on both sides.
    let actions: Vec<f64> = f
        .runs
        .iter()
        .flat_map(|r| r.actions.iter().map(|a| a.features()[0]))
        .collect();
    assert!(actions.iter().any(|&a| a > 2.0) && actions.iter().any(|&a| a < -2.0));
}

#[test]
fn mountain_car_replays_gymnasium() {
    let f = fixture(MOUNTAIN_CAR);
    assert_eq!(f.env_id, mountain_car::ID);
    assert_eq!(f.max_episode_steps, mountain_car::MAX_EPISODE_STEPS);
    let mut env = MountainCarSpec::default().build().unwrap();
    replay(&mut env, &f, Precision::F64, true, MountainCar::observation);
    // The left wall (velocity reset) and the goal are reached.
    let states = || f.runs.iter().flat_map(|r| &r.states);
    assert!(states().any(|s| s[0] == mountain_car::MIN_POSITION && s[1] == 0.0));
    assert!(f.runs.iter().any(|r| r.terminated.last() == Some(&true)));
}

#[test]
fn mountain_car_continuous_replays_gymnasium() {
    let f = fixture(MOUNTAIN_CAR_CONTINUOUS);
    assert_eq!(f.env_id, mountain_car_continuous::ID);
    assert_eq!(
        f.max_episode_steps,
        mountain_car_continuous::MAX_EPISODE_STEPS
    );
    let mut env = MountainCarContinuousSpec::default().build().unwrap();
    let dev = replay(
        &mut env,
        &f,
        Precision::F32,
        true,
        MountainCarContinuous::observation,
    );
    // Gymnasium's state is float32 after every step; the port's is the same float32 values.
    assert_eq!(
        dev.observation_ulps, 0,
        "the float32 state is reproduced exactly"
    );
    assert!(f
        .runs
        .iter()
        .flat_map(|r| &r.states)
        .all(|s| s.iter().all(|&v| f64::from(v as f32) == v)));
    let states = || f.runs.iter().flat_map(|r| &r.states);
    assert!(states().any(|s| s[0] == f64::from(mountain_car_continuous::MIN_POSITION as f32)));
    let actions: Vec<f64> = f
        .runs
        .iter()
        .flat_map(|r| r.actions.iter().map(|a| a.features()[0]))
        .collect();
    assert!(actions.iter().any(|&a| a > 1.0) && actions.iter().any(|&a| a < -1.0));
}

#[test]
fn acrobot_replays_gymnasium() {
    let f = fixture(ACROBOT);
    assert_eq!(f.env_id, acrobot::ID);
    assert_eq!(f.max_episode_steps, acrobot::MAX_EPISODE_STEPS);
    let mut env = AcrobotSpec::default().build().unwrap();
    replay(&mut env, &f, Precision::F64, true, Acrobot::observation);
    assert!(f.runs.iter().any(|r| r.terminated.last() == Some(&true)));
}

// --- all five environments --------------------------------------------------------------------

fn specs() -> Vec<(&'static str, Box<dyn EnvSpec>)> {
    vec![
        (cartpole::ID, Box::new(CartPoleSpec::default())),
        (pendulum::ID, Box::new(PendulumSpec::default())),
        (mountain_car::ID, Box::new(MountainCarSpec::default())),
        (
            mountain_car_continuous::ID,
            Box::new(MountainCarContinuousSpec::default()),
        ),
        (acrobot::ID, Box::new(AcrobotSpec::default())),
    ]
}

/// An action valid in `space` (the middle one, or 0.0).
fn some_action(space: &ActionSpace) -> Action {
    match space {
        ActionSpace::Discrete { n } => Action::Discrete(n / 2),
        ActionSpace::Continuous { low, .. } => Action::Continuous(vec![0.0; low.len()]),
    }
}

#[test]
fn seeding_is_deterministic() {
    for (id, spec) in specs() {
        let mut a = spec.make().unwrap();
        let mut b = spec.make().unwrap();
        for seed in [0, 1, 42, u64::MAX] {
            let oa = a.reset(seed);
            let ob = b.reset(seed);
            assert_eq!(oa, ob, "{id} seed {seed}");
            assert_eq!(a.state(), b.state(), "{id} seed {seed}");
            assert_eq!(oa.len(), a.observation_dim(), "{id}");
            let action = some_action(&a.action_space());
            for k in 0..5 {
                assert_eq!(
                    a.step(&action, &ctx(k)).unwrap(),
                    b.step(&action, &ctx(k)).unwrap(),
                    "{id} seed {seed} step {k}"
                );
            }
        }
        let s1 = {
            a.reset(1);
            a.state()
        };
        let s2 = {
            a.reset(2);
            a.state()
        };
        assert_ne!(s1, s2, "{id}: different seeds, different starts");
        // A fresh environment is in reset(0)'s state.
        let fresh = spec.make().unwrap();
        a.reset(0);
        assert_eq!(fresh.state(), a.state(), "{id}");
    }
}

#[test]
fn initial_states_follow_gymnasium_ranges() {
    let mut cp = CartPoleSpec::default().build().unwrap();
    let mut pe = PendulumSpec::default().build().unwrap();
    let mut mc = MountainCarSpec::default().build().unwrap();
    let mut mcc = MountainCarContinuousSpec::default().build().unwrap();
    let mut ac = AcrobotSpec::default().build().unwrap();
    let mut spread = [0.0_f64; 4];
    for seed in 0..500 {
        let obs = cp.reset(seed);
        let s = cp.state().unwrap();
        assert_eq!(obs, s);
        for (i, v) in s.iter().enumerate() {
            assert!((-0.05..0.05).contains(v), "CartPole seed {seed}: {s:?}");
            spread[i] = spread[i].max(v.abs());
        }

        let obs = pe.reset(seed);
        let s = pe.state().unwrap();
        let (th, thdot) = (s[0], s[1]);
        assert!(
            (-PI..PI).contains(&th) && (-1.0..1.0).contains(&thdot),
            "Pendulum seed {seed}"
        );
        assert_eq!(obs, vec![th.cos(), th.sin(), thdot]);

        for (id, env) in [
            ("MountainCar", &mut mc as &mut dyn Environment),
            ("MountainCarContinuous", &mut mcc),
        ] {
            let obs = env.reset(seed);
            assert!(
                (-0.6..-0.4).contains(&obs[0]) && obs[1] == 0.0,
                "{id} seed {seed}: {obs:?}"
            );
            assert_eq!(Some(obs), env.state());
        }

        ac.reset(seed);
        let s = ac.state().unwrap();
        for v in &s {
            assert!(v.abs() <= f64::from(0.1_f32), "Acrobot seed {seed}: {s:?}");
            assert_eq!(
                f64::from(*v as f32),
                *v,
                "Acrobot's initial state is float32"
            );
        }
    }
    // The draws fill the range (not stuck near 0).
    assert!(spread.iter().all(|&m| m > 0.045), "{spread:?}");
}

#[test]
fn time_limits_truncate_at_gymnasium_defaults() {
    // From states that never terminate under the held action, the default limits
    // truncate exactly at Gymnasium's step counts; the next step is refused.
    // (environment, start state, held action, Gymnasium's limit)
    type Case = (Box<dyn Environment>, Vec<f64>, Action, usize);
    let cases: Vec<Case> = vec![
        (
            Box::new(PendulumSpec::default().build().unwrap()),
            vec![PI, 0.0],
            Action::Continuous(vec![0.0]),
            200,
        ),
        (
            Box::new(MountainCarSpec::default().build().unwrap()),
            vec![-0.5, 0.0],
            Action::Discrete(1),
            200,
        ),
        (
            Box::new(MountainCarContinuousSpec::default().build().unwrap()),
            vec![-0.5, 0.0],
            Action::Continuous(vec![0.0]),
            999,
        ),
        (
            Box::new(AcrobotSpec::default().build().unwrap()),
            vec![0.0, 0.0, 0.0, 0.0],
            Action::Discrete(1),
            500,
        ),
    ];
    for (mut env, state, action, limit) in cases {
        env.reset(7);
        env.set_state(&state).unwrap();
        for k in 0..limit {
            let step = env.step(&action, &ctx(k)).unwrap();
            assert!(!step.terminated, "step {k}");
            assert_eq!(step.truncated, k + 1 == limit, "step {k} of {limit}");
        }
        assert!(env.step(&action, &ctx(limit)).is_err());
        // reset starts a new episode.
        env.reset(8);
        assert!(!env.step(&action, &ctx(0)).unwrap().truncated);
    }
    // CartPole's 500 steps are in the fixture; a configured limit cuts earlier, and a
    // step can be terminated and truncated at once.
    let mut env = CartPoleSpec {
        max_episode_steps: 3,
        ..CartPoleSpec::default()
    }
    .build()
    .unwrap();
    env.reset(0);
    env.set_state(&[2.37, 0.5, 0.0, 0.0]).unwrap();
    let s1 = env.step(&Action::Discrete(1), &ctx(0)).unwrap();
    assert!(!s1.terminated && !s1.truncated, "{s1:?}");
    let s2 = env.step(&Action::Discrete(1), &ctx(1)).unwrap();
    assert!(!s2.terminated && !s2.truncated, "{s2:?}");
    let s3 = env.step(&Action::Discrete(1), &ctx(2)).unwrap();
    assert!(
        s3.terminated && s3.truncated,
        "x = {}: {s3:?}",
        s3.observation[0]
    );
    assert_eq!(s3.reward, 1.0);
    assert_eq!(env.ticks(), 3);
}

#[test]
fn tick_context_is_ignored() {
    // The engine holds actions for several ticks; each tick is one step whatever the context.
    for (id, spec) in specs() {
        let mut a = spec.make().unwrap();
        let mut b = spec.make().unwrap();
        a.reset(3);
        b.reset(3);
        let action = some_action(&a.action_space());
        for k in 0..6u32 {
            let held = TickContext {
                tick: 100 + k as usize,
                starts_segment: k % 3 == 0,
                remaining: 3 - k % 3,
                segment_duration: 3,
            };
            assert_eq!(
                a.step(&action, &ctx(k as usize)).unwrap(),
                b.step(&action, &held).unwrap(),
                "{id} tick {k}"
            );
        }
    }
}

#[test]
fn bad_actions_and_states_are_refused() {
    for (id, spec) in specs() {
        let mut env = spec.make().unwrap();
        env.reset(0);
        let before = env.state();
        let bad: Vec<Action> = match env.action_space() {
            ActionSpace::Discrete { n } => vec![Action::Discrete(n), Action::Continuous(vec![0.0])],
            ActionSpace::Continuous { .. } => vec![
                Action::Discrete(0),
                Action::Continuous(vec![]),
                Action::Continuous(vec![0.0, 0.0]),
                Action::Continuous(vec![f64::NAN]),
                Action::Continuous(vec![f64::INFINITY]),
            ],
        };
        for action in bad {
            match env.step(&action, &ctx(0)) {
                Err(EnvError::BadAction { .. }) => {}
                other => panic!("{id}: {action:?} should be a BadAction, got {other:?}"),
            }
        }
        assert_eq!(env.state(), before, "{id}: refused actions change nothing");
        let n = before.as_ref().unwrap().len();
        assert!(env.set_state(&vec![0.0; n + 1]).is_err(), "{id}");
        assert!(env.set_state(&vec![f64::NAN; n]).is_err(), "{id}");
        assert_eq!(env.state(), before, "{id}");
        // The action space's bounds are Gymnasium's, and out-of-bound actions are clipped.
        if let ActionSpace::Continuous { low, high } = env.action_space() {
            let mut a = spec.make().unwrap();
            let mut b = spec.make().unwrap();
            a.reset(5);
            b.reset(5);
            let far = a
                .step(&Action::Continuous(vec![high[0] * 10.0]), &ctx(0))
                .unwrap();
            let edge = b.step(&Action::Continuous(vec![high[0]]), &ctx(0)).unwrap();
            assert_eq!(far.observation, edge.observation, "{id}");
            assert_eq!(a.state(), b.state(), "{id}");
            assert_eq!(low[0], -high[0]);
        }
    }
}

fn bad_field(spec: &dyn EnvSpec) -> String {
    match spec.make() {
        Err(EnvError::BadConfig { field, message }) => {
            assert!(!message.is_empty());
            field
        }
        Err(other) => panic!("expected BadConfig, got {other}"),
        Ok(_) => panic!("expected an error for {spec:?}"),
    }
}

#[test]
fn bad_config_fields_are_named() {
    let cases: Vec<(&str, Box<dyn EnvSpec>)> = vec![
        (
            "max_episode_steps",
            Box::new(CartPoleSpec {
                max_episode_steps: 0,
                ..CartPoleSpec::default()
            }),
        ),
        (
            "max_episode_steps",
            Box::new(PendulumSpec {
                max_episode_steps: 0,
                ..PendulumSpec::default()
            }),
        ),
        (
            "g",
            Box::new(PendulumSpec {
                g: f64::NAN,
                ..PendulumSpec::default()
            }),
        ),
        (
            "max_episode_steps",
            Box::new(MountainCarSpec {
                max_episode_steps: 0,
                ..MountainCarSpec::default()
            }),
        ),
        (
            "goal_velocity",
            Box::new(MountainCarSpec {
                goal_velocity: f64::INFINITY,
                ..MountainCarSpec::default()
            }),
        ),
        (
            "max_episode_steps",
            Box::new(MountainCarContinuousSpec {
                max_episode_steps: 0,
                ..MountainCarContinuousSpec::default()
            }),
        ),
        (
            "goal_velocity",
            Box::new(MountainCarContinuousSpec {
                goal_velocity: f64::NAN,
                ..MountainCarContinuousSpec::default()
            }),
        ),
        (
            "max_episode_steps",
            Box::new(AcrobotSpec {
                max_episode_steps: 0,
            }),
        ),
    ];
    for (field, spec) in cases {
        assert_eq!(bad_field(spec.as_ref()), field, "{spec:?}");
    }
    // Through a config.
    let spec: Box<dyn EnvSpec> =
        toml::from_str("type = \"Acrobot-v1\"\nmax_episode_steps = 0\n").expect("parses");
    assert_eq!(bad_field(spec.as_ref()), "max_episode_steps");
    // Unknown fields are refused at parse time.
    for (id, _) in specs() {
        let err = toml::from_str::<Box<dyn EnvSpec>>(&format!("type = \"{id}\"\nmax_steps = 5\n"))
            .expect_err("unknown field");
        assert!(err.to_string().contains("max_steps"), "{id}: {err}");
    }
}

#[test]
fn toml_round_trip() {
    for (id, spec) in specs() {
        // The bare type gives Gymnasium's defaults.
        let parsed: Box<dyn EnvSpec> =
            toml::from_str(&format!("type = \"{id}\"\n")).expect("parses");
        assert_eq!(parsed.describe(), spec.describe(), "{id}");
        let text = toml::to_string(&parsed).expect("serialises");
        assert!(text.contains(&format!("type = \"{id}\"")), "{text}");
        let back: Box<dyn EnvSpec> = toml::from_str(&text).expect("parses back");
        assert_eq!(back.describe(), spec.describe(), "{id}");
        let json = serde_json::to_string(&back).expect("json");
        let back: Box<dyn EnvSpec> = serde_json::from_str(&json).expect("json back");
        assert_eq!(back.describe(), spec.describe(), "{id}");
        assert!(spec.describe().contains(id));
    }
    // Every field survives a round trip.
    fn round_trip<T>(spec: T)
    where
        T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug,
    {
        let text = toml::to_string(&spec).expect("serialises");
        let back: T = toml::from_str(&text).expect("parses back");
        assert_eq!(back, spec, "{text}");
    }
    round_trip(CartPoleSpec {
        max_episode_steps: 200,
        sutton_barto_reward: true,
    });
    round_trip(PendulumSpec {
        max_episode_steps: 100,
        g: 9.81,
    });
    round_trip(MountainCarSpec {
        max_episode_steps: 1000,
        goal_velocity: 0.01,
    });
    round_trip(MountainCarContinuousSpec {
        max_episode_steps: 500,
        goal_velocity: -0.25,
    });
    round_trip(AcrobotSpec {
        max_episode_steps: 250,
    });
    // Defaults are Gymnasium's.
    assert_eq!(
        toml::from_str::<CartPoleSpec>("").unwrap(),
        CartPoleSpec::default()
    );
    assert_eq!(CartPoleSpec::default().max_episode_steps, 500);
    assert!(!CartPoleSpec::default().sutton_barto_reward);
    assert_eq!(
        toml::from_str::<PendulumSpec>("").unwrap(),
        PendulumSpec {
            max_episode_steps: 200,
            g: 10.0
        }
    );
    assert_eq!(
        toml::from_str::<MountainCarSpec>("").unwrap(),
        MountainCarSpec {
            max_episode_steps: 200,
            goal_velocity: 0.0
        }
    );
    assert_eq!(
        toml::from_str::<MountainCarContinuousSpec>("").unwrap(),
        MountainCarContinuousSpec {
            max_episode_steps: 999,
            goal_velocity: 0.0
        }
    );
    assert_eq!(
        toml::from_str::<AcrobotSpec>("").unwrap(),
        AcrobotSpec {
            max_episode_steps: 500
        }
    );
}

#[test]
fn spaces_and_ranges_match_gymnasium() {
    let expect: [(&str, usize, ActionSpace); 5] = [
        (cartpole::ID, 4, ActionSpace::Discrete { n: 2 }),
        (
            pendulum::ID,
            3,
            ActionSpace::Continuous {
                low: vec![-2.0],
                high: vec![2.0],
            },
        ),
        (mountain_car::ID, 2, ActionSpace::Discrete { n: 3 }),
        (
            mountain_car_continuous::ID,
            2,
            ActionSpace::Continuous {
                low: vec![-1.0],
                high: vec![1.0],
            },
        ),
        (acrobot::ID, 6, ActionSpace::Discrete { n: 3 }),
    ];
    for ((id, spec), (eid, dim, space)) in specs().into_iter().zip(expect) {
        assert_eq!(id, eid);
        let env = spec.make().unwrap();
        assert_eq!(env.observation_dim(), dim, "{id}");
        assert_eq!(env.action_space(), space, "{id}");
        let (low, high) = env.observation_range().expect("a plotting range");
        assert_eq!((low.len(), high.len()), (dim, dim), "{id}");
        assert!(low.iter().zip(&high).all(|(l, h)| l < h), "{id}");
    }
    assert_eq!(cartpole::THETA_THRESHOLD, 12.0 * 2.0 * PI / 360.0);
    assert_eq!(acrobot::MAX_VEL_1, 4.0 * PI);
    assert_eq!(acrobot::MAX_VEL_2, 9.0 * PI);
    assert_eq!(pendulum::angle_normalize(3.0 * PI / 2.0), -PI / 2.0);
    assert_eq!(acrobot::wrap(3.5, -PI, PI), 3.5 - 2.0 * PI);
}
