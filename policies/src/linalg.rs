//! Dense linear algebra for the sparse GP: a Cholesky factorisation with bounded jitter
//! escalation and triangular solves, computed with faer on ndarray storage.
//!
//! Everything here runs sequentially (`Par::Seq`): the matrices are small (`M <= 50`) and the
//! callers are often already parallel over episodes or seeds.

use crate::error::GpError;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::llt::factor::{cholesky_in_place, cholesky_in_place_scratch};
use faer::linalg::triangular_solve::{
    solve_lower_triangular_in_place, solve_upper_triangular_in_place,
};
use faer::Par;
use faer_ext::IntoFaer;
use ndarray::{Array2, ArrayView2, ArrayViewMut1, ArrayViewMut2, Axis, ShapeBuilder};

/// Number of factorisation attempts of [`Cholesky::with_jitter`]: the requested jitter, then
/// ten times more at each further attempt.
pub const MAX_JITTER_TRIES: usize = 6;

/// Relative size (to the mean absolute diagonal) of the first non-zero jitter tried when the
/// requested jitter is zero.
const ZERO_JITTER_START: f64 = 1e-10;

/// Lower Cholesky factor `L` of `A + jitter I`, with the jitter actually used.
#[derive(Debug, Clone)]
pub struct Cholesky {
    /// Lower-triangular factor (column-major, strict upper part zero).
    l: Array2<f64>,
    jitter: f64,
}

impl Cholesky {
    /// Factorises `A + jitter I` (only the lower triangle of `A` is read) with no escalation.
    ///
    /// Fails with [`GpError::NotPositiveDefinite`] if a pivot is not positive and finite, and
    /// with [`GpError::ShapeMismatch`] if `A` is not square.
    pub fn new(a: ArrayView2<f64>, jitter: f64) -> Result<Self, GpError> {
        let n = a.nrows();
        if a.ncols() != n {
            return Err(GpError::ShapeMismatch {
                what: "matrix to factorise (columns vs rows)".into(),
                expected: n,
                found: a.ncols(),
            });
        }
        let mut l = Array2::<f64>::zeros((n, n).f());
        for j in 0..n {
            for i in j..n {
                l[[i, j]] = a[[i, j]];
            }
            l[[j, j]] += jitter;
        }
        let ok = {
            let mut mem = MemBuffer::new(cholesky_in_place_scratch::<f64>(
                n,
                Par::Seq,
                Default::default(),
            ));
            let stack = MemStack::new(&mut mem);
            cholesky_in_place(
                l.view_mut().into_faer(),
                Default::default(),
                Par::Seq,
                stack,
                Default::default(),
            )
            .is_ok()
        };
        // faer leaves the strict upper triangle as it was (zero here); check the result is
        // usable (a NaN off the diagonal can survive a successful-looking factorisation).
        if !ok || !l.iter().all(|v| v.is_finite()) {
            return Err(GpError::NotPositiveDefinite {
                jitter_tried: jitter,
            });
        }
        for j in 0..n {
            for i in 0..j {
                l[[i, j]] = 0.0;
            }
        }
        Ok(Self { l, jitter })
    }

    /// Factorises `A + j I` for `j = jitter, 10 jitter, 100 jitter, ...`, at most
    /// [`MAX_JITTER_TRIES`] attempts, and returns the first success (see [`Cholesky::jitter`]
    /// for the value used). A zero `jitter` escalates from `1e-10` times the mean absolute
    /// diagonal (or `1e-10` if that is zero). When every attempt fails the error reports the
    /// largest jitter tried.
    pub fn with_jitter(a: ArrayView2<f64>, jitter: f64) -> Result<Self, GpError> {
        if !(jitter.is_finite() && jitter >= 0.0) {
            return Err(GpError::InvalidValue {
                name: "jitter".into(),
                value: jitter,
                reason: "must be finite and >= 0",
            });
        }
        let mut j = jitter;
        let mut last = GpError::NotPositiveDefinite {
            jitter_tried: jitter,
        };
        for attempt in 0..MAX_JITTER_TRIES {
            match Self::new(a, j) {
                Ok(c) => return Ok(c),
                Err(e @ GpError::NotPositiveDefinite { .. }) => last = e,
                Err(e) => return Err(e),
            }
            if attempt == 0 && j == 0.0 {
                let n = a.nrows().max(1) as f64;
                let scale = a.diag().iter().map(|v| v.abs()).sum::<f64>() / n;
                j = if scale.is_finite() && scale > 0.0 {
                    ZERO_JITTER_START * scale
                } else {
                    ZERO_JITTER_START
                };
            } else {
                j *= 10.0;
            }
        }
        Err(last)
    }

    /// Dimension `n` of the factorised matrix.
    pub fn dim(&self) -> usize {
        self.l.nrows()
    }

    /// The jitter that was added to the diagonal.
    pub fn jitter(&self) -> f64 {
        self.jitter
    }

    /// The lower-triangular factor `L`.
    pub fn factor(&self) -> ArrayView2<'_, f64> {
        self.l.view()
    }

    /// `log det (A + jitter I) = 2 sum_i log L_ii`.
    pub fn log_det(&self) -> f64 {
        2.0 * self.l.diag().iter().map(|v| v.ln()).sum::<f64>()
    }

    /// `sum_i log L_ii` (half the log-determinant).
    pub fn half_log_det(&self) -> f64 {
        self.l.diag().iter().map(|v| v.ln()).sum::<f64>()
    }

    fn check_rows(&self, rows: usize) -> Result<(), GpError> {
        if rows == self.dim() {
            Ok(())
        } else {
            Err(GpError::ShapeMismatch {
                what: "right-hand side rows of a triangular solve".into(),
                expected: self.dim(),
                found: rows,
            })
        }
    }

    /// Overwrites `B` with `L^-1 B`.
    pub fn solve_lower_in_place(&self, b: ArrayViewMut2<f64>) -> Result<(), GpError> {
        self.check_rows(b.nrows())?;
        solve_lower_triangular_in_place(self.l.view().into_faer(), b.into_faer(), Par::Seq);
        Ok(())
    }

    /// Overwrites `B` with `L^-T B`.
    pub fn solve_upper_in_place(&self, b: ArrayViewMut2<f64>) -> Result<(), GpError> {
        self.check_rows(b.nrows())?;
        solve_upper_triangular_in_place(
            self.l.view().into_faer().transpose(),
            b.into_faer(),
            Par::Seq,
        );
        Ok(())
    }

    /// Overwrites `b` with `L^-1 b`.
    pub fn solve_lower_vec_in_place(&self, b: ArrayViewMut1<f64>) -> Result<(), GpError> {
        self.solve_lower_in_place(b.insert_axis(Axis(1)))
    }

    /// Overwrites `b` with `L^-T b`.
    pub fn solve_upper_vec_in_place(&self, b: ArrayViewMut1<f64>) -> Result<(), GpError> {
        self.solve_upper_in_place(b.insert_axis(Axis(1)))
    }

    /// Overwrites `B` with `(A + jitter I)^-1 B = L^-T L^-1 B`.
    pub fn solve_in_place(&self, mut b: ArrayViewMut2<f64>) -> Result<(), GpError> {
        self.solve_lower_in_place(b.view_mut())?;
        self.solve_upper_in_place(b)
    }

    /// `L^-1` (lower triangular).
    pub fn inverse_factor(&self) -> Array2<f64> {
        let n = self.dim();
        let mut inv = Array2::<f64>::eye(n).reversed_axes(); // column-major identity
        solve_lower_triangular_in_place(
            self.l.view().into_faer(),
            inv.view_mut().into_faer(),
            Par::Seq,
        );
        inv
    }

    /// `(A + jitter I)^-1`, symmetrised.
    pub fn inverse(&self) -> Array2<f64> {
        let li = self.inverse_factor();
        let inv = li.t().dot(&li);
        symmetrise(inv)
    }
}

/// `(X + X^T) / 2`.
pub fn symmetrise(mut x: Array2<f64>) -> Array2<f64> {
    let n = x.nrows();
    for i in 0..n {
        for j in 0..i {
            let v = 0.5 * (x[[i, j]] + x[[j, i]]);
            x[[i, j]] = v;
            x[[j, i]] = v;
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;
    use ndarray::{array, Array1};

    fn spd(n: usize) -> Array2<f64> {
        let b = Array2::from_shape_fn((n, n), |(i, j)| ((i * 7 + j * 3) % 5) as f64 - 2.0);
        b.dot(&b.t()) + Array2::<f64>::eye(n)
    }

    #[test]
    fn factor_reconstructs_and_solves() {
        let a = spd(5);
        let c = Cholesky::with_jitter(a.view(), 0.0).unwrap();
        assert_eq!(c.jitter(), 0.0);
        let l = c.factor().to_owned();
        let rec = l.dot(&l.t());
        assert!((&rec - &a).iter().all(|v| v.abs() < 1e-12));
        for i in 0..5 {
            for j in i + 1..5 {
                assert_eq!(l[[i, j]], 0.0);
            }
        }
        // Solves (row-major and column-major right-hand sides).
        let b = Array2::from_shape_fn((5, 3), |(i, j)| (i + 2 * j) as f64 * 0.3 - 1.0);
        let mut x = b.clone();
        c.solve_in_place(x.view_mut()).unwrap();
        assert!((a.dot(&x) - &b).iter().all(|v| v.abs() < 1e-10));
        let mut xf = Array2::zeros((5, 3).f());
        xf.assign(&b);
        c.solve_lower_in_place(xf.view_mut()).unwrap();
        assert!((l.dot(&xf) - &b).iter().all(|v| v.abs() < 1e-12));
        let mut v = Array1::from_iter((0..5).map(|i| i as f64));
        let v0 = v.clone();
        c.solve_upper_vec_in_place(v.view_mut()).unwrap();
        assert!((l.t().dot(&v) - &v0).iter().all(|e| e.abs() < 1e-12));
        let inv = c.inverse();
        assert!((inv.dot(&a) - Array2::<f64>::eye(5))
            .iter()
            .all(|e| e.abs() < 1e-10));
        let ld: f64 = (0..5).map(|i| l[[i, i]].ln()).sum::<f64>() * 2.0;
        assert!((c.log_det() - ld).abs() < 1e-14);
        let mut wrong = Array2::zeros((4, 1));
        assert!(matches!(
            c.solve_lower_in_place(wrong.view_mut()),
            Err(GpError::ShapeMismatch { .. })
        ));
    }

    #[test]
    fn jitter_escalates_on_singular_matrix() {
        // Rank one: the second pivot is exactly zero without jitter.
        let a = array![[1.0, 1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 1.0, 1.0]];
        assert!(Cholesky::new(a.view(), 0.0).is_err());
        let c = Cholesky::with_jitter(a.view(), 0.0).unwrap();
        assert!(c.jitter() > 0.0 && c.jitter() <= 1e-4, "{}", c.jitter());
        let c = Cholesky::with_jitter(a.view(), 1e-8).unwrap();
        assert_eq!(c.jitter(), 1e-8);
        // Indefinite beyond the smallest jitters: needs escalation to 1e-3.
        let b = array![[1.0, 0.0], [0.0, -5e-4]];
        let c = Cholesky::with_jitter(b.view(), 1e-6).unwrap();
        assert!((c.jitter() - 1e-3).abs() < 1e-15, "{}", c.jitter());
    }

    #[test]
    fn typed_error_when_every_jitter_fails() {
        let a = array![[f64::NAN, 0.0], [0.0, 1.0]];
        match Cholesky::with_jitter(a.view(), 1e-6) {
            Err(GpError::NotPositiveDefinite { jitter_tried }) => {
                assert!((jitter_tried - 1e-1).abs() < 1e-12, "{jitter_tried}")
            }
            other => panic!("{other:?}"),
        }
        let b = array![[-1.0, 0.0], [0.0, 1.0]];
        assert!(matches!(
            Cholesky::with_jitter(b.view(), 1e-6),
            Err(GpError::NotPositiveDefinite { .. })
        ));
        let c = array![[1.0, f64::NAN], [f64::NAN, 1.0]];
        assert!(Cholesky::with_jitter(c.view(), 1e-6).is_err());
        assert!(matches!(
            Cholesky::with_jitter(b.view(), -1.0),
            Err(GpError::InvalidValue { .. })
        ));
        let r = Array2::<f64>::zeros((2, 3));
        assert!(matches!(
            Cholesky::new(r.view(), 0.0),
            Err(GpError::ShapeMismatch { .. })
        ));
    }
}
