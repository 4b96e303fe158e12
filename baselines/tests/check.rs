//! Every baseline policy type passes the public policy checker on a task it fits: its settings,
//! the policy they build and its saved form, before and after a fit to the checker's synthetic
//! weighted decisions.

use gpstps_baselines::FixedDurationSpec;
use gpstps_core::check::{check_duration_policy, check_policies, PolicyCheckOptions};
use gpstps_core::simple::UniformActionSpec;
use gpstps_core::{ActionSpace, TaskInfo};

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
        let report = check_policies(
            &UniformActionSpec::default(),
            &FixedDurationSpec::new(duration),
            &task(2, ActionSpace::Discrete { n: 2 }),
            &PolicyCheckOptions::default(),
        );
        eprintln!("{report}");
        assert!(report.is_ok(), "{report}");
    }
    // A duration outside 1..=tau_max is refused when the policy is built, and the checker
    // says so.
    let report = check_duration_policy(
        &FixedDurationSpec::new(7),
        &task(1, ActionSpace::Discrete { n: 2 }),
        &PolicyCheckOptions::default(),
    );
    assert!(!report.get("build").unwrap().passed, "{report}");
}

#[cfg(feature = "nn")]
mod nn {
    use super::*;
    use gpstps_baselines::{NnActionSpec, NnDurationSpec};
    use gpstps_core::check::check_action_policy;
    use gpstps_core::DurationInput;

    fn duration(input: DurationInput) -> NnDurationSpec {
        NnDurationSpec {
            input,
            ..NnDurationSpec::with_hidden(10)
        }
    }

    fn assert_passes(duration: NnDurationSpec, task: &TaskInfo) {
        let action = NnActionSpec::with_hidden(10);
        let report = check_policies(&action, &duration, task, &PolicyCheckOptions::default());
        eprintln!("{report}");
        assert!(report.is_ok(), "{report}");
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
    fn nn_action_and_nn_duration_pass_on_discrete_actions() {
        assert_passes(
            duration(DurationInput::State),
            &task(1, ActionSpace::Discrete { n: 2 }),
        );
        assert_passes(
            duration(DurationInput::StateAction),
            &task(3, ActionSpace::Discrete { n: 4 }),
        );
    }

    #[test]
    fn nn_action_and_nn_duration_pass_on_continuous_actions() {
        let space = ActionSpace::Continuous {
            low: vec![-1.0, 0.0],
            high: vec![1.0, 2.0],
        };
        assert_passes(duration(DurationInput::StateAction), &task(2, space));
    }

    #[test]
    fn bad_nn_settings_fail_the_build_check() {
        let report = check_action_policy(
            &NnActionSpec::with_hidden(0),
            &task(1, ActionSpace::Discrete { n: 2 }),
            &PolicyCheckOptions::default(),
        );
        assert!(!report.get("build").unwrap().passed, "{report}");
        let report = check_duration_policy(
            &NnDurationSpec {
                min_std: 0.0,
                ..NnDurationSpec::with_hidden(10)
            },
            &task(1, ActionSpace::Discrete { n: 2 }),
            &PolicyCheckOptions::default(),
        );
        assert!(!report.get("build").unwrap().passed, "{report}");
    }
}
