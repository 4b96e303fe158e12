//! Data-driven GP models (docs/method.md, "Scaling and initial values"): a policy whose
//! settings leave the kernel unset learns the same on inputs in any units, keeps its input
//! standardisation with its learned state, starts from values read off its first fit's data,
//! and an untrained duration policy explores 1..tau_max whatever tau_max is.

use gpstps_core::rng::stream_rng;
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationPolicy, DurationSpec, Policy,
    PolicySpec, TaskInfo,
};
use gpstps_kernels::SquaredExponentialArd;
use gpstps_policies::{
    GpCategoricalSpec, GpContinuousPolicy, GpContinuousSpec, GpDurationPolicy, GpDurationSpec,
    InputScaling, TargetScale,
};
use ndarray::{Array1, Array2};

fn task(action_space: ActionSpace, observation_dim: usize, tau_max: u32) -> TaskInfo {
    TaskInfo {
        observation_dim,
        action_space,
        tau_max,
        seed: 0,
    }
}

fn continuous_task() -> TaskInfo {
    task(
        ActionSpace::Continuous {
            low: vec![-2.0],
            high: vec![2.0],
        },
        2,
        8,
    )
}

/// 120 decisions on two inputs of very different spread (a position in [0, 3] and a
/// temperature in [15, 25]): the action is a smooth function of both, the duration grows with
/// the position, the class is the position's third; weights favour one half.
fn data(input_scale: f64) -> DecisionData {
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut durations = Vec::new();
    let mut weights = Vec::new();
    for i in 0..120 {
        let u = i as f64 / 119.0;
        let position = 3.0 * u;
        let temperature = 15.0 + 10.0 * ((i * 37) % 120) as f64 / 119.0;
        obs.push(position * input_scale);
        obs.push(temperature * input_scale);
        actions.push(Action::Continuous(vec![(1.5 * (2.0 * position).sin()
            - 0.1 * (temperature - 20.0))
            .clamp(-2.0, 2.0)]));
        durations.push(1 + (position * 2.0) as u32);
        weights.push(if i % 2 == 0 { 2.0 } else { 0.5 });
    }
    let observations = Array2::from_shape_vec((120, 2), obs).unwrap();
    DecisionData {
        observations,
        actions,
        durations,
        weights,
        duration_draws: Vec::new(),
    }
}

fn categorical_data(input_scale: f64) -> DecisionData {
    let mut d = data(input_scale);
    d.actions = (0..d.len())
        .map(|i| Action::Discrete(((3.0 * i as f64 / 120.0) as usize).min(2)))
        .collect();
    d
}

/// Test points inside and beyond the data, in the original units.
fn probes() -> Vec<[f64; 2]> {
    vec![
        [0.2, 16.0],
        [1.1, 24.0],
        [1.7, 19.5],
        [2.9, 21.0],
        [4.0, 30.0],
    ]
}

fn scaled(p: &[f64; 2], s: f64) -> Vec<f64> {
    vec![p[0] * s, p[1] * s]
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs())),
        "{what}: {a} against {b}"
    );
}

/// Fits run to convergence, so that what is compared is the optimum, not where an iteration
/// budget happened to stop two trajectories that differ by rounding.
fn converged() -> gpstps_policies::GpSettings {
    let mut gp = gpstps_policies::GpSettings::data_driven();
    // Five pseudo-inputs, not the rule's twelve for these 120 rows in 2 dimensions: the rule
    // counts rows and inputs, never their units, so it is the same at every scale; with more
    // free pseudo-inputs the optimum is flatter than the tolerance below.
    gp.inducing_points = Some(gpstps_policies::model::InducingCount::Fixed(5));
    gp.optimiser.max_iters = 5000;
    gp.optimiser.max_restarts = 20;
    gp
}

/// How close two fits' outputs must be: the optimiser's tolerances, not rounding.
const FIT_TOLERANCE: f64 = 1e-3;

#[test]
fn a_data_driven_policy_acts_the_same_on_inputs_in_other_units() {
    for input_scale in [1000.0, 1e-3] {
        let spec = GpContinuousSpec {
            gp: converged(),
            ..GpContinuousSpec::default()
        };
        let mut plain = spec.build(&continuous_task()).unwrap();
        let mut rescaled = spec.build(&continuous_task()).unwrap();
        plain.fit(&data(1.0)).unwrap();
        rescaled.fit(&data(input_scale)).unwrap();
        for p in probes() {
            let (a, b) = (
                plain.mode(&p).unwrap(),
                rescaled.mode(&scaled(&p, input_scale)).unwrap(),
            );
            let (Action::Continuous(a), Action::Continuous(b)) = (a, b) else {
                panic!("continuous actions")
            };
            close(
                a[0],
                b[0],
                FIT_TOLERANCE,
                &format!("action at {p:?}, inputs x {input_scale}"),
            );
        }
        // The lengthscales it reports are in the inputs' own units.
        let (la, lb) = (
            plain.input_lengthscales().unwrap(),
            rescaled.input_lengthscales().unwrap(),
        );
        for k in 0..2 {
            close(la[k] * input_scale, lb[k], FIT_TOLERANCE, "lengthscale");
        }

        let duration_task = task(ActionSpace::Discrete { n: 3 }, 2, 8);
        let spec = GpDurationSpec {
            input: DurationInput::StateAction,
            gp: converged(),
            ..GpDurationSpec::default()
        };
        let mut plain = spec.build(&duration_task).unwrap();
        let mut rescaled = spec.build(&duration_task).unwrap();
        plain.fit(&categorical_data(1.0)).unwrap();
        rescaled.fit(&categorical_data(input_scale)).unwrap();
        let categorical = GpCategoricalSpec {
            gp: converged(),
            ..GpCategoricalSpec::default()
        };
        let mut categorical_plain = categorical.build_policy(&duration_task).unwrap();
        let mut categorical_rescaled = categorical.build_policy(&duration_task).unwrap();
        categorical_plain.fit(&categorical_data(1.0)).unwrap();
        categorical_rescaled
            .fit(&categorical_data(input_scale))
            .unwrap();
        for p in probes() {
            let q = scaled(&p, input_scale);
            let action = Action::Discrete(1);
            close(
                plain.mean(&p, &action).unwrap(),
                rescaled.mean(&q, &action).unwrap(),
                FIT_TOLERANCE,
                "duration mean",
            );
            close(
                plain.std(&p, &action).unwrap(),
                rescaled.std(&q, &action).unwrap(),
                FIT_TOLERANCE,
                "duration std",
            );
            let (pa, pb) = (
                categorical_plain.class_probabilities(&p).unwrap(),
                categorical_rescaled.class_probabilities(&q).unwrap(),
            );
            for k in 0..3 {
                close(pa[k], pb[k], FIT_TOLERANCE, "class probability");
            }
        }
    }
}

/// The check above can fail: a configured model (its kernel set, in the inputs' units)
/// learns something else when the inputs are a thousand times larger.
#[test]
fn a_configured_policy_depends_on_the_inputs_units() {
    let mut spec = GpContinuousSpec::default();
    spec.gp.kernel = Some(Box::new(
        SquaredExponentialArd::new(1.0, vec![1.0, 1.0]).unwrap(),
    ));
    let mut plain = spec.build(&continuous_task()).unwrap();
    let mut rescaled = spec.build(&continuous_task()).unwrap();
    plain.fit(&data(1.0)).unwrap();
    rescaled.fit(&data(1000.0)).unwrap();
    let largest = probes()
        .iter()
        .map(|p| {
            let a = match plain.mode(p).unwrap() {
                Action::Continuous(v) => v[0],
                _ => unreachable!(),
            };
            let b = match rescaled.mode(&scaled(p, 1000.0)).unwrap() {
                Action::Continuous(v) => v[0],
                _ => unreachable!(),
            };
            (a - b).abs()
        })
        .fold(0.0, f64::max);
    assert!(largest > 0.05, "largest difference {largest}");
}

#[test]
fn the_standardisation_is_saved_with_the_policy_and_applied_after_loading() {
    let mut policy = GpContinuousSpec::default()
        .build(&continuous_task())
        .unwrap();
    policy.fit(&data(1000.0)).unwrap();
    let json = serde_json::to_string(&policy).unwrap();
    let value: serde_json::Value = serde_json::from_str(&json).unwrap();
    let inputs = &value["model"]["fitted"]["scales"]["inputs"];
    // The standardisation is the first fit's mean and deviation of each input.
    let x = data(1000.0).observations;
    let expected = InputScaling::from_rows(&x);
    for k in 0..2 {
        let mean = x.column(k).sum() / x.nrows() as f64;
        let std =
            (x.column(k).iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.nrows() as f64).sqrt();
        close(inputs["offset"][k].as_f64().unwrap(), mean, 1e-12, "offset");
        close(inputs["scale"][k].as_f64().unwrap(), std, 1e-12, "scale");
        assert_eq!(expected.offset[k], inputs["offset"][k].as_f64().unwrap());
    }
    let loaded: Box<dyn Policy> = serde_json::from_str(&json).unwrap();
    let mut rng_a = stream_rng(3, &[]);
    let mut rng_b = stream_rng(3, &[]);
    for p in probes() {
        let q = scaled(&p, 1000.0);
        assert_eq!(policy.mode(&q).unwrap(), loaded.mode(&q).unwrap());
        assert_eq!(
            policy.sample(&q, &mut rng_a).unwrap(),
            loaded.sample(&q, &mut rng_b).unwrap()
        );
    }
    // A later fit keeps the first fit's standardisation (its data are elsewhere).
    let before = serde_json::to_value(&policy).unwrap()["model"]["fitted"]["scales"].clone();
    let mut moved = data(1000.0);
    moved.observations.mapv_inplace(|v| v + 5000.0);
    policy.fit(&moved).unwrap();
    let after = serde_json::to_value(&policy).unwrap()["model"]["fitted"]["scales"].clone();
    assert_eq!(before, after);
}

#[test]
fn a_model_saved_without_scales_loads_and_acts_as_configured() {
    // What a file of the previous format holds: a configured model, no `target`, no `scales`.
    let mut spec = GpContinuousSpec::default();
    spec.gp.kernel = Some(Box::new(
        SquaredExponentialArd::new(1.0, vec![1.0, 1.0]).unwrap(),
    ));
    spec.gp.noise_variance = Some(1.0);
    spec.gp.noise_floor = Some(0.0);
    spec.prior_mean = Some(0.0);
    let mut policy = spec.build(&continuous_task()).unwrap();
    policy.fit(&data(1.0)).unwrap();
    let mut value = serde_json::to_value(&policy).unwrap();
    value.as_object_mut().unwrap().remove("type");
    let model = value["model"].as_object_mut().unwrap();
    assert!(model.remove("target").is_some());
    assert!(
        model["fitted"].get("scales").is_none(),
        "a configured model has no scales"
    );
    let loaded: GpContinuousPolicy = serde_json::from_value(value).unwrap();
    for p in probes() {
        assert_eq!(policy.mode(&p).unwrap(), loaded.mode(&p).unwrap());
    }
}

#[test]
fn first_fit_values_come_from_the_targets() {
    let duration_task = task(ActionSpace::Discrete { n: 3 }, 2, 8);
    let mut policy = GpDurationSpec::default().build(&duration_task).unwrap();
    let d = data(1.0);
    policy.fit(&d).unwrap();
    let value = serde_json::to_value(&policy).unwrap();
    let scales = &value["model"]["fitted"]["scales"];
    let y: Array1<f64> = d.durations.iter().map(|&t| f64::from(t)).collect();
    let w = Array1::from(d.weights.clone());
    let mean = (&y * &w).sum() / w.sum();
    let var = (&w * &y.mapv(|v| (v - mean).powi(2))).sum() / w.sum();
    close(
        scales["variance"].as_f64().unwrap(),
        var,
        1e-12,
        "kernel variance",
    );
    close(
        scales["noise_variance"].as_f64().unwrap(),
        var,
        1e-12,
        "noise",
    );
    close(
        scales["noise_floor"].as_f64().unwrap(),
        0.1 * TargetScale::durations(8).variance,
        1e-12,
        "noise floor",
    );
    close(
        scales["lengthscale"].as_f64().unwrap(),
        2f64.sqrt(),
        1e-12,
        "lengthscale",
    );
    // The prior mean is the middle duration.
    assert_eq!(value["prior_mean"].as_f64().unwrap(), 4.5);
}

#[test]
fn an_untrained_duration_policy_explores_one_to_tau_max_for_any_tau_max() {
    for tau_max in [4u32, 8, 20] {
        let policy = GpDurationSpec::default()
            .build(&task(ActionSpace::Discrete { n: 2 }, 1, tau_max))
            .unwrap();
        let action = Action::Discrete(0);
        let mid = 0.5 * (1.0 + f64::from(tau_max));
        assert_eq!(policy.mean(&[0.0], &action).unwrap(), mid);
        // The untrained spread is that of a uniform choice of 1..=tau_max.
        let std = policy.std(&[0.0], &action).unwrap();
        close(
            std * std,
            (f64::from(tau_max).powi(2) - 1.0) / 12.0,
            1e-12,
            "untrained variance",
        );
        let mut rng = stream_rng(7, &[u64::from(tau_max)]);
        let mut seen = vec![0usize; tau_max as usize + 1];
        for _ in 0..4000 {
            seen[policy.sample(&[0.0], &action, &mut rng).unwrap() as usize] += 1;
        }
        assert!(
            seen[1..].iter().all(|&c| c > 0),
            "tau_max {tau_max}: every duration is sampled: {seen:?}"
        );
        assert!(
            seen[1] > 40 && seen[tau_max as usize] > 40,
            "tau_max {tau_max}: both ends are explored: {seen:?}"
        );
    }
}

#[test]
fn explicit_settings_win_over_the_data() {
    let mut spec = GpDurationSpec::default();
    spec.gp.noise_variance = Some(0.9);
    spec.gp.noise_floor = Some(0.05);
    spec.prior_mean = Some(2.0);
    let mut value = serde_json::to_value(
        spec.build(&task(ActionSpace::Discrete { n: 3 }, 2, 8))
            .unwrap(),
    )
    .unwrap();
    value.as_object_mut().unwrap().remove("type");
    let mut policy: GpDurationPolicy = serde_json::from_value(value).unwrap();
    assert_eq!(policy.model.noise(), 0.9);
    policy.fit(&data(1.0)).unwrap();
    let value = serde_json::to_value(&policy).unwrap();
    let scales = &value["model"]["fitted"]["scales"];
    assert_eq!(scales["noise_variance"].as_f64().unwrap(), 0.9);
    assert_eq!(scales["noise_floor"].as_f64().unwrap(), 0.05);
    assert_eq!(policy.prior_mean, 2.0);
    // A noise below the floor in force is refused, naming the field.
    let mut bad = GpDurationSpec::default();
    bad.gp.noise_variance = Some(0.1);
    let err = bad
        .build(&task(ActionSpace::Discrete { n: 3 }, 2, 8))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("gp.noise_variance"), "{err}");
}
