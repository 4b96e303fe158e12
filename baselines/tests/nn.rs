//! NN-STPS policies: fitting, serialisation, configuration errors, determinism.

use gpstps_baselines::{NnActionPolicy, NnDurationPolicy};
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, Policy, PolicyError, StpsRng,
    TaskInfo,
};
use ndarray::Array2;
use rand::{RngExt, SeedableRng};
use std::time::Instant;

fn task() -> TaskInfo {
    TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Discrete { n: 2 },
        tau_max: 6,
        seed: 0,
    }
}

/// Decisions at states uniform on [0, 5] with actions and durations uniform, as an untrained
/// policy would make them; `weight(s, a, tau)` sets the return weights.
fn data(n: usize, seed: u64, weight: impl Fn(f64, usize, u32) -> f64) -> DecisionData {
    let mut rng = StpsRng::seed_from_u64(seed);
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut durations = Vec::new();
    let mut weights = Vec::new();
    for _ in 0..n {
        let s: f64 = rng.random::<f64>() * 5.0;
        let a = rng.random_range(0..2usize);
        let tau = rng.random_range(1..=6u32);
        obs.push(s);
        actions.push(Action::Discrete(a));
        durations.push(tau);
        weights.push(weight(s, a, tau));
    }
    let mean = weights.iter().sum::<f64>() / n as f64;
    DecisionData {
        observations: Array2::from_shape_vec((n, 1), obs).expect("shape"),
        actions,
        durations,
        weights: weights.iter().map(|w| w / mean).collect(),
    }
}

/// "Scatter (1) when s > 2, else grasp (0)" is rewarded.
fn threshold_weight(s: f64, a: usize, _tau: u32) -> f64 {
    if (s > 2.0) == (a == 1) {
        5.0
    } else {
        0.1
    }
}

fn action_log_lik(p: &dyn Policy, d: &DecisionData) -> f64 {
    let mut total = 0.0;
    for i in 0..d.len() {
        let probs = p
            .probabilities(&[d.observations[[i, 0]]])
            .unwrap()
            .expect("discrete");
        total += d.weights[i] * probs[d.actions[i].index().expect("discrete")].ln();
    }
    total / d.weights.iter().sum::<f64>()
}

fn prepared_action(hidden: usize) -> NnActionPolicy {
    let mut p = NnActionPolicy::with_hidden(hidden);
    p.prepare(&task()).expect("valid config");
    p
}

fn prepared_duration(hidden: usize) -> NnDurationPolicy {
    let mut p = NnDurationPolicy::with_hidden(hidden);
    p.prepare(&task()).expect("valid config");
    p
}

fn field_of(e: Result<(), PolicyError>) -> String {
    match e {
        Err(PolicyError::BadConfig { field, .. }) => field,
        other => panic!("expected a BadConfig error, got {other:?}"),
    }
}

#[test]
fn untrained_action_policy_is_uniform() {
    let p = prepared_action(100);
    for s in [0.0, 1.0, 5.0, 20.0] {
        let probs = p.probabilities(&[s]).unwrap().expect("discrete");
        assert!((probs[0] - 0.5).abs() < 0.02, "{probs:?}");
    }
    let mut q = NnActionPolicy {
        initial_probabilities: Some(vec![0.8, 0.2]),
        ..NnActionPolicy::default()
    };
    q.prepare(&task()).expect("valid");
    let probs = q.probabilities(&[1.0]).unwrap().expect("discrete");
    assert!((probs[0] - 0.8).abs() < 0.02, "{probs:?}");
}

#[test]
fn weighted_action_fit_learns_the_threshold_and_raises_the_likelihood() {
    let d = data(300, 1, threshold_weight);
    let mut p = prepared_action(32);
    let before = action_log_lik(&p, &d);
    let mut report = None;
    for _ in 0..3 {
        report = Some(p.fit(&d).expect("fits"));
    }
    let after = action_log_lik(&p, &d);
    assert!(after > before + 0.1, "log-lik {before} -> {after}");
    let report = report.expect("ran");
    assert_eq!(report.points, 300);
    // The report's objective is burn's f32 likelihood; `after` is computed here in f64 from
    // the policy's probabilities.
    let objective = report.objective.expect("has an objective");
    assert!(
        (objective - after).abs() < 1e-5 * after.abs().max(1.0),
        "{objective} vs {after}"
    );
    for s in [0.3, 1.0, 1.5] {
        assert!(
            p.probabilities(&[s]).unwrap().expect("discrete")[1] < 0.2,
            "P(1 | {s}) too high"
        );
        assert_eq!(p.mode(&[s]).unwrap(), Action::Discrete(0));
    }
    for s in [2.7, 3.5, 4.8] {
        assert!(
            p.probabilities(&[s]).unwrap().expect("discrete")[1] > 0.8,
            "P(1 | {s}) too low"
        );
        assert_eq!(p.mode(&[s]).unwrap(), Action::Discrete(1));
    }
    // Sampling follows the probabilities.
    let mut rng = StpsRng::seed_from_u64(9);
    let ones = (0..2000)
        .filter(|_| p.sample(&[4.0], &mut rng).unwrap() == Action::Discrete(1))
        .count();
    let p1 = p.probabilities(&[4.0]).unwrap().expect("discrete")[1];
    assert!((ones as f64 / 2000.0 - p1).abs() < 0.04);
}

#[test]
fn zero_weights_are_ignored() {
    // Rows with zero weight carry the opposite rule; they must not matter.
    let mut d = data(200, 2, threshold_weight);
    let noise = data(
        200,
        3,
        |s, a, _| if (s > 2.0) != (a == 1) { 1.0 } else { 0.0 },
    );
    let mut obs = d.observations.clone().into_raw_vec_and_offset().0;
    obs.extend(noise.observations.iter());
    d.observations = Array2::from_shape_vec((400, 1), obs).expect("shape");
    d.actions.extend(noise.actions);
    d.durations.extend(noise.durations);
    d.weights.extend(noise.weights.iter().map(|_| 0.0));
    let mut p = prepared_action(16);
    let mut q = prepared_action(16);
    let only = data(200, 2, threshold_weight);
    let r = p.fit(&d).expect("fits");
    q.fit(&only).expect("fits");
    assert_eq!(r.points, 200);
    assert_eq!(p, q, "zero-weight rows changed the fit");
}

#[test]
fn continuous_action_fit_learns_a_linear_mean() {
    let t = TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Continuous {
            low: vec![-2.0],
            high: vec![2.0],
        },
        tau_max: 6,
        seed: 0,
    };
    let mut p = NnActionPolicy {
        hidden: 16,
        ..NnActionPolicy::default()
    };
    p.prepare(&t).expect("valid");
    assert!(p.probabilities(&[1.0]).unwrap().is_none());
    let Action::Continuous(a0) = p.mode(&[1.0]).unwrap() else {
        panic!("continuous")
    };
    assert!(
        a0[0].abs() < 0.1,
        "untrained mean {a0:?} is not near the centre"
    );
    let mut rng = StpsRng::seed_from_u64(4);
    let n = 300;
    let s: Vec<f64> = (0..n).map(|_| rng.random::<f64>() * 4.0 - 2.0).collect();
    let d = DecisionData {
        observations: Array2::from_shape_vec((n, 1), s.clone()).expect("shape"),
        actions: s
            .iter()
            .map(|&x| Action::Continuous(vec![0.5 * x + 0.05 * (rng.random::<f64>() - 0.5)]))
            .collect(),
        durations: vec![1; n],
        weights: vec![1.0; n],
    };
    for _ in 0..5 {
        p.fit(&d).expect("fits");
    }
    for x in [-1.5, 0.0, 1.2] {
        let Action::Continuous(a) = p.mode(&[x]).unwrap() else {
            panic!("continuous")
        };
        assert!((a[0] - 0.5 * x).abs() < 0.15, "mean at {x}: {}", a[0]);
    }
    let (_, sd) = p.gaussian(&[0.0]).unwrap().expect("continuous");
    assert!(sd[0] < 0.5, "std did not shrink: {}", sd[0]);
    assert!(sd[0] >= 0.05 * 2.0 - 1e-12, "std below its floor");
    for _ in 0..200 {
        let Action::Continuous(a) = p.sample(&[1.9], &mut rng).unwrap() else {
            panic!("continuous")
        };
        assert!((-2.0..=2.0).contains(&a[0]));
    }
}

#[test]
fn untrained_duration_policy_explores_broadly() {
    let p = prepared_duration(100);
    let a = Action::Discrete(0);
    assert!((p.mean(&[1.0], &a).unwrap() - 3.5).abs() < 0.05);
    assert!((p.std(&[1.0], &a).unwrap() - 6.0 / 12f64.sqrt()).abs() < 1e-6);
    let mut rng = StpsRng::seed_from_u64(5);
    let mut counts = [0usize; 7];
    for _ in 0..3000 {
        counts[p.sample(&[2.0], &a, &mut rng).unwrap() as usize] += 1;
    }
    assert_eq!(counts[0], 0);
    for (tau, c) in counts.iter().enumerate().skip(1) {
        assert!(
            *c > 250,
            "duration {tau} sampled only {c} times: {counts:?}"
        );
    }
}

#[test]
fn duration_fit_learns_a_linear_target() {
    // tau = 1 + s (rounded), all weights 1.
    let mut d = data(300, 6, |_, _, _| 1.0);
    for i in 0..d.len() {
        d.durations[i] = (1.0 + d.observations[[i, 0]]).round() as u32;
    }
    let mut p = prepared_duration(32);
    for _ in 0..4 {
        p.fit(&d).expect("fits");
    }
    let a = Action::Discrete(0);
    // Away from the rounding steps of the target.
    for s in [0.9, 1.1, 2.0, 2.9, 3.1, 3.9] {
        let g = p.mean(&[s], &a).unwrap();
        assert!((g - (1.0 + s)).abs() < 0.35, "g({s}) = {g}");
        assert_eq!(p.mode(&[s], &a).unwrap(), (1.0 + s).round() as u32);
    }
    // The noise shrinks (slowly: rho moves about learning_rate per Adam step) towards the
    // rounding noise (std of U(-0.5, 0.5) ~ 0.29), never below its floor.
    let sd = p.std(&[1.0], &a).unwrap();
    assert!((0.3..1.0).contains(&sd), "sigma = {sd}");
}

#[test]
fn duration_fit_raises_the_weighted_likelihood() {
    // Short durations are rewarded at low states, long ones at high states.
    let d = data(
        300,
        7,
        |s, _, tau| if (s > 2.5) == (tau >= 4) { 3.0 } else { 0.2 },
    );
    let mut p = prepared_duration(32);
    let r0 = p.fit(&all_zero_weights()).expect("empty fit is a no-op");
    assert_eq!(r0.iterations, 0);
    let r1 = p.fit(&d).expect("fits");
    let r2 = p.fit(&d).expect("fits");
    let parse = |note: &str| -> (f64, f64) {
        let tail = note.split("log-lik ").nth(1).expect("note has the log-lik");
        let mut it = tail
            .split(" -> ")
            .map(|v| v.trim().parse::<f64>().expect("number"));
        (it.next().expect("before"), it.next().expect("after"))
    };
    let (b1, a1) = parse(&r1.note);
    let (b2, a2) = parse(&r2.note);
    assert!(
        a1 > b1 && a2 >= b2 - 1e-3 && a2 > b1,
        "{} / {}",
        r1.note,
        r2.note
    );
    let a = Action::Discrete(0);
    assert!(p.mean(&[0.5], &a).unwrap() < 3.0 && p.mean(&[4.5], &a).unwrap() > 4.0);
}

/// One decision with zero weight: nothing to fit.
fn all_zero_weights() -> DecisionData {
    DecisionData {
        observations: Array2::zeros((1, 1)),
        actions: vec![Action::Discrete(0)],
        durations: vec![3],
        weights: vec![0.0],
    }
}

#[test]
fn state_action_duration_input() {
    // tau = 1 after action 0, 5 after action 1, whatever the state.
    let mut d = data(300, 8, |_, _, _| 1.0);
    for i in 0..d.len() {
        d.durations[i] = if d.actions[i] == Action::Discrete(0) {
            1
        } else {
            5
        };
    }
    let mut p = NnDurationPolicy {
        input: DurationInput::StateAction,
        hidden: 16,
        ..NnDurationPolicy::default()
    };
    p.prepare(&task()).expect("valid");
    assert_eq!(p.input(), DurationInput::StateAction);
    for _ in 0..4 {
        p.fit(&d).expect("fits");
    }
    for s in [0.5, 2.0, 4.5] {
        assert_eq!(p.mode(&[s], &Action::Discrete(0)).unwrap(), 1);
        assert_eq!(p.mode(&[s], &Action::Discrete(1)).unwrap(), 5);
    }
}

#[test]
fn serde_round_trip_predicts_identically() {
    let d = data(200, 10, threshold_weight);
    let mut action: Box<dyn Policy> = Box::new(prepared_action(20));
    let mut duration: Box<dyn DurationPolicy> = Box::new(prepared_duration(20));
    action.fit(&d).expect("fits");
    duration.fit(&d).expect("fits");
    let aj = serde_json::to_string(&action).expect("serialises");
    let dj = serde_json::to_string(&duration).expect("serialises");
    assert!(aj.contains(r#""type":"nn_action""#) && dj.contains(r#""type":"nn_duration""#));
    let mut action2: Box<dyn Policy> = serde_json::from_str(&aj).expect("loads");
    let mut duration2: Box<dyn DurationPolicy> = serde_json::from_str(&dj).expect("loads");
    action2
        .prepare(&task())
        .expect("a saved policy prepares again");
    duration2
        .prepare(&task())
        .expect("a saved policy prepares again");
    assert_eq!(serde_json::to_string(&action2).expect("serialises"), aj);
    assert_eq!(serde_json::to_string(&duration2).expect("serialises"), dj);
    let (mut r1, mut r2) = (StpsRng::seed_from_u64(3), StpsRng::seed_from_u64(3));
    for i in 0..50 {
        let s = i as f64 * 0.11;
        let a = Action::Discrete(i % 2);
        assert_eq!(
            action.probabilities(&[s]).unwrap(),
            action2.probabilities(&[s]).unwrap()
        );
        assert_eq!(
            action.sample(&[s], &mut r1).unwrap(),
            action2.sample(&[s], &mut r2).unwrap()
        );
        assert_eq!(
            duration.mean(&[s], &a).unwrap().to_bits(),
            duration2.mean(&[s], &a).unwrap().to_bits()
        );
        assert_eq!(
            duration.std(&[s], &a).unwrap().to_bits(),
            duration2.std(&[s], &a).unwrap().to_bits()
        );
        assert_eq!(
            duration.sample(&[s], &a, &mut r1).unwrap(),
            duration2.sample(&[s], &a, &mut r2).unwrap()
        );
    }
    // A saved policy refuses a task it was not built for.
    let other = TaskInfo {
        tau_max: 4,
        ..task()
    };
    assert!(matches!(
        duration2.prepare(&other),
        Err(PolicyError::Incompatible(_))
    ));
    let other = TaskInfo {
        action_space: ActionSpace::Discrete { n: 3 },
        ..task()
    };
    assert!(matches!(
        action2.prepare(&other),
        Err(PolicyError::Incompatible(_))
    ));
}

#[test]
fn same_data_and_seed_give_identical_weights_on_any_thread() {
    let d = data(300, 11, threshold_weight);
    let fit = |d: DecisionData| {
        let mut a = prepared_action(24);
        let mut t = prepared_duration(24);
        a.fit(&d).expect("fits");
        t.fit(&d).expect("fits");
        a.fit(&d).expect("fits");
        (
            serde_json::to_string(&a).expect("json"),
            serde_json::to_string(&t).expect("json"),
        )
    };
    let here = fit(d.clone());
    let handles: Vec<_> = (0..2)
        .map(|_| {
            let d = d.clone();
            std::thread::spawn(move || fit(d))
        })
        .collect();
    for h in handles {
        assert_eq!(h.join().expect("thread"), here);
    }
    // Another seed gives other weights.
    let mut a = NnActionPolicy {
        hidden: 24,
        seed: 1,
        ..NnActionPolicy::default()
    };
    a.prepare(&task()).expect("valid");
    a.fit(&d).expect("fits");
    a.fit(&d).expect("fits");
    assert_ne!(serde_json::to_string(&a).expect("json"), here.0);
}

#[test]
fn config_from_toml_with_defaults_and_errors_naming_fields() {
    let p: NnDurationPolicy =
        toml::from_str("hidden = 10\nlearning_rate = 0.01\ninput = \"state_action\"")
            .expect("parses");
    assert_eq!(p.hidden, 10);
    assert_eq!(p.epochs, 20);
    assert_eq!(p.input, DurationInput::StateAction);
    assert!(
        toml::from_str::<NnDurationPolicy>("hiden = 10").is_err(),
        "unknown fields are refused"
    );
    assert!(
        toml::from_str::<NnActionPolicy>("min_sd = 0.1").is_err(),
        "unknown fields are refused"
    );
    let p: NnActionPolicy =
        toml::from_str("input_scaling = { fixed = { shift = [2.5], scale = [2.0] } }")
            .expect("parses");
    let mut p2 = p.clone();
    p2.prepare(&task()).expect("valid");
    let bad_scaling: NnActionPolicy =
        toml::from_str("input_scaling = { fixed = { shift = [2.5, 1.0], scale = [2.0, 1.0] } }")
            .expect("parses");

    let t = task();
    let cases_a: Vec<(NnActionPolicy, &str)> = vec![
        (
            NnActionPolicy {
                hidden: 0,
                ..Default::default()
            },
            "hidden",
        ),
        (
            NnActionPolicy {
                learning_rate: -1.0,
                ..Default::default()
            },
            "learning_rate",
        ),
        (
            NnActionPolicy {
                learning_rate: f64::NAN,
                ..Default::default()
            },
            "learning_rate",
        ),
        (
            NnActionPolicy {
                output_scale: -0.1,
                ..Default::default()
            },
            "output_scale",
        ),
        (
            NnActionPolicy {
                min_probability: 0.5,
                ..Default::default()
            },
            "min_probability",
        ),
        (
            NnActionPolicy {
                initial_probabilities: Some(vec![1.0]),
                ..Default::default()
            },
            "initial_probabilities",
        ),
        (
            NnActionPolicy {
                initial_probabilities: Some(vec![0.5, 0.6]),
                ..Default::default()
            },
            "initial_probabilities",
        ),
        (bad_scaling, "input_scaling"),
    ];
    for (mut p, field) in cases_a {
        assert_eq!(field_of(p.prepare(&t)), field);
    }
    let cont = TaskInfo {
        action_space: ActionSpace::Continuous {
            low: vec![0.0],
            high: vec![1.0],
        },
        ..task()
    };
    assert_eq!(
        field_of(
            NnActionPolicy {
                min_std: 0.0,
                ..Default::default()
            }
            .prepare(&cont)
        ),
        "min_std"
    );
    assert_eq!(
        field_of(
            NnActionPolicy {
                initial_std: 0.01,
                ..Default::default()
            }
            .prepare(&cont)
        ),
        "initial_std"
    );
    let unbounded = TaskInfo {
        action_space: ActionSpace::Continuous {
            low: vec![f64::NEG_INFINITY],
            high: vec![1.0],
        },
        ..task()
    };
    assert!(matches!(
        NnActionPolicy::default().prepare(&unbounded),
        Err(PolicyError::Incompatible(_))
    ));

    let cases_d: Vec<(NnDurationPolicy, &str)> = vec![
        (
            NnDurationPolicy {
                hidden: 0,
                ..Default::default()
            },
            "hidden",
        ),
        (
            NnDurationPolicy {
                min_std: 0.0,
                ..Default::default()
            },
            "min_std",
        ),
        (
            NnDurationPolicy {
                min_std: f64::INFINITY,
                ..Default::default()
            },
            "min_std",
        ),
        (
            NnDurationPolicy {
                initial_std: Some(0.2),
                ..Default::default()
            },
            "initial_std",
        ),
        (
            NnDurationPolicy {
                initial_mean: Some(f64::NAN),
                ..Default::default()
            },
            "initial_mean",
        ),
        (
            NnDurationPolicy {
                learning_rate: 0.0,
                ..Default::default()
            },
            "learning_rate",
        ),
    ];
    for (mut p, field) in cases_d {
        assert_eq!(field_of(p.prepare(&t)), field);
    }
}

#[test]
fn fit_refuses_bad_data() {
    let mut p = prepared_duration(8);
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.observations[[3, 0]] = f64::NAN;
    assert!(matches!(p.fit(&d), Err(PolicyError::Fit(_))));
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.weights[2] = -1.0;
    assert!(matches!(p.fit(&d), Err(PolicyError::Fit(_))));
    let mut a = prepared_action(8);
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.actions[0] = Action::Discrete(5);
    assert!(matches!(a.fit(&d), Err(PolicyError::Fit(_))));
    let mut unprepared = NnActionPolicy::default();
    assert!(matches!(
        unprepared.fit(&data(5, 1, |_, _, _| 1.0)),
        Err(PolicyError::Fit(_))
    ));
}

#[test]
fn fit_timing() {
    let d = data(300, 13, threshold_weight);
    for hidden in [10, 100, 300] {
        let mut a = prepared_action(hidden);
        let mut t = prepared_duration(hidden);
        a.fit(&d).expect("fits");
        let start = Instant::now();
        let r = a.fit(&d).expect("fits");
        let ta = start.elapsed();
        let start = Instant::now();
        t.fit(&d).expect("fits");
        let td = start.elapsed();
        let mut rng = StpsRng::seed_from_u64(1);
        let start = Instant::now();
        let ticks = 2000;
        for i in 0..ticks {
            let s = [i as f64 * 0.002];
            let act = a.sample(&s, &mut rng).unwrap();
            t.sample(&s, &act, &mut rng).unwrap();
        }
        let tick = start.elapsed() / ticks;
        eprintln!(
            "H = {hidden}: 300 rows, {} Adam steps: action fit {ta:?}, duration fit {td:?}; \
             one decision (both samples) {tick:?}",
            r.iterations
        );
        assert!(ta.as_secs_f64() < 20.0 && td.as_secs_f64() < 20.0);
    }
}
