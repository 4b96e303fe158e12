//! The sparse GP model: its hyperparameters, pseudo-inputs and settings, and their checks.

use crate::error::{check_rows_finite, shape, GpError};
use gpstps_kernels::Kernel;
use ndarray::{Array2, ArrayView2};
use serde::{Deserialize, Serialize};

/// Sparse GP regression model with `M` pseudo-inputs.
///
/// Serialised with the kernel (tagged), `inducing` (ndarray form), `log_noise`,
/// `noise_floor`, `mean`, `jitter` and `optimise_mean`; every entry point re-validates, so a
/// hand-edited file cannot cause a panic.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SparseGp {
    pub(super) kernel: Box<dyn Kernel>,
    pub(super) inducing: Array2<f64>,
    pub(super) log_noise: f64,
    #[serde(default)]
    pub(super) noise_floor: f64,
    pub(super) mean: f64,
    pub(super) jitter: f64,
    #[serde(default)]
    pub(super) optimise_mean: bool,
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
    pub fn kernel(&self) -> &(dyn Kernel + 'static) {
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
