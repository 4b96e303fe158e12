//! The optimal posterior `q(u)` and the predictions made from it.

use super::bound::{beta, inverses};
use super::data::WeightedData;
use super::sparse_gp::SparseGp;
use super::workspace::Workspace;
use crate::error::{shape, GpError};
use crate::linalg::symmetrise;
use gpstps_kernels::Kernel;
use ndarray::{Array1, Array2, ArrayView1, ArrayView2};
use serde::{Deserialize, Serialize};

impl SparseGp {
    /// The optimal `q(u)` for the current hyperparameters, packaged for prediction.
    pub fn posterior(&self, data: &WeightedData) -> Result<Posterior, GpError> {
        self.posterior_with(data, &mut Workspace::new())
    }

    /// [`SparseGp::posterior`], reusing `ws`.
    pub fn posterior_with(
        &self,
        data: &WeightedData,
        ws: &mut Workspace,
    ) -> Result<Posterior, GpError> {
        let f = self.factorise(data, ws)?;
        let beta = beta(&f)?;
        let (kinv, phiinv) = inverses(&f, f.lk.inverse_factor())?;
        let mut k_mm = f.kmm.clone();
        k_mm.diag_mut().mapv_inplace(|v| v + f.lk.jitter());
        Ok(Posterior {
            kernel: self.kernel.clone(),
            inducing: self.inducing.clone(),
            prior_mean: self.mean,
            noise_variance: f.sigma2,
            jitter: f.lk.jitter(),
            beta,
            v: symmetrise(kinv - phiinv),
            k_mm,
        })
    }
}

/// Predictions at several inputs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Prediction {
    /// Predictive mean of the latent function.
    pub mean: Array1<f64>,
    /// Predictive variance of the latent function (clamped at 0; add the noise variance for
    /// the variance of an observation).
    pub var_f: Array1<f64>,
}

/// The optimal variational posterior `q(u)` of a [`SparseGp`], holding what prediction needs in
/// `O(M^2)`: `beta = Phi^-1 K_mn P r` and `V = K^-1 - Phi^-1` (with `K = K_mm + jitter I`),
/// plus the kernel, pseudo-inputs, prior mean and `K` itself.
///
/// Prediction: `mean(x) = m + k_xm beta`, `var_f(x) = k_xx - k_xm V k_mx` (clamped at 0).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Posterior {
    kernel: Box<dyn Kernel>,
    inducing: Array2<f64>,
    prior_mean: f64,
    noise_variance: f64,
    jitter: f64,
    beta: Array1<f64>,
    v: Array2<f64>,
    k_mm: Array2<f64>,
}

impl Posterior {
    fn check(&self) -> Result<(), GpError> {
        let (m, d) = self.inducing.dim();
        shape(
            "posterior kernel input dimension",
            d,
            self.kernel.input_dim(),
        )?;
        shape("posterior beta length", m, self.beta.len())?;
        shape("posterior V rows", m, self.v.nrows())?;
        shape("posterior V columns", m, self.v.ncols())?;
        shape("posterior K_mm rows", m, self.k_mm.nrows())?;
        shape("posterior K_mm columns", m, self.k_mm.ncols())
    }

    /// Runs `f` on `k(x, Z)` (length `M`), held on the stack for `M <= 64`: a prediction
    /// per decision allocates nothing.
    fn with_kx<R>(&self, x: &[f64], f: impl FnOnce(&[f64]) -> R) -> Result<R, GpError> {
        self.check()?;
        shape("prediction input length", self.inducing.ncols(), x.len())?;
        let m = self.inducing.nrows();
        let mut stack = [0.0f64; 64];
        let mut heap = Vec::new();
        let kx: &mut [f64] = if m <= stack.len() {
            &mut stack[..m]
        } else {
            heap.resize(m, 0.0);
            &mut heap
        };
        for (k, z) in kx.iter_mut().zip(self.inducing.rows()) {
            *k = match z.as_slice() {
                Some(z) => self.kernel.eval(x, z)?,
                None => self.kernel.eval(x, &z.to_vec())?,
            };
        }
        Ok(f(kx))
    }

    /// Predictive mean at one point (length-`D` slice); allocation-free for `M <= 64`.
    pub fn predict_mean_point(&self, x: &[f64]) -> Result<f64, GpError> {
        self.with_kx(x, |kx| {
            self.prior_mean + kx.iter().zip(&self.beta).map(|(k, b)| k * b).sum::<f64>()
        })
    }

    /// Predictive `(mean, var_f)` at one point (length-`D` slice); allocation-free for
    /// `M <= 64`.
    pub fn predict_point(&self, x: &[f64]) -> Result<(f64, f64), GpError> {
        let (mean, quad) = self.with_kx(x, |kx| {
            let mean = self.prior_mean + kx.iter().zip(&self.beta).map(|(k, b)| k * b).sum::<f64>();
            let mut quad = 0.0;
            for (ki, row) in kx.iter().zip(self.v.rows()) {
                let vk: f64 = row.iter().zip(kx).map(|(v, k)| v * k).sum();
                quad += ki * vk;
            }
            (mean, quad)
        })?;
        let var = (self.kernel.eval(x, x)? - quad).max(0.0);
        Ok((mean, var))
    }

    /// Predictive means and latent variances at the rows of `x` (`n x D`).
    pub fn predict(&self, x: ArrayView2<f64>) -> Result<Prediction, GpError> {
        self.check()?;
        shape("prediction input columns", self.inducing.ncols(), x.ncols())?;
        let kxm = self.kernel.matrix(x, self.inducing.view())?;
        let mean = kxm.dot(&self.beta) + self.prior_mean;
        let kv = kxm.dot(&self.v);
        let kdiag = self.kernel.diag(x)?;
        let var_f = Array1::from_iter(
            kdiag
                .iter()
                .zip(kv.rows())
                .zip(kxm.rows())
                .map(|((kd, a), b)| (kd - a.dot(&b)).max(0.0)),
        );
        Ok(Prediction { mean, var_f })
    }

    /// Mean of `q(u)`: `m + K beta`.
    pub fn q_mean(&self) -> Array1<f64> {
        self.k_mm.dot(&self.beta) + self.prior_mean
    }

    /// Covariance of `q(u)`: `K Phi^-1 K = K - K V K`.
    pub fn q_cov(&self) -> Array2<f64> {
        symmetrise(&self.k_mm - &self.k_mm.dot(&self.v).dot(&self.k_mm))
    }

    /// `beta = Phi^-1 K_mn P (y - m)`.
    pub fn beta(&self) -> ArrayView1<'_, f64> {
        self.beta.view()
    }

    /// `V = K^-1 - Phi^-1`.
    pub fn v(&self) -> ArrayView2<'_, f64> {
        self.v.view()
    }

    /// The kernel.
    pub fn kernel(&self) -> &(dyn Kernel + 'static) {
        self.kernel.as_ref()
    }

    /// Pseudo-inputs `Z`.
    pub fn inducing(&self) -> ArrayView2<'_, f64> {
        self.inducing.view()
    }

    /// Prior mean `m`.
    pub fn prior_mean(&self) -> f64 {
        self.prior_mean
    }

    /// Noise variance of the model the posterior was computed from.
    pub fn noise_variance(&self) -> f64 {
        self.noise_variance
    }

    /// Jitter actually added to `K_mm`.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }
}
