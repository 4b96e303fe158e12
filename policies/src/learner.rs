//! The variational policy-search learner (docs/method.md, "The learner, iteration by iteration").
//!
//! Each iteration: keep the new batch (and up to `replay_batches` earlier ones),
//! turn the episodes' returns into non-negative weights with mean 1 (the
//! paper's w_d = R(d) / J_old after a [`ReturnTransform`]), weight every
//! decision by its episode's weight, and let each policy maximise its
//! return-weighted likelihood ([`Policy::fit`](gpstps_core::Policy::fit)): for GP
//! policies, the weighted collapsed sparse-GP bound by L-BFGS, warm-started from
//! the previous iteration. The lower bound on log J separates into one term per
//! policy, so the two fits are independent.
//!
//! With `group_by_start`, episodes are weighted only against the episodes that
//! share their start (the experiment's `episodes_per_start`): each group of
//! equal reset seeds gets its own transform, normalised to mean 1 within the
//! group. Where the return depends more on the start than on the policy (a
//! pendulum that starts upright or hanging), global weights go to the lucky
//! starts; per-start weights compare like with like. This maximises
//! E_start[log J(start)] instead of log E_start[J(start)], the group-relative
//! weighting of GRPO applied to the paper's bound.

use gpstps_core::episode::decision_data;
use gpstps_core::policy::DecisionData;
use gpstps_core::{
    Agent, Episode, LearnError, LearnReport, Learner, LearnerSpec, ReturnTransform, TaskInfo,
    Weights,
};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, VecDeque};

fn yes() -> bool {
    true
}

/// The settings of [`VariationalLearner`] (`type = "variational"`): return-weighted
/// variational policy search.
///
/// Defaults: REPS weights with a KL bound of 1 nat, no replay (only the
/// current batch), both policies fitted. The shipped configs choose otherwise (README.md,
/// "Learning defaults, and why").
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariationalSpec {
    /// How returns become weights.
    #[serde(default)]
    pub transform: Box<dyn ReturnTransform>,
    /// Earlier batches kept and learned from again (0: the current batch only).
    #[serde(default)]
    pub replay_batches: usize,
    /// Weight each episode against the episodes that share its start (see the
    /// module docs); needs `episodes_per_start >= 2` in the experiment.
    #[serde(default)]
    pub group_by_start: bool,
    /// Fit the action policy (off: an ablation that learns durations only).
    #[serde(default = "yes")]
    pub fit_action: bool,
    /// Fit the duration policy (off: an ablation that learns actions only).
    #[serde(default = "yes")]
    pub fit_duration: bool,
}

impl Default for VariationalSpec {
    fn default() -> Self {
        VariationalSpec {
            transform: Box::default(),
            replay_batches: 0,
            group_by_start: false,
            fit_action: true,
            fit_duration: true,
        }
    }
}

gpstps_core::register!(Learner VariationalSpec as "variational": "return-weighted variational policy search: each decision weighted by its episode's transformed return, each policy fitted to the weighted decisions"; example = VariationalSpec::default());

#[typetag::serde(name = "variational")]
impl LearnerSpec for VariationalSpec {
    fn build(&self, _task: &TaskInfo) -> Result<Box<dyn Learner>, LearnError> {
        self.transform.validate()?;
        if self.replay_batches > 1000 {
            return Err(LearnError::BadConfig {
                field: "replay_batches".into(),
                message: "at most 1000 earlier batches can be kept".into(),
            });
        }
        Ok(Box::new(VariationalLearner {
            settings: self.clone(),
            buffer: VecDeque::new(),
        }))
    }
}

/// Return-weighted variational policy search for one run: its settings and the batches it
/// keeps for replay.
#[derive(Clone, Debug)]
pub struct VariationalLearner {
    settings: VariationalSpec,
    buffer: VecDeque<Vec<Episode>>,
}

impl Learner for VariationalLearner {
    fn update(
        &mut self,
        agent: &mut Agent,
        batch: &[Episode],
        _iteration: usize,
    ) -> Result<LearnReport, LearnError> {
        if batch.is_empty() {
            return Err(LearnError::BadBatch("the batch has no episodes".into()));
        }
        let s = &self.settings;
        // The ticks are not needed: decisions are weighted by their episode's return.
        self.buffer
            .push_back(batch.iter().map(Episode::without_ticks).collect());
        while self.buffer.len() > s.replay_batches + 1 {
            self.buffer.pop_front();
        }
        let episodes: Vec<&Episode> = self.buffer.iter().flatten().collect();
        let returns: Vec<f64> = episodes.iter().map(|e| e.episode_return).collect();
        let weights = if s.group_by_start {
            let starts: Vec<u64> = episodes.iter().map(|e| e.reset_seed).collect();
            grouped_weights(s.transform.as_ref(), &returns, &starts)?
        } else {
            s.transform.weights(&returns)?
        };
        let data = decision_data(&episodes, &weights.values);
        if data.is_empty() {
            return Err(LearnError::BadBatch("the batch has no decisions".into()));
        }
        let mut report = LearnReport {
            effective_episodes: weights.effective_size(),
            ..LearnReport::default()
        };
        if let Some(eta) = weights.temperature {
            report.extra.push(("temperature".into(), eta));
        }
        fit_policies(agent, &data, s.fit_action, s.fit_duration, &mut report)?;
        Ok(report)
    }

    fn state(&self) -> Result<serde_json::Value, LearnError> {
        state_to_json(&self.buffer, "the replay buffer")
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<(), LearnError> {
        self.buffer = state_from_json(state, "the replay buffer")?;
        Ok(())
    }
}

/// Fits the policies a learner is set to fit (`fit_action`, `fit_duration`) to the weighted
/// decisions, their reports into `report`. The two fits are independent (each reads the same
/// data and changes only its own policy), so they run side by side on rayon's pool; each
/// gives what it gives alone, whatever the thread count. An action fit's error comes first.
pub(crate) fn fit_policies(
    agent: &mut Agent,
    data: &DecisionData,
    fit_action: bool,
    fit_duration: bool,
    report: &mut LearnReport,
) -> Result<(), LearnError> {
    let Agent { action, duration } = agent;
    let (action_fit, duration_fit) = rayon::join(
        || fit_action.then(|| action.fit(data)).transpose(),
        || fit_duration.then(|| duration.fit(data)).transpose(),
    );
    if let Some(r) = action_fit? {
        report.action = r;
    }
    if let Some(r) = duration_fit? {
        report.duration = r;
    }
    Ok(())
}

/// A learner's checkpointed state as JSON; errors name `what` it is.
pub(crate) fn state_to_json<T: Serialize>(
    state: &T,
    what: &str,
) -> Result<serde_json::Value, LearnError> {
    serde_json::to_value(state).map_err(|e| LearnError::State {
        message: what.into(),
        source: Some(e),
    })
}

/// The state [`state_to_json`] wrote; errors name `what` it is.
pub(crate) fn state_from_json<T: DeserializeOwned>(
    state: serde_json::Value,
    what: &str,
) -> Result<T, LearnError> {
    serde_json::from_value(state).map_err(|e| LearnError::State {
        message: what.into(),
        source: Some(e),
    })
}

/// `transform` applied within each group of equal `starts`, every group
/// normalised to mean 1 (so the weights have mean 1 overall). The reported
/// temperature is the mean over groups that have one.
fn grouped_weights(
    transform: &dyn ReturnTransform,
    returns: &[f64],
    starts: &[u64],
) -> Result<Weights, LearnError> {
    let mut groups: BTreeMap<u64, Vec<usize>> = BTreeMap::new();
    for (i, &s) in starts.iter().enumerate() {
        groups.entry(s).or_default().push(i);
    }
    if groups.values().all(|g| g.len() < 2) {
        return Err(LearnError::BadConfig {
            field: "group_by_start".into(),
            message: "no two episodes share a start; set episodes_per_start >= 2 in the experiment"
                .into(),
        });
    }
    let mut values = vec![0.0; returns.len()];
    let mut temperatures = Vec::new();
    for members in groups.values() {
        let group_returns: Vec<f64> = members.iter().map(|&i| returns[i]).collect();
        let w = transform.weights(&group_returns)?;
        for (&i, v) in members.iter().zip(w.values) {
            values[i] = v;
        }
        temperatures.extend(w.temperature);
    }
    let temperature = (!temperatures.is_empty())
        .then(|| temperatures.iter().sum::<f64>() / temperatures.len() as f64);
    Ok(Weights {
        values,
        temperature,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpstps_core::weights::{Reps, ShiftMin};

    #[test]
    fn grouped_weights_compare_within_starts_only() {
        let transform: &dyn ReturnTransform = &ShiftMin {};
        // Start 7 has returns 0 and 2, start 3 has -100 and -90: each group's
        // better episode takes all of its group's weight, whatever the other group's scale.
        let returns = [0.0, -100.0, 2.0, -90.0];
        let starts = [7, 3, 7, 3];
        let w = grouped_weights(transform, &returns, &starts).unwrap();
        assert_eq!(w.values, vec![0.0, 0.0, 2.0, 2.0]);
        // Globally, the better start-3 episode would get little: (-90 + 100) / mean.
        let global = transform.weights(&returns).unwrap();
        assert!((global.values[3] - 10.0 / 53.0).abs() < 1e-12);
        // REPS within groups: mean 1 in each group.
        let reps = Reps { epsilon: 0.5 };
        let w = grouped_weights(&reps, &returns, &starts).unwrap();
        assert!((w.values[0] + w.values[2] - 2.0).abs() < 1e-12);
        assert!((w.values[1] + w.values[3] - 2.0).abs() < 1e-12);
        assert!(w.values[2] > w.values[0] && w.values[3] > w.values[1]);
        assert!(w.temperature.is_some());
    }

    #[test]
    fn grouped_weights_need_shared_starts() {
        let err = grouped_weights(&ShiftMin {}, &[1.0, 2.0], &[1, 2]).unwrap_err();
        assert!(err.to_string().contains("episodes_per_start"), "{err}");
    }
}
