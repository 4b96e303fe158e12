//! The weighted regression data the bound is computed on.

use crate::error::{check_rows_finite, shape, GpError};
use ndarray::{Array1, Array2, ArrayView1, ArrayView2};

/// Regression data with per-point weights, validated on construction: `X` is `N x D`, `y` and
/// `w` have length `N`, everything is finite and every weight is positive. `N = 0` is allowed
/// (the bound is then 0 and the posterior is the prior).
#[derive(Debug, Clone, PartialEq)]
pub struct WeightedData {
    x: Array2<f64>,
    /// `X` transposed (`D x N`, row-major: one contiguous row per coordinate), which the
    /// kernel passes read block by block instead of transposing each block at every
    /// evaluation.
    pub(super) xt: Array2<f64>,
    y: Array1<f64>,
    w: Array1<f64>,
    /// `sum_i ln w_i`, a constant of the bound, summed once here instead of at every
    /// evaluation.
    pub(super) sum_log_w: f64,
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
