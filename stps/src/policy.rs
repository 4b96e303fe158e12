//! The action [`Policy`] and the [`DurationPolicy`] traits, and the weighted
//! decision data both are fitted to.
//!
//! Settings and learned state are different types, as for environments
//! ([`EnvSpec`](crate::EnvSpec) builds an [`Environment`](crate::Environment)): a config's
//! `action` table is a [`PolicySpec`], checked against the task once by
//! [`PolicySpec::build`], which gives the [`Policy`] that acts, learns and is saved with
//! its learned state. Likewise [`DurationSpec`] builds a [`DurationPolicy`].

use crate::env::{Action, ActionSpace};
use crate::error::PolicyError;
use crate::rng::StpsRng;
use dyn_clone::DynClone;
use gpstps_format::{BoundHits, FitOutcomes};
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
    /// The real value each duration was rounded and clipped from, where the duration policy
    /// drew one (see [`Decision::duration_draw`](crate::episode::Decision::duration_draw));
    /// one per decision, or empty when none was drawn.
    pub duration_draws: Vec<Option<f64>>,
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

    /// The real value duration `i` was drawn as, or the duration itself where none was drawn.
    pub fn duration_draw(&self, i: usize) -> f64 {
        self.duration_draws
            .get(i)
            .copied()
            .flatten()
            .unwrap_or(f64::from(self.durations[i]))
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
    /// How the fit's optimisations stopped (one per GP fitted; a policy of several GPs
    /// counts each) and the evaluations they took; empty for a fit without an optimiser or
    /// one that fell back.
    #[serde(default, skip_serializing_if = "FitOutcomes::is_empty")]
    pub outcomes: FitOutcomes,
    /// Which bounded hyperparameters ended at which bound, over the GPs of this fit (each
    /// fit that `outcomes.at_bound` counts, per parameter).
    #[serde(default, skip_serializing_if = "BoundHits::is_empty")]
    pub bounds: BoundHits,
}

/// The settings of an action policy: what a config's `action` table deserialises into.
///
/// Implement it for a struct of settings (deriving `Serialize`/`Deserialize`, unknown fields
/// refused) and mark the impl `#[typetag::serde(name = "...")]`; a config then names it by
/// that type. [`PolicySpec::build`] checks the settings against the task once, before any
/// episode runs, and gives the [`Policy`] that acts and learns.
#[typetag::serde(tag = "type")]
pub trait PolicySpec: Send + Sync + fmt::Debug + DynClone {
    /// Check the settings against `task` and build the untrained policy. An error names the
    /// field at fault ([`PolicyError::BadConfig`]) or says why the task does not suit the
    /// policy ([`PolicyError::Incompatible`]).
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError>;
}

/// An action policy pi_a(a | s), built by a [`PolicySpec`] for one task.
///
/// Its serialised form (by `#[typetag::serde(name = "...")]`, usually the name of its spec)
/// holds everything it acts on: its checked settings, the task facts it was built for and its
/// learned state, so that a saved agent, deserialised with serde alone, acts exactly as the
/// learned one did. The acting methods fail (rather than guess) on an observation of the
/// wrong length.
#[typetag::serde(tag = "type")]
pub trait Policy: Send + Sync + fmt::Debug + DynClone {
    /// Sample an action at observation `obs`.
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError>;
    /// The most probable action (discrete) or the mean action (continuous).
    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError>;
    /// Probabilities of each discrete action, for reports; `None` for continuous policies.
    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError>;
    /// Maximise the return-weighted likelihood of the decisions' actions.
    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError>;
    /// The learned lengthscale of each observation input, if the policy has such (a GP
    /// policy after its first fit; `None` by default): a short lengthscale marks an input
    /// the policy varies along quickly. Figures of tasks with several inputs slice through
    /// the two that matter most by these.
    fn input_lengthscales(&self) -> Option<Vec<f64>> {
        None
    }
}

/// The settings of a duration policy: what a config's `duration` table deserialises into
/// (see [`PolicySpec`]).
#[typetag::serde(tag = "type")]
pub trait DurationSpec: Send + Sync + fmt::Debug + DynClone {
    /// Check the settings against `task` and build the untrained duration policy.
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError>;
    /// The one duration this policy always chooses, if it is a fixed-duration policy (the
    /// paper's GPPS baseline): results name such a method's role from it.
    fn fixed_duration(&self) -> Option<u32> {
        None
    }
}

/// A duration policy pi_tau(tau | s) or pi_tau(tau | s, a), built by a [`DurationSpec`].
///
/// As for [`Policy`], its serialised form holds everything it acts on (tau_max included).
#[typetag::serde(tag = "type")]
pub trait DurationPolicy: Send + Sync + fmt::Debug + DynClone {
    /// Which inputs the policy conditions on.
    fn input(&self) -> DurationInput;
    /// Sample a duration in `1..=tau_max`.
    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError>;
    /// Sample a duration as [`DurationPolicy::sample`] does (the same draws from `rng`), its
    /// real value shifted by `offset` ticks (the episode's, [`DurationPolicy::episode_offset`];
    /// at 0 the duration is `sample`'s), with the real value it was rounded and clipped from,
    /// if the policy draws one. The engine records that value with the decision, so that a fit
    /// can maximise the likelihood of what the policy drew rather than of its rounded and
    /// clipped image. By default, `sample`'s duration (the offset ignored) and no value.
    fn sample_draw(
        &self,
        obs: &[f64],
        action: &Action,
        offset: f64,
        rng: &mut StpsRng,
    ) -> Result<(u32, Option<f64>), PolicyError> {
        let _ = offset;
        Ok((self.sample(obs, action, rng)?, None))
    }
    /// An offset for every duration of one stochastic episode, drawn once at its start from
    /// the episode's stream and passed to each [`DurationPolicy::sample_draw`]: exploration
    /// that moves a whole episode's durations together, so that its return tells what longer
    /// or shorter durations do. By default 0, drawing nothing.
    fn episode_offset(&self, rng: &mut StpsRng) -> Result<f64, PolicyError> {
        let _ = rng;
        Ok(0.0)
    }
    /// Mean of the duration before rounding and clipping.
    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError>;
    /// Standard deviation of the sampled duration before rounding and clipping.
    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError>;
    /// The greedy duration: the mean, rounded and clipped to `1..=tau_max`.
    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError>;
    /// Maximise the return-weighted likelihood of the decisions' durations.
    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError>;
    /// The learned lengthscale of each of the `observation_dim` observation inputs, if the
    /// policy has such (see [`Policy::input_lengthscales`]; `None` by default). For
    /// pi_tau(tau | s, a) these are of the state part of its input, the first
    /// `observation_dim` entries ([`DurationInput::input`]).
    fn input_lengthscales(&self, observation_dim: usize) -> Option<Vec<f64>> {
        let _ = observation_dim;
        None
    }
}

dyn_clone::clone_trait_object!(PolicySpec);
dyn_clone::clone_trait_object!(Policy);
dyn_clone::clone_trait_object!(DurationSpec);
dyn_clone::clone_trait_object!(DurationPolicy);

/// The check every policy makes before acting: the observation (or duration input) has
/// the length the policy was built for.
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

/// The task's `tau_max`, refused when it is 0 (a duration policy needs at least one duration).
pub fn task_tau_max(task: &TaskInfo) -> Result<u32, PolicyError> {
    if task.tau_max == 0 {
        Err(PolicyError::Incompatible("the task's tau_max is 0".into()))
    } else {
        Ok(task.tau_max)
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
