//! The GP duration policy (docs/method.md, "gp_duration"): GP regression g on the chosen durations,
//! p(tau | g) = N(g, sigma_g²); a sampled tau is rounded and clipped to
//! [1, tau_max]. Conditions on s (the paper) or on (s, a) (its Discussion).

use crate::model::{check_prior_mean, under, GpModel, GpSettings};
use crate::scaling::TargetScale;
use gpstps_core::policy::{round_duration, task_tau_max};
use gpstps_core::{
    Action, DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport, PolicyError,
    StpsRng, TaskInfo,
};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

fn yes() -> bool {
    true
}

/// What `gp_duration` regresses on ([`GpDurationSpec::fit_to`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DurationTarget {
    /// The durations taken, rounded and clipped to `1..=tau_max` (the paper's data).
    #[default]
    Durations,
    /// The real values the policy drew before rounding and clipping (each decision's
    /// duration where none was recorded). The weighted likelihood is then that of the
    /// Gaussian the policy samples from: clipping at 1 and `tau_max` no longer pulls the
    /// fitted mean towards the middle of the range, and a mean below 1.5 (always 1) or above
    /// `tau_max - 0.5` can be learned.
    Draws,
}

impl DurationTarget {
    fn is_default(&self) -> bool {
        *self == DurationTarget::default()
    }
}

/// The settings of [`GpDurationPolicy`] (`type = "gp_duration"`).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpDurationSpec {
    /// The GP's settings, the `gp` table of a config.
    #[serde(default)]
    pub gp: GpSettings,
    /// Inputs: `state` (pi_tau(tau | s), the paper) or `state_action` (pi_tau(tau | s, a)).
    #[serde(default)]
    pub input: DurationInput,
    /// Prior mean m_g. The paper uses 0; unset, it is the middle duration
    /// `(1 + tau_max) / 2`, so that the untrained policy explores all durations instead of
    /// rounding almost every sample down to 1.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub prior_mean: Option<f64>,
    /// Whether samples include the GP's latent uncertainty (tau ~ N(mu, var_f + sigma²),
    /// the marginal under q) or only the likelihood noise (N(mu, sigma²)).
    #[serde(default = "yes")]
    pub sample_latent: bool,
    /// The regression targets: `durations` (default) or the real `draws` they were rounded
    /// and clipped from. Left out of a written config at its default, so that folders written
    /// before it resume.
    #[serde(default, skip_serializing_if = "DurationTarget::is_default")]
    pub fit_to: DurationTarget,
    /// The standard deviation, in ticks, of an offset drawn once per stochastic episode and
    /// added to every duration the episode draws (default 0: none, nothing drawn; left out of
    /// a written config at 0). Best with `fit_to = "draws"`, which fits the offset draws.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub episode_spread: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for GpDurationSpec {
    fn default() -> Self {
        GpDurationSpec {
            gp: GpSettings::default(),
            input: DurationInput::State,
            prior_mean: None,
            sample_latent: true,
            fit_to: DurationTarget::default(),
            episode_spread: 0.0,
        }
    }
}

gpstps_core::register!(Duration GpDurationSpec as "gp_duration": "GP regression on the durations plus Gaussian noise, rounded and clipped to 1..tau_max; input state or state_action; also fit_to = \"draws\" and episode_spread (ticks), off by default (docs/method.md)"; example = GpDurationSpec::default());

#[typetag::serde(name = "gp_duration")]
impl DurationSpec for GpDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        let tau_max = task_tau_max(task)?;
        let prior_mean = self.prior_mean.unwrap_or(0.5 * (1.0 + f64::from(tau_max)));
        check_prior_mean(prior_mean)?;
        if !(self.episode_spread.is_finite() && self.episode_spread >= 0.0) {
            return Err(PolicyError::BadConfig {
                field: "episode_spread".into(),
                message: format!(
                    "{} is not a finite number >= 0 (ticks)",
                    self.episode_spread
                ),
            });
        }
        Ok(Box::new(GpDurationPolicy {
            input: self.input,
            prior_mean,
            sample_latent: self.sample_latent,
            fit_to: self.fit_to,
            episode_spread: self.episode_spread,
            tau_max,
            model: self
                .gp
                .build(self.input.input_dim(task), TargetScale::durations(tau_max))
                .map_err(under("gp"))?,
        }))
    }
}

/// The rows a duration policy with input `input` is fitted on: the decisions'
/// observations, or each observation followed by its action's features.
pub(crate) fn duration_inputs(
    input: DurationInput,
    data: &DecisionData,
) -> Result<ndarray::Array2<f64>, PolicyError> {
    match input {
        DurationInput::State => Ok(data.observations.clone()),
        DurationInput::StateAction => {
            let rows: Vec<Vec<f64>> = (0..data.len())
                .map(|i| input.input(&data.observation(i).to_vec(), &data.actions[i]))
                .collect();
            let d = rows.first().map(|r| r.len()).unwrap_or(0);
            ndarray::Array2::from_shape_vec((rows.len(), d), rows.concat()).map_err(|e| {
                PolicyError::Fit {
                    message: "the duration inputs are ragged".into(),
                    source: Some(Box::new(e)),
                }
            })
        }
    }
}

/// tau = clip(round(g(s) + noise), 1, tau_max), g a sparse GP.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GpDurationPolicy {
    /// What the GP conditions on.
    pub input: DurationInput,
    /// Prior mean m_g.
    pub prior_mean: f64,
    /// Whether samples include the GP's latent uncertainty.
    pub sample_latent: bool,
    /// The regression targets (absent in agents saved before it: the durations).
    #[serde(default, skip_serializing_if = "DurationTarget::is_default")]
    pub fit_to: DurationTarget,
    /// The standard deviation of each stochastic episode's offset, in ticks (absent in agents
    /// saved before it: 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub episode_spread: f64,
    /// tau_max of the task it was built for.
    pub tau_max: u32,
    /// The GP: its checked settings and learned state.
    pub model: GpModel,
}

impl GpDurationPolicy {
    fn moments(&self, obs: &[f64], action: &Action) -> Result<(f64, f64), PolicyError> {
        let x = self.input.input(obs, action);
        let (mean, var_f) = self.model.predict(&x, self.prior_mean)?;
        let var = self.model.noise() + if self.sample_latent { var_f } else { 0.0 };
        Ok((mean, var.max(0.0)))
    }
}

#[typetag::serde(name = "gp_duration")]
impl DurationPolicy for GpDurationPolicy {
    fn input(&self) -> DurationInput {
        self.input
    }

    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        Ok(self.sample_draw(obs, action, 0.0, rng)?.0)
    }

    fn sample_draw(
        &self,
        obs: &[f64],
        action: &Action,
        offset: f64,
        rng: &mut StpsRng,
    ) -> Result<(u32, Option<f64>), PolicyError> {
        let (mean, var) = self.moments(obs, action)?;
        let z: f64 = StandardNormal.sample(rng);
        let draw = mean + offset + var.sqrt() * z;
        Ok((round_duration(draw, self.tau_max), Some(draw)))
    }

    fn episode_offset(&self, rng: &mut StpsRng) -> Result<f64, PolicyError> {
        if self.episode_spread == 0.0 {
            return Ok(0.0);
        }
        let z: f64 = StandardNormal.sample(rng);
        Ok(self.episode_spread * z)
    }

    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        Ok(self.moments(obs, action)?.0)
    }

    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        Ok(self.moments(obs, action)?.1.sqrt())
    }

    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        Ok(round_duration(self.mean(obs, action)?, self.tau_max))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let inputs = duration_inputs(self.input, data)?;
        let targets: Vec<f64> = match self.fit_to {
            DurationTarget::Durations => data.durations.iter().map(|&t| f64::from(t)).collect(),
            DurationTarget::Draws => (0..data.len()).map(|i| data.duration_draw(i)).collect(),
        };
        self.model
            .fit(&inputs, &targets, &data.weights, self.prior_mean)
    }
    fn input_lengthscales(&self, observation_dim: usize) -> Option<Vec<f64>> {
        // The state comes first in either input (DurationInput::input).
        let all = self.model.lengthscales()?;
        all.get(..observation_dim).map(<[f64]>::to_vec)
    }
}
