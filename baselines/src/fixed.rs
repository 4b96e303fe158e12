//! [`FixedDuration`]: the duration policy of GPPS (SPEC §5), tau = d always.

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
}

impl FixedDuration {
    /// A policy that always chooses `duration`.
    pub fn new(duration: u32) -> Self {
        Self { duration }
    }
}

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
        Ok(())
    }

    fn input(&self) -> DurationInput {
        DurationInput::State
    }

    fn sample(
        &self,
        _obs: &[f64],
        _action: &Action,
        _rng: &mut StpsRng,
    ) -> Result<u32, PolicyError> {
        Ok(self.duration)
    }

    fn mean(&self, _obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        Ok(f64::from(self.duration))
    }

    fn std(&self, _obs: &[f64], _action: &Action) -> Result<f64, PolicyError> {
        Ok(0.0)
    }

    fn mode(&self, _obs: &[f64], _action: &Action) -> Result<u32, PolicyError> {
        Ok(self.duration)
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

    fn clone_box(&self) -> Box<dyn DurationPolicy> {
        Box::new(self.clone())
    }
}
