//! [`NnActionPolicy`]: the NN-STPS action policy pi_a(a | s), an MLP (docs/method.md, "NN-STPS").

use crate::mlp::{
    self, bad, Activation, Head, Init, InputScaling, NetSettings, NetState, TrainData,
};
use gpstps_core::rng::derive_seed;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, StpsRng, TaskInfo,
};
use rand::RngExt;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// An MLP action policy (`type = "nn_action"`).
///
/// - Discrete actions (`n` strategies): softmax over `n` logits, optionally mixed with a
///   floor, `p = (1 - n min_probability) softmax + min_probability`. The output bias starts
///   at `log initial_probabilities` (uniform by default), the output weights near 0, so the
///   untrained policy is (nearly) state-independent with those probabilities. `fit` minimises
///   `-sum_i w_i log p(a_i | s_i) / sum_i w_i`.
/// - Continuous actions (a box `[low, high]`, bounds finite): independent Gaussians with mean
///   `mid + half * out` (`mid`, `half` the box's centre and half-widths, `out` the network
///   output, starting near 0) and a learned state-independent standard deviation
///   `half * (min_std + softplus(rho))`, so `min_std` and `initial_std` are in units of the
///   half-width. Samples and the mode are clipped to the box. `fit` minimises the weighted
///   Gaussian NLL of the actions taken.
///
/// Config fields (all optional) and defaults: `hidden = 100`, `activation = "tanh"`,
/// `learning_rate = 0.003`, `epochs = 20`, `batch_size = 64` (0 = full batch),
/// `init = "xavier_uniform"`, `output_scale = 0.01`, `seed = 0`, `input_scaling =
/// "first_fit"`, `warm_start = true`, `min_probability = 0.0`, `initial_probabilities`
/// (uniform), `min_std = 0.05`, `initial_std = 0.5`. See [`crate::mlp`] for the network,
/// scaling and training. `state` holds the learned weights (absent in a config).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NnActionPolicy {
    /// Hidden units per hidden layer (H; the paper uses 10, 100, 300). Default 100.
    #[serde(default = "default_hidden")]
    pub hidden: usize,
    /// Nonlinearity of the hidden layers. Default `tanh`.
    #[serde(default)]
    pub activation: Activation,
    /// Adam step size. Default 0.003.
    #[serde(default = "default_learning_rate")]
    pub learning_rate: f64,
    /// Passes over the data per fit. Default 20.
    #[serde(default = "default_epochs")]
    pub epochs: usize,
    /// Minibatch size; 0 (or at least the number of rows) = full batch. Default 64.
    #[serde(default = "default_batch_size")]
    pub batch_size: usize,
    /// Weight initialisation scheme. Default `xavier_uniform`.
    #[serde(default)]
    pub init: Init,
    /// Scale of the output layer's initial weights relative to `init`. Default 0.01.
    #[serde(default = "default_output_scale")]
    pub output_scale: f64,
    /// Seed of the initial weights and of the minibatch order. Default 0.
    #[serde(default)]
    pub seed: u64,
    /// Input standardisation. Default `first_fit`.
    #[serde(default)]
    pub input_scaling: InputScaling,
    /// Continue from the previous fit's weights (true) or re-initialise each fit. Default true.
    #[serde(default = "default_true")]
    pub warm_start: bool,
    /// Discrete: probability floor of every action, below `1 / n`. Default 0.
    #[serde(default)]
    pub min_probability: f64,
    /// Discrete: probabilities of the untrained policy (`n` positive entries summing to 1).
    /// Default uniform.
    #[serde(default)]
    pub initial_probabilities: Option<Vec<f64>>,
    /// Continuous: floor of the standard deviation, in half-widths. Default 0.05.
    #[serde(default = "default_min_std")]
    pub min_std: f64,
    /// Continuous: initial standard deviation, in half-widths (above `min_std`). Default 0.5.
    #[serde(default = "default_initial_std")]
    pub initial_std: f64,
    /// Learned state (weights, scaling); set by `prepare` and `fit`, absent in a config.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub state: Option<ActionState>,
}

/// Per-dimension mean and standard deviation of a continuous action.
pub type MeanStd = (Vec<f64>, Vec<f64>);

/// The learned part of an [`NnActionPolicy`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionState {
    /// The action space the network was built for.
    pub space: ActionSpace,
    /// Observation length.
    pub observation_dim: usize,
    /// Weights, noise parameters and scaling.
    pub net: NetState,
}

fn default_hidden() -> usize {
    100
}
fn default_learning_rate() -> f64 {
    0.003
}
fn default_epochs() -> usize {
    20
}
fn default_batch_size() -> usize {
    64
}
fn default_output_scale() -> f64 {
    0.01
}
fn default_true() -> bool {
    true
}
fn default_min_std() -> f64 {
    0.05
}
fn default_initial_std() -> f64 {
    0.5
}

impl Default for NnActionPolicy {
    fn default() -> Self {
        Self {
            hidden: default_hidden(),
            activation: Activation::default(),
            learning_rate: default_learning_rate(),
            epochs: default_epochs(),
            batch_size: default_batch_size(),
            init: Init::default(),
            output_scale: default_output_scale(),
            seed: 0,
            input_scaling: InputScaling::default(),
            warm_start: true,
            min_probability: 0.0,
            initial_probabilities: None,
            min_std: default_min_std(),
            initial_std: default_initial_std(),
            state: None,
        }
    }
}

/// Centre and half-widths of a box.
fn mid_half(low: &[f64], high: &[f64]) -> (Vec<f64>, Vec<f64>) {
    low.iter()
        .zip(high)
        .map(|(l, h)| ((l + h) / 2.0, (h - l) / 2.0))
        .unzip()
}

impl NnActionPolicy {
    /// A policy with `hidden` units per hidden layer and the other fields at their defaults.
    pub fn with_hidden(hidden: usize) -> Self {
        Self {
            hidden,
            ..Self::default()
        }
    }

    fn settings(&self) -> NetSettings {
        NetSettings {
            hidden: self.hidden,
            activation: self.activation,
            learning_rate: self.learning_rate,
            epochs: self.epochs,
            batch_size: self.batch_size,
            init: self.init,
            output_scale: self.output_scale,
            seed: self.seed,
            input_scaling: self.input_scaling.clone(),
            warm_start: self.warm_start,
        }
    }

    fn head(&self, space: &ActionSpace) -> Head {
        match space {
            ActionSpace::Discrete { .. } => Head::Categorical {
                min_prob: self.min_probability,
            },
            ActionSpace::Continuous { low, high } => {
                let (offset, scale) = mid_half(low, high);
                Head::Gaussian {
                    min_std: self.min_std,
                    offset,
                    scale,
                }
            }
        }
    }

    /// Validate the config for `space`; returns the output bias and noise parameters of a
    /// fresh network.
    fn check(
        &self,
        space: &ActionSpace,
        observation_dim: usize,
    ) -> Result<(Vec<f64>, Vec<f32>), PolicyError> {
        self.settings().validate(observation_dim)?;
        match space {
            ActionSpace::Discrete { n } => {
                let n = *n;
                if n == 0 {
                    return Err(PolicyError::Incompatible(
                        "a discrete action space with no actions".into(),
                    ));
                }
                if !(self.min_probability.is_finite()
                    && self.min_probability >= 0.0
                    && self.min_probability * (n as f64) < 1.0)
                {
                    return Err(bad(
                        "min_probability",
                        format!(
                            "must be in [0, 1/n) = [0, {}), got {}",
                            1.0 / n as f64,
                            self.min_probability
                        ),
                    ));
                }
                let bias = match &self.initial_probabilities {
                    None => vec![0.0; n],
                    Some(p) => {
                        let sum: f64 = p.iter().sum();
                        if p.len() != n
                            || p.iter().any(|v| !(v.is_finite() && *v > 0.0))
                            || (sum - 1.0).abs() > 1e-6
                        {
                            return Err(bad(
                                "initial_probabilities",
                                format!("need {n} positive probabilities summing to 1, got {p:?}"),
                            ));
                        }
                        p.iter().map(|v| v.ln()).collect()
                    }
                };
                Ok((bias, Vec::new()))
            }
            ActionSpace::Continuous { low, high } => {
                if low.len() != high.len() || low.is_empty() {
                    return Err(PolicyError::Incompatible(
                        "a continuous action space needs as many (at least one) lower as upper bounds".into(),
                    ));
                }
                if low
                    .iter()
                    .zip(high)
                    .any(|(l, h)| !(l.is_finite() && h.is_finite() && l < h))
                {
                    return Err(PolicyError::Incompatible(format!(
                        "nn_action needs finite bounds with low < high, got {low:?} .. {high:?}"
                    )));
                }
                if !(self.min_std.is_finite() && self.min_std > 0.0) {
                    return Err(bad(
                        "min_std",
                        format!("must be finite and positive, got {}", self.min_std),
                    ));
                }
                if !(self.initial_std.is_finite() && self.initial_std > self.min_std) {
                    return Err(bad(
                        "initial_std",
                        format!(
                            "must be finite and above min_std = {}, got {}",
                            self.min_std, self.initial_std
                        ),
                    ));
                }
                let rho = mlp::softplus_inv(self.initial_std - self.min_std) as f32;
                Ok((vec![0.0; low.len()], vec![rho; low.len()]))
            }
        }
    }

    /// Network output at `obs` with the state; an error before `prepare` or for an
    /// observation of the wrong length.
    fn output(&self, obs: &[f64]) -> Result<(&ActionState, Vec<f64>), PolicyError> {
        let st = self
            .state
            .as_ref()
            .ok_or_else(|| gpstps_core::policy::not_prepared("nn_action"))?;
        gpstps_core::policy::check_input_len("the observation", st.observation_dim, obs.len())?;
        Ok((st, st.net.output(obs, self.activation)?))
    }

    /// Mean and standard deviation per dimension of a continuous policy at `obs`
    /// (`None` for a discrete one).
    pub fn gaussian(&self, obs: &[f64]) -> Result<Option<MeanStd>, PolicyError> {
        let (st, out) = self.output(obs)?;
        let ActionSpace::Continuous { low, high } = &st.space else {
            return Ok(None);
        };
        let (mid, half) = mid_half(low, high);
        let mean = (0..out.len()).map(|k| mid[k] + half[k] * out[k]).collect();
        let sd = (0..out.len())
            .map(|k| half[k] * (self.min_std + mlp::softplus(f64::from(st.net.rho[k]))))
            .collect();
        Ok(Some((mean, sd)))
    }
}

fn clip(v: Vec<f64>, space: &ActionSpace) -> Vec<f64> {
    match space {
        ActionSpace::Continuous { low, high } => v
            .iter()
            .zip(low.iter().zip(high))
            .map(|(x, (l, h))| x.clamp(*l, *h))
            .collect(),
        ActionSpace::Discrete { .. } => v,
    }
}

gpstps_core::register!(Policy NnActionPolicy as "nn_action": "a multilayer perceptron trained with Adam on the weighted log-likelihood (NN-STPS)"; learned = ["state"]; example = NnActionPolicy::default());

#[typetag::serde(name = "nn_action")]
impl Policy for NnActionPolicy {
    fn prepare(&mut self, task: &TaskInfo) -> Result<(), PolicyError> {
        let (bias, rho) = self.check(&task.action_space, task.observation_dim)?;
        let d = task.observation_dim;
        match &self.state {
            Some(st) => {
                let p = st.net.params();
                if st.space != task.action_space || st.observation_dim != d {
                    return Err(PolicyError::Incompatible(format!(
                        "the saved network was built for observation length {} and {:?}, the task has {} and {:?}",
                        st.observation_dim, st.space, d, task.action_space
                    )));
                }
                if !p.is_consistent()
                    || p.hidden != self.hidden
                    || p.input_dim != d
                    || p.output_dim != bias.len()
                {
                    return Err(PolicyError::Incompatible(format!(
                        "the saved weights do not match hidden = {} and the task's dimensions",
                        self.hidden
                    )));
                }
                if st.net.rho.len() != rho.len()
                    || st.net.scaler.as_ref().is_some_and(|s| s.shift.len() != d)
                {
                    return Err(PolicyError::Incompatible(
                        "the saved noise or scaling parameters are malformed".into(),
                    ));
                }
            }
            None => {
                let mut settings = self.settings();
                settings.seed = derive_seed(self.seed, &[task.seed]);
                let net = settings.init_state(d, &bias, rho);
                self.state = Some(ActionState {
                    space: task.action_space.clone(),
                    observation_dim: d,
                    net,
                });
            }
        }
        Ok(())
    }

    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        if let Some(p) = self.probabilities(obs)? {
            let u: f64 = rng.random();
            let mut acc = 0.0;
            for (i, pi) in p.iter().enumerate() {
                acc += pi;
                if u < acc {
                    return Ok(Action::Discrete(i));
                }
            }
            return Ok(Action::Discrete(p.len().saturating_sub(1)));
        }
        let (st, _) = self.output(obs)?;
        let (mean, sd) = self
            .gaussian(obs)?
            .ok_or_else(|| gpstps_core::policy::not_prepared("nn_action"))?;
        let v = mean
            .iter()
            .zip(&sd)
            .map(|(m, s)| {
                let e: f64 = rng.sample(StandardNormal);
                m + s * e
            })
            .collect();
        Ok(Action::Continuous(clip(v, &st.space)))
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        if let Some(p) = self.probabilities(obs)? {
            let mut best = 0;
            for (i, pi) in p.iter().enumerate() {
                if *pi > p[best] {
                    best = i;
                }
            }
            return Ok(Action::Discrete(best));
        }
        let (st, _) = self.output(obs)?;
        let (mean, _) = self
            .gaussian(obs)?
            .ok_or_else(|| gpstps_core::policy::not_prepared("nn_action"))?;
        Ok(Action::Continuous(clip(mean, &st.space)))
    }

    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        let (st, out) = self.output(obs)?;
        Ok(match st.space {
            ActionSpace::Discrete { .. } => {
                Some(mlp::categorical_probs(&out, self.min_probability))
            }
            ActionSpace::Continuous { .. } => None,
        })
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let st = self
            .state
            .as_ref()
            .ok_or_else(|| PolicyError::Fit("nn_action: fit called before prepare".into()))?;
        let d = st.observation_dim;
        let k = st.net.params().output_dim;
        if data.observations.ncols() != d
            || data.observations.nrows() != data.len()
            || data.weights.len() != data.len()
        {
            return Err(PolicyError::Fit(format!(
                "decision data has {} observation rows of length {}, {} actions and {} weights; expected length {d}",
                data.observations.nrows(),
                data.observations.ncols(),
                data.len(),
                data.weights.len()
            )));
        }
        let mut td = TrainData {
            x: Vec::new(),
            d,
            y: Vec::new(),
            k,
            w: Vec::new(),
        };
        for (i, (action, &w)) in data.actions.iter().zip(&data.weights).enumerate() {
            if !(w.is_finite() && w >= 0.0) {
                return Err(PolicyError::Fit(format!(
                    "decision {i}: weight {w} is not finite and non-negative"
                )));
            }
            if w == 0.0 {
                continue;
            }
            let obs = data.observation(i);
            if obs.iter().any(|v| !v.is_finite()) {
                return Err(PolicyError::Fit(format!(
                    "decision {i}: non-finite observation"
                )));
            }
            match (&st.space, action) {
                (ActionSpace::Discrete { n }, Action::Discrete(a)) if a < n => {
                    td.y.extend((0..*n).map(|j| if j == *a { 1.0f32 } else { 0.0 }));
                }
                (ActionSpace::Continuous { low, .. }, Action::Continuous(v))
                    if v.len() == low.len() && v.iter().all(|x| x.is_finite()) =>
                {
                    td.y.extend(v.iter().map(|&x| x as f32));
                }
                _ => {
                    return Err(PolicyError::Fit(format!(
                        "decision {i}: action {action} is not in the action space {:?}",
                        st.space
                    )))
                }
            }
            td.x.extend(obs.iter());
            td.w.push(w);
        }
        if td.len() == 0 {
            return Ok(FitReport {
                objective: None,
                iterations: 0,
                points: 0,
                note: "no positive weights: unchanged".into(),
                fell_back: true,
            });
        }
        let head = self.head(&st.space);
        let settings = self.settings();
        let (bias, rho) = self.check(&st.space, d)?;
        let outcome = mlp::train(
            &st.net,
            || settings.init_state(d, &bias, rho),
            &td,
            &head,
            &settings,
        )?;
        let points = td.len();
        if let Some(st) = self.state.as_mut() {
            st.net = outcome.state;
        }
        Ok(FitReport {
            objective: Some(outcome.after),
            iterations: outcome.steps,
            points,
            note: format!(
                "adam {} steps ({} epochs); weighted mean log-lik {:.4} -> {:.4}",
                outcome.steps, self.epochs, outcome.before, outcome.after
            ),
            fell_back: false,
        })
    }

    fn clone_box(&self) -> Box<dyn Policy> {
        Box::new(self.clone())
    }
}
