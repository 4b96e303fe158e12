//! This crate's types pass the checkers gpstps checks its own with.

use gpstps::core::check::{check_duration_policy, check_env, EnvCheckOptions, PolicyCheckOptions};
use gpstps::core::{ActionSpace, TaskInfo};
use gpstps::kernels::check::{check_kernel, KernelCheckOptions};
use water_tank::binned::BinnedDurationSpec;
use water_tank::matern32::Matern32Ard;
use water_tank::tank::WaterTankSpec;

#[test]
fn the_task_passes_the_environment_checker() {
    let report = check_env(&WaterTankSpec::default(), &EnvCheckOptions::default());
    assert!(report.is_ok(), "{report}");
}

#[test]
fn the_kernel_passes_the_kernel_checker() {
    for (v, l) in [
        (1.0, vec![0.5]),
        (0.3, vec![0.2, 2.0]),
        (2.0, vec![1.0, 0.1, 3.0]),
    ] {
        let k = Matern32Ard::new(v, l).unwrap();
        let report = check_kernel(&k, &KernelCheckOptions::default());
        assert!(report.is_ok(), "{report}");
    }
}

#[test]
fn the_duration_policy_passes_the_policy_checker() {
    let task = TaskInfo {
        observation_dim: 1,
        action_space: ActionSpace::Discrete { n: 2 },
        tau_max: 8,
        seed: 0,
    };
    let options = PolicyCheckOptions {
        observation_range: Some((vec![0.0], vec![1.0])),
        ..PolicyCheckOptions::default()
    };
    let report = check_duration_policy(&BinnedDurationSpec::default(), &task, &options);
    assert!(report.is_ok(), "{report}");
}
