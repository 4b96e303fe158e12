//! The training loop: the likelihood heads, the weighted training rows, and Adam over
//! minibatches (see the [module docs](super)).

use super::net::{read, Mlp};
use super::{NetSettings, NetState, Scaler, SHUFFLE_STREAM};
use burn::module::{Module, Param};
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{activation, Device, Tensor, TensorData};
use gpstps_core::rng::derive_seed;
use gpstps_core::{PolicyError, StpsRng};
use rand::seq::SliceRandom;
use rand::SeedableRng;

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

fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

impl Head {
    /// Negative log-likelihood per row (`[batch, 1]`) of the targets `y` (`[batch, k]`,
    /// one-hot for a categorical head) given the network's outputs `out` and, for a Gaussian
    /// head, the noise parameters `rho` (`[k]`).
    pub fn nll(
        &self,
        out: Tensor<2>,
        y: Tensor<2>,
        rho: Option<Tensor<1>>,
        dev: &Device,
    ) -> Tensor<2> {
        match self {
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
                let unit_sd = match rho {
                    Some(rho) => activation::softplus(rho, 1.0).add_scalar(*min_std),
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
    pub fn mean_log_lik(
        &self,
        state: &NetState,
        head: &Head,
        cfg: &NetSettings,
    ) -> Result<f64, PolicyError> {
        let n = self.len();
        let dev = Device::flex();
        let z = Tensor::<2>::from_data(
            TensorData::new(state.scaled(&self.x, self.d), [n, self.d]),
            &dev,
        );
        let y = Tensor::<2>::from_data(TensorData::new(self.y.clone(), [n, self.k]), &dev);
        let rho = rho_tensor(state, &dev);
        let nll = read(head.nll(state.net()?.forward(z, cfg.activation), y, rho, &dev))?;
        let sw: f64 = self.w.iter().sum();
        Ok(-nll
            .iter()
            .zip(&self.w)
            .map(|(l, w)| w * f64::from(*l))
            .sum::<f64>()
            / sw)
    }
}

/// The state's noise parameters as a tensor (`None` for a categorical policy, which has none).
fn rho_tensor(state: &NetState, dev: &Device) -> Option<Tensor<1>> {
    (!state.rho.is_empty())
        .then(|| Tensor::from_data(TensorData::new(state.rho.clone(), [state.rho.len()]), dev))
}

/// The network and its noise parameters as one burn module, for training.
#[derive(Module, Debug)]
struct Trainable {
    mlp: Mlp,
    rho: Option<Param<Tensor<1>>>,
}

impl Trainable {
    fn new(state: &NetState, dev: &Device) -> Result<Self, PolicyError> {
        Ok(Self {
            mlp: Mlp::new(state.params(), dev)?,
            rho: rho_tensor(state, dev).map(Param::from_tensor),
        })
    }

    fn into_state(self, old: &NetState, fits: u64) -> Result<NetState, PolicyError> {
        let rho = match &self.rho {
            Some(r) => read(r.val())?,
            None => Vec::new(),
        };
        Ok(NetState::new(
            self.mlp.to_params()?,
            rho,
            old.scaler.clone(),
            fits,
        ))
    }
}

/// What [`train`] did.
#[derive(Clone, Debug)]
pub(crate) struct TrainOutcome {
    pub state: NetState,
    pub steps: usize,
    pub before: f64,
    pub after: f64,
}

/// Fit `state` to `data` with Adam (see the [module docs](super)). `fresh` builds a newly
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
    let before = data.mean_log_lik(&start, head, cfg)?;

    // Scaled inputs and normalised weights (mean 1), in f32 for burn.
    let z = start.scaled(&data.x, data.d);
    let sw: f64 = data.w.iter().sum();
    let w: Vec<f32> = data
        .w
        .iter()
        .map(|&wi| (wi * n as f64 / sw) as f32)
        .collect();

    let dev = Device::flex().autodiff();
    let mut net = Trainable::new(&start, &dev)?;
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
            let out = net.mlp.forward(zt, cfg.activation);
            let rho = net.rho.as_ref().map(|r| r.val());
            let loss = (head.nll(out, yt, rho, &dev) * wt)
                .sum()
                .div_scalar(b as f64);
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(cfg.learning_rate, net, grads);
            steps += 1;
        }
    }
    let out = net.into_state(&start, state.fits + 1)?;
    let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
    let p = out.params();
    if ![&p.w1, &p.b1, &p.w2, &p.b2, &p.w3, &p.b3, &out.rho]
        .iter()
        .all(|v| finite(v))
    {
        return Err(PolicyError::fit(
            "Adam produced non-finite weights (try a smaller learning_rate); the policy is unchanged",
        ));
    }
    let after = data.mean_log_lik(&out, head, cfg)?;
    Ok(TrainOutcome {
        state: out,
        steps,
        before,
        after,
    })
}
