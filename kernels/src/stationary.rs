//! Shared machinery of stationary ARD kernels `k(x, x') = v g(s)`, with the scaled squared
//! distance `s = sum_d (x_d - x'_d)^2 / l_d^2`.
//!
//! A kernel only supplies its radial profile `g` and `dg/ds` (see [`Profile`]); values and all
//! vector-Jacobian products are computed here once for every stationary kernel. The
//! [`impl_stationary_kernel!`](crate::impl_stationary_kernel) macro turns a profile into a
//! registered [`Kernel`](crate::Kernel), from this crate or from any other; [`Stationary`]
//! holds the hyperparameters for a kernel that wants to implement the trait by hand.

use crate::error::KernelError;
use ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};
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

    /// The scaled squared distance `s` of two points (rows or slices).
    #[inline]
    fn sq_dist<'a>(
        &self,
        a: impl IntoIterator<Item = &'a f64>,
        b: impl IntoIterator<Item = &'a f64>,
    ) -> f64 {
        let mut s = 0.0;
        for ((&ai, &bi), &il) in a.into_iter().zip(b).zip(self.inv_l2.iter()) {
            let d = ai - bi;
            s += d * d * il;
        }
        s
    }

    /// One pair's share of [`Stationary::fused_vjp`]: writes `a - b` into `diff` and adds
    /// `w dK/dtheta` to `g` and `w dK/da` to `row`, from `k = K(a, b)` (no exponential).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    fn add_pair_vjp<'a, P: Profile>(
        &self,
        a: impl IntoIterator<Item = &'a f64>,
        b: impl IntoIterator<Item = &'a f64>,
        k: f64,
        w: f64,
        diff: &mut [f64],
        g: &mut [f64],
        row: &mut [f64],
    ) {
        let mut s = 0.0;
        for (((e, &ad), &bd), &il) in diff.iter_mut().zip(a).zip(b).zip(&self.inv_l2) {
            *e = ad - bd;
            s += *e * *e * il;
        }
        // The terms of param_vjp and input_vjp, with g(s) = k / v.
        let v = self.variance;
        let c = w * P::vjp_factor(s, k, v);
        g[0] += w * k;
        for (((gd, r), &e), &il) in g[1..]
            .iter_mut()
            .zip(row.iter_mut())
            .zip(diff.iter())
            .zip(&self.inv_l2)
        {
            let t = c * e * il;
            *gd -= t * e;
            *r += t;
        }
    }

    fn check_inputs(&self, x1: &ArrayView2<f64>, x2: &ArrayView2<f64>) -> Result<(), KernelError> {
        check_dim("x1 columns", self.input_dim(), x1.ncols())?;
        check_dim("x2 columns", self.input_dim(), x2.ncols())
    }

    /// `k(a, b)` for two points.
    pub fn eval<P: Profile>(&self, a: &[f64], b: &[f64]) -> Result<f64, KernelError> {
        check_dim("first point length", self.input_dim(), a.len())?;
        check_dim("second point length", self.input_dim(), b.len())?;
        let s = self.sq_dist(a, b);
        Ok(self.variance * P::value(s))
    }

    /// Writes `K(x1, x2)` into `out` (any memory layout; column-major is the fast path).
    pub fn matrix_into<P: Profile>(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        mut out: ArrayViewMut2<f64>,
    ) -> Result<(), KernelError> {
        self.check_inputs(&x1, &x2)?;
        check_dim("output rows", x1.nrows(), out.nrows())?;
        check_dim("output columns", x2.nrows(), out.ncols())?;
        let dim = self.input_dim();
        let (n1, n2) = (x1.nrows(), x2.nrows());
        if let (Some(x1s), Some(x2s)) = (x1.as_slice(), x2.as_slice()) {
            if out.view_mut().reversed_axes().into_slice().is_some() {
                // Column-major output: one column per point of x2.
                let inner = transpose(x1s, n1, dim);
                let outs = out
                    .reversed_axes()
                    .into_slice()
                    .expect("checked contiguous above");
                self.fill_rows::<P>(x2s, &coordinates(&inner, n1, dim), n1, outs);
                return Ok(());
            }
        }
        if let (Some(x1s), Some(outs)) = (x1.as_slice(), out.as_slice_mut()) {
            // Row-major output (the sparse GP's blocks of K_mn): one row per point of x1.
            if let Some(cols) = coordinate_columns(x2) {
                self.fill_rows::<P>(x1s, &cols, n2, outs);
                return Ok(());
            }
            if let Some(x2s) = x2.as_slice() {
                let inner = transpose(x2s, n2, dim);
                self.fill_rows::<P>(x1s, &coordinates(&inner, n2, dim), n2, outs);
                return Ok(());
            }
        }
        for (i, a) in x1.rows().into_iter().enumerate() {
            for (j, b) in x2.rows().into_iter().enumerate() {
                out[[i, j]] = self.variance * P::value(self.sq_dist(a, b));
            }
        }
        Ok(())
    }

    /// Writes `v g(s(a, b))` for every point `a` of `outer` (row-major, `D` columns) and every
    /// point `b` of `inner` (given by coordinate: `inner[d]` holds coordinate `d` of all
    /// `n_inner` points), one contiguous row of `out` per outer point. The distances are
    /// written first and the profile applied in one pass over all of `out`, so that the loop
    /// with the exponential vectorises even when the rows are short.
    fn fill_rows<P: Profile>(
        &self,
        outer: &[f64],
        inner: &[&[f64]],
        n_inner: usize,
        out: &mut [f64],
    ) {
        let dim = self.input_dim();
        let v = self.variance;
        let il = &self.inv_l2[..];
        #[inline(always)]
        fn body<P: Profile>(
            outer: &[f64],
            inner: &[&[f64]],
            n_inner: usize,
            dim: usize,
            v: f64,
            il: &[f64],
            out: &mut [f64],
        ) {
            if n_inner == 0 {
                return;
            }
            for (a, row) in outer.chunks_exact(dim).zip(out.chunks_exact_mut(n_inner)) {
                // s = sum_d (b_d - a_d)^2 / l_d^2 in the order d = 0, 1, ... (the first term
                // written, not added to 0.0: the same value, one pass less).
                let (&a0, &il0) = (&a[0], &il[0]);
                for (o, &b0) in row.iter_mut().zip(&inner[0][..n_inner]) {
                    let e = b0 - a0;
                    *o = e * e * il0;
                }
                for ((&ad, &ild), bt) in a[1..].iter().zip(&il[1..]).zip(&inner[1..]) {
                    for (o, &bd) in row.iter_mut().zip(&bt[..n_inner]) {
                        let e = bd - ad;
                        *o += e * e * ild;
                    }
                }
            }
            for o in out.iter_mut() {
                *o = v * P::value(*o);
            }
        }
        crate::simd::dispatch!(body::<P>(outer, inner, n_inner, dim, v, il, out));
    }

    /// The diagonal, `v` everywhere (profiles are normalised, `g(0) = 1`).
    pub fn diag(&self, x: ArrayView2<f64>) -> Result<Array1<f64>, KernelError> {
        check_dim("x columns", self.input_dim(), x.ncols())?;
        Ok(Array1::from_elem(x.nrows(), self.variance * P0))
    }

    /// `sum_ij dk_ij dK_ij / dtheta_p` for each unconstrained parameter.
    pub fn param_vjp<P: Profile>(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<Vec<f64>, KernelError> {
        self.check_inputs(&x1, &x2)?;
        check_dim("dk rows", x1.nrows(), dk.nrows())?;
        check_dim("dk columns", x2.nrows(), dk.ncols())?;
        let dim = self.input_dim();
        let mut g = vec![0.0; 1 + dim];
        let v = self.variance;
        for (i, a) in x1.rows().into_iter().enumerate() {
            for (j, b) in x2.rows().into_iter().enumerate() {
                let w = dk[[i, j]];
                if w == 0.0 {
                    continue;
                }
                let (val, dval) = P::value_and_deriv(self.sq_dist(a, b));
                g[0] += w * v * val;
                // dk/dlog l_d = v g'(s) ds/dlog l_d, ds/dlog l_d = -2 (a_d - b_d)^2 / l_d^2.
                let c = -2.0 * w * v * dval;
                for d in 0..dim {
                    let diff = a[d] - b[d];
                    g[1 + d] += c * diff * diff * self.inv_l2[d];
                }
            }
        }
        Ok(g)
    }

    /// `sum_i ddiag_i d k(x_i, x_i) / dtheta_p`: only the log-variance moves the diagonal.
    pub fn diag_param_vjp(
        &self,
        x: ArrayView2<f64>,
        ddiag: ArrayView1<f64>,
    ) -> Result<Vec<f64>, KernelError> {
        check_dim("x columns", self.input_dim(), x.ncols())?;
        check_dim("ddiag length", x.nrows(), ddiag.len())?;
        let mut g = vec![0.0; self.n_params()];
        g[0] = self.variance * P0 * ddiag.sum();
        Ok(g)
    }

    /// Gradient of `sum_ij dk_ij k(x1_i, x2_j)` with respect to `x1`.
    pub fn input_vjp<P: Profile>(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<Array2<f64>, KernelError> {
        self.check_inputs(&x1, &x2)?;
        check_dim("dk rows", x1.nrows(), dk.nrows())?;
        check_dim("dk columns", x2.nrows(), dk.ncols())?;
        let dim = self.input_dim();
        let mut out = Array2::zeros((x1.nrows(), dim));
        let v = self.variance;
        for (i, a) in x1.rows().into_iter().enumerate() {
            let mut row = out.row_mut(i);
            for (j, b) in x2.rows().into_iter().enumerate() {
                let w = dk[[i, j]];
                if w == 0.0 {
                    continue;
                }
                let (_, dval) = P::value_and_deriv(self.sq_dist(a, b));
                // dk/da_d = v g'(s) 2 (a_d - b_d) / l_d^2.
                let c = 2.0 * w * v * dval;
                for d in 0..dim {
                    row[d] += c * (a[d] - b[d]) * self.inv_l2[d];
                }
            }
        }
        Ok(out)
    }

    /// [`Stationary::param_vjp`] and [`Stationary::input_vjp`] in one pass, reusing the
    /// values `K(x1, x2)` (no exponential; row-major inputs with column-major `values` and
    /// `dk` take the fastest path).
    pub fn fused_vjp<P: Profile>(
        &self,
        x1: ArrayView2<f64>,
        x2: ArrayView2<f64>,
        values: ArrayView2<f64>,
        dk: ArrayView2<f64>,
    ) -> Result<(Vec<f64>, Array2<f64>), KernelError> {
        self.check_inputs(&x1, &x2)?;
        check_dim("dk rows", x1.nrows(), dk.nrows())?;
        check_dim("dk columns", x2.nrows(), dk.ncols())?;
        check_dim("values rows", x1.nrows(), values.nrows())?;
        check_dim("values columns", x2.nrows(), values.ncols())?;
        let dim = self.input_dim();
        let n1 = x1.nrows();
        let mut g = vec![0.0; 1 + dim];
        let mut gx = Array2::zeros((n1, dim));
        let mut diff = vec![0.0; dim];
        let gxs = gx
            .as_slice_mut()
            .expect("a freshly allocated array is contiguous");
        let column_major = values.t().as_slice().is_some() && dk.t().as_slice().is_some();
        if let (false, Some(x1s), Some(cols), Some(vs), Some(dks)) = (
            column_major,
            x1.as_slice(),
            coordinate_columns(x2),
            values.as_slice(),
            dk.as_slice(),
        ) {
            // Row-major K(x1, x2) and cotangents with x2 stored by coordinate (the sparse
            // GP's blocks): as below, without transposing x2.
            self.fused_rows::<P>(x1s, &cols, x2.nrows(), vs, dks, &mut g, gxs);
            return Ok((g, gx));
        }
        // The paths below read x2 by row.
        let x2 = x2.as_standard_layout();
        if let (Some(x1s), Some(x2s), Some(vs), Some(dks)) = (
            x1.as_slice(),
            x2.as_slice(),
            values.t().as_slice(),
            dk.t().as_slice(),
        ) {
            // Column-major K(x1, x2) and cotangents (the sparse GP's K_mm term), so each
            // point of x2 has a contiguous column. The loops run over x1 (the
            // pseudo-inputs) with per-point partial sums, so they vectorise; the partial
            // sums are added in a fixed order at the end.
            self.fused_cols::<P>(x1s, n1, x2s, vs, dks, &mut g, gxs);
        } else if let (Some(x1s), Some(x2s), Some(vs), Some(dks)) = (
            x1.as_slice(),
            x2.as_slice(),
            values.as_slice(),
            dk.as_slice(),
        ) {
            // Row-major K(x1, x2) and cotangents: the loops run over x2 (long rows even when
            // x1 has few points).
            let n2 = x2.nrows();
            let xt = transpose(x2s, n2, dim);
            self.fused_rows::<P>(x1s, &coordinates(&xt, n2, dim), n2, vs, dks, &mut g, gxs);
        } else {
            for ((a, row), (vrow, dkrow)) in x1
                .rows()
                .into_iter()
                .zip(gxs.chunks_exact_mut(dim))
                .zip(values.rows().into_iter().zip(dk.rows()))
            {
                for ((b, &k), &w) in x2.rows().into_iter().zip(vrow).zip(dkrow) {
                    if w != 0.0 {
                        self.add_pair_vjp::<P>(a, b, k, w, &mut diff, &mut g, row);
                    }
                }
            }
        }
        Ok((g, gx))
    }
}

impl Stationary {
    /// The column-major fast path of [`Stationary::fused_vjp`]: `x1s` is `n1 x D` row-major,
    /// `vs` and `dks` hold one contiguous length-`n1` column per point of `x2s`. Adds the
    /// parameter gradient to `g` and writes the `x1` gradient (row-major) into `gxs`.
    #[allow(clippy::too_many_arguments)]
    fn fused_cols<P: Profile>(
        &self,
        x1s: &[f64],
        n1: usize,
        x2s: &[f64],
        vs: &[f64],
        dks: &[f64],
        g: &mut [f64],
        gxs: &mut [f64],
    ) {
        let dim = self.input_dim();
        if n1 == 0 {
            return;
        }
        let zt = transpose(x1s, n1, dim);
        let mut acc_v = vec![0.0; n1];
        let mut acc_l = vec![0.0; dim * n1];
        let mut gxt = vec![0.0; dim * n1];
        let mut s = vec![0.0; n1];
        let mut c = vec![0.0; n1];
        let v = self.variance;
        let il = &self.inv_l2[..];
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn body<P: Profile>(
            zt: &[f64],
            n1: usize,
            x2s: &[f64],
            vs: &[f64],
            dks: &[f64],
            v: f64,
            il: &[f64],
            acc_v: &mut [f64],
            acc_l: &mut [f64],
            gxt: &mut [f64],
            s: &mut [f64],
            c: &mut [f64],
        ) {
            let dim = il.len();
            for ((b, vcol), dkcol) in x2s
                .chunks_exact(dim)
                .zip(vs.chunks_exact(n1))
                .zip(dks.chunks_exact(n1))
            {
                if P::USES_S {
                    s.fill(0.0);
                    for ((&bd, &ild), zd) in b.iter().zip(il).zip(zt.chunks_exact(n1)) {
                        for (si, &ad) in s.iter_mut().zip(zd) {
                            let e = ad - bd;
                            *si += e * e * ild;
                        }
                    }
                }
                // The terms of param_vjp and input_vjp, with g(s) = k / v; a zero cotangent
                // adds zeros (no branch, so that the loop vectorises).
                for ((((ci, av), &si), &k), &w) in c
                    .iter_mut()
                    .zip(acc_v.iter_mut())
                    .zip(s.iter())
                    .zip(vcol)
                    .zip(dkcol)
                {
                    *ci = w * P::vjp_factor(si, k, v);
                    *av += w * k;
                }
                for ((((&bd, &ild), zd), ld), gd) in b
                    .iter()
                    .zip(il)
                    .zip(zt.chunks_exact(n1))
                    .zip(acc_l.chunks_exact_mut(n1))
                    .zip(gxt.chunks_exact_mut(n1))
                {
                    for (((&ad, &ci), l), gx) in zd
                        .iter()
                        .zip(c.iter())
                        .zip(ld.iter_mut())
                        .zip(gd.iter_mut())
                    {
                        let e = ad - bd;
                        let t = ci * e * ild;
                        *l -= t * e;
                        *gx += t;
                    }
                }
            }
        }
        crate::simd::dispatch!(body::<P>(
            &zt, n1, x2s, vs, dks, v, il, &mut acc_v, &mut acc_l, &mut gxt, &mut s, &mut c
        ));
        g[0] += acc_v.iter().sum::<f64>();
        for (gd, ld) in g[1..].iter_mut().zip(acc_l.chunks_exact(n1)) {
            *gd += ld.iter().sum::<f64>();
        }
        for (i, row) in gxs.chunks_exact_mut(dim).enumerate() {
            for (d, r) in row.iter_mut().enumerate() {
                *r += gxt[d * n1 + i];
            }
        }
    }
}

impl Stationary {
    /// The row-major fast path of [`Stationary::fused_vjp`]: `vs` and `dks` hold one
    /// contiguous row of length `n2` per point of `x1s`, and `xt[d]` coordinate `d` of the
    /// `n2` points of `x2`. Sums over the row use eight fixed lanes (element `j` goes to lane
    /// `j % 8`), added in lane order at the end of the row, so they vectorise and their order
    /// does not depend on the vector unit.
    #[allow(clippy::too_many_arguments)]
    fn fused_rows<P: Profile>(
        &self,
        x1s: &[f64],
        xt: &[&[f64]],
        n2: usize,
        vs: &[f64],
        dks: &[f64],
        g: &mut [f64],
        gxs: &mut [f64],
    ) {
        if n2 == 0 {
            return;
        }
        let mut s = vec![0.0; n2];
        let mut c = vec![0.0; n2];
        let v = self.variance;
        let il = &self.inv_l2[..];
        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn body<P: Profile>(
            x1s: &[f64],
            xt: &[&[f64]],
            n2: usize,
            vs: &[f64],
            dks: &[f64],
            v: f64,
            il: &[f64],
            s: &mut [f64],
            c: &mut [f64],
            g: &mut [f64],
            gxs: &mut [f64],
        ) {
            let dim = il.len();
            for (((a, vrow), dkrow), gxrow) in x1s
                .chunks_exact(dim)
                .zip(vs.chunks_exact(n2))
                .zip(dks.chunks_exact(n2))
                .zip(gxs.chunks_exact_mut(dim))
            {
                if P::USES_S {
                    for (si, &b0) in s.iter_mut().zip(&xt[0][..n2]) {
                        let e = a[0] - b0;
                        *si = e * e * il[0];
                    }
                    for ((&ad, &ild), bt) in a[1..].iter().zip(&il[1..]).zip(&xt[1..]) {
                        for (si, &bd) in s.iter_mut().zip(&bt[..n2]) {
                            let e = ad - bd;
                            *si += e * e * ild;
                        }
                    }
                }
                for (((ci, &si), &k), &w) in c.iter_mut().zip(s.iter()).zip(vrow).zip(dkrow) {
                    *ci = w * P::vjp_factor(si, k, v);
                }
                let mut av = [0.0; 8];
                let (kc, kr) = vrow.as_chunks::<8>();
                let (wc, wr) = dkrow.as_chunks::<8>();
                for (k8, w8) in kc.iter().zip(wc) {
                    for l in 0..8 {
                        av[l] += w8[l] * k8[l];
                    }
                }
                for ((acc, &k), &w) in av.iter_mut().zip(kr).zip(wr) {
                    *acc += w * k;
                }
                g[0] += av.iter().sum::<f64>();
                let (cc, cr) = c.as_chunks::<8>();
                for (((&ad, &ild), bt), (gd, gx)) in a
                    .iter()
                    .zip(il)
                    .zip(xt)
                    .zip(g[1..].iter_mut().zip(gxrow.iter_mut()))
                {
                    let mut al = [0.0; 8];
                    let mut ax = [0.0; 8];
                    let (bc, br) = bt[..n2].as_chunks::<8>();
                    for (b8, c8) in bc.iter().zip(cc) {
                        for l in 0..8 {
                            let e = ad - b8[l];
                            let t = c8[l] * e * ild;
                            al[l] -= t * e;
                            ax[l] += t;
                        }
                    }
                    for (((l, x), &bd), &ci) in al.iter_mut().zip(ax.iter_mut()).zip(br).zip(cr) {
                        let e = ad - bd;
                        let t = ci * e * ild;
                        *l -= t * e;
                        *x += t;
                    }
                    *gd += al.iter().sum::<f64>();
                    *gx += ax.iter().sum::<f64>();
                }
            }
        }
        crate::simd::dispatch!(body::<P>(
            x1s, xt, n2, vs, dks, v, il, &mut s, &mut c, g, gxs
        ));
    }
}

/// The rows of a `dim x n` row-major buffer, one slice per coordinate.
fn coordinates(t: &[f64], n: usize, dim: usize) -> Vec<&[f64]> {
    (0..dim).map(|d| &t[d * n..(d + 1) * n]).collect()
}

/// The columns of `x` (`n x dim`) as contiguous slices, one per coordinate, when `x` is
/// stored by column (e.g. a column block of a `dim x N` row-major array, transposed), so
/// that the kernels read it without transposing; `None` otherwise.
fn coordinate_columns(x: ArrayView2<'_, f64>) -> Option<Vec<&[f64]>> {
    (0..x.ncols())
        .map(|d| x.index_axis_move(ndarray::Axis(1), d).to_slice())
        .collect()
}

/// `n x dim` row-major points as `dim x n` (one contiguous row per coordinate).
fn transpose(x: &[f64], n: usize, dim: usize) -> Vec<f64> {
    let mut t = vec![0.0; n * dim];
    for (i, p) in x.chunks_exact(dim).enumerate() {
        for (d, &v) in p.iter().enumerate() {
            t[d * n + i] = v;
        }
    }
    t
}

/// `g(0)`: every profile here is normalised so that `k(x, x) = v`.
const P0: f64 = 1.0;

fn check_dim_params(expected: usize, found: usize) -> Result<(), KernelError> {
    if expected == found {
        Ok(())
    } else {
        Err(KernelError::ParamCount { expected, found })
    }
}

/// Defines a stationary ARD kernel from its radial [`Profile`]: the struct, its constructor,
/// its serde form and its [`Kernel`](crate::Kernel) implementation, registered under a config
/// name. Works from any crate that depends on `gpstps-kernels` (no direct `serde`, `typetag`
/// or `ndarray` dependency is needed).
///
/// What a user writes: a unit struct implementing [`Profile`] (only
/// [`Profile::value_and_deriv`] is required; `g(0)` must be 1 and `dg/ds` finite at `s = 0`),
/// then one macro call naming the kernel struct, its config name and its profile:
///
/// ```
/// use gpstps_kernels::stationary::Profile;
///
/// /// Matérn-3/2: `g(s) = (1 + sqrt3 r) exp(-sqrt3 r)`, `r = sqrt(s)`.
/// pub struct Matern32;
///
/// impl Profile for Matern32 {
///     fn value_and_deriv(s: f64) -> (f64, f64) {
///         let r = s.max(0.0).sqrt();
///         let e = (-3f64.sqrt() * r).exp();
///         // dg/ds = -3/2 exp(-sqrt3 r): finite at r = 0.
///         ((1.0 + 3f64.sqrt() * r) * e, -1.5 * e)
///     }
/// }
///
/// gpstps_kernels::impl_stationary_kernel! {
///     /// Matérn-3/2 ARD kernel (`type = "matern32_ard"` in a config).
///     pub struct Matern32Ard {
///         name: "matern32_ard",
///         profile: Matern32,
///     }
/// }
///
/// fn main() {
///     use gpstps_kernels::Kernel;
///     let k = Matern32Ard::new(1.0, vec![0.5, 2.0]).unwrap();
///     assert!(gpstps_kernels::check::check_kernel(&k, &Default::default()).is_ok());
///     // Configs name it by `name`, with the raw values of every stationary kernel.
///     let json = r#"{"type": "matern32_ard", "variance": 1.0, "lengthscales": [0.5]}"#;
///     let k: Box<dyn Kernel> = serde_json::from_str(json).unwrap();
///     assert_eq!(k.lengthscales(), &[0.5]);
/// }
/// ```
///
/// The struct gets `Debug`, `Clone` and `PartialEq`, a private field holding a
/// [`Stationary`], and `pub fn new(variance: f64, lengthscales: Vec<f64>) -> Result<Self,
/// KernelError>`. It serialises as every stationary kernel does (see [`StationaryRaw`]):
/// `{ type = "<name>", variance = ..., lengthscales = [...] }`. Its hyperparameters are
/// `[log v, log l_1, ..., log l_D]`. The crate that defines it must be linked into the binary
/// that reads configs (call any function of it, as the workspace's `link()` functions do), or
/// its name is unknown there. Check a new profile with
/// [`check_kernel`](crate::check::check_kernel).
#[macro_export]
macro_rules! impl_stationary_kernel {
    (
        $(#[$meta:meta])*
        $vis:vis struct $ty:ident {
            name: $name:literal,
            profile: $profile:ty $(,)?
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, PartialEq)]
        $vis struct $ty {
            core: $crate::stationary::Stationary,
        }

        impl $ty {
            /// Builds the kernel from a positive finite variance and positive finite
            /// lengthscales (one per input dimension, or a single one to be broadcast later by
            /// `Kernel::resize`).
            pub fn new(
                variance: f64,
                lengthscales: ::std::vec::Vec<f64>,
            ) -> ::core::result::Result<Self, $crate::KernelError> {
                ::core::result::Result::Ok(Self {
                    core: $crate::stationary::Stationary::new(variance, &lengthscales)?,
                })
            }
        }

        // typetag's expansion names `typetag::...` at this site: the `use` makes it resolve to
        // this crate's typetag, so the caller needs no typetag dependency of its own (and
        // cannot register into another version's registry).
        const _: () = {
            use $crate::__private::typetag;
            use $crate::__private::ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};

            impl $crate::__private::serde::Serialize for $ty {
                fn serialize<S>(&self, serializer: S) -> ::core::result::Result<S::Ok, S::Error>
                where
                    S: $crate::__private::serde::Serializer,
                {
                    $crate::__private::serde::Serialize::serialize(&self.core.to_raw(), serializer)
                }
            }

            impl<'de> $crate::__private::serde::Deserialize<'de> for $ty {
                fn deserialize<D>(deserializer: D) -> ::core::result::Result<Self, D::Error>
                where
                    D: $crate::__private::serde::Deserializer<'de>,
                {
                    let raw = <$crate::stationary::StationaryRaw as $crate::__private::serde::Deserialize<'de>>::deserialize(deserializer)?;
                    $crate::stationary::Stationary::from_raw(&raw)
                        .map(|core| Self { core })
                        .map_err(<D::Error as $crate::__private::serde::de::Error>::custom)
                }
            }

            #[typetag::serde(name = $name)]
            impl $crate::Kernel for $ty {
                fn input_dim(&self) -> usize {
                    self.core.input_dim()
                }
                fn n_params(&self) -> usize {
                    self.core.n_params()
                }
                fn params(&self) -> ::std::vec::Vec<f64> {
                    self.core.params()
                }
                fn set_params(&mut self, params: &[f64]) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.set_params(params)
                }
                fn param_names(&self) -> ::std::vec::Vec<::std::string::String> {
                    self.core.param_names()
                }
                fn variance(&self) -> f64 {
                    self.core.variance()
                }
                fn lengthscales(&self) -> &[f64] {
                    self.core.lengthscales()
                }
                fn log_variance_index(&self) -> ::core::option::Option<usize> {
                    ::core::option::Option::Some(0)
                }
                fn log_lengthscale_indices(&self) -> ::std::vec::Vec<usize> {
                    (1..=self.core.input_dim()).collect()
                }
                fn resize(&mut self, input_dim: usize) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.resize(input_dim)
                }
                fn eval(&self, a: &[f64], b: &[f64]) -> ::core::result::Result<f64, $crate::KernelError> {
                    self.core.eval::<$profile>(a, b)
                }
                fn matrix_into(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    out: ArrayViewMut2<f64>,
                ) -> ::core::result::Result<(), $crate::KernelError> {
                    self.core.matrix_into::<$profile>(x1, x2, out)
                }
                fn diag(
                    &self,
                    x: ArrayView2<f64>,
                ) -> ::core::result::Result<Array1<f64>, $crate::KernelError> {
                    self.core.diag(x)
                }
                fn param_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<::std::vec::Vec<f64>, $crate::KernelError> {
                    self.core.param_vjp::<$profile>(x1, x2, dk)
                }
                fn diag_param_vjp(
                    &self,
                    x: ArrayView2<f64>,
                    ddiag: ArrayView1<f64>,
                ) -> ::core::result::Result<::std::vec::Vec<f64>, $crate::KernelError> {
                    self.core.diag_param_vjp(x, ddiag)
                }
                fn input_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<Array2<f64>, $crate::KernelError> {
                    self.core.input_vjp::<$profile>(x1, x2, dk)
                }
                fn fused_vjp(
                    &self,
                    x1: ArrayView2<f64>,
                    x2: ArrayView2<f64>,
                    values: ArrayView2<f64>,
                    dk: ArrayView2<f64>,
                ) -> ::core::result::Result<(::std::vec::Vec<f64>, Array2<f64>), $crate::KernelError> {
                    self.core.fused_vjp::<$profile>(x1, x2, values, dk)
                }
                fn clone_box(&self) -> ::std::boxed::Box<dyn $crate::Kernel> {
                    ::std::boxed::Box::new(::core::clone::Clone::clone(self))
                }
            }
        };
    };
}
