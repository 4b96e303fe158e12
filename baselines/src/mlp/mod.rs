//! The multilayer perceptron behind the NN-STPS policies: the network as burn modules
//! ([`net`]: three `burn::nn::Linear` layers, the record its weights are saved as, and a
//! policy's learned state) and its training loop (`train.rs`: likelihood heads and Adam).
//!
//! # Network
//!
//! Three fully connected layers, input -> H -> H -> output (the paper's "three
//! full-connect layers" with H hidden units), with a configurable [`Activation`] after the
//! two hidden layers and a linear output. Layer weights are `[fan_in, fan_out]`, so
//! `y = x W + b` (burn's `Linear` layout). Predictions and training both run the same burn
//! forward pass, in `f32`, on burn's single-threaded `flex` CPU backend.
//!
//! # Initialisation
//!
//! Weights are drawn in plain Rust from the policy's `seed` (never from burn's global RNG),
//! so initialisation is reproducible and thread-independent. Hidden layers use the
//! [`Init`] scheme with zero biases; the output layer's weights are the same scheme scaled
//! by `output_scale` (default 0.01) and its bias is set by the policy, so that the untrained
//! policy is (nearly) input-independent: uniform action probabilities, or durations around
//! `initial_mean`.
//!
//! # Input scaling
//!
//! Inputs are standardised before the first layer, `z = (x - shift) / scale`, by a
//! [`Scaler`] chosen with [`InputScaling`]: by default (`first_fit`) the return-weighted
//! mean and standard deviation of the inputs of the first fit, frozen afterwards so that
//! warm-started weights keep their meaning (a feature with standard deviation below 1e-6
//! gets scale 1). `fixed` sets them from the config; `none` uses the raw inputs. When
//! `warm_start = false` the network is re-initialised before every fit and a `first_fit`
//! scaler is recomputed from that fit's data.
//!
//! # Training
//!
//! Each fit runs `epochs` passes of Adam (betas 0.9/0.999, epsilon 1e-8, a fresh optimiser
//! state each fit) over the rows with positive weight, in minibatches of `batch_size`
//! (0 = full batch) whose order is shuffled from the policy's `seed` and fit count. Row
//! weights are normalised to mean 1 over those rows, and a minibatch's loss is the mean of
//! `w_i * nll_i` over its rows, so each step follows an unbiased estimate of the gradient
//! of `-sum_i w_i log p_i / sum_i w_i`. The backend is single-threaded, so the same data and
//! seed give bit-identical weights.

pub mod net;
pub(crate) mod train;

pub use net::{Mlp, MlpParams, NetState};
pub(crate) use train::{categorical_probs, train, Head, TrainData};

use burn::tensor::{activation, Tensor};
use gpstps_core::rng::derive_seed;
use gpstps_core::{PolicyError, StpsRng};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Nonlinearity after each hidden layer.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// Hyperbolic tangent (default).
    #[default]
    Tanh,
    /// Rectified linear unit.
    Relu,
}

impl Activation {
    fn apply(self, t: Tensor<2>) -> Tensor<2> {
        match self {
            Activation::Tanh => activation::tanh(t),
            Activation::Relu => activation::relu(t),
        }
    }
}

/// Weight initialisation scheme: uniform on `[-a, a]` with `a` from the layer's fans.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Init {
    /// Glorot/Xavier: `a = sqrt(6 / (fan_in + fan_out))` (default; suits `tanh`).
    #[default]
    XavierUniform,
    /// He/Kaiming: `a = sqrt(6 / fan_in)` (suits `relu`).
    KaimingUniform,
    /// LeCun: `a = sqrt(3 / fan_in)`.
    LecunUniform,
}

impl Init {
    fn bound(self, fan_in: usize, fan_out: usize) -> f64 {
        match self {
            Init::XavierUniform => (6.0 / (fan_in + fan_out) as f64).sqrt(),
            Init::KaimingUniform => (6.0 / fan_in as f64).sqrt(),
            Init::LecunUniform => (3.0 / fan_in as f64).sqrt(),
        }
    }
}

/// How inputs are standardised before the first layer (see the [module docs](self)).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputScaling {
    /// Raw inputs.
    None,
    /// Weighted mean and standard deviation of the first fit's inputs, then frozen (default).
    #[default]
    FirstFit,
    /// Fixed `z = (x - shift) / scale`, one entry per input.
    Fixed {
        /// Subtracted from each input.
        shift: Vec<f64>,
        /// Each shifted input is divided by this (must be positive).
        scale: Vec<f64>,
    },
}

impl InputScaling {
    /// Check a `fixed` scaling against the input length.
    pub(crate) fn validate(&self, input_dim: usize) -> Result<(), PolicyError> {
        if let InputScaling::Fixed { shift, scale } = self {
            if shift.len() != input_dim || scale.len() != input_dim {
                return Err(bad(
                    "input_scaling",
                    format!(
                        "fixed shift and scale need {input_dim} entries each (the input length), got {} and {}",
                        shift.len(),
                        scale.len()
                    ),
                ));
            }
            if shift.iter().any(|v| !v.is_finite())
                || scale.iter().any(|v| !(v.is_finite() && *v > 0.0))
            {
                return Err(bad(
                    "input_scaling",
                    "shift must be finite and scale finite and positive".into(),
                ));
            }
        }
        Ok(())
    }
}

/// A frozen input standardisation `z = (x - shift) / scale` (stored in `f32` so that it
/// round-trips exactly through JSON).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scaler {
    /// Subtracted from each input.
    pub shift: Vec<f32>,
    /// Each shifted input is divided by this.
    pub scale: Vec<f32>,
}

impl Scaler {
    /// The identity scaling for `dim` inputs.
    pub fn identity(dim: usize) -> Self {
        Self {
            shift: vec![0.0; dim],
            scale: vec![1.0; dim],
        }
    }

    /// Weighted mean and standard deviation of the rows of `x` (`n x dim`, row-major).
    fn from_data(x: &[f64], dim: usize, w: &[f64]) -> Self {
        let sw: f64 = w.iter().sum();
        let mut mean = vec![0.0; dim];
        let mut var = vec![0.0; dim];
        if sw > 0.0 {
            for (row, wi) in x.chunks_exact(dim).zip(w) {
                for (m, v) in mean.iter_mut().zip(row) {
                    *m += wi * v / sw;
                }
            }
            for (row, wi) in x.chunks_exact(dim).zip(w) {
                for ((s, v), m) in var.iter_mut().zip(row).zip(&mean) {
                    *s += wi * (v - m) * (v - m) / sw;
                }
            }
        }
        Self {
            shift: mean.iter().map(|&m| m as f32).collect(),
            scale: var
                .iter()
                .map(|&v| {
                    if v.sqrt() > 1e-6 {
                        v.sqrt() as f32
                    } else {
                        1.0
                    }
                })
                .collect(),
        }
    }

    fn apply(&self, x: &[f64]) -> Vec<f64> {
        x.iter()
            .zip(self.shift.iter().zip(&self.scale))
            .map(|(v, (s, c))| (v - f64::from(*s)) / f64::from(*c))
            .collect()
    }
}

/// What is wrong with the input scaling of a saved state for inputs of length `input_dim`, if
/// anything.
pub(crate) fn scaler_mismatch(state: &NetState, input_dim: usize) -> Option<String> {
    let scaler = state.scaler.as_ref()?;
    (scaler.shift.len() != input_dim || scaler.scale.len() != input_dim).then(|| {
        format!(
            "the input scaling has {} shifts and {} scales, the input length is {input_dim}",
            scaler.shift.len(),
            scaler.scale.len()
        )
    })
}

/// `log(1 + exp(x))`, stable.
pub(crate) fn softplus(x: f64) -> f64 {
    if x > 20.0 {
        x
    } else {
        x.exp().ln_1p()
    }
}

/// Inverse of [`softplus`] for `y > 0`.
pub(crate) fn softplus_inv(y: f64) -> f64 {
    if y > 20.0 {
        y
    } else {
        y.exp_m1().ln()
    }
}

/// The network's settings shared by the NN policies (copied from their specs' fields).
#[derive(Clone, Debug)]
pub(crate) struct NetSettings {
    pub hidden: usize,
    pub activation: Activation,
    pub learning_rate: f64,
    pub epochs: usize,
    pub batch_size: usize,
    pub init: Init,
    pub output_scale: f64,
    pub seed: u64,
    pub input_scaling: InputScaling,
    pub warm_start: bool,
}

const INIT_STREAM: u64 = 0x1A17;
const SHUFFLE_STREAM: u64 = 0x5EFF;

pub(crate) fn bad(field: &str, message: String) -> PolicyError {
    PolicyError::BadConfig {
        field: field.into(),
        message,
    }
}

impl NetSettings {
    /// Check the shared fields.
    pub fn validate(&self, input_dim: usize) -> Result<(), PolicyError> {
        if self.hidden == 0 {
            return Err(bad("hidden", "must be at least 1".into()));
        }
        if !(self.learning_rate.is_finite() && self.learning_rate > 0.0) {
            return Err(bad(
                "learning_rate",
                format!("must be finite and positive, got {}", self.learning_rate),
            ));
        }
        if !(self.output_scale.is_finite() && self.output_scale >= 0.0) {
            return Err(bad(
                "output_scale",
                format!("must be finite and non-negative, got {}", self.output_scale),
            ));
        }
        self.input_scaling.validate(input_dim)
    }

    /// A freshly initialised state.
    pub fn init_state(&self, input_dim: usize, out_bias: &[f64], rho: Vec<f32>) -> NetState {
        let mut rng = StpsRng::seed_from_u64(derive_seed(self.seed, &[INIT_STREAM]));
        let params = MlpParams::init(
            input_dim,
            self.hidden,
            out_bias,
            self.init,
            self.output_scale,
            &mut rng,
        );
        let scaler = match &self.input_scaling {
            InputScaling::None => Some(Scaler::identity(input_dim)),
            InputScaling::FirstFit => None,
            InputScaling::Fixed { shift, scale } => Some(Scaler {
                shift: shift.iter().map(|&v| v as f32).collect(),
                scale: scale.iter().map(|&v| v as f32).collect(),
            }),
        };
        NetState::new(params, rho, scaler, 0)
    }
}

#[cfg(test)]
mod tests;
