//! The task as figures and reports need it (`manifest.json`'s `task`), so that they never
//! assume one task's vocabulary.

use serde::{Deserialize, Serialize};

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
    /// Number of numbers an action of this space is fed to a duration policy as: 1 (the
    /// index) for discrete actions, the dimension for continuous ones.
    pub fn feature_dim(&self) -> usize {
        match self {
            ActionSpace::Discrete { .. } => 1,
            ActionSpace::Continuous { low, .. } => low.len(),
        }
    }

    /// Whether the actions are continuous.
    pub fn is_continuous(&self) -> bool {
        matches!(self, ActionSpace::Continuous { .. })
    }
}

/// The task of a results folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TaskFacts {
    /// The environment's one-line description.
    pub env: String,
    /// Length of the observation vector.
    pub observation_dim: usize,
    /// The action space.
    pub action_space: ActionSpace,
    /// One name per discrete action (or per continuous dimension).
    pub action_names: Vec<String>,
    /// Longest duration.
    pub tau_max: u32,
    /// The range of observations worth plotting over (lower and upper bounds), if the task
    /// gives one.
    pub observation_range: Option<(Vec<f64>, Vec<f64>)>,
    /// The states of `policy.csv` (1-D tasks).
    pub policy_grid: Option<Vec<f64>>,
}

impl TaskFacts {
    /// Name of action `i`: the task's own name, else the neutral `action i`.
    pub fn action_name(&self, i: usize) -> String {
        match self.action_names.get(i) {
            Some(n) if !n.trim().is_empty() => n.clone(),
            _ => format!("action {i}"),
        }
    }
}
