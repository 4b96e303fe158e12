//! Error type of the kernel crate.

use thiserror::Error;

/// Errors raised when building, configuring or evaluating a kernel.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum KernelError {
    /// A hyperparameter (raw or unconstrained) is not a positive finite number.
    #[error("kernel field `{field}` must be positive and finite, got {value}")]
    InvalidValue {
        /// Name of the offending field, e.g. `lengthscales[1]`.
        field: String,
        /// The value that was refused.
        value: f64,
    },
    /// A saved exact log value disagrees with the raw value beside it (one was edited).
    #[error("kernel field `{field}` = {log} is not the log of its raw value {raw}; remove it or fix the raw value")]
    InconsistentLog {
        /// The log field, e.g. `log_lengthscales[0]`.
        field: String,
        /// The log value found.
        log: f64,
        /// The raw value beside it.
        raw: f64,
    },
    /// An unconstrained (log) parameter is not finite or its exponential is 0 or infinite.
    #[error(
        "unconstrained kernel parameter `{name}` = {value} does not map to a positive finite value"
    )]
    InvalidParam {
        /// Name of the parameter, e.g. `log_lengthscales[0]`.
        name: String,
        /// The value that was refused.
        value: f64,
    },
    /// A kernel was given no lengthscale at all.
    #[error("kernel field `lengthscales` must hold at least one value")]
    EmptyLengthscales,
    /// `set_params` got the wrong number of parameters.
    #[error("kernel expects {expected} parameters, got {found}")]
    ParamCount {
        /// Number of unconstrained parameters of the kernel.
        expected: usize,
        /// Number given.
        found: usize,
    },
    /// An input or gradient array does not have the expected size.
    #[error("kernel shape mismatch in {what}: expected {expected}, found {found}")]
    DimensionMismatch {
        /// What was being checked (e.g. "x1 columns").
        what: &'static str,
        /// Expected size.
        expected: usize,
        /// Found size.
        found: usize,
    },
    /// `resize` cannot broadcast the lengthscales to the requested dimension.
    #[error("cannot resize a kernel with {from} lengthscales to input dimension {to} (only 1 -> d broadcasts)")]
    Resize {
        /// Current number of lengthscales.
        from: usize,
        /// Requested input dimension.
        to: usize,
    },
}
