//! [`NnDurationPolicy`]: the NN-STPS duration policy pi_tau(tau | s) or pi_tau(tau | s, a),
//! an MLP with a Gaussian output (docs/method.md, "NN-STPS"), built from its settings
//! [`NnDurationSpec`].

use crate::mlp::{
    self, bad, Activation, Head, Init, InputScaling, NetSettings, NetState, TrainData,
};
use gpstps_core::policy::{check_input_len, round_duration, task_tau_max};
use gpstps_core::rng::derive_seed;
use gpstps_core::{
    Action, DecisionData, DurationInput, DurationPolicy, DurationSpec, FitReport, PolicyError,
    StpsRng, TaskInfo,
};
use rand::RngExt;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// The settings of an MLP duration policy (`type = "nn_duration"`), which build an
/// [`NnDurationPolicy`]: `p(tau | g) = N(g, sigma^2)` with `g` the network's output at the
/// input chosen by `input` (the state, or the state and the action's features) and
/// `sigma = min_std + softplus(rho)` one learned, input-independent parameter with a floor.
///
/// `sample` is `round_duration(g + sigma * eps)`, `mode` is `round_duration(g)` (rounded and
/// clipped to `1..=tau_max`). `fit` minimises the return-weighted Gaussian NLL of the
/// chosen durations, `sum_i w_i [ (tau_i - g_i)^2 / (2 sigma^2) + log sigma ] / sum_i w_i`
/// (plus the constant).
///
/// The output bias starts at `initial_mean` and the output weights near 0, and `sigma` at
/// `initial_std`, so the untrained policy explores durations broadly: by default
/// `initial_mean = (1 + tau_max) / 2` and `initial_std = tau_max / sqrt(12)` (the standard
/// deviation of a uniform draw on `[0.5, tau_max + 0.5]`, the range that rounds into
/// `1..=tau_max`).
///
/// Config fields (all optional) and defaults: `input = "state"`, `hidden = 100`,
/// `activation = "tanh"`, `learning_rate = 0.003`, `epochs = 20`, `batch_size = 64`
/// (0 = full batch), `init = "xavier_uniform"`, `output_scale = 0.01`, `seed = 0`,
/// `input_scaling = "first_fit"`, `warm_start = true`, `min_std = 0.3`, `initial_mean`,
/// `initial_std` (as above). See [`crate::mlp`] for the network, scaling and training.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NnDurationSpec {
    /// Condition on the state (`state`, default) or the state and the action (`state_action`).
    #[serde(default)]
    pub input: DurationInput,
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
    /// Floor of sigma, in ticks. Default 0.3.
    #[serde(default = "default_min_std")]
    pub min_std: f64,
    /// Mean duration of the untrained policy. Default `(1 + tau_max) / 2`.
    #[serde(default)]
    pub initial_mean: Option<f64>,
    /// Sigma of the untrained policy (above `min_std`). Default `tau_max / sqrt(12)`.
    #[serde(default)]
    pub initial_std: Option<f64>,
}

/// The learned part of an [`NnDurationPolicy`], with the task facts its network was built for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DurationState {
    /// Longest duration (tau_max) of the task the network was built for.
    pub tau_max: u32,
    /// Input length.
    pub input_dim: usize,
    /// Weights, the noise parameter and scaling.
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
    0.3
}

impl Default for NnDurationSpec {
    fn default() -> Self {
        Self {
            input: DurationInput::State,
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
            min_std: default_min_std(),
            initial_mean: None,
            initial_std: None,
        }
    }
}

impl NnDurationSpec {
    /// Settings with `hidden` units per hidden layer and the other fields at their defaults.
    pub fn with_hidden(hidden: usize) -> Self {
        Self {
            hidden,
            ..Self::default()
        }
    }

    /// [`DurationSpec::build`], as the concrete policy. The initial weights are drawn from
    /// `seed` and the run's seed (`task.seed`), so that each run starts differently.
    pub fn build_policy(&self, task: &TaskInfo) -> Result<NnDurationPolicy, PolicyError> {
        let tau_max = task_tau_max(task)?;
        let d = self.input.input_dim(task);
        let (mean, rho) = self.check(tau_max, d)?;
        let mut settings = self.net_settings();
        settings.seed = derive_seed(self.seed, &[task.seed]);
        let net = settings.init_state(d, &[mean], vec![rho]);
        Ok(NnDurationPolicy {
            settings: self.clone(),
            state: DurationState {
                tau_max,
                input_dim: d,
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

    fn head(&self) -> Head {
        Head::Gaussian {
            min_std: self.min_std,
            offset: vec![0.0],
            scale: vec![1.0],
        }
    }

    /// Check the settings for `tau_max` (at least 1) and inputs of length `input_dim`;
    /// returns the initial output bias and noise parameter.
    fn check(&self, tau_max: u32, input_dim: usize) -> Result<(f64, f32), PolicyError> {
        self.net_settings().validate(input_dim)?;
        if !(self.min_std.is_finite() && self.min_std > 0.0) {
            return Err(bad(
                "min_std",
                format!("must be finite and positive, got {}", self.min_std),
            ));
        }
        let mean = self
            .initial_mean
            .unwrap_or((1.0 + f64::from(tau_max)) / 2.0);
        if !mean.is_finite() {
            return Err(bad("initial_mean", format!("must be finite, got {mean}")));
        }
        let sd = self
            .initial_std
            .unwrap_or(f64::from(tau_max) / 12f64.sqrt());
        if !(sd.is_finite() && sd > self.min_std) {
            return Err(bad(
                "initial_std",
                format!(
                    "must be finite and above min_std = {}, got {sd}",
                    self.min_std
                ),
            ));
        }
        Ok((mean, mlp::softplus_inv(sd - self.min_std) as f32))
    }
}

gpstps_core::register!(Duration NnDurationSpec as "nn_duration": "a multilayer perceptron Gaussian duration, rounded and clipped (NN-STPS)"; example = NnDurationSpec::default());

#[typetag::serde(name = "nn_duration")]
impl DurationSpec for NnDurationSpec {
    fn build(&self, task: &TaskInfo) -> Result<Box<dyn DurationPolicy>, PolicyError> {
        Ok(Box::new(self.build_policy(task)?))
    }
}

/// An MLP duration policy built by [`NnDurationSpec`] for one task: its settings and its
/// learned state (see [`NnDurationSpec`] for what it computes).
///
/// A saved policy whose settings do not suit the task facts it holds, or whose weights do not
/// match its settings and input length, is refused at deserialisation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SavedNnDuration")]
pub struct NnDurationPolicy {
    /// The checked settings.
    pub settings: NnDurationSpec,
    /// The learned state and the task facts it was built for.
    pub state: DurationState,
}

/// The serialised form of an [`NnDurationPolicy`], checked before it becomes one.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SavedNnDuration {
    settings: NnDurationSpec,
    state: DurationState,
}

impl TryFrom<SavedNnDuration> for NnDurationPolicy {
    type Error = String;

    fn try_from(saved: SavedNnDuration) -> Result<Self, String> {
        let policy = NnDurationPolicy {
            settings: saved.settings,
            state: saved.state,
        };
        let what = "the saved nn_duration policy";
        if let Some(mismatch) = policy.state_mismatch() {
            return Err(format!("{what} is inconsistent: {mismatch}"));
        }
        policy
            .settings
            .check(policy.state.tau_max, policy.state.input_dim)
            .map_err(|e| format!("{what} does not suit the task it holds: {e}"))?;
        Ok(policy)
    }
}

impl NnDurationPolicy {
    /// What in the learned state does not match the settings and the task facts, if anything:
    /// what prediction would otherwise trip over.
    fn state_mismatch(&self) -> Option<String> {
        let st = &self.state;
        if st.tau_max == 0 {
            return Some("tau_max is 0".into());
        }
        let p = st.net.params();
        if !p.is_consistent() {
            return Some("the weight vectors do not match the network's dimensions".into());
        }
        let want = (st.input_dim, self.settings.hidden, 1);
        if (p.input_dim, p.hidden, p.output_dim) != want {
            return Some(format!(
                "the network is {} -> {} -> {} -> {}; the input length and hidden need {} -> {} -> {} -> 1",
                p.input_dim, p.hidden, p.hidden, p.output_dim, want.0, want.1, want.1
            ));
        }
        if st.net.rho.len() != 1 {
            return Some(format!(
                "{} noise parameters, a duration has 1",
                st.net.rho.len()
            ));
        }
        mlp::scaler_mismatch(&st.net, st.input_dim)
    }

    /// The network's output g at the duration input for `obs` and `action`.
    fn g(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        let x = self.settings.input.input(obs, action);
        check_input_len("the duration input", self.state.input_dim, x.len())?;
        let out = self.state.net.output(&x, self.settings.activation)?;
        Ok(out.first().copied().unwrap_or(f64::NAN))
    }

    fn sigma(&self) -> f64 {
        let rho = self.state.net.rho.first().map_or(0.0, |r| f64::from(*r));
        self.settings.min_std + mlp::softplus(rho)
    }
}

#[typetag::serde(name = "nn_duration")]
impl DurationPolicy for NnDurationPolicy {
    fn input(&self) -> DurationInput {
        self.settings.input
    }

    fn sample(&self, obs: &[f64], action: &Action, rng: &mut StpsRng) -> Result<u32, PolicyError> {
        let g = self.g(obs, action)?;
        let e: f64 = rng.sample(StandardNormal);
        Ok(round_duration(g + self.sigma() * e, self.state.tau_max))
    }

    fn mean(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        self.g(obs, action)
    }

    fn std(&self, obs: &[f64], action: &Action) -> Result<f64, PolicyError> {
        self.g(obs, action)?;
        Ok(self.sigma())
    }

    fn mode(&self, obs: &[f64], action: &Action) -> Result<u32, PolicyError> {
        Ok(round_duration(self.g(obs, action)?, self.state.tau_max))
    }

    fn fit(&mut self, data: &DecisionData) -> Result<FitReport, PolicyError> {
        let st = &self.state;
        let spec = &self.settings;
        let d = st.input_dim;
        if data.observations.nrows() != data.len()
            || data.weights.len() != data.len()
            || data.durations.len() != data.len()
        {
            return Err(PolicyError::fit(format!(
                "decision data has {} observation rows, {} actions, {} durations and {} weights",
                data.observations.nrows(),
                data.len(),
                data.durations.len(),
                data.weights.len()
            )));
        }
        let mut td = TrainData {
            x: Vec::new(),
            d,
            y: Vec::new(),
            k: 1,
            w: Vec::new(),
        };
        for i in 0..data.len() {
            let w = data.weights[i];
            if !(w.is_finite() && w >= 0.0) {
                return Err(PolicyError::fit(format!(
                    "decision {i}: weight {w} is not finite and non-negative"
                )));
            }
            if w == 0.0 {
                continue;
            }
            let obs = data.observation(i).to_vec();
            let x = spec.input.input(&obs, &data.actions[i]);
            if x.len() != d || x.iter().any(|v| !v.is_finite()) {
                return Err(PolicyError::fit(format!(
                    "decision {i}: input {x:?} is not {d} finite numbers (observation and action features)"
                )));
            }
            td.x.extend(x);
            td.y.push(data.durations[i] as f32);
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
        let settings = spec.net_settings();
        let (mean, rho) = spec.check(st.tau_max, d)?;
        let outcome = mlp::train(
            &st.net,
            || settings.init_state(d, &[mean], vec![rho]),
            &td,
            &spec.head(),
            &settings,
        )?;
        let points = td.len();
        let epochs = spec.epochs;
        self.state.net = outcome.state;
        Ok(FitReport {
            objective: Some(outcome.after),
            iterations: outcome.steps,
            points,
            note: format!(
                "adam {} steps ({} epochs); weighted mean log-lik {:.4} -> {:.4}",
                outcome.steps, epochs, outcome.before, outcome.after
            ),
            fell_back: false,
            ..FitReport::default()
        })
    }
}
