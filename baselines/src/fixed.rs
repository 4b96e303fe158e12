//! [`FixedDuration`]: the duration policy of GPPS (docs/method.md, "Baselines"), tau = d always.

use gpstps_core::{
    Action, DecisionData, DurationInput, DurationPolicy, FitReport, PolicyError, StpsRng, TaskInfo,
};
use serde::{Deserialize, Serialize};

/// A duration policy that always chooses `duration` ticks (GPPS with a fixed duration).
///
/// Config: `type = "fixed"`, `duration` (required, in `1..=tau_max`). Nothing is learned:
/// [`DurationPolicy::fit`] is a no-op and the standard deviation is 0.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FixedDuration {
    /// The duration every decision chooses, in `1..=tau_max`.
    pub duration: u32,
    /// Observation length of the task it was prepared for (0 before `prepare`).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub observation_dim: usize,
}

fn is_zero(v: &usize) -> bool {
    *v == 0
}

impl FixedDuration {
    /// A policy that always chooses `duration`.
    pub fn new(duration: u32) -> Self {
        Self {
            duration,
            observation_dim: 0,
        }
    }

    /// The duration, after checking the observation (a fixed duration ignores it, but a
    /// wrong length is the caller's bug all the same).
    fn checked(&self, obs: &[f64]) -> Result<u32, PolicyError> {
        if self.observation_dim == 0 {
            return Err(gpstps_core::policy::not_prepared("fixed"));
        }
        gpstps_core::policy::check_input_len("the observation", self.observation_dim, obs.len())?;
        Ok(self.duration)
    }
}

gpstps_core::register!(Duration FixedDuration as "fixed": "always the same duration (GPPS, the paper's fixed-duration baseline); settings: duration");

#[typetag::serde(name = "fixed")]
impl DurationPolicy for FixedDuration {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        if self.duration == 0 || self.duration > task.tau_max {
            return Err(PolicyError::BadConfig {
                field: "duration".into(),
                message: format!(
                    "must be in 1..={} (tau_max), got {}",
                    task.tau_max, self.duration
                ),
            });
        }
        gpstps_core::policy::prepare_observation_dim(&mut self.observation_dim, task, "fixed")
    }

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
        })
    }

    fn fixed_duration(&self) -> Option<u32> {
        Some(self.duration)
    }

    fn clone_box(&self) -> Box<dyn DurationPolicy> {
        Box::new(self.clone())
    }
}
