//! Every baseline policy type passes the public policy checker on a task it fits, before and
//! after a fit to the checker's synthetic weighted decisions.

use gpstps_baselines::FixedDuration;
use gpstps_core::check::{check_duration_policy, check_policies, PolicyCheckOptions};
use gpstps_core::simple::UniformAction;
use gpstps_core::{ActionSpace, Agent, TaskInfo};

fn task(observation_dim: usize, action_space: ActionSpace) -> TaskInfo {
    TaskInfo {
        observation_dim,
        action_space,
        tau_max: 6,
        seed: 5,
    }
}

#[test]
fn fixed_passes() {
    for duration in [1, 3, 6] {
        let agent = Agent {
            action: Box::new(UniformAction::default()),
            duration: Box::new(FixedDuration::new(duration)),
        };
        let report = check_policies(
            &agent,
            &task(2, ActionSpace::Discrete { n: 2 }),
            &PolicyCheckOptions::default(),
        );
        eprintln!("{report}");
        assert!(report.is_ok(), "{report}");
    }
    // A duration outside 1..=tau_max is refused at `prepare`, and the checker says so.
    let report = check_duration_policy(
        &FixedDuration::new(7),
        &task(1, ActionSpace::Discrete { n: 2 }),
        &PolicyCheckOptions::default(),
    );
    assert!(!report.get("prepare").unwrap().passed, "{report}");
}

#[cfg(feature = "nn")]
mod nn {
    use super::*;
    use gpstps_baselines::{NnActionPolicy, NnDurationPolicy};
    use gpstps_core::DurationInput;

    fn agent(input: DurationInput) -> Agent {
        Agent {
            action: Box::new(NnActionPolicy::with_hidden(10)),
            duration: Box::new(NnDurationPolicy {
                input,
                ..NnDurationPolicy::with_hidden(10)
            }),
        }
    }

    fn assert_passes(agent: Agent, task: &TaskInfo) {
        let report = check_policies(&agent, task, &PolicyCheckOptions::default());
        eprintln!("{report}");
        assert!(report.is_ok(), "{report}");
        assert!(
            report.get("action: JSON round trip after fit").is_some(),
            "{report}"
        );
    }

    #[test]
    fn nn_action_and_nn_duration_pass_on_discrete_actions() {
        assert_passes(
            agent(DurationInput::State),
            &task(1, ActionSpace::Discrete { n: 2 }),
        );
        assert_passes(
            agent(DurationInput::StateAction),
            &task(3, ActionSpace::Discrete { n: 4 }),
        );
    }

    #[test]
    fn nn_action_and_nn_duration_pass_on_continuous_actions() {
        let space = ActionSpace::Continuous {
            low: vec![-1.0, 0.0],
            high: vec![1.0, 2.0],
        };
        assert_passes(agent(DurationInput::StateAction), &task(2, space));
    }
}
