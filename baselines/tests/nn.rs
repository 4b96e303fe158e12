//! NN-STPS policies: fitting, serialisation, configuration errors, determinism.

use gpstps_baselines::{NnActionPolicy, NnActionSpec, NnDurationPolicy, NnDurationSpec};
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, DurationSpec, Policy,
    PolicyError, PolicySpec, StpsRng, TaskInfo,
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
        duration_draws: Vec::new(),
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

fn built_action(hidden: usize) -> NnActionPolicy {
    NnActionSpec::with_hidden(hidden)
        .build_policy(&task())
        .expect("valid config")
}

fn built_duration(hidden: usize) -> NnDurationPolicy {
    NnDurationSpec::with_hidden(hidden)
        .build_policy(&task())
        .expect("valid config")
}

fn field_of<T: std::fmt::Debug>(e: Result<T, PolicyError>) -> String {
    match e {
        Err(PolicyError::BadConfig { field, .. }) => field,
        other => panic!("expected a BadConfig error, got {other:?}"),
    }
}

#[test]
fn untrained_action_policy_is_uniform() {
    let p = built_action(100);
    for s in [0.0, 1.0, 5.0, 20.0] {
        let probs = p.probabilities(&[s]).unwrap().expect("discrete");
        assert!((probs[0] - 0.5).abs() < 0.02, "{probs:?}");
    }
    let q = NnActionSpec {
        initial_probabilities: Some(vec![0.8, 0.2]),
        ..NnActionSpec::default()
    }
    .build_policy(&task())
    .expect("valid");
    let probs = q.probabilities(&[1.0]).unwrap().expect("discrete");
    assert!((probs[0] - 0.8).abs() < 0.02, "{probs:?}");
}

#[test]
fn weighted_action_fit_learns_the_threshold_and_raises_the_likelihood() {
    let d = data(300, 1, threshold_weight);
    let mut p = built_action(32);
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
    let mut p = built_action(16);
    let mut q = built_action(16);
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
    let mut p = NnActionSpec::with_hidden(16)
        .build_policy(&t)
        .expect("valid");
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
        duration_draws: Vec::new(),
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
    let p = built_duration(100);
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
    let mut p = built_duration(32);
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
    let mut p = built_duration(32);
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
        duration_draws: Vec::new(),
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
    let mut p = NnDurationSpec {
        input: DurationInput::StateAction,
        ..NnDurationSpec::with_hidden(16)
    }
    .build_policy(&task())
    .expect("valid");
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
    let mut action = NnActionSpec::with_hidden(20).build(&task()).expect("valid");
    let mut duration = NnDurationSpec::with_hidden(20)
        .build(&task())
        .expect("valid");
    action.fit(&d).expect("fits");
    duration.fit(&d).expect("fits");
    let aj = serde_json::to_string(&action).expect("serialises");
    let dj = serde_json::to_string(&duration).expect("serialises");
    assert!(aj.contains(r#""type":"nn_action""#) && dj.contains(r#""type":"nn_duration""#));
    // A saved policy acts as it is loaded, with no further step.
    let action2: Box<dyn Policy> = serde_json::from_str(&aj).expect("loads");
    let duration2: Box<dyn DurationPolicy> = serde_json::from_str(&dj).expect("loads");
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
    // A saved policy refuses an observation of another length.
    assert!(action2.probabilities(&[1.0, 2.0]).is_err());
    assert!(action2.sample(&[], &mut r1).is_err());
    assert!(duration2.mean(&[1.0, 2.0], &Action::Discrete(0)).is_err());
}

/// `json` with the value at `path` (keys from the top) replaced by `value`.
fn edited(json: &str, path: &[&str], value: serde_json::Value) -> String {
    let mut v: serde_json::Value = serde_json::from_str(json).expect("JSON");
    let mut at = &mut v;
    for key in path {
        at = at.get_mut(*key).expect("the path exists");
    }
    *at = value;
    v.to_string()
}

#[test]
fn a_saved_policy_whose_state_does_not_match_is_refused_at_load() {
    let d = data(50, 14, threshold_weight);
    let mut action = NnActionSpec::with_hidden(6).build(&task()).expect("valid");
    let mut duration = NnDurationSpec::with_hidden(6)
        .build(&task())
        .expect("valid");
    action.fit(&d).expect("fits");
    duration.fit(&d).expect("fits");
    let aj = serde_json::to_string(&action).expect("serialises");
    let dj = serde_json::to_string(&duration).expect("serialises");
    let refused = |what: &str, json: String, duration_policy: bool| {
        let err = if duration_policy {
            serde_json::from_str::<Box<dyn DurationPolicy>>(&json)
                .map(|_| ())
                .expect_err(what)
        } else {
            serde_json::from_str::<Box<dyn Policy>>(&json)
                .map(|_| ())
                .expect_err(what)
        };
        assert!(err.to_string().contains("saved nn_"), "{what}: {err}");
    };
    let three = serde_json::json!({"type": "discrete", "n": 3});
    refused(
        "more actions than outputs",
        edited(&aj, &["state", "space"], three),
        false,
    );
    refused(
        "another hidden size",
        edited(&aj, &["settings", "hidden"], 7.into()),
        false,
    );
    refused(
        "another observation length",
        edited(&aj, &["state", "observation_dim"], 2.into()),
        false,
    );
    refused(
        "a short weight vector",
        edited(
            &aj,
            &["state", "net", "params", "b2"],
            serde_json::json!([0.0]),
        ),
        false,
    );
    refused(
        "a noise parameter on a discrete policy",
        edited(&aj, &["state", "net", "rho"], serde_json::json!([0.0])),
        false,
    );
    refused(
        "a short scaler",
        edited(
            &aj,
            &["state", "net", "scaler", "scale"],
            serde_json::json!([]),
        ),
        false,
    );
    refused(
        "settings the task does not allow",
        edited(&aj, &["settings", "min_probability"], 0.7.into()),
        false,
    );
    refused(
        "tau_max 0",
        edited(&dj, &["state", "tau_max"], 0.into()),
        true,
    );
    refused(
        "another input length",
        edited(&dj, &["state", "input_dim"], 3.into()),
        true,
    );
    refused(
        "two noise parameters",
        edited(&dj, &["state", "net", "rho"], serde_json::json!([0.0, 0.0])),
        true,
    );
    refused(
        "an initial std below its floor",
        edited(&dj, &["settings", "initial_std"], 0.1.into()),
        true,
    );
    // The unedited forms load (the edits are what is refused).
    serde_json::from_str::<Box<dyn Policy>>(&aj).expect("loads");
    serde_json::from_str::<Box<dyn DurationPolicy>>(&dj).expect("loads");
}

#[test]
fn same_data_and_seed_give_identical_weights_on_any_thread() {
    let d = data(300, 11, threshold_weight);
    let fit = |d: DecisionData| {
        let mut a = built_action(24);
        let mut t = built_duration(24);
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
    let mut a = NnActionSpec {
        seed: 1,
        ..NnActionSpec::with_hidden(24)
    }
    .build_policy(&task())
    .expect("valid");
    a.fit(&d).expect("fits");
    a.fit(&d).expect("fits");
    assert_ne!(serde_json::to_string(&a).expect("json"), here.0);
}

#[test]
fn initial_weights_depend_on_the_settings_seed_and_the_run_seed() {
    let weights = |seed: u64, run_seed: u64| {
        let task = TaskInfo {
            seed: run_seed,
            ..task()
        };
        let spec = NnActionSpec {
            seed,
            ..NnActionSpec::with_hidden(5)
        };
        let a = spec
            .build_policy(&task)
            .expect("valid")
            .state
            .net
            .params()
            .clone();
        let spec = NnDurationSpec {
            seed,
            ..NnDurationSpec::with_hidden(5)
        };
        let d = spec
            .build_policy(&task)
            .expect("valid")
            .state
            .net
            .params()
            .clone();
        (a, d)
    };
    assert_eq!(weights(0, 0), weights(0, 0), "two builds agree");
    for (other, what) in [
        (weights(1, 0), "settings seed"),
        (weights(0, 1), "run seed"),
    ] {
        let here = weights(0, 0);
        assert_ne!(
            other.0.w1, here.0.w1,
            "the {what} changes the action network"
        );
        assert_ne!(
            other.1.w1, here.1.w1,
            "the {what} changes the duration network"
        );
    }
}

#[test]
fn config_from_toml_with_defaults_and_errors_naming_fields() {
    let p: NnDurationSpec =
        toml::from_str("hidden = 10\nlearning_rate = 0.01\ninput = \"state_action\"")
            .expect("parses");
    assert_eq!(p.hidden, 10);
    assert_eq!(p.epochs, 20);
    assert_eq!(p.input, DurationInput::StateAction);
    assert!(
        toml::from_str::<NnDurationSpec>("hiden = 10").is_err(),
        "unknown fields are refused"
    );
    assert!(
        toml::from_str::<NnActionSpec>("min_sd = 0.1").is_err(),
        "unknown fields are refused"
    );
    let p: NnActionSpec =
        toml::from_str("input_scaling = { fixed = { shift = [2.5], scale = [2.0] } }")
            .expect("parses");
    p.build_policy(&task()).expect("valid");
    assert!(
        toml::from_str::<NnActionSpec>("state = {}").is_err(),
        "a config holds settings only"
    );
    let bad_scaling: NnActionSpec =
        toml::from_str("input_scaling = { fixed = { shift = [2.5, 1.0], scale = [2.0, 1.0] } }")
            .expect("parses");

    let t = task();
    let cases_a: Vec<(NnActionSpec, &str)> = vec![
        (
            NnActionSpec {
                hidden: 0,
                ..Default::default()
            },
            "hidden",
        ),
        (
            NnActionSpec {
                learning_rate: -1.0,
                ..Default::default()
            },
            "learning_rate",
        ),
        (
            NnActionSpec {
                learning_rate: f64::NAN,
                ..Default::default()
            },
            "learning_rate",
        ),
        (
            NnActionSpec {
                output_scale: -0.1,
                ..Default::default()
            },
            "output_scale",
        ),
        (
            NnActionSpec {
                min_probability: 0.5,
                ..Default::default()
            },
            "min_probability",
        ),
        (
            NnActionSpec {
                initial_probabilities: Some(vec![1.0]),
                ..Default::default()
            },
            "initial_probabilities",
        ),
        (
            NnActionSpec {
                initial_probabilities: Some(vec![0.5, 0.6]),
                ..Default::default()
            },
            "initial_probabilities",
        ),
        (bad_scaling, "input_scaling"),
    ];
    for (p, field) in cases_a {
        assert_eq!(field_of(p.build(&t)), field);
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
            NnActionSpec {
                min_std: 0.0,
                ..Default::default()
            }
            .build(&cont)
        ),
        "min_std"
    );
    assert_eq!(
        field_of(
            NnActionSpec {
                initial_std: 0.01,
                ..Default::default()
            }
            .build(&cont)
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
        NnActionSpec::default().build(&unbounded),
        Err(PolicyError::Incompatible(_))
    ));

    let cases_d: Vec<(NnDurationSpec, &str)> = vec![
        (
            NnDurationSpec {
                hidden: 0,
                ..Default::default()
            },
            "hidden",
        ),
        (
            NnDurationSpec {
                min_std: 0.0,
                ..Default::default()
            },
            "min_std",
        ),
        (
            NnDurationSpec {
                min_std: f64::INFINITY,
                ..Default::default()
            },
            "min_std",
        ),
        (
            NnDurationSpec {
                initial_std: Some(0.2),
                ..Default::default()
            },
            "initial_std",
        ),
        (
            NnDurationSpec {
                initial_mean: Some(f64::NAN),
                ..Default::default()
            },
            "initial_mean",
        ),
        (
            NnDurationSpec {
                learning_rate: 0.0,
                ..Default::default()
            },
            "learning_rate",
        ),
    ];
    for (p, field) in cases_d {
        assert_eq!(field_of(p.build(&t)), field);
    }
}

#[test]
fn fit_refuses_bad_data() {
    let mut p = built_duration(8);
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.observations[[3, 0]] = f64::NAN;
    assert!(matches!(p.fit(&d), Err(PolicyError::Fit { .. })));
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.weights[2] = -1.0;
    assert!(matches!(p.fit(&d), Err(PolicyError::Fit { .. })));
    let mut a = built_action(8);
    let mut d = data(10, 12, |_, _, _| 1.0);
    d.actions[0] = Action::Discrete(5);
    assert!(matches!(a.fit(&d), Err(PolicyError::Fit { .. })));
    // Observations of another length than the policy was built for.
    let mut wide = data(5, 1, |_, _, _| 1.0);
    wide.observations = Array2::zeros((5, 2));
    assert!(matches!(a.fit(&wide), Err(PolicyError::Fit { .. })));
}

#[test]
fn fit_timing() {
    let d = data(300, 13, threshold_weight);
    for hidden in [10, 100, 300] {
        let mut a = built_action(hidden);
        let mut t = built_duration(hidden);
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
