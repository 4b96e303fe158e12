//! The [`Environment`] trait, the [`EnvSpec`] that builds one from a config, and the
//! action and step types they exchange with the engine.
//!
//! An environment is stepped once per *tick*. Self-triggering adds a
//! [`TickContext`] to Gymnasium's `step`: whether this tick opens a new segment
//! (a decision, o_t = 1) and how many ticks the segment has left, this one
//! included. Terminated (a terminal state) and truncated (a time limit) are
//! kept apart, as in Gymnasium, and both may hold at once.

use crate::error::EnvError;
use serde::{Deserialize, Serialize};
use std::fmt;

/// An action: a discrete choice or a continuous vector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Action {
    /// Index of one of `n` predetermined strategies.
    Discrete(usize),
    /// A continuous action vector.
    Continuous(Vec<f64>),
}

impl Action {
    /// The action as numbers: the index for discrete actions, the vector otherwise.
    /// Used to feed the action into a duration policy pi_tau(tau | s, a).
    pub fn features(&self) -> Vec<f64> {
        match self {
            Action::Discrete(i) => vec![*i as f64],
            Action::Continuous(v) => v.clone(),
        }
    }

    /// The discrete index, if this is a discrete action.
    pub fn index(&self) -> Option<usize> {
        match self {
            Action::Discrete(i) => Some(*i),
            Action::Continuous(_) => None,
        }
    }
}

impl fmt::Display for Action {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Action::Discrete(i) => write!(f, "{i}"),
            Action::Continuous(v) => write!(f, "{v:?}"),
        }
    }
}

/// The set of actions an environment accepts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum ActionSpace {
    /// `n` discrete strategies, indexed `0..n`.
    Discrete {
        /// Number of strategies.
        n: usize,
    },
    /// A box of continuous actions.
    Continuous {
        /// Lower bounds, one per dimension.
        low: Vec<f64>,
        /// Upper bounds, one per dimension.
        high: Vec<f64>,
    },
}

impl ActionSpace {
    /// Number of features [`Action::features`] yields for this space.
    pub fn feature_dim(&self) -> usize {
        match self {
            ActionSpace::Discrete { .. } => 1,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }

    /// Whether `action` belongs to this space (continuous actions are not
    /// bounds-checked: environments clip, as Gymnasium's do).
    pub fn contains(&self, action: &Action) -> bool {
        match (self, action) {
            (ActionSpace::Discrete { n }, Action::Discrete(i)) => i < n,
            (ActionSpace::Continuous { low, .. }, Action::Continuous(v)) => v.len() == low.len(),
            _ => false,
        }
    }
}

/// What the engine tells the environment at each tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickContext {
    /// Tick index within the episode, from 0.
    pub tick: usize,
    /// Whether this tick starts a new segment (a decision was just made, o_t = 1).
    pub starts_segment: bool,
    /// Ticks left in the current segment, this one included (tau_t); 1 on its last tick.
    pub remaining: u32,
    /// The duration chosen when the segment started.
    pub segment_duration: u32,
}

/// What one tick of the environment returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// The observation after the tick.
    pub observation: Vec<f64>,
    /// The reward of the tick.
    pub reward: f64,
    /// A terminal state was reached.
    pub terminated: bool,
    /// A limit other than a terminal state ended the episode.
    pub truncated: bool,
}

/// A task. One instance runs one episode at a time; the engine builds one per
/// episode from an [`EnvSpec`], so instances are never shared between threads.
pub trait Environment: Send {
    /// Length of the observation vector.
    fn observation_dim(&self) -> usize;
    /// The actions this environment accepts.
    fn action_space(&self) -> ActionSpace;
    /// Start a new episode; all randomness of the episode comes from `seed`.
    fn reset(&mut self, seed: u64) -> Vec<f64>;
    /// Advance one tick with `action`.
    fn step(&mut self, action: &Action, ctx: &TickContext) -> Result<Step, EnvError>;
    /// Set the full internal state (for replaying recorded trajectories, e.g.
    /// `stps rollout --init-state`); call after [`Environment::reset`]. Tasks whose
    /// state cannot be set say so.
    fn set_state(&mut self, state: &[f64]) -> Result<(), EnvError> {
        let _ = state;
        Err(EnvError::Other(
            "this environment cannot set its state".into(),
        ))
    }
    /// The full internal state, as [`Environment::set_state`] takes it, if the task exposes it.
    fn state(&self) -> Option<Vec<f64>> {
        None
    }
    /// The range of observations worth plotting a policy over, if known.
    fn observation_range(&self) -> Option<(Vec<f64>, Vec<f64>)> {
        None
    }
}

/// A serialisable description of an environment: what a config's `[env]` table
/// deserialises into (by its `type` field), and what builds environments.
///
/// Adding a task is one file: a struct with the task's settings that derives
/// `Serialize`/`Deserialize`, an `impl EnvSpec` marked
/// `#[typetag::serde(name = "my-task")]`, and the [`Environment`] itself.
#[typetag::serde(tag = "type")]
pub trait EnvSpec: Send + Sync + fmt::Debug {
    /// Check the settings and build a fresh environment.
    fn make(&self) -> Result<Box<dyn Environment>, EnvError>;
    /// A one-line description, for listings and reports.
    fn describe(&self) -> String;
}
