//! The error type of the sparse GP, its linear algebra, fitting and inspection, and the
//! input checks that several of them share.

use gpstps_kernels::KernelError;
use ndarray::ArrayView2;
use thiserror::Error;

/// Errors of the sparse GP, its linear algebra, fitting and inspection.
#[derive(Debug, Error)]
#[non_exhaustive]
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
    /// Malformed input of the JSON inspection backend that JSON parsing lets through (an
    /// empty list where values are required, ...).
    #[error("invalid input: {0}")]
    InvalidInput(String),
    /// The JSON inspection backend's input could not be parsed (syntax, unknown or missing
    /// field, wrong type), or its output could not be converted to JSON.
    #[error("invalid input: {source}")]
    Json {
        /// The parser's error, which names the field and the position.
        #[source]
        source: serde_json::Error,
    },
    /// A computed output of the JSON inspection backend (the bound, a gradient entry, a
    /// prediction) is not finite, which JSON cannot represent: the inputs are beyond the range
    /// in which it can be computed.
    #[error("output `{field}` is not finite ({value}): the inputs are beyond the range in which it can be computed")]
    NonFiniteOutput {
        /// Where in the output, e.g. `grad.Z[1][0]` or `predict.var_f[3]`.
        field: String,
        /// The value computed.
        value: f64,
    },
}

/// `Ok` when `found == expected`, else [`GpError::ShapeMismatch`] about `what`.
pub(crate) fn shape(what: &str, expected: usize, found: usize) -> Result<(), GpError> {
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

/// `Ok` when every entry of `x` is finite, else [`GpError::NonFinite`] naming `field` and the
/// first bad row.
pub(crate) fn check_rows_finite(field: &str, x: ArrayView2<f64>) -> Result<(), GpError> {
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
