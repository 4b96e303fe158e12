//! The `gp_categorical` policy: a learned weighted 4-class mapping, probabilities summing to
//! one, sampling frequencies, zero weights, save/load, config errors.

use gpstps_core::rng::stream_rng;
use gpstps_core::{Action, ActionSpace, DecisionData, Policy, PolicyError, PolicySpec, TaskInfo};
use gpstps_policies::categorical::{GpCategoricalPolicy, GpCategoricalSpec};
use ndarray::Array2;
use serde::Deserialize;

fn task(n: usize) -> TaskInfo {
    TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Discrete { n },
        tau_max: 6,
        seed: 0,
    }
}

/// The class the data reward at state `s` in `0..8`: `floor(s / 2)`.
fn good(s: f64) -> usize {
    ((s / 2.0).floor() as usize).min(3)
}

/// States 0..8 in steps of 0.2; at each, the good class with weight 3 and every other
/// class with weight 0.2.
fn data() -> DecisionData {
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut weights = Vec::new();
    for i in 0..40 {
        let s = i as f64 * 0.2 + 0.1;
        for a in 0..4 {
            obs.push(s);
            actions.push(Action::Discrete(a));
            weights.push(if a == good(s) { 3.0 } else { 0.2 });
        }
    }
    let n = actions.len();
    DecisionData {
        observations: Array2::from_shape_vec((n, 1), obs).unwrap(),
        actions,
        durations: vec![1; n],
        weights,
        duration_draws: Vec::new(),
    }
}

fn fitted() -> GpCategoricalPolicy {
    let mut p = GpCategoricalSpec::default().build_policy(&task(4)).unwrap();
    let report = p.fit(&data()).unwrap();
    assert!(report.objective.is_some_and(f64::is_finite), "{report:?}");
    assert_eq!(report.points, data().len());
    p
}

fn assert_distribution(p: &[f64], n: usize) {
    assert_eq!(p.len(), n);
    assert!(p.iter().all(|&q| (0.0..=1.0).contains(&q)), "{p:?}");
    assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-12, "{p:?}");
}

#[test]
fn untrained_policy_is_uniform() {
    let p = GpCategoricalSpec::default().build_policy(&task(3)).unwrap();
    assert_eq!(p.classes(), 3);
    assert_eq!(p.prior_mean(), 1.0 / 3.0);
    let probs = p.probabilities(&[1.0]).unwrap().unwrap();
    assert_distribution(&probs, 3);
    assert!(probs.iter().all(|&q| (q - 1.0 / 3.0).abs() < 1e-15));
    let mut rng = stream_rng(4, &[]);
    let mut seen = [0usize; 3];
    for _ in 0..3000 {
        seen[p.sample(&[1.0], &mut rng).unwrap().index().unwrap()] += 1;
    }
    assert!(seen.iter().all(|&c| (800..1200).contains(&c)), "{seen:?}");
}

#[test]
fn learns_a_weighted_four_class_mapping() {
    let p = fitted();
    for s in [0.5, 1.5, 2.5, 3.5, 4.5, 5.5, 6.5, 7.5] {
        let probs = p.probabilities(&[s]).unwrap().unwrap();
        assert_distribution(&probs, 4);
        assert_eq!(
            p.mode(&[s]).unwrap(),
            Action::Discrete(good(s)),
            "s = {s}: {probs:?}"
        );
    }
    for s in [1.0, 3.0, 5.0, 7.0] {
        let probs = p.probabilities(&[s]).unwrap().unwrap();
        assert!(probs[good(s)] > 0.6, "s = {s}: {probs:?}");
    }
    // Far outside the data the GPs fall back to the prior: close to uniform.
    let far = p.probabilities(&[60.0]).unwrap().unwrap();
    assert_distribution(&far, 4);
    assert!(far.iter().all(|&q| (q - 0.25).abs() < 0.05), "{far:?}");
    // Sampling follows the probabilities.
    let probs = p.probabilities(&[5.0]).unwrap().unwrap();
    let mut rng = stream_rng(2, &[]);
    let mut seen = [0usize; 4];
    let n = 4000;
    for _ in 0..n {
        seen[p.sample(&[5.0], &mut rng).unwrap().index().unwrap()] += 1;
    }
    for k in 0..4 {
        let freq = seen[k] as f64 / n as f64;
        assert!(
            (freq - probs[k]).abs() < 0.03,
            "class {k}: {freq} vs {}",
            probs[k]
        );
    }
}

#[test]
fn probabilities_always_sum_to_one() {
    let mut p = fitted();
    for min_probability in [0.0, 0.05, 0.2] {
        p.min_probability = min_probability;
        for i in -20..120 {
            let s = i as f64 * 0.1;
            let probs = p.probabilities(&[s]).unwrap().unwrap();
            assert_distribution(&probs, 4);
            if min_probability > 0.0 {
                // Each clipped mean is in [m, 1], so p_k >= m / (m + 3) at worst.
                let floor = min_probability / (min_probability + 3.0);
                assert!(probs.iter().all(|&q| q >= floor - 1e-12), "{probs:?}");
            }
        }
    }
}

#[test]
fn zero_weight_rows_change_nothing() {
    let mut with = data();
    with.observations = ndarray::concatenate![
        ndarray::Axis(0),
        with.observations,
        Array2::from_elem((5, 1), 3.0)
    ];
    with.actions.extend((0..5).map(|_| Action::Discrete(3)));
    with.durations.extend([1; 5]);
    with.weights.extend([0.0; 5]);
    let a = fitted();
    let mut b = GpCategoricalSpec::default().build_policy(&task(4)).unwrap();
    b.fit(&with).unwrap();
    for s in [0.0, 2.0, 3.0, 5.0, 9.0] {
        assert_eq!(
            a.probabilities(&[s]).unwrap(),
            b.probabilities(&[s]).unwrap()
        );
    }
}

#[test]
fn saved_policy_predicts_identically() {
    let boxed: Box<dyn Policy> = Box::new(fitted());
    let json = serde_json::to_string(&boxed).unwrap();
    assert!(json.contains("\"gp_categorical\""));
    let loaded: Box<dyn Policy> = serde_json::from_str(&json).unwrap();
    for s in [0.0, 1.3, 2.7, 4.1, 6.6, 9.0] {
        let want = boxed.probabilities(&[s]).unwrap();
        assert_eq!(want, loaded.probabilities(&[s]).unwrap());
        assert_eq!(boxed.mode(&[s]).unwrap(), loaded.mode(&[s]).unwrap());
        let (mut r1, mut r2) = (stream_rng(9, &[]), stream_rng(9, &[]));
        for _ in 0..20 {
            assert_eq!(
                boxed.sample(&[s], &mut r1).unwrap(),
                loaded.sample(&[s], &mut r2).unwrap()
            );
        }
    }
    // A saved policy refuses an observation of another length.
    assert!(matches!(
        loaded.probabilities(&[1.0, 2.0]),
        Err(PolicyError::Act { .. })
    ));
}

#[derive(Deserialize)]
struct Config {
    action_policy: Box<dyn PolicySpec>,
}

#[test]
fn config_by_type_name_and_bad_settings_named() {
    let cfg: Config = toml::from_str(
        "[action_policy]\ntype = \"gp_categorical\"\nmin_probability = 0.05\n\
         [action_policy.gp]\ninducing_points = 4\n",
    )
    .unwrap();
    let p = cfg.action_policy.build(&task(4)).unwrap();
    assert_eq!(p.probabilities(&[0.0]).unwrap().unwrap(), vec![0.25; 4]);

    let cases: [(&str, usize, &str); 5] = [
        (r#"{"min_probability": 0.25}"#, 4, "min_probability"),
        (r#"{"min_probability": -0.1}"#, 3, "min_probability"),
        (r#"{"gp": {"inducing_points": 0}}"#, 3, "inducing_points"),
        (r#"{"gp": {"noise_variance": -1.0}}"#, 3, "noise_variance"),
        (
            r#"{"gp": {"optimiser": {"lengthscale_bounds": [2.0, 1.0]}}}"#,
            3,
            "lengthscale_bounds",
        ),
    ];
    for (json, n, field) in cases {
        let spec: GpCategoricalSpec = serde_json::from_str(json).unwrap();
        match spec.build_policy(&task(n)) {
            Err(e @ PolicyError::BadConfig { .. }) => {
                assert!(e.to_string().contains(field), "{json}: {e}")
            }
            other => panic!("{json}: expected a bad `{field}`, got {other:?}"),
        }
    }
    assert!(serde_json::from_str::<GpCategoricalSpec>(r#"{"bogus": 1}"#).is_err());
    assert!(serde_json::from_str::<GpCategoricalSpec>(r#"{"gp": {"bogus": 1}}"#).is_err());
    for space in [
        ActionSpace::Discrete { n: 1 },
        ActionSpace::Continuous {
            low: vec![0.0],
            high: vec![1.0],
        },
    ] {
        let t = TaskInfo {
            action_space: space,
            ..task(2)
        };
        assert!(matches!(
            GpCategoricalSpec::default().build_policy(&t),
            Err(PolicyError::Incompatible(_))
        ));
    }
    // Actions outside the classes are a fit error, not a panic.
    let mut p = GpCategoricalSpec::default().build_policy(&task(3)).unwrap();
    assert!(matches!(p.fit(&data()), Err(PolicyError::Fit { .. })));
}
