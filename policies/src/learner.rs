//! The variational policy-search learner (SPEC §3).
//!
//! Each iteration: keep the new batch (and up to `replay_batches` earlier ones),
//! turn the episodes' returns into non-negative weights with mean 1 (the
//! paper's w_d = R(d) / J_old after a [`ReturnTransform`]), weight every
//! decision by its episode's weight, and let each policy maximise its
//! return-weighted likelihood ([`Policy::fit`](gpstps_core::Policy::fit)): for GP
//! policies, the weighted collapsed sparse-GP bound by L-BFGS, warm-started from
//! the previous iteration. The lower bound on log J separates into one term per
//! policy, so the two fits are independent.

use gpstps_core::episode::decision_data;
use gpstps_core::{Agent, Episode, LearnError, LearnReport, Learner, ReturnTransform};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

fn yes() -> bool {
    true
}

/// Return-weighted variational policy search.
///
/// Defaults: REPS weights with a KL bound of 1 nat, no replay (only the
/// current batch), both policies fitted. See README.md for why.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariationalLearner {
    /// How returns become weights.
    #[serde(default)]
    pub transform: ReturnTransform,
    /// Earlier batches kept and learned from again (0: the current batch only).
    #[serde(default)]
    pub replay_batches: usize,
    /// Fit the action policy (off: an ablation that learns durations only).
    #[serde(default = "yes")]
    pub fit_action: bool,
    /// Fit the duration policy (off: an ablation that learns actions only).
    #[serde(default = "yes")]
    pub fit_duration: bool,
    #[serde(skip)]
    buffer: VecDeque<Vec<Episode>>,
}

impl Default for VariationalLearner {
    fn default() -> Self {
        VariationalLearner {
            transform: ReturnTransform::default(),
            replay_batches: 0,
            fit_action: true,
            fit_duration: true,
            buffer: VecDeque::new(),
        }
    }
}

#[typetag::serde(name = "variational")]
impl Learner for VariationalLearner {
    fn validate(&self) -> Result<(), LearnError> {
        self.transform.validate()?;
        if self.replay_batches > 1000 {
            return Err(LearnError::BadConfig {
                field: "replay_batches".into(),
                message: "at most 1000 earlier batches can be kept".into(),
            });
        }
        Ok(())
    }

    fn update(
        &mut self,
        agent: &mut Agent,
        batch: &[Episode],
        _iteration: usize,
    ) -> Result<LearnReport, LearnError> {
        if batch.is_empty() {
            return Err(LearnError::BadBatch("the batch has no episodes".into()));
        }
        self.buffer.push_back(batch.to_vec());
        while self.buffer.len() > self.replay_batches + 1 {
            self.buffer.pop_front();
        }
        let episodes: Vec<&Episode> = self.buffer.iter().flatten().collect();
        let returns: Vec<f64> = episodes.iter().map(|e| e.episode_return).collect();
        let weights = self.transform.weights(&returns)?;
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
        if self.fit_action {
            report.action = agent.action.fit(&data)?;
        }
        if self.fit_duration {
            report.duration = agent.duration.fit(&data)?;
        }
        Ok(report)
    }

    fn clone_box(&self) -> Box<dyn Learner> {
        Box::new(self.clone())
    }
}
