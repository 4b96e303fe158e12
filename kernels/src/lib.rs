//! Covariance kernels with analytic gradients for gpstps.
//!
//! Every kernel implements the object-safe, serialisable [`Kernel`] trait. Hyperparameters are
//! held in an unconstrained space (logs of the positive raw values) so that optimisers can move
//! freely; gradients are supplied as vector-Jacobian products (VJPs), so that no
//! per-parameter `n1 x n2` derivative matrix is ever built.
//!
//! Kernels serialise with an internal `type` tag and their raw values, e.g.
//! `{ type = "se_ard", variance = 1.0, lengthscales = [1.0] }`; a single lengthscale may be
//! given before the input dimension is known and broadcast later with [`Kernel::resize`].
//!
//! A new stationary kernel, in this crate or another, is its radial profile and one
//! [`impl_stationary_kernel!`] call (see [`stationary`]); [`check::check_kernel`] checks any
//! kernel (gradients against finite differences, symmetry, positive semi-definiteness, the
//! diagonal, shapes and the serde round trip) as the shipped ones are checked.

#![warn(missing_docs)]

pub mod check;
mod error;
mod matern52;
mod se;
mod simd;
pub mod stationary;

pub use error::KernelError;
pub use matern52::Matern52Ard;
pub use se::SquaredExponentialArd;

use ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};
use std::fmt::Debug;

/// What [`impl_stationary_kernel!`] expands to refers to, so that a crate using the macro
/// needs no dependency on these crates (and gets this crate's versions of them). Not a public
/// API.
#[doc(hidden)]
pub mod __private {
    pub use ndarray;
    pub use serde;
    pub use typetag;
}

/// A positive-definite covariance function on `R^D` with unconstrained hyperparameters.
///
/// Conventions: `x1` is `n1 x D`, `x2` is `n2 x D`; `dk` is an `n1 x n2` array of cotangents
/// (weights). All methods check shapes and return [`KernelError::DimensionMismatch`] rather
/// than panicking.
#[typetag::serde(tag = "type")]
pub trait Kernel: Send + Sync + Debug + dyn_clone::DynClone {
    /// Input dimension `D` (the number of lengthscales).
    fn input_dim(&self) -> usize;
    /// Number of unconstrained hyperparameters.
    fn n_params(&self) -> usize;
    /// Unconstrained hyperparameters (e.g. `[log v, log l_1, ..., log l_D]`).
    fn params(&self) -> Vec<f64>;
    /// Sets the unconstrained hyperparameters; refuses a wrong count or values whose
    /// transform is not positive finite (the kernel is left unchanged on error).
    fn set_params(&mut self, params: &[f64]) -> Result<(), KernelError>;
    /// Names of the unconstrained hyperparameters, in [`Kernel::params`] order.
    fn param_names(&self) -> Vec<String>;
    /// Raw (positive) signal variance.
    fn variance(&self) -> f64;
    /// Raw (positive) lengthscales, one per input dimension.
    fn lengthscales(&self) -> &[f64];
    /// Index of the log-variance in [`Kernel::params`], if the kernel has one.
    fn log_variance_index(&self) -> Option<usize>;
    /// Indices of the log-lengthscales in [`Kernel::params`] (so optimisers can bound them).
    fn log_lengthscale_indices(&self) -> Vec<usize>;
    /// Sets the input dimension to `input_dim`: a no-op if it already matches, broadcasts a
    /// single lengthscale to `input_dim` copies, and fails otherwise.
    fn resize(&mut self, input_dim: usize) -> Result<(), KernelError>;
    /// `k(a, b)` for two single points given as slices of length `D` (no allocation).
    fn eval(&self, a: &[f64], b: &[f64]) -> Result<f64, KernelError>;
    /// Writes the `n1 x n2` matrix `K(x1, x2)` into `out` (any memory layout).
    fn matrix_into(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        out: ArrayViewMut2<f64>,
    ) -> Result<(), KernelError>;
    /// The `n1 x n2` matrix `K(x1, x2)`.
    fn matrix(&self, x1: ArrayView2<f64>, x2: ArrayView2<f64>) -> Result<Array2<f64>, KernelError> {
        let mut out = Array2::zeros((x1.nrows(), x2.nrows()));
        self.matrix_into(x1, x2, out.view_mut())?;
        Ok(out)
    }
    /// The diagonal `k(x_i, x_i)`, length `n`.
    fn diag(&self, x: ArrayView2<f64>) -> Result<Array1<f64>, KernelError>;
    /// For each unconstrained parameter `p`: `sum_ij dk_ij dK_ij / dtheta_p`.
    fn param_vjp(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<Vec<f64>, KernelError>;
    /// For each unconstrained parameter `p`: `sum_i ddiag_i d k(x_i, x_i) / dtheta_p`.
    fn diag_param_vjp(
        &self,
        x: ArrayView2<f64>,
        ddiag: ArrayView1<f64>,
    ) -> Result<Vec<f64>, KernelError>;
    /// Gradient of `sum_ij dk_ij k(x1_i, x2_j)` with respect to `x1` (`n1 x D`). For the
    /// gradient with respect to `x2`, call with the arguments swapped and `dk` transposed.
    fn input_vjp(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<Array2<f64>, KernelError>;
    /// [`Kernel::param_vjp`] and [`Kernel::input_vjp`] in one pass over the pairs. `values`
    /// is `K(x1, x2)` as computed by [`Kernel::matrix_into`] for the same inputs, which lets
    /// a kernel reuse it (the stationary kernels here then evaluate no exponential: this is
    /// the sparse GP's hot path). The default calls the two separately and ignores `values`.
    fn fused_vjp(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        values: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<(Vec<f64>, Array2<f64>), KernelError> {
        let _ = values;
        Ok((self.param_vjp(x1, x2, dk)?, self.input_vjp(x1, x2, dk)?))
    }
}

dyn_clone::clone_trait_object!(Kernel);

#[cfg(test)]
pub(crate) mod testutil {
    //! Checks of the stationary kernels' raw values, shared by their tests (the contract of
    //! every kernel is checked by [`crate::check::check_kernel`]).
    use super::*;
    use ndarray::ShapeBuilder;

    /// Deterministic pseudo-random points in `[-1.5, 1.5]^d`.
    pub fn points(n: usize, d: usize, seed: u64) -> Array2<f64> {
        crate::check::points(n, d, seed, 1.5)
    }

    /// The kernel passes the public checker (with two seeds of inputs).
    pub fn check_contract(k: &dyn Kernel) {
        for seed in [1, 2] {
            let options = crate::check::KernelCheckOptions {
                seed,
                ..Default::default()
            };
            let report = crate::check::check_kernel(k, &options);
            assert!(report.is_ok(), "{report}");
        }
    }

    /// The contiguous (vectorised) paths of `matrix_into` and `fused_vjp` against the generic
    /// indexed ones, on sizes that are not multiples of any vector width: values bit for bit,
    /// VJPs (whose sums are ordered differently) to 1e-13.
    pub fn check_fast_paths(k: &dyn Kernel) {
        let d = k.input_dim();
        let (n1, n2) = (13, 37);
        let x1 = points(n1, d, 31);
        let mut x2 = points(n2, d, 32);
        x2.row_mut(5).assign(&x1.row(3));
        // Strided copies take the generic paths.
        let wide1 = Array2::from_shape_fn((n1, 2 * d), |(i, j)| x1[[i, j / 2]]);
        let wide2 = Array2::from_shape_fn((n2, 2 * d), |(i, j)| x2[[i, j / 2]]);
        let s1 = wide1.slice(ndarray::s![.., ..;2]);
        let s2 = wide2.slice(ndarray::s![.., ..;2]);
        assert!(s1.as_slice().is_none());
        let mut generic = Array2::zeros((n1, n2));
        k.matrix_into(s1, s2, generic.view_mut()).unwrap();
        let mut col_major = Array2::zeros((n1, n2).f());
        k.matrix_into(x1.view(), x2.view(), col_major.view_mut())
            .unwrap();
        let row_major = k.matrix(x1.view(), x2.view()).unwrap();
        assert_eq!(col_major, generic, "column-major matrix_into");
        assert_eq!(row_major, generic, "row-major matrix_into");
        for i in 0..n1 {
            for j in 0..n2 {
                let e = k
                    .eval(x1.row(i).as_slice().unwrap(), x2.row(j).as_slice().unwrap())
                    .unwrap();
                assert_eq!(e, generic[[i, j]], "eval ({i}, {j})");
            }
        }
        let dk = points(n1, n2, 33);
        let mut dk_f = Array2::zeros((n1, n2).f());
        dk_f.assign(&dk);
        dk_f[[2, 4]] = 0.0;
        let (g_slow, gx_slow) = k.fused_vjp(s1, s2, generic.view(), dk_f.view()).unwrap();
        let (g_fast, gx_fast) = k
            .fused_vjp(x1.view(), x2.view(), col_major.view(), dk_f.view())
            .unwrap();
        for (a, b) in g_fast.iter().zip(&g_slow) {
            assert!(
                (a - b).abs() <= 1e-13 * b.abs().max(1.0),
                "fused param {a} vs {b}"
            );
        }
        for (a, b) in gx_fast.iter().zip(gx_slow.iter()) {
            assert!(
                (a - b).abs() <= 1e-13 * b.abs().max(1.0),
                "fused input {a} vs {b}"
            );
        }
        let dk_c = dk_f.as_standard_layout().to_owned();
        let (g_rows, gx_rows) = k
            .fused_vjp(x1.view(), x2.view(), row_major.view(), dk_c.view())
            .unwrap();
        for (a, b) in g_rows.iter().zip(&g_slow) {
            assert!(
                (a - b).abs() <= 1e-13 * b.abs().max(1.0),
                "row-major param {a} vs {b}"
            );
        }
        for (a, b) in gx_rows.iter().zip(gx_slow.iter()) {
            assert!(
                (a - b).abs() <= 1e-13 * b.abs().max(1.0),
                "row-major input {a} vs {b}"
            );
        }
        // No point on one side: zeros, not a panic.
        let empty = Array2::<f64>::zeros((0, d));
        let mut none = Array2::zeros((0, n2).f());
        k.matrix_into(empty.view(), x2.view(), none.view_mut())
            .unwrap();
        let (g0, gx0) = k
            .fused_vjp(empty.view(), x2.view(), none.view(), none.view())
            .unwrap();
        assert!(g0.iter().all(|&v| v == 0.0) && gx0.is_empty());
    }

    /// The serialised form is the stationary kernels' one, under `tag`.
    pub fn check_serialised_form(k: Box<dyn Kernel>, tag: &str) {
        let json = serde_json::to_string(&k).unwrap();
        assert!(json.contains(&format!("\"type\":\"{tag}\"")), "{json}");
        assert!(json.contains("\"variance\""), "{json}");
        assert!(json.contains("\"lengthscales\""), "{json}");
        assert!(!json.contains("log_"), "{json}");
        // After an optimiser step the logs are kept exactly, though ln(exp(t)) != t.
        let mut stepped = k.clone();
        let p: Vec<f64> = k.params().iter().map(|t| t + 0.1).collect();
        stepped.set_params(&p).unwrap();
        let json = serde_json::to_string(&stepped).unwrap();
        let back: Box<dyn Kernel> = serde_json::from_str(&json).unwrap();
        assert_eq!(back.params(), p, "{json}");
    }
    /// Bad raw and unconstrained values are refused with errors naming the field.
    pub fn check_bad_values(make: impl Fn(f64, Vec<f64>) -> Result<Box<dyn Kernel>, KernelError>) {
        for v in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            match make(v, vec![1.0]) {
                Err(KernelError::InvalidValue { field, .. }) => assert_eq!(field, "variance"),
                other => panic!("variance {v} accepted: {other:?}"),
            }
        }
        for l in [0.0, -0.5, f64::NAN, f64::INFINITY, 1e-200] {
            match make(1.0, vec![1.0, l]) {
                Err(KernelError::InvalidValue { field, .. }) => {
                    assert_eq!(field, "lengthscales[1]")
                }
                other => panic!("lengthscale {l} accepted: {other:?}"),
            }
        }
        assert!(matches!(
            make(1.0, vec![]),
            Err(KernelError::EmptyLengthscales)
        ));
        let mut k = make(1.0, vec![1.0, 2.0]).unwrap();
        let before = k.params();
        assert!(matches!(
            k.set_params(&[0.0, 0.0]),
            Err(KernelError::ParamCount {
                expected: 3,
                found: 2
            })
        ));
        assert!(matches!(
            k.set_params(&[0.0, f64::NAN, 0.0]),
            Err(KernelError::InvalidParam { ref name, .. }) if name == "log_lengthscales[0]"
        ));
        assert!(k.set_params(&[0.0, 0.0, 1e5]).is_err());
        assert!(k.set_params(&[-800.0, 0.0, 0.0]).is_err());
        assert_eq!(
            k.params(),
            before,
            "failed set_params must leave the kernel unchanged"
        );
        k.set_params(&[0.5, -0.25, 0.75]).unwrap();
        assert!((k.variance() - 0.5f64.exp()).abs() < 1e-15);
        assert!((k.lengthscales()[1] - 0.75f64.exp()).abs() < 1e-15);
        assert_eq!(k.param_names().len(), 3);
        assert_eq!(k.log_lengthscale_indices(), vec![1, 2]);
        assert_eq!(k.log_variance_index(), Some(0));
    }
}
