//! A continuous GP action policy (docs/method.md, "gp_continuous"): GP regression f on the chosen
//! actions, p(a | f) = N(f, sigma_f²), clipped to the action bounds. For
//! one-dimensional action boxes (every continuous classic-control task).

use crate::model::{check_prior_mean, under, GpModel, GpSettings};
use crate::scaling::TargetScale;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, PolicySpec, StpsRng,
    TaskInfo,
};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

fn yes() -> bool {
    true
}

/// The settings of [`GpContinuousPolicy`] (`type = "gp_continuous"`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpContinuousSpec {
    /// The GP's settings, the `gp` table of a config.
    #[serde(default)]
    pub gp: GpSettings,
    /// Prior mean m_f; unset: the middle of the action bounds (0 for a symmetric box).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_mean: Option<f64>,
    /// Whether samples include the GP's latent uncertainty as well as sigma_f².
    #[serde(default = "yes")]
    pub sample_latent: bool,
}

impl Default for GpContinuousSpec {
    fn default() -> Self {
        GpContinuousSpec {
            gp: GpSettings::default(),
            prior_mean: None,
            sample_latent: true,
        }
    }
}

gpstps_core::register!(Policy GpContinuousSpec as "gp_continuous": "a 1-D continuous action: GP regression plus Gaussian noise, clipped to the bounds"; example = GpContinuousSpec::default());

#[typetag::serde(name = "gp_continuous")]
impl PolicySpec for GpContinuousSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        let action_bounds = match &task.action_space {
            ActionSpace::Continuous { low, high }
                if low.len() == 1 && high.len() == 1 && low[0] <= high[0] =>
            {
                [low[0], high[0]]
            }
            other => {
                return Err(PolicyError::Incompatible(format!(
                    "gp_continuous needs a one-dimensional continuous action box, the task has {other:?}"
                )))
            }
        };
        let prior_mean = self
            .prior_mean
            .unwrap_or(0.5 * (action_bounds[0] + action_bounds[1]));
        check_prior_mean(prior_mean)?;
        Ok(Box::new(GpContinuousPolicy {
            prior_mean,
            sample_latent: self.sample_latent,
            action_bounds,
            model: self
                .gp
                .build(
                    task.observation_dim,
                    TargetScale::interval(action_bounds[0], action_bounds[1]),
                )
                .map_err(under("gp"))?,
        }))
    }
}

/// a = clip(f(s) + noise, low, high), f a sparse GP.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpContinuousPolicy {
    /// Prior mean m_f.
    pub prior_mean: f64,
    /// Whether samples include the GP's latent uncertainty as well as sigma_f².
    pub sample_latent: bool,
    /// The action bounds `[low, high]` of the task it was built for.
    pub action_bounds: [f64; 2],
    /// The GP: its checked settings and learned state.
    pub model: GpModel,
}

impl GpContinuousPolicy {
    fn moments(&self, obs: &[f64]) -> Result<(f64, f64), PolicyError> {
        let (mean, var_f) = self.model.predict(obs, self.prior_mean)?;
        let var = self.model.noise() + if self.sample_latent { var_f } else { 0.0 };
        Ok((mean, var.max(0.0)))
    }

    fn clip(&self, a: f64) -> f64 {
        let [low, high] = self.action_bounds;
        if a.is_finite() {
            a.clamp(low, high)
        } else {
            self.prior_mean.clamp(low, high)
        }
    }
}

#[typetag::serde(name = "gp_continuous")]
impl Policy for GpContinuousPolicy {
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let (mean, var) = self.moments(obs)?;
        let z: f64 = StandardNormal.sample(rng);
        Ok(Action::Continuous(vec![self.clip(mean + var.sqrt() * z)]))
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        Ok(Action::Continuous(vec![self.clip(self.moments(obs)?.0)]))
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
                other => Err(PolicyError::fit(format!(
                    "gp_continuous got action {other}"
                ))),
            })
            .collect::<Result<_, _>>()?;
        self.model
            .fit(&data.observations, &targets, &data.weights, self.prior_mean)
    }
    fn input_lengthscales(&self) -> Option<Vec<f64>> {
        self.model.lengthscales()
    }
}
