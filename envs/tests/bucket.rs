//! The crane-bucket simulation: hand-checked noiseless sequences, the two garbage kinds,
//! determinism, truncation, config errors and round trips.

use gpstps_core::{Action, EnvError, EnvSpec, Environment, Step, TickContext};
use gpstps_envs::bucket::{rms_from_ideal, Bucket, BucketSpec, Garbage};
use gpstps_envs::{GRASP, SCATTER};

const TOL: f64 = 1e-12;

fn segment(env: &mut dyn Environment, action: usize, tau: u32) -> Vec<Step> {
    (0..tau)
        .map(|k| {
            let ctx = TickContext {
                tick: 0,
                starts_segment: k == 0,
                remaining: tau - k,
                segment_duration: tau,
            };
            env.step(&Action::Discrete(action), &ctx)
                .expect("consistent contexts are accepted")
        })
        .collect()
}

fn time_reward(u: f64) -> f64 {
    (-2.5e-4 * (u - 30.0) * (u - 30.0)).exp()
}

/// Run "grasp `g` at weight 0, scatter `d` otherwise" on `env`; returns (return, weights
/// after scatter ticks, seconds, terminated).
fn rule(env: &mut Bucket, seed: u64, g: u32, d: u32) -> (f64, Vec<f64>, f64, bool) {
    let mut obs = env.reset(seed);
    let mut ret = 0.0;
    let mut tick = 0;
    loop {
        let (a, tau) = if obs[0] <= 0.0 {
            (GRASP, g)
        } else {
            (SCATTER, d)
        };
        for k in 0..tau {
            let ctx = TickContext {
                tick,
                starts_segment: k == 0,
                remaining: tau - k,
                segment_duration: tau,
            };
            tick += 1;
            let st = env.step(&Action::Discrete(a), &ctx).expect("valid step");
            ret += st.reward;
            obs = st.observation;
            if st.terminated || st.truncated {
                return (
                    ret,
                    env.scatter_weights().to_vec(),
                    env.elapsed_seconds(),
                    st.terminated,
                );
            }
        }
    }
}

#[test]
fn rms_helper_by_hand() {
    assert!((rms_from_ideal(1.0, &[0.5, 0.0]) - 0.0).abs() < TOL);
    // ideal for K = 2 from 1: [0.5, 0]; m = [1, 0] -> sqrt(0.25 / 2)
    assert!((rms_from_ideal(1.0, &[1.0, 0.0]) - (0.125f64).sqrt()).abs() < TOL);
    assert_eq!(rms_from_ideal(1.0, &[]), 0.0);
}

#[test]
fn noiseless_paper_grasp_one_scatter_one_is_the_ideal_line() {
    let mut env = BucketSpec::noiseless(Garbage::Paper).build().unwrap();
    env.reset(3);
    let s = segment(&mut env, GRASP, 1);
    assert!((s[0].observation[0] - 0.25).abs() < TOL);
    assert_eq!(s[0].reward, 0.0);
    let mut seen = vec![];
    for k in 0..4 {
        let st = segment(&mut env, SCATTER, 1).pop().unwrap();
        seen.push(st.observation[0]);
        if k < 3 {
            assert!(!st.terminated && st.reward == 0.0);
        } else {
            assert!(st.terminated && !st.truncated);
            // m = [0.1875, 0.125, 0.0625, 0] is exactly linear: RMS 0, u = 10 + 20 = 30 s.
            assert!((st.reward - 0.25).abs() < 1e-9, "{}", st.reward);
        }
    }
    let want = [0.1875, 0.125, 0.0625, 0.0];
    for (a, b) in seen.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{seen:?}");
    }
}

#[test]
fn noiseless_paper_overlong_scatter_pays_for_trailing_zeros_and_time() {
    let mut env = BucketSpec::noiseless(Garbage::Paper).build().unwrap();
    env.reset(0);
    segment(&mut env, GRASP, 2); // 0.26 - 0.015 = 0.245
    assert!((env.weight() - 0.245).abs() < TOL);
    let steps = segment(&mut env, SCATTER, 6);
    let last = steps.last().unwrap();
    assert!(last.terminated);
    let w = 0.245;
    let m = [0.75 * w, 0.5 * w, 0.25 * w, 0.0, 0.0, 0.0];
    let rms = rms_from_ideal(w, &m);
    let want = time_reward(20.0 + 30.0) * w * (-7.0 * rms).exp();
    assert!(
        (last.reward - want).abs() < 1e-12,
        "{} vs {want}",
        last.reward
    );
    assert_eq!(env.scatter_weights(), &m[..]);
}

#[test]
fn noiseless_magnet_clumps_of_a_fixed_fraction() {
    let mut env = BucketSpec::noiseless(Garbage::Magnet).build().unwrap();
    env.reset(0);
    segment(&mut env, GRASP, 3);
    assert!((env.weight() - 0.25).abs() < TOL);
    let steps = segment(&mut env, SCATTER, 2);
    // clumps of 0.35 * 0.25 = 0.0875: 0.1625, then the rest 0.075 < 0.0875 (the smallest
    // clump) goes with the second clump: 0.
    let m: Vec<f64> = steps.iter().map(|s| s.observation[0]).collect();
    let want = [0.1625, 0.0];
    for (a, b) in m.iter().zip(want) {
        assert!((a - b).abs() < 1e-12, "{m:?}");
    }
    let last = steps.last().unwrap();
    assert!(last.terminated);
    let r = time_reward(40.0) * 0.25 * (-7.0 * rms_from_ideal(0.25, &want)).exp();
    assert!((last.reward - r).abs() < 1e-12);
}

#[test]
fn grasp_tables_paper_short_suffices_magnet_grows() {
    let paper = BucketSpec::new(Garbage::Paper).build().unwrap();
    let magnet = BucketSpec::new(Garbage::Magnet).build().unwrap();
    for tau in 2..=6 {
        assert!(
            paper.grasp_gain(tau) <= paper.grasp_gain(1),
            "paper tau {tau}"
        );
    }
    for tau in 1..4 {
        assert!(
            magnet.grasp_gain(tau + 1) > 1.15 * magnet.grasp_gain(tau),
            "magnet {tau}"
        );
    }
    assert!((magnet.grasp_gain(6) - 0.30).abs() < TOL);
    assert!(magnet.grasp_gain(1) < 0.5 * paper.grasp_gain(1));
}

#[test]
fn a_new_grasp_drops_the_content_first() {
    let mut env = BucketSpec::noiseless(Garbage::Magnet).build().unwrap();
    env.reset(0);
    segment(&mut env, GRASP, 4);
    assert!((env.weight() - 0.30).abs() < TOL);
    let s = segment(&mut env, GRASP, 2);
    assert_eq!(s[0].observation[0], 0.0, "the bucket opened");
    assert!(
        (s[1].observation[0] - 0.17).abs() < TOL,
        "loads do not add up"
    );
}

#[test]
fn scatter_from_empty_terminates_with_zero() {
    let mut env = BucketSpec::default().build().unwrap();
    env.reset(1);
    let s = segment(&mut env, SCATTER, 2);
    assert!(s[1].terminated);
    assert_eq!(s[1].reward, 0.0);
}

#[test]
fn paper_falls_gradually_magnet_in_clumps() {
    // Per-tick falls relative to the load over many seeds (grasp 1 / 4, then scatter ticks).
    let mut zero_falls = [0usize; 2];
    let mut ticks = [0usize; 2];
    let mut big_falls = [0usize; 2];
    for (k, garbage) in [Garbage::Paper, Garbage::Magnet].into_iter().enumerate() {
        let mut env = BucketSpec::new(garbage).build().unwrap();
        for seed in 0..200 {
            env.reset(seed);
            segment(&mut env, GRASP, if k == 0 { 1 } else { 4 });
            let load = env.weight();
            let mut prev = load;
            for _ in 0..30 {
                let st = segment(&mut env, SCATTER, 1).pop().unwrap();
                let fall = (prev - st.observation[0]) / load;
                prev = st.observation[0];
                if st.terminated {
                    break;
                }
                ticks[k] += 1;
                if fall == 0.0 {
                    zero_falls[k] += 1;
                }
                if fall > 0.4 {
                    big_falls[k] += 1;
                }
            }
        }
    }
    let zf = |k: usize| zero_falls[k] as f64 / ticks[k] as f64;
    assert!(zf(0) < 0.02, "paper falls on almost every tick: {}", zf(0));
    assert!(zf(1) > 0.25, "magnet often drops nothing: {}", zf(1));
    assert!(big_falls[0] as f64 / (ticks[0] as f64) < 0.05);
    assert!(big_falls[1] as f64 / (ticks[1] as f64) > 0.1);
}

fn mean_return(garbage: Garbage, g: u32, d: u32, n: u64) -> f64 {
    let mut env = BucketSpec::new(garbage).build().unwrap();
    (0..n).map(|s| rule(&mut env, s, g, d).0).sum::<f64>() / n as f64
}

#[test]
fn best_grasp_duration_is_short_for_paper_and_long_for_magnet() {
    let best = |garbage| {
        let mut best = (0, 0, f64::MIN);
        for g in 1..=6 {
            for d in 1..=3 {
                let r = mean_return(garbage, g, d, 1500);
                if r > best.2 {
                    best = (g, d, r);
                }
            }
        }
        best
    };
    let p = best(Garbage::Paper);
    let m = best(Garbage::Magnet);
    eprintln!("best paper rule {p:?}, best magnet rule {m:?}");
    assert_eq!(p.0, 1, "paper {p:?}");
    assert!((3..=4).contains(&m.0), "magnet {m:?}");
    // the initial-policy durations of the example
    eprintln!(
        "grasp 2 scatter 3: paper {:.4}, magnet {:.4}",
        mean_return(Garbage::Paper, 2, 3, 1500),
        mean_return(Garbage::Magnet, 2, 3, 1500)
    );
}

#[test]
fn same_seed_same_episode() {
    for garbage in [Garbage::Paper, Garbage::Magnet] {
        let mut a = BucketSpec::new(garbage).build().unwrap();
        let mut b = BucketSpec::new(garbage).build().unwrap();
        let ra = rule(&mut a, 42, 3, 2);
        let rb = rule(&mut b, 42, 3, 2);
        assert_eq!(ra, rb);
        let rc = rule(&mut a, 43, 3, 2);
        assert_ne!(ra.1, rc.1);
    }
}

#[test]
fn truncation_pays_the_partial_return() {
    let mut spec = BucketSpec::noiseless(Garbage::Paper);
    spec.max_ticks = 3;
    let mut env = spec.build().unwrap();
    env.reset(0);
    segment(&mut env, GRASP, 1);
    let steps: Vec<Step> = (0..2)
        .map(|k| {
            env.step(
                &Action::Discrete(SCATTER),
                &TickContext {
                    tick: 1 + k,
                    starts_segment: k == 0,
                    remaining: 5 - k as u32,
                    segment_duration: 5,
                },
            )
            .unwrap()
        })
        .collect();
    assert_eq!(steps[0].reward, 0.0);
    let last = &steps[1];
    assert!(last.truncated && !last.terminated);
    let m = [0.1875, 0.125];
    let want = time_reward(20.0) * 0.25 * (-7.0 * rms_from_ideal(0.25, &m)).exp();
    assert!((last.reward - want).abs() < 1e-12);
    assert!(env
        .step(
            &Action::Discrete(SCATTER),
            &TickContext {
                tick: 3,
                starts_segment: true,
                remaining: 1,
                segment_duration: 1
            }
        )
        .is_err());
    // grasps only: truncated with 0
    let mut env = BucketSpec::default().build().unwrap();
    let (ret, m, _, term) = rule(&mut env, 0, 1000, 1);
    assert!(!term && m.is_empty() && ret == 0.0);
}

#[test]
fn bad_actions_and_contexts() {
    let mut env = BucketSpec::default().build().unwrap();
    env.reset(0);
    let ctx = TickContext {
        tick: 0,
        starts_segment: true,
        remaining: 2,
        segment_duration: 2,
    };
    assert!(matches!(
        env.step(&Action::Discrete(2), &ctx),
        Err(EnvError::BadAction { .. })
    ));
    env.step(&Action::Discrete(GRASP), &ctx).unwrap();
    let next = TickContext {
        tick: 1,
        starts_segment: false,
        remaining: 1,
        segment_duration: 2,
    };
    assert!(env.step(&Action::Discrete(SCATTER), &next).is_err());
}

fn bad_field(spec: &BucketSpec) -> String {
    match spec.build() {
        Err(EnvError::BadConfig { field, .. }) => field,
        other => panic!("expected BadConfig, got {other:?}"),
    }
}

#[test]
fn bad_config_fields_are_named() {
    let mut s = BucketSpec::new(Garbage::Paper);
    s.clump_probability = Some(0.5);
    assert_eq!(bad_field(&s), "clump_probability");
    let mut s = BucketSpec::new(Garbage::Magnet);
    s.fall_fraction = Some(0.5);
    assert_eq!(bad_field(&s), "fall_fraction");
    let mut s = BucketSpec::new(Garbage::Magnet);
    s.clump_min = Some(0.6);
    assert_eq!(bad_field(&s), "clump_max");
    let mut s = BucketSpec::new(Garbage::Paper);
    s.grasp_gain = Some(vec![]);
    assert_eq!(bad_field(&s), "grasp_gain");
    s.grasp_gain = Some(vec![0.1, -1.0]);
    assert_eq!(bad_field(&s), "grasp_gain");
    type Edit = Box<dyn Fn(&mut BucketSpec)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("grasp_leak", Box::new(|s| s.grasp_leak = Some(-0.1))),
        (
            "grasp_noise_sd",
            Box::new(|s| s.grasp_noise_sd = Some(f64::NAN)),
        ),
        ("fall_fraction", Box::new(|s| s.fall_fraction = Some(1.5))),
        ("fall_noise_sd", Box::new(|s| s.fall_noise_sd = Some(-1.0))),
        ("gamma", Box::new(|s| s.gamma = -1.0)),
        ("beta", Box::new(|s| s.beta = f64::INFINITY)),
        ("u_min", Box::new(|s| s.u_min = f64::NAN)),
        ("grasp_seconds", Box::new(|s| s.grasp_seconds = -1.0)),
        ("scatter_seconds", Box::new(|s| s.scatter_seconds = -1.0)),
        ("empty_threshold", Box::new(|s| s.empty_threshold = -1.0)),
        ("max_ticks", Box::new(|s| s.max_ticks = 0)),
    ];
    for (field, f) in cases {
        let mut s = BucketSpec::new(Garbage::Paper);
        f(&mut s);
        assert_eq!(bad_field(&s), field);
    }
    let err = toml::from_str::<BucketSpec>("garbage = \"paper\"\nbogus = 1\n").unwrap_err();
    assert!(err.to_string().contains("bogus"), "{err}");
    let err = toml::from_str::<BucketSpec>("garbage = \"glass\"\n").unwrap_err();
    assert!(err.to_string().contains("glass"), "{err}");
}

#[test]
fn toml_round_trip() {
    let spec: BucketSpec = toml::from_str("garbage = \"magnet\"\n").unwrap();
    assert_eq!(spec, BucketSpec::new(Garbage::Magnet));
    let spec: BucketSpec = toml::from_str("").unwrap();
    assert_eq!(spec, BucketSpec::default());
    let mut custom = BucketSpec::noiseless(Garbage::Magnet);
    custom.grasp_gain = Some(vec![0.1, 0.2]);
    custom.max_ticks = 12;
    let text = toml::to_string(&custom).unwrap();
    assert_eq!(toml::from_str::<BucketSpec>(&text).unwrap(), custom);
    let boxed: Box<dyn EnvSpec> =
        toml::from_str("type = \"crane-bucket\"\ngarbage = \"paper\"\nmax_ticks = 9\n").unwrap();
    assert!(boxed.describe().contains("Paper"));
    let json = serde_json::to_string(&(Box::new(custom.clone()) as Box<dyn EnvSpec>)).unwrap();
    assert!(json.contains("crane-bucket"));
    let back: Box<dyn EnvSpec> = serde_json::from_str(&json).unwrap();
    let env = back.make().unwrap();
    assert_eq!(env.observation_dim(), 1);
}
