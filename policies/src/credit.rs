//! The per-decision credit learner (docs/method.md, "Per-decision credit").
//!
//! The paper's learner ([`crate::VariationalSpec`]) weights every decision of an episode by
//! that episode's return. This one weights each decision by its own advantage: the discounted
//! reward-to-go from the tick the decision was made, over its own segment and every later one,
//! minus a learned baseline of the state,
//!
//! ```text
//! G_j = sum_{t = t_j}^{T - 1} gamma^(t - t_j) r_t  [+ gamma^(T - t_j) V(s_T) if truncated]
//! A_j = G_j - V(s_j)
//! ```
//!
//! where `t_j` is the decision's tick, `T` the episode's length and `V` a sparse GP regression
//! of the reward-to-go on the observation, refitted every iteration to the decisions kept.
//! A decision's duration decides when the next decision comes, so its credit spans its whole
//! segment: the duration and the action of a decision share one `A_j`. The advantages become
//! weights through the same transforms as returns (REPS by default), and the policies' fits are
//! the same weighted sparse-GP fits as the paper's learner: only the weights change.

use crate::learner::{fit_policies, state_from_json, state_to_json};
use crate::model::{GpModel, GpSettings};
use crate::scaling::TargetScale;
use gpstps_core::episode::{weighted_decisions, Decision};
use gpstps_core::{
    Agent, Episode, LearnError, LearnReport, Learner, LearnerSpec, PolicyError, ReturnTransform,
    TaskInfo,
};
use ndarray::Array2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

fn yes() -> bool {
    true
}

fn default_gamma() -> f64 {
    0.99
}

fn default_lambda() -> f64 {
    1.0
}

/// The value function's default model: data-driven (standardised observations, initial
/// values from the standardised returns-to-go), 20 pseudo-inputs, a noise floor of 1e-4 of
/// the returns' variance.
fn default_baseline() -> GpSettings {
    GpSettings {
        inducing_points: Some(crate::model::InducingCount::Fixed(20)),
        noise_floor: Some(1e-4),
        ..GpSettings::data_driven()
    }
}

/// One segment of an episode, as the learner keeps it: the decision that opened it, the
/// discounted sum of its rewards (`sum gamma^(t - t_j) r_t` over its ticks) and its length.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Segment {
    /// The decision that opened the segment.
    pub decision: Decision,
    /// Discounted reward of the segment's own ticks, from its first tick.
    pub reward: f64,
    /// Ticks the segment ran (its duration, or fewer if the episode ended first).
    pub ticks: u32,
}

/// An episode reduced to its segments, plus where its reward-to-go is bootstrapped.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CreditEpisode {
    /// The segments, in order.
    pub segments: Vec<Segment>,
    /// The final observation of an episode cut by a time limit (not terminated), where
    /// the value function continues its return; `None` for a terminated episode.
    pub bootstrap: Option<Vec<f64>>,
}

impl CreditEpisode {
    /// Splits `episode` into its segments with discount `gamma`. Fails on an episode whose
    /// decisions do not follow its ticks.
    pub fn new(episode: &Episode, gamma: f64) -> Result<Self, LearnError> {
        let n = episode.ticks.len();
        let mut segments = Vec::with_capacity(episode.decisions.len());
        for (j, d) in episode.decisions.iter().enumerate() {
            let end = episode.decisions.get(j + 1).map_or(n, |next| next.tick);
            if d.tick >= end || end > n {
                return Err(LearnError::BadBatch(format!(
                    "decision {j} at tick {} does not open a segment of the episode's {n} ticks \
                     (the next starts at {end}); per-decision credit needs the episode's ticks",
                    d.tick
                )));
            }
            let mut reward = 0.0;
            let mut discount = 1.0;
            for tick in &episode.ticks[d.tick..end] {
                reward += discount * tick.reward;
                discount *= gamma;
            }
            segments.push(Segment {
                decision: d.clone(),
                reward,
                ticks: (end - d.tick) as u32,
            });
        }
        Ok(CreditEpisode {
            segments,
            bootstrap: (episode.truncated && !episode.terminated)
                .then(|| episode.final_observation.clone()),
        })
    }

    /// `G_j` for every segment, backwards from the bootstrap value `end_value` (0 if the
    /// episode terminated).
    pub fn returns_to_go(&self, gamma: f64, end_value: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.segments.len()];
        let mut g = end_value;
        for (j, s) in self.segments.iter().enumerate().rev() {
            g = s.reward + gamma.powi(s.ticks as i32) * g;
            out[j] = g;
        }
        out
    }

    /// The lambda-advantages of the segments, given the value `values[j]` of each
    /// decision's state and `end_value` where the episode stops (0 if it terminated):
    /// `A_j = delta_j + (gamma lambda)^(ticks_j) A_(j+1)`, with the segment's own surprise
    /// `delta_j = reward_j + gamma^(ticks_j) V(s_(j+1)) - V(s_j)` (`V(s_n)` = `end_value`).
    /// At lambda = 1 it is `G_j - V(s_j)` ([`CreditEpisode::returns_to_go`] from
    /// `end_value`); at lambda = 0 the segment's own surprise alone.
    pub fn lambda_advantages(
        &self,
        gamma: f64,
        lambda: f64,
        values: &[f64],
        end_value: f64,
    ) -> Vec<f64> {
        let mut out = vec![0.0; self.segments.len()];
        let mut next_value = end_value;
        let mut next_advantage = 0.0;
        for (j, s) in self.segments.iter().enumerate().rev() {
            let value = values.get(j).copied().unwrap_or(0.0);
            let discount = gamma.powi(s.ticks as i32);
            let delta = s.reward + discount * next_value - value;
            next_advantage = delta + lambda.powi(s.ticks as i32) * discount * next_advantage;
            out[j] = next_advantage;
            next_value = value;
        }
        out
    }
}

/// The fitted state baseline: a sparse GP on returns-to-go standardised by `offset` and
/// `scale`.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct ValueFunction {
    model: GpModel,
    offset: f64,
    scale: f64,
}

impl ValueFunction {
    fn value(&self, observation: &[f64]) -> Result<f64, PolicyError> {
        let (mean, _) = self.model.predict(observation, 0.0)?;
        Ok(self.offset + self.scale * mean)
    }
}

/// What [`CreditState`] is called in checkpoint errors.
const STATE: &str = "the per-decision learner's buffer and value function";

/// What the learner carries between iterations (its checkpoint).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct CreditState {
    buffer: VecDeque<Vec<CreditEpisode>>,
    value: Option<ValueFunction>,
}

/// The settings of [`AdvantageLearner`] (`type = "advantage"`): policy search with
/// per-decision credit, each decision weighted by its transformed advantage (see the
/// [module docs](self)).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdvantageSpec {
    /// How advantages become weights (the same transforms as for returns).
    #[serde(default)]
    pub transform: Box<dyn ReturnTransform>,
    /// Discount per tick, in (0, 1].
    #[serde(default = "default_gamma")]
    pub gamma: f64,
    /// Subtract the learned value of the decision's state (off: the raw reward-to-go).
    #[serde(default = "yes")]
    pub state_baseline: bool,
    /// The advantage's lambda per tick, in [0, 1] (see the [module docs](self)): 1 is the
    /// whole reward-to-go minus the value, `G_j - V(s_j)`; below 1 the later segments'
    /// surprises count less, bootstrapping from the value function at each decision instead
    /// (GAE over segments). Needs `state_baseline`.
    #[serde(default = "default_lambda")]
    pub lambda: f64,
    /// The value function's sparse GP (it is fitted to standardised returns-to-go, so unit
    /// variance suits any task's scale).
    #[serde(default = "default_baseline")]
    pub baseline: GpSettings,
    /// Earlier batches kept and learned from again (0: the current batch only).
    #[serde(default)]
    pub replay_batches: usize,
    /// Fit the action policy.
    #[serde(default = "yes")]
    pub fit_action: bool,
    /// Fit the duration policy.
    #[serde(default = "yes")]
    pub fit_duration: bool,
}

impl Default for AdvantageSpec {
    fn default() -> Self {
        AdvantageSpec {
            transform: Box::default(),
            gamma: default_gamma(),
            state_baseline: true,
            lambda: default_lambda(),
            baseline: default_baseline(),
            replay_batches: 0,
            fit_action: true,
            fit_duration: true,
        }
    }
}

gpstps_core::register!(Learner AdvantageSpec as "advantage": "per-decision credit: each decision weighted by its transformed advantage (discounted reward-to-go from its tick minus a sparse-GP value of its state)"; example = AdvantageSpec::default());

#[typetag::serde(name = "advantage")]
impl LearnerSpec for AdvantageSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Learner>, LearnError> {
        self.transform.validate()?;
        if !(self.gamma > 0.0 && self.gamma <= 1.0) {
            return Err(bad_config("gamma", "must be in (0, 1]"));
        }
        if !(0.0..=1.0).contains(&self.lambda) {
            return Err(bad_config("lambda", "must be in [0, 1]"));
        }
        if self.lambda < 1.0 && !self.state_baseline {
            return Err(bad_config(
                "lambda",
                "below 1 it bootstraps from the value function: needs state_baseline = true",
            ));
        }
        if self.replay_batches > 1000 {
            return Err(bad_config(
                "replay_batches",
                "at most 1000 earlier batches can be kept",
            ));
        }
        let value_model = self
            .baseline
            .build(task.observation_dim, TargetScale::default())
            .map_err(baseline_error)?;
        Ok(Box::new(AdvantageLearner {
            settings: self.clone(),
            untrained_value: value_model,
            state: CreditState::default(),
        }))
    }
}

/// Policy search with per-decision credit for one run: its settings, the untrained value
/// model, and what it carries between iterations.
#[derive(Clone, Debug)]
pub struct AdvantageLearner {
    settings: AdvantageSpec,
    untrained_value: GpModel,
    state: CreditState,
}

fn bad_config(field: &str, message: impl Into<String>) -> LearnError {
    LearnError::BadConfig {
        field: field.into(),
        message: message.into(),
    }
}

/// A value-model error, its field named below `baseline`.
fn baseline_error(e: PolicyError) -> LearnError {
    match e {
        PolicyError::BadConfig { field, message } => {
            bad_config(&format!("baseline.{field}"), message)
        }
        other => LearnError::Policy(other),
    }
}

impl AdvantageLearner {
    /// The advantages (or, without a baseline, the returns-to-go) of every kept decision,
    /// in buffer order (`observations` holds their rows in that order); the value function's
    /// fit goes into `report` (a fit that fails keeps the previous value function, and is
    /// counted as a fallback).
    fn advantages(
        &mut self,
        observations: &Array2<f64>,
        report: &mut LearnReport,
    ) -> Result<Vec<f64>, LearnError> {
        let value =
            |v: &Option<ValueFunction>, obs: &Option<Vec<f64>>| -> Result<f64, LearnError> {
                match (v, obs) {
                    (Some(v), Some(obs)) => Ok(v.value(obs)?),
                    _ => Ok(0.0),
                }
            };
        let mut returns = Vec::new();
        for episode in self.state.buffer.iter().flatten() {
            let end = value(&self.state.value, &episode.bootstrap)?;
            returns.extend(episode.returns_to_go(self.settings.gamma, end));
        }
        if !self.settings.state_baseline {
            return Ok(returns);
        }
        let (offset, spread) = gpstps_core::stats::mean_std(&returns);
        let scale = if spread > 0.0 { spread } else { 1.0 };
        let targets: Vec<f64> = returns.iter().map(|g| (g - offset) / scale).collect();
        let mut model = match self.state.value.take() {
            Some(v) => v.model,
            None => self.untrained_value.clone(),
        };
        let fit = model.fit(observations, &targets, &vec![1.0; targets.len()], 0.0)?;
        report.value = Some(fit);
        let value = ValueFunction {
            model,
            offset,
            scale,
        };
        let values = observations
            .outer_iter()
            .map(|row| {
                let obs = row.as_slice().ok_or_else(|| {
                    LearnError::BadBatch("the decisions' observations are not contiguous".into())
                })?;
                Ok(value.value(obs)?)
            })
            .collect::<Result<Vec<f64>, LearnError>>()?;
        let lambda = self.settings.lambda;
        let advantages = if lambda >= 1.0 {
            returns.iter().zip(&values).map(|(g, v)| g - v).collect()
        } else {
            let mut out = Vec::with_capacity(values.len());
            for episode in self.state.buffer.iter().flatten() {
                let first = out.len();
                let own = values
                    .get(first..first + episode.segments.len())
                    .ok_or_else(|| {
                        LearnError::BadBatch("fewer decision rows than segments".into())
                    })?;
                let end = match &episode.bootstrap {
                    Some(obs) => value.value(obs)?,
                    None => 0.0,
                };
                out.extend(episode.lambda_advantages(self.settings.gamma, lambda, own, end));
            }
            out
        };
        self.state.value = Some(value);
        Ok(advantages)
    }
}

impl Learner for AdvantageLearner {
    fn update(
        &mut self,
        agent: &mut Agent,
        batch: &[Episode],
        _iteration: usize,
    ) -> Result<LearnReport, LearnError> {
        if batch.is_empty() {
            return Err(LearnError::BadBatch("the batch has no episodes".into()));
        }
        let episodes = batch
            .iter()
            .map(|e| CreditEpisode::new(e, self.settings.gamma))
            .collect::<Result<Vec<_>, _>>()?;
        self.state.buffer.push_back(episodes);
        while self.state.buffer.len() > self.settings.replay_batches + 1 {
            self.state.buffer.pop_front();
        }
        let segments = self.state.buffer.iter().flatten().flat_map(|e| &e.segments);
        let total = segments.clone().count();
        let mut data = weighted_decisions(segments.map(|s| (&s.decision, 1.0)), total);
        let mut report = LearnReport::default();
        let advantages = self.advantages(&data.observations, &mut report)?;
        if advantages.is_empty() {
            return Err(LearnError::BadBatch("the batch has no decisions".into()));
        }
        let weights = self.settings.transform.weights(&advantages)?;
        let n_episodes = self.state.buffer.iter().map(Vec::len).sum::<usize>();
        // Kish's size in decisions, expressed in episodes of the buffer's mean length.
        report.effective_episodes =
            weights.effective_size() * n_episodes as f64 / advantages.len() as f64;
        if let Some(eta) = weights.temperature {
            report.extra.push(("temperature".into(), eta));
        }
        data.weights = weights.values;
        fit_policies(
            agent,
            &data,
            self.settings.fit_action,
            self.settings.fit_duration,
            &mut report,
        )?;
        Ok(report)
    }

    fn state(&self) -> Result<serde_json::Value, LearnError> {
        state_to_json(&self.state, STATE)
    }

    fn restore(&mut self, state: serde_json::Value) -> Result<(), LearnError> {
        self.state = state_from_json(state, STATE)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpstps_core::episode::Tick;
    use gpstps_core::Action;

    /// An episode of segments with the given durations (the last may be cut short by
    /// `len`), rewards `r_t = t + 1` and observations `[t]`.
    fn episode(durations: &[u32], len: usize, truncated: bool) -> Episode {
        let mut ticks = Vec::new();
        let mut decisions = Vec::new();
        for &tau in durations {
            let start = ticks.len();
            decisions.push(Decision {
                tick: start,
                observation: vec![start as f64],
                action: Action::Discrete(0),
                duration: tau,
                duration_draw: None,
            });
            for k in 0..tau {
                if ticks.len() == len {
                    break;
                }
                let t = ticks.len();
                ticks.push(Tick {
                    observation: vec![t as f64],
                    action: Action::Discrete(0),
                    remaining: tau - k,
                    decision: k == 0,
                    reward: (t + 1) as f64,
                });
            }
        }
        Episode {
            episode_return: ticks.iter().map(|t| t.reward).sum(),
            ticks,
            decisions,
            terminated: !truncated,
            truncated,
            final_observation: vec![len as f64],
            reset_seed: 0,
        }
    }

    #[test]
    fn lambda_advantages_are_the_discounted_sum_of_the_segments_surprises() {
        let gamma = 0.9;
        let e = episode(&[3, 1, 4, 2], 9, true);
        let credit = CreditEpisode::new(&e, gamma).unwrap();
        let values = [4.0, -1.0, 2.5, 0.5];
        let end_value = 3.0;
        // Directly: the decisions' ticks t_j, each segment's surprise delta_j, and
        // A_j = sum_{k >= j} (gamma lambda)^(t_k - t_j) delta_k.
        let ticks: Vec<usize> = e.decisions.iter().map(|d| d.tick).collect();
        let n = ticks.len();
        let next_tick = |k: usize| ticks.get(k + 1).copied().unwrap_or(e.ticks.len());
        let delta: Vec<f64> = (0..n)
            .map(|k| {
                let own: f64 = (ticks[k]..next_tick(k))
                    .map(|t| gamma.powi((t - ticks[k]) as i32) * e.ticks[t].reward)
                    .sum();
                let next = values.get(k + 1).copied().unwrap_or(end_value);
                own + gamma.powi((next_tick(k) - ticks[k]) as i32) * next - values[k]
            })
            .collect();
        for lambda in [0.0, 0.3, 0.95] {
            let got = credit.lambda_advantages(gamma, lambda, &values, end_value);
            for j in 0..n {
                let want: f64 = (j..n)
                    .map(|k| (gamma * lambda).powi((ticks[k] - ticks[j]) as i32) * delta[k])
                    .sum();
                assert!(
                    (got[j] - want).abs() < 1e-12,
                    "lambda {lambda}, segment {j}"
                );
            }
        }
        // At lambda = 1 it is the reward-to-go minus the value.
        let g = credit.returns_to_go(gamma, end_value);
        let got = credit.lambda_advantages(gamma, 1.0, &values, end_value);
        for j in 0..n {
            assert!((got[j] - (g[j] - values[j])).abs() < 1e-12, "segment {j}");
        }
    }

    #[test]
    fn returns_to_go_match_the_sum_over_ticks() {
        let gamma = 0.9;
        // Segments of 3, 1 and 4 ticks, the last cut to 2 by the episode's end at 6 ticks.
        let e = episode(&[3, 1, 4], 6, true);
        let credit = CreditEpisode::new(&e, gamma).unwrap();
        assert_eq!(
            credit.segments.iter().map(|s| s.ticks).collect::<Vec<_>>(),
            vec![3, 1, 2]
        );
        assert_eq!(credit.bootstrap, Some(vec![6.0]));
        let end_value = 10.0;
        let g = credit.returns_to_go(gamma, end_value);
        // Directly: G_j = sum_{t >= t_j} gamma^(t - t_j) r_t + gamma^(T - t_j) V(s_T).
        for (j, d) in e.decisions.iter().enumerate() {
            let direct: f64 = (d.tick..e.ticks.len())
                .map(|t| gamma.powi((t - d.tick) as i32) * e.ticks[t].reward)
                .sum::<f64>()
                + gamma.powi((e.ticks.len() - d.tick) as i32) * end_value;
            assert!((g[j] - direct).abs() < 1e-12, "G_{j}: {} vs {direct}", g[j]);
        }
        // Undiscounted, terminated: G_0 is the return.
        let e = episode(&[2, 2], 4, false);
        let credit = CreditEpisode::new(&e, 1.0).unwrap();
        assert_eq!(credit.bootstrap, None);
        assert_eq!(credit.returns_to_go(1.0, 0.0), vec![10.0, 7.0]);
    }

    #[test]
    fn decisions_that_do_not_follow_the_ticks_are_refused() {
        let mut e = episode(&[2, 2], 4, false);
        e.ticks.clear();
        let err = CreditEpisode::new(&e, 0.9).unwrap_err();
        assert!(
            err.to_string().contains("needs the episode's ticks"),
            "{err}"
        );
    }

    fn task(observation_dim: usize) -> TaskInfo {
        TaskInfo {
            observation_dim,
            action_space: gpstps_core::ActionSpace::Discrete { n: 2 },
            tau_max: 4,
            seed: 0,
        }
    }

    fn build_error(spec: &AdvantageSpec, observation_dim: usize) -> String {
        match spec.build(&task(observation_dim)) {
            Ok(_) => panic!("{spec:?} built"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn bad_settings_name_their_field() {
        let spec = AdvantageSpec {
            gamma: 1.5,
            ..AdvantageSpec::default()
        };
        assert!(build_error(&spec, 1).contains("gamma"));
        let spec = AdvantageSpec {
            lambda: -0.1,
            ..AdvantageSpec::default()
        };
        assert!(build_error(&spec, 1).contains("lambda"));
        let spec = AdvantageSpec {
            lambda: 0.9,
            state_baseline: false,
            ..AdvantageSpec::default()
        };
        let err = build_error(&spec, 1);
        assert!(
            err.contains("lambda") && err.contains("state_baseline"),
            "{err}"
        );
        let mut spec = AdvantageSpec::default();
        spec.baseline.inducing_points = Some(crate::model::InducingCount::Fixed(0));
        let err = build_error(&spec, 1);
        assert!(err.contains("baseline.inducing_points"), "{err}");
        // One lengthscale per observation dimension suits that observation length only.
        let mut spec = AdvantageSpec::default();
        spec.baseline.kernel = Some(Box::new(
            gpstps_kernels::SquaredExponentialArd::new(1.0, vec![1.0, 0.5, 2.0]).unwrap(),
        ));
        assert!(spec.build(&task(3)).is_ok());
        let err = build_error(&spec, 2);
        assert!(err.contains("baseline.kernel"), "{err}");
    }
}
