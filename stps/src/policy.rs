//! The action [`Policy`] and the [`DurationPolicy`] traits, and the weighted
//! decision data both are fitted to.
//!
//! A policy is both its configuration and its learned state: the same type
//! deserialises from a config table (unfitted) and from a saved policy file
//! (fitted). [`Policy::prepare`] checks the configuration against the task once,
//! before any episode runs.

use crate::env::{Action, ActionSpace};
use crate::error::PolicyError;
use crate::rng::StpsRng;
use ndarray::{Array2, ArrayView1};
use serde::{Deserialize, Serialize};
use std::fmt;

/// What a policy needs to know about the task it will act in.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskInfo {
    /// Length of the observation vector.
    pub observation_dim: usize,
    /// The environment's action space.
    pub action_space: ActionSpace,
    /// Longest duration a decision may choose (tau_max).
    pub tau_max: u32,
    /// Seed of the run. Policies that draw random initial values (network
    /// weights) derive them from it, so that each seed starts differently.
    pub seed: u64,
}

/// Which inputs a duration policy conditions on: the paper's pi_tau(tau | s), or the
/// alternative factorisation of its Discussion, pi_tau(tau | s, a).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DurationInput {
    /// pi_tau(tau | s).
    #[default]
    State,
    /// pi_tau(tau | s, a): the action's features are appended to the state.
    StateAction,
}

impl DurationInput {
    /// The duration policy's input for observation `obs` and action `action`.
    pub fn input(&self, obs: &[f64], action: &Action) -> Vec<f64> {
        match self {
            DurationInput::State => obs.to_vec(),
            DurationInput::StateAction => {
                let mut v = obs.to_vec();
                v.extend(action.features());
                v
            }
        }
    }

    /// Length of that input.
    pub fn input_dim(&self, task: &TaskInfo) -> usize {
        match self {
            DurationInput::State => task.observation_dim,
            DurationInput::StateAction => task.observation_dim + task.action_space.feature_dim(),
        }
    }
}

/// Weighted decisions (o_t = 1) gathered from episodes: what policies are fitted to.
///
/// Row `i` holds the observation at a decision, the action and duration chosen
/// there, and the weight of the episode it came from. Weights are non-negative;
/// the learner drops nothing, so a policy must cope with zero weights (usually
/// by ignoring those rows).
#[derive(Clone, Debug, PartialEq)]
pub struct DecisionData {
    /// Observations, one row per decision.
    pub observations: Array2<f64>,
    /// Actions chosen.
    pub actions: Vec<Action>,
    /// Durations chosen (1..=tau_max).
    pub durations: Vec<u32>,
    /// Return weights, one per decision.
    pub weights: Vec<f64>,
}

impl DecisionData {
    /// Number of decisions.
    pub fn len(&self) -> usize {
        self.actions.len()
    }

    /// Whether there are no decisions.
    pub fn is_empty(&self) -> bool {
        self.actions.is_empty()
    }

    /// Observation of decision `i`.
    pub fn observation(&self, i: usize) -> ArrayView1<'_, f64> {
        self.observations.row(i)
    }
}

/// What a fit reports, for logs.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct FitReport {
    /// The fit failed and the policy kept its previous state (a fallback, counted and
    /// shown in results; a policy that never fits is flagged).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub fell_back: bool,
    /// Final objective value (higher is better), if the fit has one.
    pub objective: Option<f64>,
    /// Optimiser iterations used.
    pub iterations: usize,
    /// Number of data rows with positive weight.
    pub points: usize,
    /// A short note (e.g. why the optimiser stopped).
    pub note: String,
}

/// An action policy pi_a(a | s).
///
/// Implement it in one file and mark the impl `#[typetag::serde(name = "...")]`;
/// a config then names it by that type.
///
/// After [`Policy::prepare`], a policy's serialised form holds everything it acts on
/// (settings, the task facts it was prepared for, its learned state): deserialised
/// with serde alone it acts exactly as before. The acting methods fail (rather than
/// guess) on an observation of the wrong length or before `prepare`.
#[typetag::serde(tag = "type")]
pub trait Policy: Send + Sync + fmt::Debug {
    /// Check the configuration against the task; size internal state. A policy that
    /// was already prepared (a saved one) checks that the task is the one it was
    /// prepared for.
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError>;
    /// Sample an action at observation `obs`.
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError>;
    /// The most probable action (discrete) or the mean action (continuous).
    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError>;
    /// Probabilities of each discrete action, for reports; `None` for continuous policies.
    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError>;
    /// Maximise the return-weighted likelihood of the decisions' actions.
    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError>;
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn Policy>;
}

/// A duration policy pi_tau(tau | s) or pi_tau(tau | s, a).
///
/// As for [`Policy`], a prepared duration policy serialises everything it acts on
/// (tau_max included).
#[typetag::serde(tag = "type")]
pub trait DurationPolicy: Send + Sync + fmt::Debug {
    /// Check the configuration against the task; size internal state.
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError>;
    /// Which inputs the policy conditions on.
    fn input(&self) -> DurationInput;
    /// Sample a duration in `1..=tau_max`.
    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError>;
    /// Mean of the duration before rounding and clipping.
    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError>;
    /// Standard deviation of the sampled duration before rounding and clipping.
    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError>;
    /// The greedy duration: the mean, rounded and clipped to `1..=tau_max`.
    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError>;
    /// Maximise the return-weighted likelihood of the decisions' durations.
    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError>;
    /// The duration this policy always chooses, if it is a fixed-duration baseline
    /// (`None`: it chooses each segment's length). Results folders record it as the
    /// method's role, so that figures and tables know the fixed durations without
    /// reading method names.
    fn fixed_duration(&self) -> Option<u32> {
        None
    }
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn DurationPolicy>;
}

impl Clone for Box<dyn Policy> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

impl Clone for Box<dyn DurationPolicy> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The check every policy makes before acting: the observation (or duration input) has
/// the length the policy was prepared for.
pub fn check_input_len(what: &str, expected: usize, found: usize) -> Result<(), PolicyError> {
    if expected == found {
        Ok(())
    } else {
        Err(PolicyError::Act {
            message: format!("{what} has length {found}, the policy expects {expected}"),
            source: None,
        })
    }
}

/// Set a duration policy's `tau_max` from the task at `prepare`: a fresh policy (0)
/// takes the task's, a saved one must have been prepared for the same.
pub fn prepare_tau_max(
    tau_max: &mut u32,
    task: &TaskInfo,
    policy: &str,
) -> Result<(), PolicyError> {
    if task.tau_max == 0 {
        return Err(PolicyError::Incompatible("the task's tau_max is 0".into()));
    }
    if *tau_max != 0 && *tau_max != task.tau_max {
        return Err(PolicyError::Incompatible(format!(
            "{policy} was prepared for tau_max {}, the task has tau_max {}",
            tau_max, task.tau_max
        )));
    }
    *tau_max = task.tau_max;
    Ok(())
}

/// Set a policy's `observation_dim` from the task at `prepare`: a fresh policy (0) takes
/// the task's, a saved one must have been prepared for the same.
pub fn prepare_observation_dim(
    observation_dim: &mut usize,
    task: &TaskInfo,
    policy: &str,
) -> Result<(), PolicyError> {
    if *observation_dim != 0 && *observation_dim != task.observation_dim {
        return Err(PolicyError::Incompatible(format!(
            "{policy} was prepared for observations of length {}, the task has {}",
            observation_dim, task.observation_dim
        )));
    }
    *observation_dim = task.observation_dim;
    Ok(())
}

/// The error of a policy used before [`Policy::prepare`] (or [`DurationPolicy::prepare`]).
pub fn not_prepared(policy: &str) -> PolicyError {
    PolicyError::Act {
        message: format!("{policy} was used before `prepare` (it has no task facts)"),
        source: None,
    }
}

/// Round a real duration and clip it to `1..=tau_max` (NaN maps to 1).
pub fn round_duration(value: f64, tau_max: u32) -> u32 {
    if !value.is_finite() {
        return if value == f64::INFINITY { tau_max } else { 1 };
    }
    value.round().clamp(1.0, tau_max as f64) as u32
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rounding_clips() {
        assert_eq!(round_duration(0.2, 6), 1);
        assert_eq!(round_duration(-3.0, 6), 1);
        assert_eq!(round_duration(2.5, 6), 3);
        assert_eq!(round_duration(2.49, 6), 2);
        assert_eq!(round_duration(9.0, 6), 6);
        assert_eq!(round_duration(f64::NAN, 6), 1);
        assert_eq!(round_duration(f64::INFINITY, 6), 6);
    }

    #[test]
    fn duration_input_appends_action() {
        let a = Action::Discrete(1);
        assert_eq!(DurationInput::State.input(&[2.0], &a), vec![2.0]);
        assert_eq!(DurationInput::StateAction.input(&[2.0], &a), vec![2.0, 1.0]);
    }
}
