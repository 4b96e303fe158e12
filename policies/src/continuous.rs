//! A continuous GP action policy (SPEC §2): GP regression f on the chosen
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
    #[serde(skip)]
    bounds: (f64, f64),
}

impl GpContinuousPolicy {
    fn moments(&self, obs: &[f64]) -> (f64, f64) {
        let (mean, var_f) = self.model.predict(obs, self.prior_mean);
        let var = self.model.noise() + if self.sample_latent { var_f } else { 0.0 };
        (mean, var.max(0.0))
    }

    fn clip(&self, a: f64) -> f64 {
        if a.is_finite() {
            a.clamp(self.bounds.0, self.bounds.1)
        } else {
            self.prior_mean.clamp(self.bounds.0, self.bounds.1)
        }
    }
}

#[typetag::serde(name = "gp_continuous")]
impl Policy for GpContinuousPolicy {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        match &task.action_space {
            ActionSpace::Continuous { low, high } if low.len() == 1 && high.len() == 1 && low[0] <= high[0] => {
                self.bounds = (low[0], high[0]);
            }
            other => {
                return Err(PolicyError::Incompatible(format!(
                    "gp_continuous needs a one-dimensional continuous action box, the task has {other:?}"
                )))
            }
        }
        self.model.prepare(task.observation_dim, self.prior_mean)
    }

    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Action {
        let (mean, var) = self.moments(obs);
        let z: f64 = StandardNormal.sample(rng);
        Action::Continuous(vec![self.clip(mean + var.sqrt() * z)])
    }

    fn mode(&self, obs: &[f64]) -> Action {
        Action::Continuous(vec![self.clip(self.moments(obs).0)])
    }

    fn probabilities(&self, _obs: &[f64]) -> Option<Vec<f64>> {
        None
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
