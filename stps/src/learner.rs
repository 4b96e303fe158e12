//! The [`LearnerSpec`] a config names, the [`Learner`] it builds for each run, and the
//! [`Agent`] a learner updates.

use crate::episode::Episode;
use crate::error::LearnError;
use crate::policy::{DurationPolicy, FitReport, Policy, TaskInfo};
use dyn_clone::DynClone;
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

/// The settings of a learner: what a config's `learner` table deserialises into.
///
/// Implement it for a struct of settings and mark the impl `#[typetag::serde(name = "...")]`.
/// [`LearnerSpec::build`] checks the settings once, before the run starts, and gives the
/// [`Learner`] that carries the run's state from one iteration to the next.
#[typetag::serde(tag = "type")]
pub trait LearnerSpec: Send + Sync + fmt::Debug + DynClone {
    /// Check the settings against `task` and build a learner for one run (with no state).
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Learner>, LearnError>;
}

dyn_clone::clone_trait_object!(LearnerSpec);

/// Updates an agent's policies from each iteration's batch of episodes, for one run.
///
/// A learner may keep state between iterations (a replay buffer, a step size, a value
/// function); [`Learner::state`] and [`Learner::restore`] carry it through checkpoints.
pub trait Learner: Send {
    /// Update `agent` from the episodes of `iteration`.
    fn update(
        &mut self,
        agent: &mut Agent,
        batch: &[Episode],
        iteration: usize,
    ) -> Result<LearnReport, LearnError>;
    /// Everything this learner carries from one update to the next, for run checkpoints: a
    /// run resumed from it with [`Learner::restore`] must continue bit for bit as if never
    /// stopped. `Null` (the default) for a learner that carries nothing. The settings are not
    /// part of it: a checkpoint is restored into a learner built from the same config.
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
