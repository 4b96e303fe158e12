//! Episodes: the ticks an engine ran, the decisions among them, and the return.

use crate::env::Action;
use crate::policy::DecisionData;
use ndarray::Array2;
use serde::{Deserialize, Serialize};

/// One tick of an episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tick {
    /// Observation the tick started from (s_t).
    pub observation: Vec<f64>,
    /// Action held during the tick (a_t).
    pub action: Action,
    /// Remaining duration tau_t, this tick included (counts down to 1).
    pub remaining: u32,
    /// Whether the policies were asked at this tick (o_t = 1).
    pub decision: bool,
    /// Reward of the tick.
    pub reward: f64,
}

/// A decision (o_t = 1): the data policies learn from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// Tick at which it was made.
    pub tick: usize,
    /// Observation the policies saw.
    pub observation: Vec<f64>,
    /// Action chosen.
    pub action: Action,
    /// Duration chosen.
    pub duration: u32,
    /// The real value the duration policy drew and rounded and clipped to `duration`, if it
    /// draws one ([`DurationPolicy::sample_draw`](crate::DurationPolicy::sample_draw)); `None`
    /// for a greedy decision, a policy that draws durations directly, and records written
    /// before draws were kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_draw: Option<f64>,
}

/// A whole episode.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Episode {
    /// Every tick, in order.
    pub ticks: Vec<Tick>,
    /// The decisions, in order.
    pub decisions: Vec<Decision>,
    /// Sum of the tick rewards, R(d).
    pub episode_return: f64,
    /// The environment reached a terminal state.
    pub terminated: bool,
    /// The episode was cut by a time limit.
    pub truncated: bool,
    /// Observation after the last tick.
    pub final_observation: Vec<f64>,
    /// Seed the environment was reset from: episodes with equal seeds share their start.
    #[serde(default)]
    pub reset_seed: u64,
}

impl Episode {
    /// Number of ticks run.
    pub fn len(&self) -> usize {
        self.ticks.len()
    }

    /// Whether no tick was run.
    pub fn is_empty(&self) -> bool {
        self.ticks.is_empty()
    }

    /// A copy without the ticks (decisions, return, flags and start kept): what a
    /// learner that weights decisions by episode returns needs to keep.
    pub fn without_ticks(&self) -> Episode {
        Episode {
            ticks: Vec::new(),
            decisions: self.decisions.clone(),
            episode_return: self.episode_return,
            terminated: self.terminated,
            truncated: self.truncated,
            final_observation: self.final_observation.clone(),
            reset_seed: self.reset_seed,
        }
    }
}

/// Mean of the returns of `episodes` (0 for none).
pub fn mean_return(episodes: &[Episode]) -> f64 {
    if episodes.is_empty() {
        return 0.0;
    }
    episodes.iter().map(|e| e.episode_return).sum::<f64>() / episodes.len() as f64
}

/// Sample standard deviation of the returns (0 for fewer than two).
pub fn std_return(episodes: &[Episode]) -> f64 {
    let values: Vec<f64> = episodes.iter().map(|e| e.episode_return).collect();
    crate::stats::mean_std(&values).1
}

/// The decisions of `episodes`, each weighted by its episode's weight.
///
/// `weights[i]` belongs to `episodes[i]`. Episodes without decisions add nothing.
pub fn decision_data(episodes: &[&Episode], weights: &[f64]) -> DecisionData {
    debug_assert_eq!(episodes.len(), weights.len());
    let total = episodes.iter().map(|e| e.decisions.len()).sum();
    weighted_decisions(
        episodes
            .iter()
            .zip(weights)
            .flat_map(|(episode, &w)| episode.decisions.iter().map(move |d| (d, w))),
        total,
    )
}

/// Decisions with a weight each (`total` of them, for the allocation), as the policies fit
/// them: one row per decision, in order. The observation length is the first decision's.
pub fn weighted_decisions<'a>(
    decisions: impl IntoIterator<Item = (&'a Decision, f64)>,
    total: usize,
) -> DecisionData {
    let mut flat = Vec::new();
    let mut actions = Vec::with_capacity(total);
    let mut durations = Vec::with_capacity(total);
    let mut duration_draws = Vec::with_capacity(total);
    let mut w = Vec::with_capacity(total);
    let mut dim = None;
    for (d, weight) in decisions {
        if dim.is_none() {
            dim = Some(d.observation.len());
            flat.reserve(total * d.observation.len());
        }
        flat.extend_from_slice(&d.observation);
        actions.push(d.action.clone());
        durations.push(d.duration);
        duration_draws.push(d.duration_draw);
        w.push(weight);
    }
    let dim = dim.unwrap_or(0);
    let observations = Array2::from_shape_vec((actions.len(), dim), flat)
        .unwrap_or_else(|_| Array2::zeros((0, dim)));
    DecisionData {
        observations,
        actions,
        durations,
        duration_draws,
        weights: w,
    }
}
