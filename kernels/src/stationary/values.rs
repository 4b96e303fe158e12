//! Values and the separate vector-Jacobian products of every stationary kernel.

use super::layout::{coordinate_columns, coordinates, transpose};
use super::{check_dim, Profile, Stationary};
use crate::error::KernelError;
use ndarray::{Array1, Array2, ArrayView1, ArrayView2, ArrayViewMut2};

/// `g(0)`: every profile here is normalised so that `k(x, x) = v`.
const P0: f64 = 1.0;

impl Stationary {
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

    /// Both inputs have `D` columns.
    pub(super) fn check_inputs(
        &self,
        x1: &ArrayView2<f64>,
        x2: &ArrayView2<f64>,
    ) -> Result<(), KernelError> {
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
}
