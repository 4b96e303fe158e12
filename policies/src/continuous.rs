//! A continuous GP action policy (docs/method.md, "gp_continuous"): GP regression f on the chosen
//! actions, p(a | f) = N(f, sigma_f²), clipped to the action bounds. For
//! one-dimensional action boxes (every continuous classic-control task).

use crate::model::GpModel;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, StpsRng, TaskInfo,
};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

fn yes() -> bool {
    true
}

/// a = clip(f(s) + noise, low, high), f a sparse GP.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpContinuousPolicy {
    /// The GP (settings and learned state), the `gp` table of a config.
    #[serde(default, rename = "gp")]
    pub model: GpModel,
    /// Prior mean m_f (default 0).
    #[serde(default)]
    pub prior_mean: f64,
    /// Whether samples include the GP's latent uncertainty as well as sigma_f².
    #[serde(default = "yes")]
    pub sample_latent: bool,
    /// The action bounds `[low, high]` of the task it was prepared for (set by
    /// `prepare`; absent before).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub action_bounds: Option<[f64; 2]>,
}

impl Default for GpContinuousPolicy {
    fn default() -> Self {
        GpContinuousPolicy {
            model: GpModel::default(),
            prior_mean: 0.0,
            sample_latent: true,
            action_bounds: None,
        }
    }
}

impl GpContinuousPolicy {
    fn moments(&self, obs: &[f64]) -> Result<(f64, f64), PolicyError> {
        let (mean, var_f) = self.model.predict(obs, self.prior_mean)?;
        let var = self.model.noise() + if self.sample_latent { var_f } else { 0.0 };
        Ok((mean, var.max(0.0)))
    }

    fn clip(&self, a: f64) -> Result<f64, PolicyError> {
        let [low, high] = self
            .action_bounds
            .ok_or_else(|| gpstps_core::policy::not_prepared("gp_continuous"))?;
        Ok(if a.is_finite() {
            a.clamp(low, high)
        } else {
            self.prior_mean.clamp(low, high)
        })
    }
}

gpstps_core::register!(Policy GpContinuousPolicy as "gp_continuous": "a 1-D continuous action: GP regression plus Gaussian noise, clipped to the bounds"; learned = ["action_bounds", "fitted", "posterior", "input_dim"]; example = GpContinuousPolicy::default());

#[typetag::serde(name = "gp_continuous")]
impl Policy for GpContinuousPolicy {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        match &task.action_space {
            ActionSpace::Continuous { low, high } if low.len() == 1 && high.len() == 1 && low[0] <= high[0] => {
                let bounds = [low[0], high[0]];
                if self.action_bounds.is_some_and(|b| b != bounds) {
                    return Err(PolicyError::Incompatible(format!(
                        "gp_continuous was prepared for actions in {:?}, the task has {bounds:?}",
                        self.action_bounds.unwrap_or_default()
                    )));
                }
                self.action_bounds = Some(bounds);
            }
            other => {
                return Err(PolicyError::Incompatible(format!(
                    "gp_continuous needs a one-dimensional continuous action box, the task has {other:?}"
                )))
            }
        }
        self.model.prepare(task.observation_dim, self.prior_mean)
    }

    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let (mean, var) = self.moments(obs)?;
        let z: f64 = StandardNormal.sample(rng);
        Ok(Action::Continuous(vec![self.clip(mean + var.sqrt() * z)?]))
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        Ok(Action::Continuous(vec![self.clip(self.moments(obs)?.0)?]))
    }

    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        self.moments(obs)?;
        Ok(None)
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let targets: Vec<f64> = data
            .actions
            .iter()
            .map(|a| match a {
                Action::Continuous(v) if v.len() == 1 => Ok(v[0]),
                other => Err(PolicyError::Fit(format!(
                    "gp_continuous got action {other}"
                ))),
            })
            .collect::<Result<_, _>>()?;
        self.model
            .fit(&data.observations, &targets, &data.weights, self.prior_mean)
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
