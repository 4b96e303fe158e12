//! `binned_duration`: a duration policy that keeps, for each action and each bin of the
//! (first) observation, a categorical distribution over the durations 1..tau_max, fitted
//! in closed form: the return-weighted maximum-likelihood counts of the decisions' durations
//! plus a Dirichlet pseudo-count.

use gpstps::prelude::*;

fn ten() -> usize {
    10
}
fn one() -> f64 {
    1.0
}

/// A table of duration probabilities per (action, observation bin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields)]
pub struct BinnedDuration {
    /// Number of bins over `[low, high]` of the first observation dimension.
    #[serde(default = "ten")]
    pub bins: usize,
    /// Lower edge of the first bin (observations below fall into it).
    #[serde(default)]
    pub low: f64,
    /// Upper edge of the last bin (observations above fall into it).
    #[serde(default = "one")]
    pub high: f64,
    /// Pseudo-count added to every duration of every bin (> 0).
    #[serde(default = "one")]
    pub prior_count: f64,
    /// tau_max of the task it was prepared for (0 before `prepare`).
    #[serde(default, skip_serializing_if = "is_zero_u32")]
    pub tau_max: u32,
    /// Number of discrete actions of the task (0 before `prepare`).
    #[serde(default, skip_serializing_if = "is_zero_usize")]
    pub actions: usize,
    /// Observation length of the task (0 before `prepare`).
    #[serde(default, skip_serializing_if = "is_zero_usize")]
    pub observation_dim: usize,
    /// Learned weighted counts, `[action][bin][duration - 1]` flattened (empty before the
    /// first fit).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub counts: Vec<f64>,
}

fn is_zero_u32(v: &u32) -> bool {
    *v == 0
}
fn is_zero_usize(v: &usize) -> bool {
    *v == 0
}

impl Default for BinnedDuration {
    fn default() -> Self {
        BinnedDuration {
            bins: ten(),
            low: 0.0,
            high: 1.0,
            prior_count: 1.0,
            tau_max: 0,
            actions: 0,
            observation_dim: 0,
            counts: Vec::new(),
        }
    }
}

impl BinnedDuration {
    fn bin(&self, obs: &[f64]) -> Result<usize, PolicyError> {
        check_input_len("the observation", self.observation_dim, obs.len())?;
        let x = *obs.first().ok_or_else(|| PolicyError::Act {
            message: "binned_duration needs an observation of length >= 1".into(),
            source: None,
        })?;
        let t = ((x - self.low) / (self.high - self.low) * self.bins as f64).floor();
        Ok(if t.is_finite() {
            t.clamp(0.0, (self.bins - 1) as f64) as usize
        } else {
            0
        })
    }

    /// The probabilities of the durations 1..=tau_max after `action` at `obs`.
    pub fn probabilities(&self, obs: &[f64], action: &Action) -> Result<Vec<f64>, PolicyError> {
        if self.tau_max == 0 || self.actions == 0 {
            return Err(not_prepared("binned_duration"));
        }
        let a = action.index().unwrap_or(0).min(self.actions - 1);
        let tau = self.tau_max as usize;
        let start = (a * self.bins + self.bin(obs)?) * tau;
        let counts = self.counts.get(start..start + tau);
        let raw: Vec<f64> = (0..tau)
            .map(|k| self.prior_count + counts.map_or(0.0, |c| c[k]))
            .collect();
        let total: f64 = raw.iter().sum();
        Ok(raw.into_iter().map(|c| c / total).collect())
    }
}

gpstps::register!(Duration BinnedDuration as "binned_duration":
    "a categorical over 1..tau_max per action and observation bin, fitted to the weighted durations in closed form";
    learned = ["tau_max", "actions", "observation_dim", "counts"]; example = BinnedDuration::default());

#[typetag::serde(name = "binned_duration")]
impl DurationPolicy for BinnedDuration {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        let bad = |field: &str, message: &str| PolicyError::BadConfig {
            field: field.into(),
            message: message.into(),
        };
        if self.bins == 0 {
            return Err(bad("bins", "must be at least 1"));
        }
        if !(self.low.is_finite() && self.high.is_finite() && self.high > self.low) {
            return Err(bad("high", "needs finite low < high"));
        }
        if !(self.prior_count.is_finite() && self.prior_count > 0.0) {
            return Err(bad("prior_count", "must be a positive number"));
        }
        let actions = match task.action_space {
            ActionSpace::Discrete { n } => n,
            ActionSpace::Continuous { .. } => {
                return Err(PolicyError::Incompatible(
                    "binned_duration keys its tables by a discrete action".into(),
                ))
            }
        };
        gpstps::core::policy::prepare_tau_max(&mut self.tau_max, task, "binned_duration")?;
        gpstps::core::policy::prepare_observation_dim(
            &mut self.observation_dim,
            task,
            "binned_duration",
        )?;
        if self.actions != 0 && self.actions != actions {
            return Err(PolicyError::Incompatible(format!(
                "binned_duration was prepared for {} actions, the task has {actions}",
                self.actions
            )));
        }
        self.actions = actions;
        let size = actions * self.bins * self.tau_max as usize;
        if !self.counts.is_empty() && self.counts.len() != size {
            return Err(PolicyError::Incompatible(format!(
                "the saved counts have {} entries, {size} expected",
                self.counts.len()
            )));
        }
        Ok(())
    }

    fn input(&self) -> DurationInput {
        DurationInput::State
    }

    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        let p = self.probabilities(obs, action)?;
        let u: f64 = rng.random();
        let mut acc = 0.0;
        for (k, pk) in p.iter().enumerate() {
            acc += pk;
            if u < acc {
                return Ok(k as u32 + 1);
            }
        }
        Ok(self.tau_max)
    }

    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        let p = self.probabilities(obs, action)?;
        Ok(p.iter()
            .enumerate()
            .map(|(k, pk)| (k + 1) as f64 * pk)
            .sum())
    }

    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        let p = self.probabilities(obs, action)?;
        let mean = self.mean(obs, action)?;
        let var: f64 = p
            .iter()
            .enumerate()
            .map(|(k, pk)| pk * ((k + 1) as f64 - mean).powi(2))
            .sum();
        Ok(var.sqrt())
    }

    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        // The trait's greedy duration: the mean, rounded and clipped.
        Ok(round_duration(self.mean(obs, action)?, self.tau_max))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        if self.tau_max == 0 || self.actions == 0 {
            return Err(not_prepared("binned_duration"));
        }
        let tau = self.tau_max as usize;
        let mut counts = vec![0.0; self.actions * self.bins * tau];
        let mut points = 0;
        for i in 0..data.len() {
            let w = data.weights[i];
            if w <= 0.0 {
                continue;
            }
            let obs = data.observation(i).to_vec();
            let a = data.actions[i].index().unwrap_or(0).min(self.actions - 1);
            let d = data.durations[i] as usize;
            if !(1..=tau).contains(&d) {
                return Err(PolicyError::Fit(format!(
                    "decision {i} has duration {d}, outside 1..={tau}"
                )));
            }
            counts[(a * self.bins + self.bin(&obs)?) * tau + d - 1] += w;
            points += 1;
        }
        self.counts = counts;
        Ok(FitReport {
            objective: Some(0.0),
            iterations: 1,
            points,
            note: "weighted counts".into(),
            fell_back: false,
        })
    }

    fn clone_box(&self) -> Box<dyn DurationPolicy> {
        Box::new(self.clone())
    }
}
