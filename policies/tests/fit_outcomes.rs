//! Every GP fit reports how its optimiser stopped: a fit given too few iterations is counted
//! at `max_iters`, one that converges as converged, a policy of several GPs counts each, and
//! a warm start at the previous optimum converges at once.

use gpstps_core::{Action, ActionSpace, DecisionData, FitOutcomes, Policy, PolicySpec, TaskInfo};
use gpstps_policies::categorical::GpCategoricalSpec;
use gpstps_policies::GpBinarySpec;
use ndarray::Array2;

fn task(n: usize) -> TaskInfo {
    TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Discrete { n },
        tau_max: 6,
        seed: 0,
    }
}

/// States 0..8; action `floor(s / 2) mod n` carries weight 3, every other one 0.2.
fn data(n: usize) -> DecisionData {
    let (mut obs, mut actions, mut weights) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..40 {
        let s = i as f64 * 0.2 + 0.1;
        for a in 0..n {
            obs.push(s);
            actions.push(Action::Discrete(a));
            weights.push(if a == (s / 2.0) as usize % n {
                3.0
            } else {
                0.2
            });
        }
    }
    let rows = actions.len();
    DecisionData {
        observations: Array2::from_shape_vec((rows, 1), obs).unwrap(),
        actions,
        durations: vec![1; rows],
        weights,
        duration_draws: Vec::new(),
    }
}

fn binary(max_iters: u64) -> Box<dyn Policy> {
    let mut spec = GpBinarySpec::default();
    spec.gp.optimiser.max_iters = max_iters;
    spec.build(&task(2)).unwrap()
}

#[test]
fn a_fit_out_of_iterations_is_counted_at_max_iters() {
    let report = binary(2).fit(&data(2)).unwrap();
    assert_eq!(report.iterations, 2);
    let o = &report.outcomes;
    assert_eq!(
        (o.converged, o.max_iters, o.line_search),
        (0, 1, 0),
        "{report:?}"
    );
    assert!(o.evaluations >= 3, "{report:?}");
}

#[test]
fn a_converged_fit_is_counted_as_converged_and_its_warm_start_at_once() {
    let mut policy = binary(1000);
    let first = policy.fit(&data(2)).unwrap();
    let o = &first.outcomes;
    assert_eq!(
        (o.converged, o.max_iters, o.line_search),
        (1, 0, 0),
        "{first:?}"
    );
    assert!(first.iterations < 1000 && o.evaluations > 1, "{first:?}");
    // The same data again: the warm start sits at the optimum the first fit stopped at.
    let again = policy.fit(&data(2)).unwrap();
    assert_eq!(
        again.outcomes,
        FitOutcomes {
            converged: 1,
            evaluations: again.outcomes.evaluations,
            at_bound: again.outcomes.at_bound,
            ..FitOutcomes::default()
        },
        "{again:?}"
    );
    assert!(
        again.outcomes.evaluations < o.evaluations / 2,
        "{first:?} {again:?}"
    );
}

#[test]
fn a_policy_of_several_gps_counts_each_fit() {
    let mut policy = GpCategoricalSpec::default().build(&task(3)).unwrap();
    let report = policy.fit(&data(3)).unwrap();
    assert_eq!(report.outcomes.fits(), 3, "{report:?}");
    assert!(report.outcomes.evaluations >= 3);
}
