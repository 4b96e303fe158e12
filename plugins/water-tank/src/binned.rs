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

/// The settings of [`BinnedDuration`] (`type = "binned_duration"`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields)]
pub struct BinnedDurationSpec {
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
}

impl Default for BinnedDurationSpec {
    fn default() -> Self {
        BinnedDurationSpec {
            bins: ten(),
            low: 0.0,
            high: 1.0,
            prior_count: 1.0,
        }
    }
}

gpstps::register!(Duration BinnedDurationSpec as "binned_duration":
    "a categorical over 1..tau_max per action and observation bin, fitted to the weighted durations in closed form";
    example = BinnedDurationSpec::default());

#[typetag::serde(name = "binned_duration")]
impl DurationSpec for BinnedDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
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
            ActionSpace::Discrete { n } if n >= 1 => n,
            _ => {
                return Err(PolicyError::Incompatible(
                    "binned_duration keys its tables by a discrete action".into(),
                ))
            }
        };
        let tau_max = task_tau_max(task)?;
        Ok(Box::new(BinnedDuration {
            settings: self.clone(),
            tau_max,
            actions,
            observation_dim: task.observation_dim,
            counts: vec![0.0; actions * self.bins * tau_max as usize],
        }))
    }
}

/// A table of duration probabilities per (action, observation bin).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(crate = "gpstps::serde", deny_unknown_fields)]
pub struct BinnedDuration {
    /// Its settings.
    pub settings: BinnedDurationSpec,
    /// tau_max of the task it was built for.
    pub tau_max: u32,
    /// Number of discrete actions of the task.
    pub actions: usize,
    /// Observation length of the task.
    pub observation_dim: usize,
    /// Learned weighted counts, `[action][bin][duration - 1]` flattened.
    pub counts: Vec<f64>,
}

impl BinnedDuration {
    fn bin(&self, obs: &[f64]) -> Result<usize, PolicyError> {
        check_input_len("the observation", self.observation_dim, obs.len())?;
        let BinnedDurationSpec {
            bins, low, high, ..
        } = self.settings;
        let x = *obs.first().ok_or_else(|| PolicyError::Act {
            message: "binned_duration needs an observation of length >= 1".into(),
            source: None,
        })?;
        let t = ((x - low) / (high - low) * bins as f64).floor();
        Ok(if t.is_finite() {
            t.clamp(0.0, bins.saturating_sub(1) as f64) as usize
        } else {
            0
        })
    }

    /// The probabilities of the durations 1..=tau_max after `action` at `obs`.
    pub fn probabilities(&self, obs: &[f64], action: &Action) -> Result<Vec<f64>, PolicyError> {
        let a = action
            .index()
            .unwrap_or(0)
            .min(self.actions.saturating_sub(1));
        let tau = self.tau_max as usize;
        let start = (a * self.settings.bins + self.bin(obs)?) * tau;
        let counts = self.counts.get(start..start + tau).ok_or_else(|| PolicyError::Act {
            message: format!(
                "the saved counts have {} entries, too few for {} actions, {} bins and tau_max {tau}",
                self.counts.len(),
                self.actions,
                self.settings.bins
            ),
            source: None,
        })?;
        let raw: Vec<f64> = counts
            .iter()
            .map(|c| self.settings.prior_count + c)
            .collect();
        let total: f64 = raw.iter().sum();
        Ok(raw.into_iter().map(|c| c / total).collect())
    }
}

#[typetag::serde(name = "binned_duration")]
impl DurationPolicy for BinnedDuration {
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
        let tau = self.tau_max as usize;
        let bins = self.settings.bins;
        let mut counts = vec![0.0; self.actions * bins * tau];
        let mut points = 0;
        for i in 0..data.len() {
            let w = data.weights[i];
            if w <= 0.0 {
                continue;
            }
            let obs = data.observation(i).to_vec();
            let a = data.actions[i]
                .index()
                .unwrap_or(0)
                .min(self.actions.saturating_sub(1));
            let d = data.durations[i] as usize;
            if !(1..=tau).contains(&d) {
                return Err(PolicyError::fit(format!(
                    "decision {i} has duration {d}, outside 1..={tau}"
                )));
            }
            counts[(a * bins + self.bin(&obs)?) * tau + d - 1] += w;
            points += 1;
        }
        self.counts = counts;
        Ok(FitReport {
            objective: Some(0.0),
            iterations: 1,
            points,
            note: "weighted counts".into(),
            fell_back: false,
            ..FitReport::default()
        })
    }
}
