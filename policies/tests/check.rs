//! Every GP policy type passes the public policy checker on a task it fits, before and after a
//! fit to the checker's synthetic weighted decisions.

use gpstps_core::check::{check_policies, PolicyCheckOptions};
use gpstps_core::{ActionSpace, Agent, DurationInput, TaskInfo};
use gpstps_policies::{GpBinaryPolicy, GpCategoricalPolicy, GpContinuousPolicy, GpDurationPolicy};

fn task(observation_dim: usize, action_space: ActionSpace) -> TaskInfo {
    TaskInfo {
        observation_dim,
        action_space,
        tau_max: 6,
        seed: 3,
    }
}

fn duration(input: DurationInput) -> Box<GpDurationPolicy> {
    Box::new(GpDurationPolicy {
        input,
        ..GpDurationPolicy::default()
    })
}

fn assert_passes(agent: Agent, task: &TaskInfo) {
    let report = check_policies(&agent, task, &PolicyCheckOptions::default());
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
        let agent = Agent {
            action: Box::new(GpBinaryPolicy::default()),
            duration: duration(input),
        };
        assert_passes(agent, &task(d, ActionSpace::Discrete { n: 2 }));
    }
}

#[test]
fn gp_continuous_passes() {
    let space = ActionSpace::Continuous {
        low: vec![-2.0],
        high: vec![2.0],
    };
    for (d, input) in [(1, DurationInput::StateAction), (3, DurationInput::State)] {
        let agent = Agent {
            action: Box::new(GpContinuousPolicy::default()),
            duration: duration(input),
        };
        assert_passes(agent, &task(d, space.clone()));
    }
}

#[test]
fn gp_categorical_passes() {
    for (n, d) in [(4, 1), (3, 2)] {
        let agent = Agent {
            action: Box::new(GpCategoricalPolicy::default()),
            duration: duration(DurationInput::StateAction),
        };
        assert_passes(agent, &task(d, ActionSpace::Discrete { n }));
    }
}
