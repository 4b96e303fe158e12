//! [`FixedDuration`]: the duration policy of GPPS (docs/method.md, "Baselines"), tau = d always,
//! built from its settings [`FixedDurationSpec`].

use gpstps_core::policy::{check_input_len, task_tau_max};
use gpstps_core::{
    Action, DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport, PolicyError,
    StpsRng, TaskInfo,
};
use serde::{Deserialize, Serialize};

/// The settings of [`FixedDuration`] (`type = "fixed"`): `duration` (required, in
/// `1..=tau_max`).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedDurationSpec {
    /// The duration every decision chooses, in `1..=tau_max`.
    pub duration: u32,
}

impl FixedDurationSpec {
    /// Settings of a policy that always chooses `duration`.
    pub fn new(duration: u32) -> Self {
        Self { duration }
    }

    /// [`DurationSpec::build`], as the concrete policy.
    pub fn build_policy(&self, task: &TaskInfo) -> Result<FixedDuration, PolicyError> {
        let tau_max = task_tau_max(task)?;
        if self.duration == 0 || self.duration > tau_max {
            return Err(PolicyError::BadConfig {
                field: "duration".into(),
                message: format!("must be in 1..={tau_max} (tau_max), got {}", self.duration),
            });
        }
        Ok(FixedDuration {
            duration: self.duration,
            observation_dim: task.observation_dim,
        })
    }
}

gpstps_core::register!(Duration FixedDurationSpec as "fixed": "always the same duration (GPPS, the paper's fixed-duration baseline); settings: duration");

#[typetag::serde(name = "fixed")]
impl DurationSpec for FixedDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        Ok(Box::new(self.build_policy(task)?))
    }

    fn fixed_duration(&self) -> Option<u32> {
        Some(self.duration)
    }
}

/// A duration policy that always chooses `duration` ticks (GPPS with a fixed duration).
///
/// Nothing is learned: [`DurationPolicy::fit`] is a no-op and the standard deviation is 0.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedDuration {
    /// The duration every decision chooses, in `1..=tau_max` of the task it was built for.
    pub duration: u32,
    /// Observation length of the task it was built for.
    pub observation_dim: usize,
}

impl FixedDuration {
    /// The duration, after checking the observation (a fixed duration ignores it, but a
    /// wrong length is the caller's bug all the same).
    fn checked(&self, obs: &[f64]) -> Result<u32, PolicyError> {
        check_input_len("the observation", self.observation_dim, obs.len())?;
        if self.duration == 0 {
            // Only a hand-edited saved policy can hold it: `build` refuses 0.
            return Err(PolicyError::Act {
                message: "the saved fixed duration is 0; durations start at 1".into(),
                source: None,
            });
        }
        Ok(self.duration)
    }
}

#[typetag::serde(name = "fixed")]
impl DurationPolicy for FixedDuration {
    fn input(&self) -> DurationInput {
        DurationInput::State
    }

    fn sample(
        &self,
        obs: &[f64],
        _action: &Action,
        _rng: &mut StpsRng,
    ) -> Result<u32, PolicyError> {
        self.checked(obs)
    }

    fn mean(&self, obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        Ok(f64::from(self.checked(obs)?))
    }

    fn std(&self, obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        self.checked(obs)?;
        Ok(0.0)
    }

    fn mode(&self, obs: &[f64], _action: &Action) -> Result<u32, PolicyError> {
        self.checked(obs)
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        Ok(FitReport {
            objective: None,
            iterations: 0,
            points: data.weights.iter().filter(|w| **w > 0.0).count(),
            note: format!("fixed duration {}: nothing to fit", self.duration),
            fell_back: false,
            ..FitReport::default()
        })
    }
}
