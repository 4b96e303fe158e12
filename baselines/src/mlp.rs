//! The multilayer perceptron behind the NN-STPS policies: plain-Rust parameters and
//! forward pass (used for every prediction), and a `burn` training loop (used by `fit`).
//!
//! # Network
//!
//! Three fully connected layers, input -> H -> H -> output (the paper's "three
//! full-connect layers" with H hidden units), with a configurable [`Activation`] after the
//! two hidden layers and a linear output. Layer weights are stored row-major with shape
//! `[fan_in, fan_out]`, so `y = x W + b` (burn's `Linear` layout).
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
//! of `-sum_i w_i log p_i / sum_i w_i`. Training is in `f32` on burn's single-threaded
//! `flex` CPU backend, so the same data and seed give bit-identical weights.

use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{activation, Device, Tensor, TensorData};
use gpstps_core::rng::derive_seed;
use gpstps_core::{PolicyError, StpsRng};
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};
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
    fn apply(self, v: f64) -> f64 {
        match self {
            Activation::Tanh => v.tanh(),
            Activation::Relu => v.max(0.0),
        }
    }

    fn apply_tensor(self, t: Tensor<2>) -> Tensor<2> {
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

/// Weights of the MLP `input -> hidden -> hidden -> output`, row-major `[fan_in, fan_out]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MlpParams {
    /// Input length.
    pub input_dim: usize,
    /// Hidden units per hidden layer (H).
    pub hidden: usize,
    /// Output length.
    pub output_dim: usize,
    /// First layer weights, `input_dim x hidden`.
    pub w1: Vec<f32>,
    /// First layer bias, `hidden`.
    pub b1: Vec<f32>,
    /// Second layer weights, `hidden x hidden`.
    pub w2: Vec<f32>,
    /// Second layer bias, `hidden`.
    pub b2: Vec<f32>,
    /// Output layer weights, `hidden x output_dim`.
    pub w3: Vec<f32>,
    /// Output layer bias, `output_dim`.
    pub b3: Vec<f32>,
}

fn dense(x: &[f64], w: &[f32], b: &[f32], out: usize) -> Vec<f64> {
    let mut y: Vec<f64> = b.iter().map(|&v| f64::from(v)).collect();
    for (xi, row) in x.iter().zip(w.chunks_exact(out)) {
        for (yj, wij) in y.iter_mut().zip(row) {
            *yj += xi * f64::from(*wij);
        }
    }
    y
}

impl MlpParams {
    /// Random weights from `rng` (see the [module docs](self)); the output bias is `out_bias`.
    pub fn init(
        input_dim: usize,
        hidden: usize,
        out_bias: &[f64],
        init: Init,
        output_scale: f64,
        rng: &mut StpsRng,
    ) -> Self {
        let output_dim = out_bias.len();
        let mut draw = |fan_in: usize, fan_out: usize, scale: f64| -> Vec<f32> {
            let a = init.bound(fan_in, fan_out) * scale;
            (0..fan_in * fan_out)
                .map(|_| ((rng.random::<f64>() * 2.0 - 1.0) * a) as f32)
                .collect()
        };
        let w1 = draw(input_dim, hidden, 1.0);
        let w2 = draw(hidden, hidden, 1.0);
        let w3 = draw(hidden, output_dim, output_scale);
        Self {
            input_dim,
            hidden,
            output_dim,
            w1,
            b1: vec![0.0; hidden],
            w2,
            b2: vec![0.0; hidden],
            w3,
            b3: out_bias.iter().map(|&v| v as f32).collect(),
        }
    }

    /// Whether the vectors have the lengths the dimensions imply.
    pub fn is_consistent(&self) -> bool {
        let (d, h, o) = (self.input_dim, self.hidden, self.output_dim);
        self.w1.len() == d * h
            && self.b1.len() == h
            && self.w2.len() == h * h
            && self.b2.len() == h
            && self.w3.len() == h * o
            && self.b3.len() == o
    }

    /// The network's output for the (already scaled) input `z`, in `f64`.
    pub fn forward(&self, z: &[f64], act: Activation) -> Vec<f64> {
        let h = self.hidden;
        let mut h1 = dense(z, &self.w1, &self.b1, h);
        h1.iter_mut().for_each(|v| *v = act.apply(*v));
        let mut h2 = dense(&h1, &self.w2, &self.b2, h);
        h2.iter_mut().for_each(|v| *v = act.apply(*v));
        dense(&h2, &self.w3, &self.b3, self.output_dim)
    }
}

/// The learned state of an NN policy: weights, noise parameters, input scaling, fit count.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetState {
    /// The MLP's weights.
    pub params: MlpParams,
    /// Unconstrained standard-deviation parameters, one per Gaussian output
    /// (`std = min_std + softplus(rho)`); empty for a categorical policy.
    pub rho: Vec<f32>,
    /// Input standardisation; `None` until the first fit for `first_fit` scaling.
    pub scaler: Option<Scaler>,
    /// Number of fits done (seeds each fit's minibatch order).
    pub fits: u64,
}

impl NetState {
    /// The network's output at raw input `x`.
    pub fn output(&self, x: &[f64], act: Activation) -> Vec<f64> {
        match &self.scaler {
            Some(s) => self.params.forward(&s.apply(x), act),
            None => self.params.forward(x, act),
        }
    }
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

/// The network's settings shared by the NN policies (copied from their config fields).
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
        NetState {
            params,
            rho,
            scaler,
            fits: 0,
        }
    }
}

/// The likelihood head on top of the network's output.
#[derive(Clone, Debug)]
pub(crate) enum Head {
    /// Softmax over the outputs, mixed with a floor: `p = (1 - n m) softmax + m`.
    Categorical {
        /// The floor `m` (0 = plain softmax).
        min_prob: f64,
    },
    /// Independent Gaussians: mean `offset + scale * out`, standard deviation
    /// `scale * (min_std + softplus(rho))`.
    Gaussian {
        /// Floor of the standard deviation, in units of `scale`.
        min_std: f64,
        /// Mean offset per output.
        offset: Vec<f64>,
        /// Mean and standard-deviation scale per output.
        scale: Vec<f64>,
    },
}

/// Probabilities of a categorical head from its logits.
pub(crate) fn categorical_probs(logits: &[f64], min_prob: f64) -> Vec<f64> {
    let max = logits.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let e: Vec<f64> = logits.iter().map(|l| (l - max).exp()).collect();
    let s: f64 = e.iter().sum();
    let n = logits.len() as f64;
    e.iter()
        .map(|v| (1.0 - n * min_prob) * v / s + min_prob)
        .collect()
}

impl Head {
    /// Log-likelihood of target `y` given the network output `out` and noise parameters
    /// `rho`. For a categorical head `y` is one-hot.
    pub fn log_lik(&self, out: &[f64], y: &[f32], rho: &[f32]) -> f64 {
        match self {
            Head::Categorical { min_prob } => {
                let p = categorical_probs(out, *min_prob);
                p.iter().zip(y).map(|(p, y)| f64::from(*y) * p.ln()).sum()
            }
            Head::Gaussian {
                min_std,
                offset,
                scale,
            } => {
                let mut ll = 0.0;
                for k in 0..out.len() {
                    let mu = offset[k] + scale[k] * out[k];
                    let sd = scale[k] * (min_std + softplus(f64::from(rho[k])));
                    let z = (f64::from(y[k]) - mu) / sd;
                    ll += -0.5 * z * z - sd.ln() - 0.5 * (2.0 * std::f64::consts::PI).ln();
                }
                ll
            }
        }
    }
}

/// Training rows: inputs `x` (`n x d`), targets `y` (`n x k`), weights `w` (positive).
#[derive(Clone, Debug)]
pub(crate) struct TrainData {
    pub x: Vec<f64>,
    pub d: usize,
    pub y: Vec<f32>,
    pub k: usize,
    pub w: Vec<f64>,
}

impl TrainData {
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// Weighted mean log-likelihood of the rows under `state`.
    pub fn mean_log_lik(&self, state: &NetState, head: &Head, act: Activation) -> f64 {
        let sw: f64 = self.w.iter().sum();
        let mut total = 0.0;
        for i in 0..self.len() {
            let out = state.output(&self.x[i * self.d..(i + 1) * self.d], act);
            total +=
                self.w[i] * head.log_lik(&out, &self.y[i * self.k..(i + 1) * self.k], &state.rho);
        }
        total / sw
    }
}

/// The MLP (and noise parameters) as a burn module, for training.
#[derive(Module, Debug)]
pub(crate) struct BurnNet {
    w1: Param<Tensor<2>>,
    b1: Param<Tensor<1>>,
    w2: Param<Tensor<2>>,
    b2: Param<Tensor<1>>,
    w3: Param<Tensor<2>>,
    b3: Param<Tensor<1>>,
    rho: Option<Param<Tensor<1>>>,
}

fn p2(v: &[f32], rows: usize, cols: usize, dev: &Device) -> Param<Tensor<2>> {
    Param::from_tensor(Tensor::from_data(
        TensorData::new(v.to_vec(), [rows, cols]),
        dev,
    ))
}

fn p1(v: &[f32], dev: &Device) -> Param<Tensor<1>> {
    Param::from_tensor(Tensor::from_data(
        TensorData::new(v.to_vec(), [v.len()]),
        dev,
    ))
}

fn read<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, PolicyError> {
    let err = |e: String| PolicyError::Fit(format!("reading weights back from burn: {e}"));
    t.try_into_data()
        .map_err(|e| err(format!("{e:?}")))?
        .try_into_vec::<f32>()
        .map_err(|e| err(format!("{e:?}")))
}

impl BurnNet {
    pub fn new(state: &NetState, dev: &Device) -> Self {
        let p = &state.params;
        Self {
            w1: p2(&p.w1, p.input_dim, p.hidden, dev),
            b1: p1(&p.b1, dev),
            w2: p2(&p.w2, p.hidden, p.hidden, dev),
            b2: p1(&p.b2, dev),
            w3: p2(&p.w3, p.hidden, p.output_dim, dev),
            b3: p1(&p.b3, dev),
            rho: if state.rho.is_empty() {
                None
            } else {
                Some(p1(&state.rho, dev))
            },
        }
    }

    /// The network's output for scaled inputs `z` (`[batch, input_dim]`).
    pub fn forward(&self, z: Tensor<2>, act: Activation) -> Tensor<2> {
        let h = act.apply_tensor(z.matmul(self.w1.val()) + self.b1.val().unsqueeze());
        let h = act.apply_tensor(h.matmul(self.w2.val()) + self.b2.val().unsqueeze());
        h.matmul(self.w3.val()) + self.b3.val().unsqueeze()
    }

    /// Negative log-likelihood per row, `[batch, 1]`.
    fn nll(&self, out: Tensor<2>, y: Tensor<2>, head: &Head, dev: &Device) -> Tensor<2> {
        match head {
            Head::Categorical { min_prob } => {
                let lp = if *min_prob > 0.0 {
                    let n = out.dims()[1] as f64;
                    (activation::softmax(out, 1)
                        .mul_scalar(1.0 - n * min_prob)
                        .add_scalar(*min_prob))
                    .log()
                } else {
                    activation::log_softmax(out, 1)
                };
                (lp * y).sum_dim(1).neg()
            }
            Head::Gaussian {
                min_std,
                offset,
                scale,
            } => {
                let k = offset.len();
                let off = Tensor::<1>::from_data(TensorData::new(to_f32(offset), [k]), dev)
                    .unsqueeze::<2>();
                let sc = Tensor::<1>::from_data(TensorData::new(to_f32(scale), [k]), dev)
                    .unsqueeze::<2>();
                let mu = out * sc.clone() + off;
                let unit_sd = match &self.rho {
                    Some(rho) => activation::softplus(rho.val(), 1.0).add_scalar(*min_std),
                    None => Tensor::<1>::ones([k], dev).mul_scalar(*min_std),
                };
                let sd = unit_sd.unsqueeze::<2>() * sc;
                let z = (y - mu) / sd.clone();
                (z.square().mul_scalar(0.5) + sd.log())
                    .sum_dim(1)
                    .add_scalar(0.5 * k as f64 * (2.0 * std::f64::consts::PI).ln())
            }
        }
    }

    fn into_state(self, old: &NetState) -> Result<NetState, PolicyError> {
        let p = &old.params;
        let params = MlpParams {
            input_dim: p.input_dim,
            hidden: p.hidden,
            output_dim: p.output_dim,
            w1: read(self.w1.val())?,
            b1: read(self.b1.val())?,
            w2: read(self.w2.val())?,
            b2: read(self.b2.val())?,
            w3: read(self.w3.val())?,
            b3: read(self.b3.val())?,
        };
        let rho = match self.rho {
            Some(r) => read(r.val())?,
            None => Vec::new(),
        };
        Ok(NetState {
            params,
            rho,
            scaler: old.scaler.clone(),
            fits: old.fits,
        })
    }
}

fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// What [`train`] did.
#[derive(Clone, Debug)]
pub(crate) struct TrainOutcome {
    pub state: NetState,
    pub steps: usize,
    pub before: f64,
    pub after: f64,
}

/// Fit `state` to `data` with Adam (see the [module docs](self)). `fresh` builds a newly
/// initialised state (used when `warm_start` is off). `data` must be non-empty with
/// positive weights. The returned state has its scaler set and its fit count advanced.
pub(crate) fn train(
    state: &NetState,
    fresh: impl FnOnce() -> NetState,
    data: &TrainData,
    head: &Head,
    cfg: &NetSettings,
) -> Result<TrainOutcome, PolicyError> {
    let n = data.len();
    let mut start = if cfg.warm_start {
        state.clone()
    } else {
        fresh()
    };
    start.fits = state.fits;
    if start.scaler.is_none() {
        start.scaler = Some(Scaler::from_data(&data.x, data.d, &data.w));
    }
    let before = data.mean_log_lik(&start, head, cfg.activation);

    // Scaled inputs and normalised weights (mean 1), in f32 for burn.
    let scaler = start
        .scaler
        .clone()
        .unwrap_or_else(|| Scaler::identity(data.d));
    let z: Vec<f32> = data
        .x
        .chunks_exact(data.d)
        .flat_map(|row| scaler.apply(row))
        .map(|v| v as f32)
        .collect();
    let sw: f64 = data.w.iter().sum();
    let w: Vec<f32> = data
        .w
        .iter()
        .map(|&wi| (wi * n as f64 / sw) as f32)
        .collect();

    let dev = Device::flex().autodiff();
    let mut net = BurnNet::new(&start, &dev);
    let mut optim = AdamConfig::new().with_epsilon(1e-8).init();
    let batch = if cfg.batch_size == 0 || cfg.batch_size >= n {
        n
    } else {
        cfg.batch_size
    };
    let mut rng = StpsRng::seed_from_u64(derive_seed(cfg.seed, &[SHUFFLE_STREAM, state.fits]));
    let mut order: Vec<usize> = (0..n).collect();
    let (d, k) = (data.d, data.k);
    let mut steps = 0;
    let (mut zb, mut yb, mut wb) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..cfg.epochs {
        if batch < n {
            order.shuffle(&mut rng);
        }
        for chunk in order.chunks(batch) {
            let b = chunk.len();
            zb.clear();
            yb.clear();
            wb.clear();
            for &i in chunk {
                zb.extend_from_slice(&z[i * d..(i + 1) * d]);
                yb.extend_from_slice(&data.y[i * k..(i + 1) * k]);
                wb.push(w[i]);
            }
            let zt = Tensor::<2>::from_data(TensorData::new(zb.clone(), [b, d]), &dev);
            let yt = Tensor::<2>::from_data(TensorData::new(yb.clone(), [b, k]), &dev);
            let wt = Tensor::<2>::from_data(TensorData::new(wb.clone(), [b, 1]), &dev);
            let out = net.forward(zt, cfg.activation);
            let loss = (net.nll(out, yt, head, &dev) * wt)
                .sum()
                .div_scalar(b as f64);
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(cfg.learning_rate, net, grads);
            steps += 1;
        }
    }
    let mut out = net.into_state(&start)?;
    out.fits = state.fits + 1;
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    let p = &out.params;
    if ![&p.w1, &p.b1, &p.w2, &p.b2, &p.w3, &p.b3, &out.rho]
        .iter()
        .all(|v| finite(v))
    {
        return Err(PolicyError::Fit(
            "Adam produced non-finite weights (try a smaller learning_rate); the policy is unchanged".into(),
        ));
    }
    let after = data.mean_log_lik(&out, head, cfg.activation);
    Ok(TrainOutcome {
        state: out,
        steps,
        before,
        after,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn settings() -> NetSettings {
        NetSettings {
            hidden: 7,
            activation: Activation::Tanh,
            learning_rate: 0.01,
            epochs: 5,
            batch_size: 0,
            init: Init::XavierUniform,
            output_scale: 1.0,
            seed: 3,
            input_scaling: InputScaling::FirstFit,
            warm_start: true,
        }
    }

    #[test]
    fn plain_forward_matches_burn_forward() {
        for act in [Activation::Tanh, Activation::Relu] {
            let mut state = settings().init_state(3, &[0.1, -0.2], Vec::new());
            state
                .params
                .b1
                .iter_mut()
                .enumerate()
                .for_each(|(i, b)| *b = 0.1 * i as f32 - 0.3);
            state
                .params
                .b2
                .iter_mut()
                .enumerate()
                .for_each(|(i, b)| *b = 0.05 * i as f32);
            let xs: Vec<f64> = (0..12).map(|i| (i as f64 * 0.37).sin() * 2.0).collect();
            let dev = Device::flex();
            let net = BurnNet::new(&state, &dev);
            let xt = Tensor::<2>::from_data(TensorData::new(to_f32(&xs), [4, 3]), &dev);
            let burn_out = read(net.forward(xt, act)).expect("readable");
            for (row, bo) in xs.chunks_exact(3).zip(burn_out.chunks_exact(2)) {
                let x32: Vec<f64> = row.iter().map(|&v| f64::from(v as f32)).collect();
                let plain = state.params.forward(&x32, act);
                for (p, b) in plain.iter().zip(bo) {
                    assert!(
                        (p - f64::from(*b)).abs() < 1e-5,
                        "{act:?}: plain {p} vs burn {b}"
                    );
                }
            }
        }
    }

    #[test]
    fn burn_nll_matches_plain_log_lik() {
        let mut cfg = settings();
        cfg.input_scaling = InputScaling::None;
        let heads = [
            (
                Head::Categorical { min_prob: 0.0 },
                vec![],
                vec![1.0f32, 0.0, 0.0, 1.0],
            ),
            (
                Head::Categorical { min_prob: 0.05 },
                vec![],
                vec![0.0, 1.0, 1.0, 0.0],
            ),
            (
                Head::Gaussian {
                    min_std: 0.2,
                    offset: vec![1.0, -1.0],
                    scale: vec![2.0, 0.5],
                },
                vec![0.3f32, -0.7],
                vec![1.5, -0.2, 0.0, 0.4],
            ),
        ];
        for (head, rho, y) in heads {
            let state = cfg.init_state(1, &[0.2, -0.1], rho);
            let xs = [0.5f64, -1.5];
            let dev = Device::flex();
            let net = BurnNet::new(&state, &dev);
            let xt = Tensor::<2>::from_data(TensorData::new(to_f32(&xs), [2, 1]), &dev);
            let yt = Tensor::<2>::from_data(TensorData::new(y.clone(), [2, 2]), &dev);
            let nll =
                read(net.nll(net.forward(xt, cfg.activation), yt, &head, &dev)).expect("readable");
            for i in 0..2 {
                let ll = head.log_lik(
                    &state.output(&xs[i..i + 1], cfg.activation),
                    &y[2 * i..2 * i + 2],
                    &state.rho,
                );
                assert!(
                    (ll + f64::from(nll[i])).abs() < 1e-4,
                    "{head:?}: {ll} vs {}",
                    -nll[i]
                );
            }
        }
    }

    #[test]
    fn weighted_scaler() {
        let s = Scaler::from_data(&[0.0, 5.0, 2.0, 5.0, 100.0, 5.0], 2, &[1.0, 1.0, 0.0]);
        assert_eq!(s.shift, vec![1.0, 5.0]);
        assert_eq!(s.scale, vec![1.0, 1.0]);
    }

    #[test]
    fn softplus_inverse() {
        for y in [1e-3, 0.5, 3.0, 25.0] {
            assert!((softplus(softplus_inv(y)) - y).abs() < 1e-9 * y.max(1.0));
        }
    }
}
