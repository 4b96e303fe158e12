//! [`NnActionPolicy`]: the NN-STPS action policy pi_a(a | s), an MLP (docs/method.md, "NN-STPS"),
//! built from its settings [`NnActionSpec`].

use crate::mlp::{
    self, bad, Activation, Head, Init, InputScaling, NetSettings, NetState, TrainData,
};
use gpstps_core::policy::check_input_len;
use gpstps_core::rng::derive_seed;
use gpstps_core::{
    Action, ActionSpace, DecisionData, FitReport, Policy, PolicyError, PolicySpec, StpsRng,
    TaskInfo,
};
use rand::RngExt;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The settings of an MLP action policy (`type = "nn_action"`), which build an
/// [`NnActionPolicy`].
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
/// scaling and training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NnActionSpec {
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
    /// Seed of the initial weights (with the run's seed) and of the minibatch order. Default 0.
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
}

/// Per-dimension mean and standard deviation of a continuous action.
pub type MeanStd = (Vec<f64>, Vec<f64>);

/// The learned part of an [`NnActionPolicy`], with the task facts its network was built for.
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

impl Default for NnActionSpec {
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

impl NnActionSpec {
    /// Settings with `hidden` units per hidden layer and the other fields at their defaults.
    pub fn with_hidden(hidden: usize) -> Self {
        Self {
            hidden,
            ..Self::default()
        }
    }

    /// [`PolicySpec::build`], as the concrete policy. The initial weights are drawn from
    /// `seed` and the run's seed (`task.seed`), so that each run starts differently.
    pub fn build_policy(&self, task: &TaskInfo) -> Result<NnActionPolicy, PolicyError> {
        let d = task.observation_dim;
        let (bias, rho) = self.check(&task.action_space, d)?;
        let mut settings = self.net_settings();
        settings.seed = derive_seed(self.seed, &[task.seed]);
        let net = settings.init_state(d, &bias, rho);
        Ok(NnActionPolicy {
            settings: self.clone(),
            state: ActionState {
                space: task.action_space.clone(),
                observation_dim: d,
                net,
            },
        })
    }

    fn net_settings(&self) -> NetSettings {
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

    /// Check the settings for `space`; returns the output bias and noise parameters of a
    /// fresh network.
    fn check(
        &self,
        space: &ActionSpace,
        observation_dim: usize,
    ) -> Result<(Vec<f64>, Vec<f32>), PolicyError> {
        self.net_settings().validate(observation_dim)?;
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
}

gpstps_core::register!(Policy NnActionSpec as "nn_action": "a multilayer perceptron trained with Adam on the weighted log-likelihood (NN-STPS)"; example = NnActionSpec::default());

#[typetag::serde(name = "nn_action")]
impl PolicySpec for NnActionSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn Policy>, PolicyError> {
        Ok(Box::new(self.build_policy(task)?))
    }
}

/// An MLP action policy built by [`NnActionSpec`] for one task: its settings and its learned
/// state (see [`NnActionSpec`] for what it computes).
///
/// A saved policy whose settings do not suit the task facts it holds, or whose weights do not
/// match its settings and action space, is refused at deserialisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SavedNnAction")]
pub struct NnActionPolicy {
    /// The checked settings.
    pub settings: NnActionSpec,
    /// The learned state and the task facts it was built for.
    pub state: ActionState,
}

/// The serialised form of an [`NnActionPolicy`], checked before it becomes one.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedNnAction {
    settings: NnActionSpec,
    state: ActionState,
}

impl TryFrom<SavedNnAction> for NnActionPolicy {
    type Error = String;

    fn try_from(saved: SavedNnAction) -> Result<Self, String> {
        let policy = NnActionPolicy {
            settings: saved.settings,
            state: saved.state,
        };
        let what = "the saved nn_action policy";
        if let Some(mismatch) = policy.state_mismatch() {
            return Err(format!("{what} is inconsistent: {mismatch}"));
        }
        policy
            .settings
            .check(&policy.state.space, policy.state.observation_dim)
            .map_err(|e| format!("{what} does not suit the task it holds: {e}"))?;
        Ok(policy)
    }
}

impl NnActionPolicy {
    /// What in the learned state does not match the settings and the action space, if
    /// anything: what prediction would otherwise trip over.
    fn state_mismatch(&self) -> Option<String> {
        let st = &self.state;
        let (outputs, noise) = match &st.space {
            ActionSpace::Discrete { n } => (*n, 0),
            ActionSpace::Continuous { low, high } => {
                if low.len() != high.len() {
                    return Some(format!(
                        "the action space has {} lower and {} upper bounds",
                        low.len(),
                        high.len()
                    ));
                }
                (low.len(), low.len())
            }
        };
        let p = st.net.params();
        if !p.is_consistent() {
            return Some("the weight vectors do not match the network's dimensions".into());
        }
        let want = (st.observation_dim, self.settings.hidden, outputs);
        if (p.input_dim, p.hidden, p.output_dim) != want {
            return Some(format!(
                "the network is {} -> {} -> {} -> {}; the observation length, hidden and the action space need {} -> {} -> {} -> {}",
                p.input_dim, p.hidden, p.hidden, p.output_dim, want.0, want.1, want.1, want.2
            ));
        }
        if st.net.rho.len() != noise {
            return Some(format!(
                "{} noise parameters, the action space needs {noise}",
                st.net.rho.len()
            ));
        }
        mlp::scaler_mismatch(&st.net, st.observation_dim)
    }

    /// Network output at `obs`; an error for an observation of the wrong length.
    fn output(&self, obs: &[f64]) -> Result<Vec<f64>, PolicyError> {
        check_input_len("the observation", self.state.observation_dim, obs.len())?;
        self.state.net.output(obs, self.settings.activation)
    }

    /// Mean and standard deviation per dimension of the Gaussians of the box `[low, high]`
    /// for network output `out`.
    fn moments(&self, out: &[f64], low: &[f64], high: &[f64]) -> MeanStd {
        let (mid, half) = mid_half(low, high);
        let rho = &self.state.net.rho;
        let mean = (0..out.len()).map(|k| mid[k] + half[k] * out[k]).collect();
        let sd = (0..out.len())
            .map(|k| half[k] * (self.settings.min_std + mlp::softplus(f64::from(rho[k]))))
            .collect();
        (mean, sd)
    }

    /// Mean and standard deviation per dimension of a continuous policy at `obs`
    /// (`None` for a discrete one).
    pub fn gaussian(&self, obs: &[f64]) -> Result<Option<MeanStd>, PolicyError> {
        let out = self.output(obs)?;
        Ok(match &self.state.space {
            ActionSpace::Continuous { low, high } => Some(self.moments(&out, low, high)),
            ActionSpace::Discrete { .. } => None,
        })
    }
}

fn clip(v: Vec<f64>, low: &[f64], high: &[f64]) -> Vec<f64> {
    v.iter()
        .zip(low.iter().zip(high))
        .map(|(x, (l, h))| x.clamp(*l, *h))
        .collect()
}

#[typetag::serde(name = "nn_action")]
impl Policy for NnActionPolicy {
    fn sample(&self, obs: &[f64], rng: &mut StpsRng) -> Result<Action, PolicyError> {
        let out = self.output(obs)?;
        match &self.state.space {
            ActionSpace::Discrete { .. } => {
                let p = mlp::categorical_probs(&out, self.settings.min_probability);
                let u: f64 = rng.random();
                let mut acc = 0.0;
                for (i, pi) in p.iter().enumerate() {
                    acc += pi;
                    if u < acc {
                        return Ok(Action::Discrete(i));
                    }
                }
                Ok(Action::Discrete(p.len().saturating_sub(1)))
            }
            ActionSpace::Continuous { low, high } => {
                let (mean, sd) = self.moments(&out, low, high);
                let v = mean
                    .iter()
                    .zip(&sd)
                    .map(|(m, s)| {
                        let e: f64 = rng.sample(StandardNormal);
                        m + s * e
                    })
                    .collect();
                Ok(Action::Continuous(clip(v, low, high)))
            }
        }
    }

    fn mode(&self, obs: &[f64]) -> Result<Action, PolicyError> {
        let out = self.output(obs)?;
        match &self.state.space {
            ActionSpace::Discrete { .. } => {
                let p = mlp::categorical_probs(&out, self.settings.min_probability);
                let mut best = 0;
                for (i, pi) in p.iter().enumerate() {
                    if *pi > p[best] {
                        best = i;
                    }
                }
                Ok(Action::Discrete(best))
            }
            ActionSpace::Continuous { low, high } => {
                let (mean, _) = self.moments(&out, low, high);
                Ok(Action::Continuous(clip(mean, low, high)))
            }
        }
    }

    fn probabilities(&self, obs: &[f64]) -> Result<Option<Vec<f64>>, PolicyError> {
        let out = self.output(obs)?;
        Ok(match self.state.space {
            ActionSpace::Discrete { .. } => {
                Some(mlp::categorical_probs(&out, self.settings.min_probability))
            }
            ActionSpace::Continuous { .. } => None,
        })
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let st = &self.state;
        let d = st.observation_dim;
        let k = st.net.params().output_dim;
        if data.observations.ncols() != d
            || data.observations.nrows() != data.len()
            || data.weights.len() != data.len()
        {
            return Err(PolicyError::fit(format!(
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
                return Err(PolicyError::fit(format!(
                    "decision {i}: weight {w} is not finite and non-negative"
                )));
            }
            if w == 0.0 {
                continue;
            }
            let obs = data.observation(i);
            if obs.iter().any(|v| !v.is_finite()) {
                return Err(PolicyError::fit(format!(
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
                    return Err(PolicyError::fit(format!(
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
                ..FitReport::default()
            });
        }
        let spec = &self.settings;
        let head = spec.head(&st.space);
        let settings = spec.net_settings();
        let (bias, rho) = spec.check(&st.space, d)?;
        let outcome = mlp::train(
            &st.net,
            || settings.init_state(d, &bias, rho),
            &td,
            &head,
            &settings,
        )?;
        let points = td.len();
        self.state.net = outcome.state;
        Ok(FitReport {
            objective: Some(outcome.after),
            iterations: outcome.steps,
            points,
            note: format!(
                "adam {} steps ({} epochs); weighted mean log-lik {:.4} -> {:.4}",
                outcome.steps, self.settings.epochs, outcome.before, outcome.after
            ),
            fell_back: false,
            ..FitReport::default()
        })
    }
}
