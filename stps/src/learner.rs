//! The [`Learner`] trait and the [`Agent`] it updates.

use crate::episode::Episode;
use crate::error::{LearnError, PolicyError};
use crate::policy::{DurationPolicy, FitReport, Policy, TaskInfo};
use serde::{Deserialize, Serialize};
use std::fmt;

/// A self-triggered agent: an action policy and a duration policy.
///
/// This is also what a saved policy file holds (`policies/<method>-seed<k>.json`),
/// each part named by its `type`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Agent {
    /// pi_a(a | s).
    pub action: Box<dyn Policy>,
    /// pi_tau(tau | s) or pi_tau(tau | s, a).
    pub duration: Box<dyn DurationPolicy>,
}

impl Agent {
    /// Check both policies against the task.
    pub fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        self.action.prepare(task)?;
        self.duration.prepare(task)
    }
}

/// What one learner update reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct LearnReport {
    /// The action policy's fit.
    pub action: FitReport,
    /// The duration policy's fit.
    pub duration: FitReport,
    /// The fit of a learner's own value function (a state baseline), if it has one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value: Option<FitReport>,
    /// Effective sample size of the return weights, in episodes.
    pub effective_episodes: f64,
    /// Extra numbers a learner wants logged (e.g. a temperature).
    pub extra: Vec<(String, f64)>,
}

/// Updates an agent's policies from each iteration's batch of episodes.
///
/// A learner may keep state between iterations (a replay buffer, a step size);
/// it is created from the config once per seed and used for one run.
#[typetag::serde(tag = "type")]
pub trait Learner: Send + Sync + fmt::Debug {
    /// Check the configuration once, before the run starts.
    fn validate(&self) -> Result<(), LearnError>;
    /// Update `agent` from the episodes of `iteration`.
    fn update(
        &mut self,
        agent: &mut Agent,
        batch: &[Episode],
        iteration: usize,
    ) -> Result<LearnReport, LearnError>;
    /// A boxed copy (fresh state is not required: copies are taken before a run).
    fn clone_box(&self) -> Box<dyn Learner>;
    /// Everything this learner carries from one update to the next (a replay buffer, an
    /// adaptive step or temperature), for run checkpoints: a run resumed from it with
    /// [`Learner::restore`] must continue bit for bit as if never stopped. `Null` (the
    /// default) for a learner that carries nothing. The settings are not part of it: a
    /// checkpoint is restored into a learner built from the same config.
    fn state(&self) -> Result<serde_json::Value, LearnError> {
        Ok(serde_json::Value::Null)
    }
    /// Restore what [`Learner::state`] returned.
    fn restore(&mut self, state: serde_json::Value) -> Result<(), LearnError> {
        if state.is_null() {
            Ok(())
        } else {
            Err(LearnError::State {
                message: "this learner carries no state, but the checkpoint holds some".into(),
                source: None,
            })
        }
    }
}

impl Clone for Box<dyn Learner> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}
