//! Shared machinery of stationary ARD kernels `k(x, x') = v g(s)`, with the scaled squared
//! distance `s = sum_d (x_d - x'_d)^2 / l_d^2`.
//!
//! A kernel only supplies its radial profile `g` and `dg/ds` (see [`Profile`]); values and all
//! vector-Jacobian products are computed here once for every stationary kernel. The
//! [`impl_stationary_kernel!`](crate::impl_stationary_kernel) macro turns a profile into a
//! registered [`Kernel`](crate::Kernel), from this crate or from any other; [`Stationary`]
//! holds the hyperparameters for a kernel that wants to implement the trait by hand.

mod fused;
mod layout;
mod macros;
mod values;

use crate::error::KernelError;
use serde::{Deserialize, Serialize};

/// Radial profile of a stationary kernel, as a function of the scaled squared distance
/// `s = r^2 >= 0`: the kernel is `k(x, x') = v g(s)`.
///
/// `g` must be normalised, `g(0) = 1` (so that `k(x, x) = v`: the diagonal is computed as `v`
/// without evaluating `g`), and make `v g` positive definite in every input dimension. Only
/// [`Profile::value_and_deriv`] is required; the other two default to it and exist so that a
/// profile can skip work on the hot paths (values without the derivative; the derivative
/// from an already known value, without a transcendental function).
pub trait Profile {
    /// `(g(s), dg/ds)` (unit variance). Must be finite at `s = 0`: write `dg/ds` in `s`,
    /// not in `r = sqrt(s)`.
    fn value_and_deriv(s: f64) -> (f64, f64);
    /// `g(s)` (unit variance).
    #[inline]
    fn value(s: f64) -> f64 {
        Self::value_and_deriv(s).0
    }
    /// `dg/ds` given `s` and `g = g(s)` already known.
    #[inline]
    fn deriv_from_value(s: f64, g: f64) -> f64 {
        let _ = g;
        Self::value_and_deriv(s).1
    }
    /// Whether [`Profile::vjp_factor`] reads `s` (if not, the VJP loops do not compute it).
    const USES_S: bool = true;
    /// `2 v g'(s)` from `k = v g(s)`: the factor of every pair's VJP terms (a profile can
    /// give it without `s`, as SE does: `-k`).
    #[inline(always)]
    fn vjp_factor(s: f64, k: f64, v: f64) -> f64 {
        2.0 * v * Self::deriv_from_value(s, k / v)
    }
}

/// Serialised form of every stationary ARD kernel: raw (positive) values, plus the exact
/// unconstrained values where `ln` of the raw value would not give them back bit for bit.
///
/// The optimiser works on `log v` and `log l_d`; `ln(exp(t))` can differ from `t` in the
/// last bit, so a kernel saved after a fit and loaded again would warm-start the next fit
/// from a slightly different point. Keeping the logs makes a save and load exact (resumed
/// runs equal uninterrupted ones). A config never needs them: they are written only when
/// they differ from `ln` of the raw values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StationaryRaw {
    /// Signal variance `v`.
    pub variance: f64,
    /// Lengthscales `l_d` (one, to be broadcast, or one per input dimension).
    pub lengthscales: Vec<f64>,
    /// `log v` exactly, when it is not `ln(variance)` bit for bit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_variance: Option<f64>,
    /// `log l_d` exactly, when one of them is not `ln(lengthscales[d])` bit for bit.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log_lengthscales: Option<Vec<f64>>,
}

/// Hyperparameters of a stationary ARD kernel, held unconstrained (logs) with cached raw values,
/// and the kernel's values and gradients for any [`Profile`].
///
/// The unconstrained parameters are `[log v, log l_1, ..., log l_D]`. Every method checks
/// shapes and returns [`KernelError`] rather than panicking; each one is what the
/// [`Kernel`](crate::Kernel) method of the same name needs.
#[derive(Debug, Clone, PartialEq)]
pub struct Stationary {
    log_variance: f64,
    log_lengthscales: Vec<f64>,
    variance: f64,
    lengthscales: Vec<f64>,
    inv_l2: Vec<f64>,
}

fn check_positive(field: String, value: f64) -> Result<f64, KernelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(KernelError::InvalidValue { field, value })
    }
}

/// `exp(theta)`, refused if `theta` is not finite or the result is 0 or infinite.
fn checked_exp(name: String, theta: f64) -> Result<f64, KernelError> {
    let v = theta.exp();
    if theta.is_finite() && v.is_finite() && v > 0.0 && (1.0 / (v * v)).is_finite() {
        Ok(v)
    } else {
        Err(KernelError::InvalidParam { name, value: theta })
    }
}

fn check_dim(what: &'static str, expected: usize, found: usize) -> Result<(), KernelError> {
    if expected == found {
        Ok(())
    } else {
        Err(KernelError::DimensionMismatch {
            what,
            expected,
            found,
        })
    }
}

impl Stationary {
    /// Builds from raw positive values.
    pub fn new(variance: f64, lengthscales: &[f64]) -> Result<Self, KernelError> {
        let variance = check_positive("variance".into(), variance)?;
        if lengthscales.is_empty() {
            return Err(KernelError::EmptyLengthscales);
        }
        for (d, &l) in lengthscales.iter().enumerate() {
            check_positive(format!("lengthscales[{d}]"), l)?;
            if !(1.0 / (l * l)).is_finite() {
                return Err(KernelError::InvalidValue {
                    field: format!("lengthscales[{d}]"),
                    value: l,
                });
            }
        }
        Ok(Self {
            log_variance: variance.ln(),
            log_lengthscales: lengthscales.iter().map(|l| l.ln()).collect(),
            variance,
            lengthscales: lengthscales.to_vec(),
            inv_l2: lengthscales.iter().map(|l| 1.0 / (l * l)).collect(),
        })
    }

    /// Builds from the serialised form, taking the exact logs where it has them; each must
    /// agree with its raw value (to 1e-12, relative), so an edited raw value with a stale log
    /// is refused rather than silently overridden.
    pub fn from_raw(raw: &StationaryRaw) -> Result<Self, KernelError> {
        let mut k = Self::new(raw.variance, &raw.lengthscales)?;
        let agrees =
            |log: f64, value: f64| log.is_finite() && (log.exp() / value - 1.0).abs() <= 1e-12;
        if let Some(lv) = raw.log_variance {
            if !agrees(lv, k.variance) {
                return Err(KernelError::InconsistentLog {
                    field: "log_variance".into(),
                    log: lv,
                    raw: k.variance,
                });
            }
            k.log_variance = lv;
        }
        if let Some(ll) = &raw.log_lengthscales {
            check_dim("log_lengthscales", k.lengthscales.len(), ll.len())?;
            for (d, (&t, &l)) in ll.iter().zip(&k.lengthscales).enumerate() {
                if !agrees(t, l) {
                    return Err(KernelError::InconsistentLog {
                        field: format!("log_lengthscales[{d}]"),
                        log: t,
                        raw: l,
                    });
                }
            }
            k.log_lengthscales.copy_from_slice(ll);
        }
        Ok(k)
    }

    /// The serialised form (with the exact logs only where `ln` of a raw value differs).
    pub fn to_raw(&self) -> StationaryRaw {
        let exact = |t: f64, v: f64| t.to_bits() == v.ln().to_bits();
        let logs_exact = self
            .log_lengthscales
            .iter()
            .zip(&self.lengthscales)
            .all(|(&t, &l)| exact(t, l));
        StationaryRaw {
            variance: self.variance,
            lengthscales: self.lengthscales.clone(),
            log_variance: (!exact(self.log_variance, self.variance)).then_some(self.log_variance),
            log_lengthscales: (!logs_exact).then(|| self.log_lengthscales.clone()),
        }
    }

    /// Input dimension `D`.
    pub fn input_dim(&self) -> usize {
        self.lengthscales.len()
    }

    /// Number of unconstrained parameters, `1 + D`.
    pub fn n_params(&self) -> usize {
        1 + self.lengthscales.len()
    }

    /// `[log v, log l_1, ..., log l_D]`.
    pub fn params(&self) -> Vec<f64> {
        let mut p = Vec::with_capacity(self.n_params());
        p.push(self.log_variance);
        p.extend_from_slice(&self.log_lengthscales);
        p
    }

    /// Sets `[log v, log l_1, ..., log l_D]`; unchanged on error.
    pub fn set_params(&mut self, p: &[f64]) -> Result<(), KernelError> {
        check_dim_params(self.n_params(), p.len())?;
        let variance = checked_exp("log_variance".into(), p[0])?;
        let mut ls = Vec::with_capacity(p.len() - 1);
        for (d, &t) in p[1..].iter().enumerate() {
            ls.push(checked_exp(format!("log_lengthscales[{d}]"), t)?);
        }
        self.log_variance = p[0];
        self.log_lengthscales.copy_from_slice(&p[1..]);
        self.variance = variance;
        self.inv_l2 = ls.iter().map(|l| 1.0 / (l * l)).collect();
        self.lengthscales = ls;
        Ok(())
    }

    /// `log_variance`, `log_lengthscales[0]`, ...
    pub fn param_names(&self) -> Vec<String> {
        let mut names = Vec::with_capacity(self.n_params());
        names.push("log_variance".to_string());
        names.extend((0..self.input_dim()).map(|d| format!("log_lengthscales[{d}]")));
        names
    }

    /// Raw variance `v`.
    pub fn variance(&self) -> f64 {
        self.variance
    }

    /// Raw lengthscales `l_d`.
    pub fn lengthscales(&self) -> &[f64] {
        &self.lengthscales
    }

    /// Broadcasts a single lengthscale to `d` (a no-op if the dimension matches).
    pub fn resize(&mut self, d: usize) -> Result<(), KernelError> {
        let from = self.input_dim();
        if d == from {
            return Ok(());
        }
        if from != 1 || d == 0 {
            return Err(KernelError::Resize { from, to: d });
        }
        let l = self.lengthscales[0];
        *self = Self::new(self.variance, &vec![l; d])?;
        Ok(())
    }
}

fn check_dim_params(expected: usize, found: usize) -> Result<(), KernelError> {
    if expected == found {
        Ok(())
    } else {
        Err(KernelError::ParamCount { expected, found })
    }
}
