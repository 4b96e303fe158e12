//! The packed vector of every unconstrained parameter, which the optimiser works on.

use super::gradient::BoundGrad;
use super::sparse_gp::SparseGp;
use crate::error::{shape, GpError};

impl SparseGp {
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
}
