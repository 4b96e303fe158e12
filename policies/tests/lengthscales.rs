//! The GP policies' input lengthscales, by which figures of tasks with several inputs pick the
//! two inputs to slice through: fitted to decisions that ignore an input, a policy learns a
//! long lengthscale there, and the slice leaves that input out.

use gpstps_core::slice::{choose_inputs, SliceChoice};
use gpstps_core::stats::mean_std;
use gpstps_core::{
    Action, ActionSpace, DecisionData, DurationInput, DurationSpec, Policy, PolicySpec, TaskInfo,
};
use gpstps_policies::categorical::GpCategoricalSpec;
use gpstps_policies::{GpBinarySpec, GpContinuousSpec, GpDurationSpec};
use ndarray::Array2;

fn task(action_space: ActionSpace) -> TaskInfo {
    TaskInfo {
        observation_dim: 3,
        action_space,
        tau_max: 6,
        seed: 0,
    }
}

/// The states of a 7 x 7 x 7 grid over [-2, 2]³.
fn states() -> Vec<[f64; 3]> {
    let axis: Vec<f64> = (0..7).map(|k| -2.0 + k as f64 * (4.0 / 6.0)).collect();
    let mut out = Vec::new();
    for &a in &axis {
        for &b in &axis {
            for &c in &axis {
                out.push([a, b, c]);
            }
        }
    }
    out
}

/// Decisions at every state: the action `good(s)` with weight 3, every other of `n` actions
/// with weight 0.2, each with the duration `1 + round(s[2] + 2)`. Neither depends on input 1
/// (unless `good` does).
fn decisions(n: usize, good: impl Fn(&[f64; 3]) -> usize) -> DecisionData {
    let mut obs = Vec::new();
    let mut actions = Vec::new();
    let mut durations = Vec::new();
    let mut weights = Vec::new();
    for s in states() {
        for a in 0..n {
            let is_good = a == good(&s);
            obs.extend_from_slice(&s);
            actions.push(Action::Discrete(a));
            durations.push(1 + (s[2] + 2.0).round() as u32);
            weights.push(if is_good { 3.0 } else { 0.2 });
        }
    }
    DecisionData {
        observations: Array2::from_shape_vec((actions.len(), 3), obs).unwrap(),
        actions,
        durations,
        weights,
        duration_draws: Vec::new(),
    }
}

/// The spread (standard deviation) of each input over the grid.
fn spreads() -> Vec<f64> {
    let s = states();
    (0..3)
        .map(|i| mean_std(&s.iter().map(|x| x[i]).collect::<Vec<_>>()).1)
        .collect()
}

fn longest(ls: &[f64]) -> usize {
    (0..ls.len())
        .max_by(|&a, &b| ls[a].total_cmp(&ls[b]))
        .unwrap()
}

#[test]
fn an_ignored_input_gets_the_longest_lengthscale_and_is_left_out_of_the_slice() {
    let mut policy = GpBinarySpec::default()
        .build(&task(ActionSpace::Discrete { n: 2 }))
        .unwrap();
    assert_eq!(
        policy.input_lengthscales(),
        None,
        "an untrained policy has learned nothing about its inputs"
    );
    policy
        .fit(&decisions(2, |s| usize::from(s[0] + s[2] > 0.0)))
        .unwrap();
    let ls = policy
        .input_lengthscales()
        .expect("a fitted GP policy has lengthscales");
    assert_eq!(ls.len(), 3);
    assert!(ls.iter().all(|l| l.is_finite() && *l > 0.0), "{ls:?}");
    assert_eq!(longest(&ls), 1, "{ls:?}");
    let (mut inputs, by) = choose_inputs(Some(&ls), None, &spreads());
    inputs.sort_unstable();
    assert_eq!((inputs, by), ([0, 2], SliceChoice::ActionLengthscales));
}

#[test]
fn a_state_action_duration_policy_gives_its_state_part() {
    let spec = GpDurationSpec {
        input: DurationInput::StateAction,
        ..GpDurationSpec::default()
    };
    let mut policy = spec.build(&task(ActionSpace::Discrete { n: 2 })).unwrap();
    assert_eq!(policy.input_lengthscales(3), None);
    policy
        .fit(&decisions(2, |s| usize::from(s[0] > 0.0)))
        .unwrap();
    let ls = policy.input_lengthscales(3).expect("fitted");
    assert_eq!(
        ls.len(),
        3,
        "the state part of the four inputs (state, action)"
    );
    // The durations follow input 2 alone.
    let shortest = (0..3).min_by(|&a, &b| ls[a].total_cmp(&ls[b])).unwrap();
    assert_eq!(shortest, 2, "{ls:?}");
    assert_eq!(
        policy.input_lengthscales(5),
        None,
        "the input has no five state inputs"
    );
    // Without action lengthscales the slice goes by the duration policy's.
    let (inputs, by) = choose_inputs(None, Some(&ls), &spreads());
    assert_eq!(by, SliceChoice::DurationLengthscales);
    assert_eq!(inputs[0], 2);
}

#[test]
fn categorical_takes_the_shortest_lengthscale_over_its_classes() {
    let mut policy = GpCategoricalSpec::default()
        .build_policy(&task(ActionSpace::Discrete { n: 3 }))
        .unwrap();
    assert_eq!(policy.input_lengthscales(), None);
    // Class 0 where s[0] < -0.5, class 2 where s[2] > 0.5 (elsewhere), else class 1.
    policy
        .fit(&decisions(3, |s| {
            if s[0] < -0.5 {
                0
            } else if s[2] > 0.5 {
                2
            } else {
                1
            }
        }))
        .unwrap();
    let ls = policy.input_lengthscales().expect("fitted");
    let per_class: Vec<Vec<f64>> = policy
        .models
        .iter()
        .map(|m| m.lengthscales().expect("every class fitted"))
        .collect();
    for (i, l) in ls.iter().enumerate() {
        let shortest = per_class.iter().map(|c| c[i]).fold(f64::INFINITY, f64::min);
        assert_eq!(l.to_bits(), shortest.to_bits(), "input {i}: {ls:?}");
    }
    assert_eq!(longest(&ls), 1, "{ls:?}");
}

#[test]
fn a_continuous_policy_has_lengthscales_once_fitted() {
    let space = ActionSpace::Continuous {
        low: vec![-2.0],
        high: vec![2.0],
    };
    let mut policy = GpContinuousSpec::default().build(&task(space)).unwrap();
    assert_eq!(policy.input_lengthscales(), None);
    let s = states();
    let data = DecisionData {
        observations: Array2::from_shape_vec((s.len(), 3), s.concat()).unwrap(),
        actions: s.iter().map(|x| Action::Continuous(vec![x[2]])).collect(),
        durations: vec![1; s.len()],
        weights: vec![1.0; s.len()],
        duration_draws: Vec::new(),
    };
    policy.fit(&data).unwrap();
    let ls = policy.input_lengthscales().expect("fitted");
    assert_eq!(ls.len(), 3);
    let shortest = (0..3).min_by(|&a, &b| ls[a].total_cmp(&ls[b])).unwrap();
    assert_eq!(shortest, 2, "{ls:?}");
}
