//! The factorisation shared by the bound, its gradient and the posterior, and the bound.

use super::blocked::{self, Layout};
use super::data::WeightedData;
use super::sparse_gp::SparseGp;
use super::workspace::Workspace;
use crate::error::{shape, GpError};
use crate::linalg::{symmetrise, Cholesky};
use ndarray::{Array1, Array2};

/// `ln(2 pi)`.
pub(super) const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Internal results of the factorisation shared by bound, gradient and posterior.
pub(super) struct Factors {
    pub(super) layout: Layout,
    pub(super) lk: Cholesky,
    pub(super) lb: Cholesky,
    pub(super) kmm: Array2<f64>,
    pub(super) aat: Array2<f64>,
    pub(super) c: Array1<f64>,
    pub(super) p: Array1<f64>,
    pub(super) r: Array1<f64>,
    pub(super) kdiag: Array1<f64>,
    pub(super) sigma2: f64,
}

impl SparseGp {
    /// The bound `F` (allocating a fresh [`Workspace`]).
    pub fn bound(&self, data: &WeightedData) -> Result<f64, GpError> {
        self.bound_with(data, &mut Workspace::new())
    }

    /// The bound `F`, reusing `ws`.
    pub fn bound_with(&self, data: &WeightedData, ws: &mut Workspace) -> Result<f64, GpError> {
        let f = self.factorise(data, ws)?;
        self.value(data, &f)
    }

    /// Validates the model and the data, and computes the factors shared by the bound, its
    /// gradient and the posterior.
    pub(super) fn factorise(
        &self,
        data: &WeightedData,
        ws: &mut Workspace,
    ) -> Result<Factors, GpError> {
        self.validate()?;
        shape(
            "data input dimension (columns of X)",
            self.input_dim(),
            data.input_dim(),
        )?;
        let m = self.num_inducing();
        let n = data.len();
        let z = self.inducing.view();
        let x = data.x();
        let kmm = self.kernel.matrix(z, z)?;
        let lk = Cholesky::with_jitter(kmm.view(), self.jitter)?;
        let layout = Layout::new(m, n);
        ws.bufs.ensure(&layout, n);
        let kdiag = self.kernel.diag(x)?;
        let sigma2 = self.noise_variance();
        let p = data.w().mapv(|w| w / sigma2);
        let r = data.y().mapv(|y| y - self.mean);
        let sp = p.mapv(f64::sqrt);
        let spr = &sp * &r;
        let pass = blocked::pass1(
            self.kernel.as_ref(),
            z,
            data.xt.view(),
            as_slice(&sp),
            as_slice(&spr),
            &lk,
            &layout,
            &mut ws.bufs,
        )?;
        let aat = pass.aat;
        let b = &aat + &Array2::<f64>::eye(m);
        let lb = Cholesky::new(b.view(), 0.0)?;
        let mut c = Array1::from(pass.c);
        lb.solve_lower_vec_in_place(c.view_mut())?;
        Ok(Factors {
            layout,
            lk,
            lb,
            kmm,
            aat,
            c,
            p,
            r,
            kdiag,
            sigma2,
        })
    }

    /// The bound from the factorisation.
    pub(super) fn value(&self, data: &WeightedData, f: &Factors) -> Result<f64, GpError> {
        let n = data.len() as f64;
        let sum_log_p: f64 = f.p.iter().map(|p| p.ln()).sum();
        let sum_log_w = data.sum_log_w;
        let sum_prr: f64 = f.p.iter().zip(&f.r).map(|(p, r)| p * r * r).sum();
        let sum_pk: f64 = f.p.iter().zip(&f.kdiag).map(|(p, k)| p * k).sum();
        let value = -0.5 * n * LN_2PI + 0.5 * sum_log_p - f.lb.half_log_det() - 0.5 * sum_prr
            + 0.5 * f.c.dot(&f.c)
            - 0.5 * sum_pk
            + 0.5 * f.aat.diag().sum()
            + 0.5 * sum_log_w;
        if value.is_finite() {
            Ok(value)
        } else {
            Err(GpError::NonFiniteBound(value))
        }
    }
}

/// The elements of a freshly built (hence contiguous) vector.
pub(super) fn as_slice(v: &Array1<f64>) -> &[f64] {
    v.as_slice().expect("a freshly built vector is contiguous")
}

/// `beta = Phi^-1 U P r = L^-T L_B^-T c`.
pub(super) fn beta(f: &Factors) -> Result<Array1<f64>, GpError> {
    let mut beta = f.c.clone();
    f.lb.solve_upper_vec_in_place(beta.view_mut())?;
    f.lk.solve_upper_vec_in_place(beta.view_mut())?;
    Ok(beta)
}

/// `(K^-1, Phi^-1)` with `Phi^-1 = L^-T B^-1 L^-1`, given `linv = L^-1`.
pub(super) fn inverses(
    f: &Factors,
    linv: Array2<f64>,
) -> Result<(Array2<f64>, Array2<f64>), GpError> {
    let kinv = symmetrise(linv.t().dot(&linv));
    let mut x = linv;
    f.lb.solve_lower_in_place(x.view_mut())?;
    let phiinv = symmetrise(x.t().dot(&x));
    Ok((kinv, phiinv))
}
