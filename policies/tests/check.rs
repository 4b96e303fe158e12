//! Every GP policy type passes the public policy checker on a task it fits, before and after a
//! fit to the checker's synthetic weighted decisions.

use gpstps_core::check::{check_policies, PolicyCheckOptions};
use gpstps_core::{ActionSpace, DurationInput, PolicySpec, TaskInfo};
use gpstps_policies::{GpBinarySpec, GpCategoricalSpec, GpContinuousSpec, GpDurationSpec};

fn task(observation_dim: usize, action_space: ActionSpace) -> TaskInfo {
    TaskInfo {
        observation_dim,
        action_space,
        tau_max: 6,
        seed: 3,
    }
}

fn duration(input: DurationInput) -> GpDurationSpec {
    GpDurationSpec {
        input,
        ..GpDurationSpec::default()
    }
}

fn assert_passes(action: &(dyn PolicySpec + 'static), duration: GpDurationSpec, task: &TaskInfo) {
    let report = check_policies(action, &duration, task, &PolicyCheckOptions::default());
    eprintln!("{report}");
    assert!(report.is_ok(), "{report}");
    // The fits ran: the checks after them are in the report.
    assert!(
        report.get("action: JSON round trip after fit").is_some(),
        "{report}"
    );
    assert!(
        report.get("duration: moments after fit").is_some(),
        "{report}"
    );
}

#[test]
fn gp_binary_and_gp_duration_pass() {
    for (d, input) in [(1, DurationInput::State), (2, DurationInput::StateAction)] {
        assert_passes(
            &GpBinarySpec::default(),
            duration(input),
            &task(d, ActionSpace::Discrete { n: 2 }),
        );
    }
}

#[test]
fn gp_continuous_passes() {
    let space = ActionSpace::Continuous {
        low: vec![-2.0],
        high: vec![2.0],
    };
    for (d, input) in [(1, DurationInput::StateAction), (3, DurationInput::State)] {
        assert_passes(
            &GpContinuousSpec::default(),
            duration(input),
            &task(d, space.clone()),
        );
    }
}

#[test]
fn gp_categorical_passes() {
    for (n, d) in [(4, 1), (3, 2)] {
        assert_passes(
            &GpCategoricalSpec::default(),
            duration(DurationInput::StateAction),
            &task(d, ActionSpace::Discrete { n }),
        );
    }
}
