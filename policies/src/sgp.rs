//! Weighted sparse GP regression: the collapsed (Titsias 2009) variational bound with per-point
//! weights, its analytic gradient and the optimal posterior `q(u)`.
//!
//! # The objective (docs/method.md, "The weighted sparse-GP bound")
//!
//! With data `X` (`N x D`), targets `y`, weights `w > 0`, pseudo-inputs `Z` (`M x D`), kernel
//! `k`, noise variance `sigma^2`, constant prior mean `m`, `W = diag(w)` and
//! `Q_nn = K_nm K_mm^-1 K_mn` (`K_mm` with `jitter` on its diagonal, `k_ii` without):
//!
//! ```text
//! F = log N(y | m 1, Q_nn + sigma^2 W^-1) - 1/(2 sigma^2) sum_i w_i (k_ii - q_ii) + 1/2 sum_i log w_i
//! ```
//!
//! Every constant is kept, so for `w = 1` this is GPflow's SGPR ELBO. It is computed in
//! `O(N M^2)` time and `O(N M)` memory through `L = chol(K_mm + jitter I)`,
//! `A = L^-1 K_mn diag(sqrt(p))` with `p_i = w_i / sigma^2`, `B = I + A A^T`, `L_B = chol(B)`
//! and `c = L_B^-1 A (sqrt(p) . (y - m))`:
//!
//! ```text
//! F = -N/2 log 2pi + 1/2 sum log p_i - sum log diag(L_B) - 1/2 sum p_i r_i^2 + 1/2 |c|^2
//!     - 1/2 sum p_i k_ii + 1/2 tr(A A^T) + 1/2 sum log w_i,          r = y - m.
//! ```
//!
//! # Gradient
//!
//! With `P = diag(p)`, `U = K_mn`, `K = K_mm + jitter I`, `Phi = K + U P U^T = L B L^T` and
//! `beta = Phi^-1 U P r`:
//!
//! ```text
//! dF/dK      = 1/2 K^-1 - 1/2 (Phi^-1 + beta beta^T) - 1/2 K^-1 U P U^T K^-1
//! dF/dU      = beta (P r)^T + (K^-1 - Phi^-1 - beta beta^T) U P
//! dF/dk_ii   = -p_i / 2
//! dF/dm      = sum_i p_i (r_i - (U^T beta)_i)
//! dF/dsigma2 = -1/(2 sigma^2) [N - (M - tr B^-1) - sum p_i (r_i - (U^T beta)_i)^2
//!                              - sum p_i k_ii + tr(A A^T)]
//! ```
//!
//! and the kernel's vector-Jacobian products carry `dF/dK`, `dF/dU`, `dF/dk_ii` to the kernel
//! hyperparameters and `Z` (`K_mm` depends on `Z` through both arguments). The jitter is held
//! fixed (it is not a parameter); if the Cholesky of `K_mm` needs a larger jitter (see
//! [`crate::linalg::Cholesky::with_jitter`]) the bound and its gradient are those of the jitter
//! actually used, reported in [`BoundGrad::jitter_used`] and [`Posterior::jitter`].
//!
//! # Noise parametrisation
//!
//! `sigma^2 = noise_floor + exp(log_noise)`: the floor (config-set, may be 0) keeps the
//! exploration noise of a policy from collapsing. The optimiser works on `log_noise`.

mod blocked;

use crate::linalg::{symmetrise, Cholesky};
use blocked::Layout;
use gpstps_kernels::{Kernel, KernelError};
use ndarray::{Array1, Array2, ArrayView1, ArrayView2};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// `ln(2 pi)`.
const LN_2PI: f64 = 1.837_877_066_409_345_5;

/// Errors of the sparse GP, its linear algebra, fitting and inspection.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GpError {
    /// A kernel error (bad hyperparameter, shape mismatch inside the kernel).
    #[error("kernel: {0}")]
    Kernel(#[from] KernelError),
    /// An array has the wrong size.
    #[error("shape mismatch in {what}: expected {expected}, found {found}")]
    ShapeMismatch {
        /// What was checked.
        what: String,
        /// Expected size.
        expected: usize,
        /// Found size.
        found: usize,
    },
    /// A data weight is not positive and finite.
    #[error("weight w[{index}] must be positive and finite, got {value}")]
    InvalidWeight {
        /// Index of the data point.
        index: usize,
        /// The refused weight.
        value: f64,
    },
    /// A non-finite number in an input array (`index` is the row for matrices).
    #[error("{field}[{index}] is not finite")]
    NonFinite {
        /// Name of the array (`X`, `y`, `Z`, ...).
        field: String,
        /// Row (matrices) or element (vectors) index.
        index: usize,
    },
    /// A scalar setting or parameter is out of its domain.
    #[error("invalid value {value} for `{name}`: {reason}")]
    InvalidValue {
        /// Name of the setting.
        name: String,
        /// The refused value.
        value: f64,
        /// The rule it broke.
        reason: &'static str,
    },
    /// A Cholesky factorisation failed even with the largest jitter tried.
    #[error("matrix is not positive definite, even with jitter {jitter_tried}")]
    NotPositiveDefinite {
        /// The largest jitter that was tried.
        jitter_tried: f64,
    },
    /// The sparse GP has no pseudo-input.
    #[error("a sparse GP needs at least one pseudo-input")]
    NoInducingPoints,
    /// The bound evaluated to a non-finite number.
    #[error("the bound is not finite ({0})")]
    NonFiniteBound(f64),
    /// Malformed input of the JSON inspection backend (parse error, unknown field, ...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
}

fn shape(what: &str, expected: usize, found: usize) -> Result<(), GpError> {
    if expected == found {
        Ok(())
    } else {
        Err(GpError::ShapeMismatch {
            what: what.to_string(),
            expected,
            found,
        })
    }
}

fn check_rows_finite(field: &str, x: ArrayView2<f64>) -> Result<(), GpError> {
    for (i, row) in x.rows().into_iter().enumerate() {
        if !row.iter().all(|v| v.is_finite()) {
            return Err(GpError::NonFinite {
                field: field.to_string(),
                index: i,
            });
        }
    }
    Ok(())
}

/// Regression data with per-point weights, validated on construction: `X` is `N x D`, `y` and
/// `w` have length `N`, everything is finite and every weight is positive. `N = 0` is allowed
/// (the bound is then 0 and the posterior is the prior).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedData {
    x: Array2<f64>,
    /// `X` transposed (`D x N`, row-major: one contiguous row per coordinate), which the
    /// kernel passes read block by block instead of transposing each block at every
    /// evaluation.
    xt: Array2<f64>,
    y: Array1<f64>,
    w: Array1<f64>,
    /// `sum_i ln w_i`, a constant of the bound, summed once here instead of at every
    /// evaluation.
    sum_log_w: f64,
}

impl WeightedData {
    /// Validates and wraps the data.
    pub fn new(x: Array2<f64>, y: Array1<f64>, w: Array1<f64>) -> Result<Self, GpError> {
        let n = x.nrows();
        shape("y length (rows of X)", n, y.len())?;
        shape("w length (rows of X)", n, w.len())?;
        check_rows_finite("X", x.view())?;
        if let Some(i) = y.iter().position(|v| !v.is_finite()) {
            return Err(GpError::NonFinite {
                field: "y".into(),
                index: i,
            });
        }
        if let Some(i) = w.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(GpError::InvalidWeight {
                index: i,
                value: w[i],
            });
        }
        // Row-major once, so that every evaluation can view the rows without a copy.
        let x = if x.is_standard_layout() {
            x
        } else {
            x.as_standard_layout().into_owned()
        };
        let xt = x.t().as_standard_layout().into_owned();
        let sum_log_w = w.iter().map(|w| w.ln()).sum();
        Ok(Self {
            x,
            xt,
            y,
            w,
            sum_log_w,
        })
    }

    /// Data with all weights 1.
    pub fn unweighted(x: Array2<f64>, y: Array1<f64>) -> Result<Self, GpError> {
        let n = x.nrows();
        Self::new(x, y, Array1::ones(n))
    }

    /// Inputs `X` (`N x D`, row-major).
    pub fn x(&self) -> ArrayView2<'_, f64> {
        self.x.view()
    }

    /// Targets `y`.
    pub fn y(&self) -> ArrayView1<'_, f64> {
        self.y.view()
    }

    /// Weights `w`.
    pub fn w(&self) -> ArrayView1<'_, f64> {
        self.w.view()
    }

    /// Number of points `N`.
    pub fn len(&self) -> usize {
        self.y.len()
    }

    /// Whether there is no data point.
    pub fn is_empty(&self) -> bool {
        self.y.is_empty()
    }

    /// Input dimension `D`.
    pub fn input_dim(&self) -> usize {
        self.x.ncols()
    }

    /// The owned arrays `(X, y, w)`.
    pub fn into_parts(self) -> (Array2<f64>, Array1<f64>, Array1<f64>) {
        (self.x, self.y, self.w)
    }
}

/// Reusable buffers (`K_mn` and per-chunk blocks), so that repeated bound evaluations
/// (inside L-BFGS) do not allocate the large arrays each time. Resized automatically when the
/// shapes change.
#[derive(Debug, Clone, Default)]
pub struct Workspace {
    bufs: blocked::Buffers,
}

impl Workspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Self::default()
    }
}

/// Gradient of the bound `F`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundGrad {
    /// `dF/dtheta` for each unconstrained kernel parameter ([`Kernel::params`] order).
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

/// Sparse GP regression model with `M` pseudo-inputs.
///
/// Serialised with the kernel (tagged), `inducing` (ndarray form), `log_noise`,
/// `noise_floor`, `mean`, `jitter` and `optimise_mean`; every entry point re-validates, so a
/// hand-edited file cannot cause a panic.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SparseGp {
    kernel: Box<dyn Kernel>,
    inducing: Array2<f64>,
    log_noise: f64,
    #[serde(default)]
    noise_floor: f64,
    mean: f64,
    jitter: f64,
    #[serde(default)]
    optimise_mean: bool,
}

/// Internal results of the factorisation shared by bound, gradient and posterior.
struct Factors {
    layout: Layout,
    lk: Cholesky,
    lb: Cholesky,
    kmm: Array2<f64>,
    aat: Array2<f64>,
    c: Array1<f64>,
    p: Array1<f64>,
    r: Array1<f64>,
    kdiag: Array1<f64>,
    sigma2: f64,
}

impl SparseGp {
    /// Builds a sparse GP. The kernel is resized to the pseudo-inputs' dimension (a single
    /// lengthscale is broadcast). Requires `M >= 1`, finite `Z`, `noise_floor >= 0`,
    /// `noise_variance > noise_floor`, finite `mean` and `jitter >= 0`.
    pub fn new(
        mut kernel: Box<dyn Kernel>,
        inducing: Array2<f64>,
        noise_variance: f64,
        noise_floor: f64,
        mean: f64,
        jitter: f64,
    ) -> Result<Self, GpError> {
        kernel.resize(inducing.ncols())?;
        if !(noise_floor.is_finite() && noise_floor >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "noise_floor".into(),
                value: noise_floor,
                reason: "must be finite and >= 0",
            });
        }
        let gp = Self {
            kernel,
            inducing: inducing.as_standard_layout().to_owned(),
            log_noise: log_excess(noise_variance, noise_floor)?,
            noise_floor,
            mean,
            jitter,
            optimise_mean: false,
        };
        gp.validate()?;
        Ok(gp)
    }

    /// Checks every invariant (called by every computation).
    pub fn validate(&self) -> Result<(), GpError> {
        let (m, d) = self.inducing.dim();
        if m == 0 {
            return Err(GpError::NoInducingPoints);
        }
        shape(
            "kernel input dimension (columns of Z)",
            d,
            self.kernel.input_dim(),
        )?;
        check_rows_finite("Z", self.inducing.view())?;
        if !(self.noise_floor.is_finite() && self.noise_floor >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "noise_floor".into(),
                value: self.noise_floor,
                reason: "must be finite and >= 0",
            });
        }
        let nv = self.noise_variance();
        if !(self.log_noise.is_finite() && nv.is_finite() && nv > 0.0) {
            return Err(GpError::InvalidValue {
                name: "log_noise".into(),
                value: self.log_noise,
                reason: "noise_floor + exp(log_noise) must be positive and finite",
            });
        }
        if !self.mean.is_finite() {
            return Err(GpError::InvalidValue {
                name: "mean".into(),
                value: self.mean,
                reason: "must be finite",
            });
        }
        if !(self.jitter.is_finite() && self.jitter >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "jitter".into(),
                value: self.jitter,
                reason: "must be finite and >= 0",
            });
        }
        Ok(())
    }

    /// The kernel.
    pub fn kernel(&self) -> &dyn Kernel {
        self.kernel.as_ref()
    }

    /// Replaces the kernel (resized to the pseudo-inputs' dimension).
    pub fn set_kernel(&mut self, mut kernel: Box<dyn Kernel>) -> Result<(), GpError> {
        kernel.resize(self.inducing.ncols())?;
        self.kernel = kernel;
        Ok(())
    }

    /// Pseudo-inputs `Z` (`M x D`).
    pub fn inducing(&self) -> ArrayView2<'_, f64> {
        self.inducing.view()
    }

    /// Replaces the pseudo-inputs; the dimension must stay `D` (`M` may change).
    pub fn set_inducing(&mut self, z: Array2<f64>) -> Result<(), GpError> {
        shape("columns of Z", self.input_dim(), z.ncols())?;
        if z.nrows() == 0 {
            return Err(GpError::NoInducingPoints);
        }
        check_rows_finite("Z", z.view())?;
        self.inducing = z.as_standard_layout().to_owned();
        Ok(())
    }

    /// Number of pseudo-inputs `M`.
    pub fn num_inducing(&self) -> usize {
        self.inducing.nrows()
    }

    /// Input dimension `D`.
    pub fn input_dim(&self) -> usize {
        self.inducing.ncols()
    }

    /// Noise variance `sigma^2 = noise_floor + exp(log_noise)`.
    pub fn noise_variance(&self) -> f64 {
        self.noise_floor + self.log_noise.exp()
    }

    /// Sets `sigma^2` (must exceed the floor).
    pub fn set_noise_variance(&mut self, noise_variance: f64) -> Result<(), GpError> {
        self.log_noise = log_excess(noise_variance, self.noise_floor)?;
        Ok(())
    }

    /// The unconstrained noise parameter `log(sigma^2 - noise_floor)`.
    pub fn log_noise(&self) -> f64 {
        self.log_noise
    }

    /// Sets the unconstrained noise parameter.
    pub fn set_log_noise(&mut self, log_noise: f64) -> Result<(), GpError> {
        let nv = self.noise_floor + log_noise.exp();
        if !(log_noise.is_finite() && nv.is_finite() && nv > 0.0) {
            return Err(GpError::InvalidValue {
                name: "log_noise".into(),
                value: log_noise,
                reason: "noise_floor + exp(log_noise) must be positive and finite",
            });
        }
        self.log_noise = log_noise;
        Ok(())
    }

    /// The noise floor.
    pub fn noise_floor(&self) -> f64 {
        self.noise_floor
    }

    /// Sets the noise floor, keeping `sigma^2` if it still exceeds the new floor, else setting
    /// `sigma^2` to twice the floor.
    pub fn set_noise_floor(&mut self, noise_floor: f64) -> Result<(), GpError> {
        if !(noise_floor.is_finite() && noise_floor >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "noise_floor".into(),
                value: noise_floor,
                reason: "must be finite and >= 0",
            });
        }
        let nv = self.noise_variance();
        let target = if nv > noise_floor {
            nv
        } else {
            2.0 * noise_floor
        };
        let log_noise = log_excess(target, noise_floor)?;
        self.noise_floor = noise_floor;
        self.log_noise = log_noise;
        Ok(())
    }

    /// Constant prior mean `m`.
    pub fn mean(&self) -> f64 {
        self.mean
    }

    /// Sets the prior mean.
    pub fn set_mean(&mut self, mean: f64) -> Result<(), GpError> {
        if !mean.is_finite() {
            return Err(GpError::InvalidValue {
                name: "mean".into(),
                value: mean,
                reason: "must be finite",
            });
        }
        self.mean = mean;
        Ok(())
    }

    /// Jitter added to `K_mm`'s diagonal.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// Sets the jitter (finite, `>= 0`).
    pub fn set_jitter(&mut self, jitter: f64) -> Result<(), GpError> {
        if !(jitter.is_finite() && jitter >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "jitter".into(),
                value: jitter,
                reason: "must be finite and >= 0",
            });
        }
        self.jitter = jitter;
        Ok(())
    }

    /// Whether the prior mean is part of the packed parameter vector (default `false`: the
    /// policies fix their prior means).
    pub fn optimise_mean(&self) -> bool {
        self.optimise_mean
    }

    /// Includes (or not) the prior mean in the packed parameter vector.
    pub fn set_optimise_mean(&mut self, optimise_mean: bool) {
        self.optimise_mean = optimise_mean;
    }

    // ----- packed parameters -----

    /// Length of the packed vector `[kernel params..., log_noise, Z row-major..., (mean)]`.
    pub fn n_packed(&self) -> usize {
        self.kernel.n_params() + 1 + self.inducing.len() + usize::from(self.optimise_mean)
    }

    /// Index of `log_noise` in the packed vector.
    pub fn packed_log_noise_index(&self) -> usize {
        self.kernel.n_params()
    }

    /// Index range of `Z` (row-major) in the packed vector.
    pub fn packed_inducing_range(&self) -> std::ops::Range<usize> {
        let start = self.kernel.n_params() + 1;
        start..start + self.inducing.len()
    }

    /// Index of the mean in the packed vector, if it is optimised.
    pub fn packed_mean_index(&self) -> Option<usize> {
        self.optimise_mean
            .then(|| self.kernel.n_params() + 1 + self.inducing.len())
    }

    /// The packed unconstrained parameter vector.
    pub fn packed_params(&self) -> Vec<f64> {
        let mut p = self.kernel.params();
        p.push(self.log_noise);
        p.extend(self.inducing.iter().copied());
        if self.optimise_mean {
            p.push(self.mean);
        }
        p
    }

    /// Names of the packed parameters, in order.
    pub fn packed_names(&self) -> Vec<String> {
        let mut names = self.kernel.param_names();
        names.push("log_noise".into());
        let (m, d) = self.inducing.dim();
        for i in 0..m {
            for j in 0..d {
                names.push(format!("Z[{i}][{j}]"));
            }
        }
        if self.optimise_mean {
            names.push("mean".into());
        }
        names
    }

    /// Sets every parameter from a packed vector; on error the model is left unchanged.
    pub fn set_packed_params(&mut self, params: &[f64]) -> Result<(), GpError> {
        shape("packed parameter vector", self.n_packed(), params.len())?;
        if let Some(i) = params.iter().position(|v| !v.is_finite()) {
            return Err(GpError::NonFinite {
                field: "packed parameters".into(),
                index: i,
            });
        }
        let nk = self.kernel.n_params();
        let log_noise = params[nk];
        let nv = self.noise_floor + log_noise.exp();
        if !(nv.is_finite() && nv > 0.0) {
            return Err(GpError::InvalidValue {
                name: "log_noise".into(),
                value: log_noise,
                reason: "noise_floor + exp(log_noise) must be positive and finite",
            });
        }
        self.kernel.set_params(&params[..nk])?;
        self.log_noise = log_noise;
        let zr = self.packed_inducing_range();
        for (z, &v) in self.inducing.iter_mut().zip(&params[zr]) {
            *z = v;
        }
        if let Some(i) = self.packed_mean_index() {
            self.mean = params[i];
        }
        Ok(())
    }

    /// The gradient in packed order (see [`SparseGp::packed_params`]).
    pub fn packed_gradient(&self, grad: &BoundGrad) -> Vec<f64> {
        let mut g = grad.kernel.clone();
        g.push(grad.log_noise);
        g.extend(grad.inducing.iter().copied());
        if self.optimise_mean {
            g.push(grad.mean);
        }
        g
    }

    // ----- bound, gradient, posterior -----

    /// The bound `F` (allocating a fresh [`Workspace`]).
    pub fn bound(&self, data: &WeightedData) -> Result<f64, GpError> {
        self.bound_with(data, &mut Workspace::new())
    }

    /// The bound `F`, reusing `ws`.
    pub fn bound_with(&self, data: &WeightedData, ws: &mut Workspace) -> Result<f64, GpError> {
        let f = self.factorise(data, ws)?;
        self.value(data, &f)
    }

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

    fn factorise(&self, data: &WeightedData, ws: &mut Workspace) -> Result<Factors, GpError> {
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

    fn value(&self, data: &WeightedData, f: &Factors) -> Result<f64, GpError> {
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

/// `log(noise_variance - floor)`, requiring `noise_variance > floor`.
fn log_excess(noise_variance: f64, floor: f64) -> Result<f64, GpError> {
    let excess = noise_variance - floor;
    let l = excess.ln();
    if noise_variance.is_finite() && excess > 0.0 && l.is_finite() {
        Ok(l)
    } else {
        Err(GpError::InvalidValue {
            name: "noise_variance".into(),
            value: noise_variance,
            reason: "must be finite and exceed noise_floor",
        })
    }
}

/// The elements of a freshly built (hence contiguous) vector.
fn as_slice(v: &Array1<f64>) -> &[f64] {
    v.as_slice().expect("a freshly built vector is contiguous")
}

/// `beta = Phi^-1 U P r = L^-T L_B^-T c`.
fn beta(f: &Factors) -> Result<Array1<f64>, GpError> {
    let mut beta = f.c.clone();
    f.lb.solve_upper_vec_in_place(beta.view_mut())?;
    f.lk.solve_upper_vec_in_place(beta.view_mut())?;
    Ok(beta)
}

/// `(K^-1, Phi^-1)` with `Phi^-1 = L^-T B^-1 L^-1`, given `linv = L^-1`.
fn inverses(f: &Factors, linv: Array2<f64>) -> Result<(Array2<f64>, Array2<f64>), GpError> {
    let kinv = symmetrise(linv.t().dot(&linv));
    let mut x = linv;
    f.lb.solve_lower_in_place(x.view_mut())?;
    let phiinv = symmetrise(x.t().dot(&x));
    Ok((kinv, phiinv))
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
    pub fn kernel(&self) -> &dyn Kernel {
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

#[cfg(test)]
pub(crate) mod tests;

#[cfg(test)]
mod props;
