//! The GP duration policy (docs/method.md, "gp_duration"): GP regression g on the chosen durations,
//! p(tau | g) = N(g, sigma_g²); a sampled tau is rounded and clipped to
//! [1, tau_max]. Conditions on s (the paper) or on (s, a) (its Discussion).

use crate::model::GpModel;
use gpstps_core::policy::round_duration;
use gpstps_core::{
    Action, DecisionData, DurationInput, DurationPolicy, FitReport, PolicyError, StpsRng, TaskInfo,
};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

fn default_prior_mean() -> f64 {
    3.5
}
fn yes() -> bool {
    true
}

/// tau = clip(round(g(s) + noise), 1, tau_max), g a sparse GP.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpDurationPolicy {
    /// The GP (settings and learned state), the `gp` table of a config.
    #[serde(default, rename = "gp")]
    pub model: GpModel,
    /// Inputs: `state` (pi_tau(tau | s), the paper) or `state_action` (pi_tau(tau | s, a)).
    #[serde(default)]
    pub input: DurationInput,
    /// Prior mean m_g. The paper uses 0; the default, 3.5 = (1 + tau_max) / 2 for
    /// tau_max = 6, makes the untrained policy explore all durations instead of
    /// rounding almost every sample down to 1.
    #[serde(default = "default_prior_mean")]
    pub prior_mean: f64,
    /// Whether samples include the GP's latent uncertainty (tau ~ N(mu, var_f + sigma²),
    /// the marginal under q) or only the likelihood noise (N(mu, sigma²)).
    #[serde(default = "yes")]
    pub sample_latent: bool,
    /// tau_max of the task it was prepared for (set by `prepare`; 0 before).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub tau_max: u32,
}

fn is_zero(v: &u32) -> bool {
    *v == 0
}

impl Default for GpDurationPolicy {
    fn default() -> Self {
        GpDurationPolicy {
            model: GpModel::default(),
            input: DurationInput::State,
            prior_mean: default_prior_mean(),
            sample_latent: true,
            tau_max: 0,
        }
    }
}

impl GpDurationPolicy {
    fn moments(&self, obs: &[f64], action: &Action) -> Result<(f64, f64), PolicyError> {
        let x = self.input.input(obs, action);
        let (mean, var_f) = self.model.predict(&x, self.prior_mean)?;
        let var = self.model.noise() + if self.sample_latent { var_f } else { 0.0 };
        Ok((mean, var.max(0.0)))
    }

    fn tau_max(&self) -> Result<u32, PolicyError> {
        match self.tau_max {
            0 => Err(gpstps_core::policy::not_prepared("gp_duration")),
            t => Ok(t),
        }
    }
}

gpstps_core::register!(Duration GpDurationPolicy as "gp_duration": "GP regression on the durations plus Gaussian noise, rounded and clipped to 1..tau_max; input state or state_action"; learned = ["tau_max", "fitted", "posterior", "input_dim"]; example = GpDurationPolicy::default());

#[typetag::serde(name = "gp_duration")]
impl DurationPolicy for GpDurationPolicy {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        gpstps_core::policy::prepare_tau_max(&mut self.tau_max, task, "gp_duration")?;
        self.model
            .prepare(self.input.input_dim(task), self.prior_mean)
    }

    fn input(&self) -> DurationInput {
        self.input
    }

    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        let tau_max = self.tau_max()?;
        let (mean, var) = self.moments(obs, action)?;
        let z: f64 = StandardNormal.sample(rng);
        Ok(round_duration(mean + var.sqrt() * z, tau_max))
    }

    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        Ok(self.moments(obs, action)?.0)
    }

    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        Ok(self.moments(obs, action)?.1.sqrt())
    }

    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        Ok(round_duration(self.mean(obs, action)?, self.tau_max()?))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let inputs = match self.input {
            DurationInput::State => data.observations.clone(),
            DurationInput::StateAction => {
                let rows: Vec<Vec<f64>> = (0..data.len())
                    .map(|i| {
                        self.input
                            .input(&data.observation(i).to_vec(), &data.actions[i])
                    })
                    .collect();
                let d = rows.first().map(|r| r.len()).unwrap_or(0);
                ndarray::Array2::from_shape_vec((rows.len(), d), rows.concat())
                    .map_err(|e| PolicyError::Fit(format!("duration inputs: {e}")))?
            }
        };
        let targets: Vec<f64> = data.durations.iter().map(|&t| t as f64).collect();
        self.model
            .fit(&inputs, &targets, &data.weights, self.prior_mean)
    }

    fn clone_box(&self) -> Box<dyn DurationPolicy> {
        Box::new(self.clone())
    }
}
