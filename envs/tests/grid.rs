//! The `grid-beacon` task: hand-checked transitions (walls, goal, rewards), sensor semantics,
//! determinism, truncation, state access, config errors, and the claim that an
//! observation-dependent duration beats every fixed one.

use gpstps_core::{Action, ActionSpace, EnvError, EnvSpec, Environment, Step, TickContext};
use gpstps_envs::grid::{GridBeacon, GridBeaconSpec, EAST, NORTH, SOUTH, WEST};
use gpstps_envs::{mean_return, run_rule};
use serde::Deserialize;

const TOL: f64 = 1e-12;

/// Distances: `S` (1,1) 3, (1,2) 2, (1,3) 3, (2,2) 1, `G` (3,2) 0.
const SMALL: [&str; 5] = ["#####", "#S..#", "##.##", "##G##", "#####"];

fn small(bump_sensor: bool) -> GridBeaconSpec {
    GridBeaconSpec {
        map: SMALL.iter().map(|r| r.to_string()).collect(),
        noise_std: 0.0,
        bump_sensor,
        goal_reward: 7.0,
        tick_cost: 0.01,
        decision_cost: 0.2,
        bump_cost: 3.0,
        progress_reward: 0.5,
        ..GridBeaconSpec::default()
    }
}

/// Step one whole segment of `dir` for `tau` ticks, stopping early at the episode's end.
fn segment(env: &mut dyn Environment, dir: usize, tau: u32) -> Vec<Step> {
    let mut steps = Vec::new();
    for k in 0..tau {
        let ctx = TickContext {
            tick: 0,
            starts_segment: k == 0,
            remaining: tau - k,
            segment_duration: tau,
        };
        let step = env
            .step(&Action::Discrete(dir), &ctx)
            .expect("consistent contexts are accepted");
        let done = step.terminated || step.truncated;
        steps.push(step);
        if done {
            break;
        }
    }
    steps
}

fn running(step: &Step) -> bool {
    !step.terminated && !step.truncated
}

#[test]
fn hand_checked_walk_with_walls_rewards_and_goal() {
    let mut env = small(true).build().unwrap();
    assert_eq!(env.action_space(), ActionSpace::Discrete { n: 4 });
    assert_eq!(env.observation_dim(), 2);
    assert_eq!(env.reset(1), vec![3.0, 0.0]);
    assert_eq!(env.position(), (1, 1));

    // East twice: closer, then farther again (the dead end at (1,3)).
    let s = segment(&mut env, EAST, 2);
    assert_eq!(s[0].observation, vec![2.0, 0.0]);
    assert!(
        (s[0].reward - (-0.01 - 0.2 + 0.5)).abs() < TOL,
        "{:?}",
        s[0]
    );
    assert_eq!(s[1].observation, vec![3.0, 0.0]);
    assert!((s[1].reward - (-0.01 - 0.5)).abs() < TOL, "{:?}", s[1]);
    assert!(s.iter().all(running));
    assert_eq!(env.position(), (1, 3));

    // North into the wall: no move, a bump, the bump flag set.
    let s = segment(&mut env, NORTH, 1);
    assert_eq!(s[0].observation, vec![3.0, 1.0]);
    assert!(
        (s[0].reward - (-0.01 - 0.2 - 3.0)).abs() < TOL,
        "{:?}",
        s[0]
    );
    assert_eq!(env.position(), (1, 3));
    // East off the map's interior (wall column 4) bumps too.
    let s = segment(&mut env, EAST, 1);
    assert_eq!(s[0].observation, vec![3.0, 1.0]);
    assert_eq!(env.position(), (1, 3));

    // West, then south for 4: the goal is entered on the 2nd tick and ends the episode there.
    let s = segment(&mut env, WEST, 1);
    assert_eq!(s[0].observation, vec![2.0, 0.0]);
    let s = segment(&mut env, SOUTH, 4);
    assert_eq!(s.len(), 2, "the rest of the segment is not run");
    assert!((s[0].reward - (-0.01 - 0.2 + 0.5)).abs() < TOL);
    assert!(running(&s[0]));
    assert_eq!(s[1].observation, vec![0.0, 0.0]);
    assert!(
        (s[1].reward - (-0.01 + 0.5 + 7.0)).abs() < TOL,
        "{:?}",
        s[1]
    );
    assert!(s[1].terminated && !s[1].truncated);
    assert_eq!(env.position(), env.goal());
    assert_eq!(env.ticks(), 7);
    let ctx = TickContext {
        tick: 7,
        starts_segment: true,
        remaining: 1,
        segment_duration: 1,
    };
    assert!(env.step(&Action::Discrete(NORTH), &ctx).is_err());
    // A reset starts over.
    assert_eq!(env.reset(2), vec![3.0, 0.0]);
    assert_eq!(env.position(), (1, 1));
}

#[test]
fn default_map_distances_and_range() {
    let spec = GridBeaconSpec {
        noise_std: 0.0,
        ..GridBeaconSpec::default()
    };
    let mut env = spec.build().unwrap();
    assert_eq!(env.observation_dim(), 1);
    assert_eq!(env.reset(0), vec![23.0]);
    assert_eq!(env.distance_of((8, 1)), Some(16));
    assert_eq!(env.distance_of((8, 12)), Some(5));
    assert_eq!(env.distance_of((0, 0)), None);
    assert_eq!(env.observation_range(), Some((vec![0.0], vec![23.0])));
    // 7 south, 11 east, 5 north reach the goal in 23 ticks with 3 decisions, no bump.
    let mut total = 0.0;
    for (dir, tau) in [(SOUTH, 7), (EAST, 11), (NORTH, 5)] {
        for step in segment(&mut env, dir, tau) {
            total += step.reward;
        }
    }
    assert_eq!(env.position(), env.goal());
    let want = -0.1 * 23.0 - 0.5 * 3.0 + 0.5 * 23.0 + 10.0;
    assert!((total - want).abs() < 1e-9, "{total} vs {want}");
}

#[test]
fn beacon_reading_rounds_quantises_clips_and_is_noisy() {
    let coarse = GridBeaconSpec {
        resolution: 2.0,
        noise_std: 0.5,
        ..small(false)
    }
    .build()
    .unwrap();
    assert_eq!(coarse.reading(3, 0.0), 4.0, "1.5 rounds away from zero");
    assert_eq!(coarse.reading(2, 0.0), 2.0);
    assert_eq!(coarse.reading(1, 0.0), 2.0);
    assert_eq!(coarse.reading(0, 0.0), 0.0);
    assert_eq!(coarse.reading(3, -1.2), 2.0, "(3 - 0.6) / 2 = 1.2 -> 1");
    assert_eq!(coarse.reading(1, -5.0), 0.0, "readings are clipped at 0");

    // Default sensor (std 0.3, resolution 1) at d = 23: off by one with probability
    // P(|z| > 1 / 0.6) = 0.0956, off by two with probability ~1e-6.
    let mut env = GridBeaconSpec::default().build().unwrap();
    let n = 4000;
    let mut off = 0;
    for seed in 0..n {
        let r = env.reset(seed)[0];
        assert_eq!(r.fract(), 0.0);
        assert!((r - 23.0).abs() <= 1.0, "{r}");
        off += usize::from(r != 23.0);
    }
    let rate = off as f64 / n as f64;
    assert!((rate - 0.0956).abs() < 0.02, "off-by-one rate {rate}");
}

/// Observations and rewards of a fixed action sequence.
fn trace(env: &mut GridBeacon, seed: u64) -> Vec<(Vec<f64>, f64)> {
    let mut out = vec![(env.reset(seed), 0.0)];
    for (dir, tau) in [(SOUTH, 4), (WEST, 2), (SOUTH, 5), (EAST, 6)] {
        for s in segment(env, dir, tau) {
            out.push((s.observation, s.reward));
        }
    }
    out
}

#[test]
fn same_seed_same_episode() {
    let spec = GridBeaconSpec {
        noise_std: 1.0,
        ..GridBeaconSpec::default()
    };
    let (mut a, mut b) = (spec.build().unwrap(), spec.build().unwrap());
    let ta = trace(&mut a, 42);
    assert_eq!(ta, trace(&mut b, 42));
    assert_eq!(ta, trace(&mut a, 42), "a reset replays the episode");
    assert_ne!(ta, trace(&mut b, 43));
}

#[test]
fn truncation_at_the_tick_limit_and_termination_on_it() {
    // Bumping west at the start for ever: truncated after max_ticks.
    let spec = GridBeaconSpec {
        max_ticks: 5,
        ..GridBeaconSpec::default()
    };
    let mut env = spec.build().unwrap();
    env.reset(0);
    let s = segment(&mut env, WEST, 6);
    assert_eq!(s.len(), 5);
    assert!(s[..4].iter().all(running));
    assert!(s[4].truncated && !s[4].terminated);
    assert!((s[4].reward - (-0.1 - 1.0)).abs() < TOL);
    assert!(env.step(&Action::Discrete(WEST), &ctx1()).is_err());

    // Entering the goal on the last allowed tick terminates (and does not truncate).
    let spec = GridBeaconSpec {
        max_ticks: 3,
        ..small(false)
    };
    let mut env = spec.build().unwrap();
    env.reset(0);
    let mut last = None;
    for (dir, tau) in [(EAST, 1), (SOUTH, 2)] {
        last = segment(&mut env, dir, tau).pop();
    }
    let last = last.unwrap();
    assert!(last.terminated && !last.truncated, "{last:?}");

    // The rule driver agrees.
    let mut env = GridBeaconSpec::default().build().unwrap();
    let r = run_rule(&mut env, 3, 6, 1000, |_| (Action::Discrete(NORTH), 6)).unwrap();
    assert_eq!(r.ticks, 80);
    assert!(r.truncated && !r.terminated);
}

fn ctx1() -> TickContext {
    TickContext {
        tick: 0,
        starts_segment: true,
        remaining: 1,
        segment_duration: 1,
    }
}

#[test]
fn bad_actions_and_contexts_are_refused() {
    let mut env = GridBeaconSpec::default().build().unwrap();
    env.reset(0);
    assert!(matches!(
        env.step(&Action::Discrete(4), &ctx1()),
        Err(EnvError::BadAction { .. })
    ));
    assert!(matches!(
        env.step(&Action::Continuous(vec![0.0]), &ctx1()),
        Err(EnvError::BadAction { .. })
    ));
    let continuing = TickContext {
        starts_segment: false,
        ..ctx1()
    };
    assert!(
        env.step(&Action::Discrete(SOUTH), &continuing).is_err(),
        "no segment open"
    );
    let open = TickContext {
        remaining: 3,
        segment_duration: 3,
        ..ctx1()
    };
    env.step(&Action::Discrete(SOUTH), &open).unwrap();
    let next = TickContext {
        starts_segment: false,
        remaining: 2,
        segment_duration: 3,
        tick: 1,
    };
    assert!(
        env.step(&Action::Discrete(EAST), &next).is_err(),
        "the action changed"
    );
    assert!(
        env.step(&Action::Discrete(SOUTH), &ctx1()).is_err(),
        "a new segment while one runs"
    );
    env.step(&Action::Discrete(SOUTH), &next).unwrap();
}

#[test]
fn state_is_the_position_and_can_be_set() {
    let spec = GridBeaconSpec {
        noise_std: 0.0,
        ..GridBeaconSpec::default()
    };
    let mut env = spec.build().unwrap();
    env.reset(0);
    assert_eq!(env.state(), Some(vec![1.0, 1.0]));
    env.set_state(&[8.0, 5.0]).unwrap();
    assert_eq!(env.state(), Some(vec![8.0, 5.0]));
    assert_eq!(env.distance(), 12);
    let s = segment(&mut env, EAST, 1);
    assert_eq!(s[0].observation, vec![11.0]);
    for bad in [
        vec![0.0, 0.0],  // a wall
        vec![3.0, 12.0], // the goal
        vec![8.5, 5.0],  // not a cell
        vec![20.0, 1.0], // outside
        vec![-1.0, 1.0],
        vec![8.0],
    ] {
        assert!(env.set_state(&bad).is_err(), "{bad:?}");
    }
    assert_eq!(env.state(), Some(vec![8.0, 6.0]));
}

#[derive(Deserialize)]
struct Config {
    env: Box<dyn EnvSpec>,
}

#[test]
fn config_by_type_name_and_bad_fields_named() {
    let cfg: Config = toml::from_str(
        "[env]\ntype = \"grid-beacon\"\nnoise_std = 0.0\nbump_sensor = true\nmax_ticks = 9\n",
    )
    .unwrap();
    let mut env = cfg.env.make().unwrap();
    assert_eq!(env.reset(0), vec![23.0, 0.0]);
    assert!(cfg.env.describe().contains("bump sensor"));
    assert!(toml::from_str::<Config>("[env]\ntype = \"grid-beacon\"\nbogus = 1\n").is_err());

    let map = |rows: &[&str]| GridBeaconSpec {
        map: rows.iter().map(|r| r.to_string()).collect(),
        ..GridBeaconSpec::default()
    };
    let cases: Vec<(GridBeaconSpec, &str)> = vec![
        (map(&[]), "map"),
        (map(&["#S.G#", "###"]), "map"),
        (map(&["#S..#"]), "map"),
        (map(&["#..G#"]), "map"),
        (map(&["#SSG#"]), "map"),
        (map(&["#S.GG"]), "map"),
        (map(&["#S#G#"]), "map"),
        (map(&["#SxG#"]), "map"),
        (
            GridBeaconSpec {
                noise_std: -0.1,
                ..GridBeaconSpec::default()
            },
            "noise_std",
        ),
        (
            GridBeaconSpec {
                resolution: 0.0,
                ..GridBeaconSpec::default()
            },
            "resolution",
        ),
        (
            GridBeaconSpec {
                goal_reward: f64::NAN,
                ..GridBeaconSpec::default()
            },
            "goal_reward",
        ),
        (
            GridBeaconSpec {
                tick_cost: -1.0,
                ..GridBeaconSpec::default()
            },
            "tick_cost",
        ),
        (
            GridBeaconSpec {
                decision_cost: f64::INFINITY,
                ..GridBeaconSpec::default()
            },
            "decision_cost",
        ),
        (
            GridBeaconSpec {
                bump_cost: -2.0,
                ..GridBeaconSpec::default()
            },
            "bump_cost",
        ),
        (
            GridBeaconSpec {
                progress_reward: f64::NAN,
                ..GridBeaconSpec::default()
            },
            "progress_reward",
        ),
        (
            GridBeaconSpec {
                max_ticks: 0,
                ..GridBeaconSpec::default()
            },
            "max_ticks",
        ),
    ];
    for (spec, field) in cases {
        match spec.make() {
            Err(EnvError::BadConfig { field: f, message }) => {
                assert_eq!(f, field, "{message}")
            }
            Err(other) => panic!("{spec:?}: expected a bad `{field}`, got {other}"),
            Ok(_) => panic!("{spec:?}: accepted, expected a bad `{field}`"),
        }
    }
}

/// The direction the default map's corridor needs at beacon reading `r`.
fn direction(r: f64) -> usize {
    if r >= 17.0 {
        SOUTH
    } else if r >= 6.0 {
        EAST
    } else {
        NORTH
    }
}

/// Cells left to the next corner at reading `r` (the last corridor ends at the goal: 6).
fn to_corner(r: f64) -> u32 {
    let d = r.max(0.0) as u32;
    match direction(r) {
        SOUTH => d - 16,
        EAST => d - 5,
        _ => 6,
    }
}

#[test]
fn an_observation_dependent_duration_beats_every_fixed_one() {
    let mut env = GridBeaconSpec::default().build().unwrap();
    let seeds = 0..400;
    let adaptive = mean_return(&mut env, seeds.clone(), 6, 1000, |obs| {
        (Action::Discrete(direction(obs[0])), to_corner(obs[0]))
    })
    .unwrap();
    let mut best_fixed = f64::NEG_INFINITY;
    for tau in 1..=6 {
        let fixed = mean_return(&mut env, seeds.clone(), 6, 1000, |obs| {
            (Action::Discrete(direction(obs[0])), tau)
        })
        .unwrap();
        best_fixed = best_fixed.max(fixed);
    }
    assert!(
        adaptive > best_fixed + 2.0,
        "adaptive {adaptive} vs best fixed {best_fixed}"
    );
}
