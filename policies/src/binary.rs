//! The binary GP action policy of the paper's crane (docs/method.md): "binary sparse GP
//! classification with m_f = 0.5 that regresses the probability of the action
//! directly": GP regression on targets a in {0, 1} with prior mean 0.5, whose
//! predictive mean, clipped, is P(a = 1). Its predictive uncertainty is ignored,
//! as in the paper.

use crate::model::{check_prior_mean, under, GpModel, GpSettings};
use crate::scaling::TargetScale;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, PolicySpec, StpsRng,
    TaskInfo,
};
use rand::RngExt;
use serde::{Deserialize, Serialize};

fn half() -> f64 {
    0.5
}

/// The settings of [`GpBinaryPolicy`] (`type = "gp_binary"`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpBinarySpec {
    /// The GP's settings, the `gp` table of a config.
    #[serde(default)]
    pub gp: GpSettings,
    /// Prior mean m_f of the GP (paper: 0.5, i.e. no preference).
    #[serde(default = "half")]
    pub prior_mean: f64,
    /// Probabilities are clipped to `[min_probability, 1 - min_probability]`:
    /// 0 is the paper's plain clip to [0, 1]; a small positive value keeps both
    /// actions explored.
    #[serde(default)]
    pub min_probability: f64,
}

impl Default for GpBinarySpec {
    fn default() -> Self {
        GpBinarySpec {
            gp: GpSettings::default(),
            prior_mean: 0.5,
            min_probability: 0.0,
        }
    }
}

gpstps_core::register!(Policy GpBinarySpec as "gp_binary": "two actions: GP regression on a in {0, 1} with prior mean 0.5, its clipped mean is P(a = 1) (the paper's)"; example = GpBinarySpec::default());

#[typetag::serde(name = "gp_binary")]
impl PolicySpec for GpBinarySpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        if task.action_space != (ActionSpace::Discrete { n: 2 }) {
            return Err(PolicyError::Incompatible(format!(
                "gp_binary needs two discrete actions, the task has {:?}",
                task.action_space
            )));
        }
        if !(0.0..0.5).contains(&self.min_probability) {
            return Err(PolicyError::BadConfig {
                field: "min_probability".into(),
                message: "must be in [0, 0.5)".into(),
            });
        }
        check_prior_mean(self.prior_mean)?;
        Ok(Box::new(GpBinaryPolicy {
            prior_mean: self.prior_mean,
            min_probability: self.min_probability,
            model: self
                .gp
                .build(task.observation_dim, TargetScale::indicator(2))
                .map_err(under("gp"))?,
        }))
    }
}

/// P(a = 1 | s) = clip(mean of a GP regression on a in {0, 1}, p_min, 1 - p_min).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpBinaryPolicy {
    /// Prior mean m_f of the GP.
    pub prior_mean: f64,
    /// Probabilities are clipped to `[min_probability, 1 - min_probability]`.
    pub min_probability: f64,
    /// The GP: its checked settings and learned state.
    pub model: GpModel,
}

impl GpBinaryPolicy {
    /// P(a = 1 | obs).
    pub fn p_action1(&self, obs: &[f64]) -> Result<f64, PolicyError> {
        let (mean, _) = self.model.predict(obs, self.prior_mean)?;
        let p = if mean.is_finite() {
            mean
        } else {
            self.prior_mean
        };
        Ok(p.clamp(self.min_probability, 1.0 - self.min_probability))
    }
}

#[typetag::serde(name = "gp_binary")]
impl Policy for GpBinaryPolicy {
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let p = self.p_action1(obs)?;
        Ok(Action::Discrete(usize::from(rng.random::<f64>() < p)))
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        Ok(Action::Discrete(usize::from(self.p_action1(obs)? > 0.5)))
    }

    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        let p = self.p_action1(obs)?;
        Ok(Some(vec![1.0 - p, p]))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let targets: Vec<f64> = data
            .actions
            .iter()
            .map(|a| match a {
                Action::Discrete(i) => Ok(*i as f64),
                Action::Continuous(_) => Err(PolicyError::fit("gp_binary got a continuous action")),
            })
            .collect::<Result<_, _>>()?;
        self.model
            .fit(&data.observations, &targets, &data.weights, self.prior_mean)
    }
    fn input_lengthscales(&self) -> Option<Vec<f64>> {
        self.model.lengthscales()
    }
}
