//! The network: three `burn::nn::Linear` layers ([`Mlp`]), the plain record its weights are
//! saved as ([`MlpParams`]), and a policy's learned state around them ([`NetState`]).

use super::{Activation, Init, Scaler};
use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData};
use gpstps_core::{PolicyError, StpsRng};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::sync::OnceLock;

/// Weights of the MLP `input -> hidden -> hidden -> output`, row-major `[fan_in, fan_out]`
/// (burn's `Linear` layout): the form in which a policy saves and loads them.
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

impl MlpParams {
    /// Random weights from `rng` (see the [module docs](super)); the output bias is `out_bias`.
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
}

/// The MLP as burn modules: `input -> H -> H -> output`, the [`Activation`] after each
/// hidden layer, a linear output.
#[derive(Module, Debug)]
pub struct Mlp {
    hidden1: Linear,
    hidden2: Linear,
    output: Linear,
}

fn linear(w: &[f32], b: &[f32], fan_in: usize, fan_out: usize, dev: &Device) -> Linear {
    Linear {
        weight: Param::from_tensor(Tensor::from_data(
            TensorData::new(w.to_vec(), [fan_in, fan_out]),
            dev,
        )),
        bias: Some(Param::from_tensor(Tensor::from_data(
            TensorData::new(b.to_vec(), [fan_out]),
            dev,
        ))),
    }
}

/// The values of a tensor, as `f32`.
pub(crate) fn read<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, PolicyError> {
    fn err(e: impl std::error::Error + Send + Sync + 'static) -> PolicyError {
        PolicyError::Fit {
            message: "reading values back from burn failed".into(),
            source: Some(Box::new(e)),
        }
    }
    t.try_into_data()
        .map_err(err)?
        .try_into_vec::<f32>()
        .map_err(err)
}

impl Mlp {
    /// The network holding `params` on `dev`; an error if the weight vectors do not have the
    /// lengths the dimensions imply.
    pub fn new(params: &MlpParams, dev: &Device) -> Result<Self, PolicyError> {
        if !params.is_consistent() {
            return Err(PolicyError::Incompatible(
                "the network's weight vectors do not match its dimensions".into(),
            ));
        }
        let (d, h, o) = (params.input_dim, params.hidden, params.output_dim);
        Ok(Self {
            hidden1: linear(&params.w1, &params.b1, d, h, dev),
            hidden2: linear(&params.w2, &params.b2, h, h, dev),
            output: linear(&params.w3, &params.b3, h, o, dev),
        })
    }

    /// The outputs for a batch of scaled inputs `z` (`[batch, input_dim]`).
    pub fn forward(&self, z: Tensor<2>, act: Activation) -> Tensor<2> {
        let h = act.apply(self.hidden1.forward(z));
        let h = act.apply(self.hidden2.forward(h));
        self.output.forward(h)
    }

    /// The weights as a record.
    pub fn to_params(&self) -> Result<MlpParams, PolicyError> {
        let layer = |l: &Linear| -> Result<(Vec<f32>, Vec<f32>), PolicyError> {
            let b = match &l.bias {
                Some(b) => read(b.val())?,
                None => Vec::new(),
            };
            Ok((read(l.weight.val())?, b))
        };
        let [input_dim, hidden] = self.hidden1.weight.dims();
        let [_, output_dim] = self.output.weight.dims();
        let (w1, b1) = layer(&self.hidden1)?;
        let (w2, b2) = layer(&self.hidden2)?;
        let (w3, b3) = layer(&self.output)?;
        Ok(MlpParams {
            input_dim,
            hidden,
            output_dim,
            w1,
            b1,
            w2,
            b2,
            w3,
            b3,
        })
    }
}

/// The learned state of an NN policy: weights, noise parameters, input scaling, fit count.
///
/// The weights are kept as a record ([`NetState::params`]), which is what is saved; the
/// [`Mlp`] that predicts with them is built from it on first use and kept.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetState {
    params: MlpParams,
    /// Unconstrained standard-deviation parameters, one per Gaussian output
    /// (`std = min_std + softplus(rho)`); empty for a categorical policy.
    pub rho: Vec<f32>,
    /// Input standardisation; `None` until the first fit for `first_fit` scaling.
    pub scaler: Option<Scaler>,
    /// Number of fits done (seeds each fit's minibatch order).
    pub fits: u64,
    #[serde(skip)]
    net: OnceLock<Mlp>,
}

impl PartialEq for NetState {
    fn eq(&self, other: &Self) -> bool {
        self.params == other.params
            && self.rho == other.rho
            && self.scaler == other.scaler
            && self.fits == other.fits
    }
}

impl NetState {
    /// A state with these weights, noise parameters, scaling and fit count.
    pub fn new(params: MlpParams, rho: Vec<f32>, scaler: Option<Scaler>, fits: u64) -> Self {
        Self {
            params,
            rho,
            scaler,
            fits,
            net: OnceLock::new(),
        }
    }

    /// The weights.
    pub fn params(&self) -> &MlpParams {
        &self.params
    }

    /// The network (built from the weights on first use).
    pub fn net(&self) -> Result<&Mlp, PolicyError> {
        if let Some(net) = self.net.get() {
            return Ok(net);
        }
        let net = Mlp::new(&self.params, &Device::flex())?;
        Ok(self.net.get_or_init(|| net))
    }

    /// The scaled inputs of the rows of `x` (`n x d`, row-major), as `f32`.
    pub(crate) fn scaled(&self, x: &[f64], d: usize) -> Vec<f32> {
        let identity;
        let scaler = match &self.scaler {
            Some(s) => s,
            None => {
                identity = Scaler::identity(d);
                &identity
            }
        };
        x.chunks_exact(d)
            .flat_map(|row| scaler.apply(row))
            .map(|v| v as f32)
            .collect()
    }

    /// The network's outputs at the rows of `x` (`n x d` raw inputs, row-major; one row for
    /// one input), `n x output_dim` row-major.
    pub fn output(&self, x: &[f64], act: Activation) -> Result<Vec<f64>, PolicyError> {
        let d = self.params.input_dim;
        if d == 0 || !x.len().is_multiple_of(d) {
            return Err(PolicyError::Incompatible(format!(
                "the network takes inputs of length {d}; got {} values",
                x.len()
            )));
        }
        let n = x.len() / d;
        let dev = Device::flex();
        let z = Tensor::<2>::from_data(TensorData::new(self.scaled(x, d), [n, d]), &dev);
        Ok(read(self.net()?.forward(z, act))?
            .into_iter()
            .map(f64::from)
            .collect())
    }
}
