//! The analytic gradient of the bound.

use super::blocked;
use super::bound::{as_slice, beta, inverses, Factors};
use super::data::WeightedData;
use super::sparse_gp::SparseGp;
use super::workspace::Workspace;
use crate::error::GpError;
use crate::linalg::symmetrise;
use ndarray::Array2;
use serde::Serialize;

/// Gradient of the bound `F`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundGrad {
    /// `dF/dtheta` for each unconstrained kernel parameter ([`Kernel::params`](gpstps_kernels::Kernel::params) order).
    pub kernel: Vec<f64>,
    /// `dF/dsigma^2` (raw noise variance).
    pub noise_variance: f64,
    /// `dF/dlog_noise` (`sigma^2 = noise_floor + exp(log_noise)`).
    pub log_noise: f64,
    /// `dF/dm` (prior mean), whether or not the mean is optimised.
    pub mean: f64,
    /// `dF/dZ` (`M x D`).
    pub inducing: Array2<f64>,
    /// Jitter actually added to `K_mm` (at least the configured one).
    pub jitter_used: f64,
}

impl SparseGp {
    /// The bound and its gradient (allocating a fresh [`Workspace`]).
    pub fn bound_and_grad(&self, data: &WeightedData) -> Result<(f64, BoundGrad), GpError> {
        self.bound_and_grad_with(data, &mut Workspace::new())
    }

    /// The bound and its gradient, reusing `ws`.
    pub fn bound_and_grad_with(
        &self,
        data: &WeightedData,
        ws: &mut Workspace,
    ) -> Result<(f64, BoundGrad), GpError> {
        let f = self.factorise(data, ws)?;
        let value = self.value(data, &f)?;
        let grad = self.gradient(data, &f, ws)?;
        Ok((value, grad))
    }

    /// The gradient from the factorisation.
    fn gradient(
        &self,
        data: &WeightedData,
        f: &Factors,
        ws: &mut Workspace,
    ) -> Result<BoundGrad, GpError> {
        let m = self.num_inducing();
        let n = data.len();
        let z = self.inducing.view();
        let x = data.x();
        let beta = beta(f)?;
        let linv = f.lk.inverse_factor();
        let t = linv.t().dot(&f.aat).dot(&linv);
        let (kinv, phiinv) = inverses(f, linv)?;

        // dF/dU = beta (P r)^T + G U P, G = K^-1 - Phi^-1 - beta beta^T; column i is
        // p_i (G u_i + r_i beta), formed and contracted block by block.
        let mut g = kinv - phiinv;
        for ((i, j), v) in g.indexed_iter_mut() {
            *v -= beta[i] * beta[j];
        }
        // dF/dK (symmetric) = (G - L^-T A A^T L^-1) / 2.
        let dk = symmetrise(0.5 * (&g - &t));
        let pass = blocked::pass2(
            self.kernel.as_ref(),
            z,
            data.xt.view(),
            g.view(),
            as_slice(&beta),
            as_slice(&f.p),
            as_slice(&f.r),
            &f.layout,
            &mut ws.bufs,
        )?;
        let mut gk = pass.gk;
        let mut gz = pass.gz;

        // Kernel parameters and pseudo-inputs through K_mm (both arguments: dK is exactly
        // symmetric, and so is K_mm, so the second argument's share equals the first's).
        let (gkk, gzz) = self.kernel.fused_vjp(z, z, f.kmm.t(), dk.t())?;
        let ddiag = f.p.mapv(|p| -0.5 * p);
        let gkd = self.kernel.diag_param_vjp(x, ddiag.view())?;
        for ((a, b), c) in gk.iter_mut().zip(&gkk).zip(&gkd) {
            *a += b + c;
        }
        gz += &(2.0 * &gzz);

        // Noise and mean.
        let sum_p_rs2 = pass.sum_p_rs2;
        let sum_pk: f64 = f.p.iter().zip(&f.kdiag).map(|(p, k)| p * k).sum();
        let lbinv = f.lb.inverse_factor();
        let tr_binv: f64 = lbinv.iter().map(|v| v * v).sum();
        let tr_aat = f.aat.diag().sum();
        let d_sigma2 =
            -0.5 / f.sigma2 * (n as f64 - (m as f64 - tr_binv) - sum_p_rs2 - sum_pk + tr_aat);
        let d_mean = pass.d_mean;

        Ok(BoundGrad {
            kernel: gk,
            noise_variance: d_sigma2,
            log_noise: d_sigma2 * self.log_noise.exp(),
            mean: d_mean,
            inducing: gz,
            jitter_used: f.lk.jitter(),
        })
    }
}
