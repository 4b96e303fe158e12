//! Matérn-5/2 kernel with automatic relevance determination (ARD).

use crate::stationary::Profile;

const SQRT5: f64 = 2.236_067_977_499_79;

crate::impl_stationary_kernel! {
    /// Matérn-5/2 ARD kernel `k(x, x') = v (1 + sqrt5 r + 5/3 r^2) exp(-sqrt5 r)`,
    /// `r^2 = sum_d (x_d - x'_d)^2 / l_d^2`.
    ///
    /// Serialised (tag `"matern52_ard"`) with raw values: `{ type = "matern52_ard", variance = 1.0,
    /// lengthscales = [1.0] }`. Held internally as `[log v, log l_1, ..., log l_D]`. The gradient
    /// is written through `dk/d(r^2) = -5/6 v (1 + sqrt5 r) exp(-sqrt5 r)`, which is finite at
    /// `r = 0`, so coincident points need no special case.
    pub struct Matern52Ard {
        name: "matern52_ard",
        profile: Matern52Profile,
    }
}

/// Profile `g(s) = (1 + sqrt5 r + 5/3 s) exp(-sqrt5 r)`, `r = sqrt(s)`.
struct Matern52Profile;

impl Profile for Matern52Profile {
    #[inline(always)]
    fn value(s: f64) -> f64 {
        let r = s.max(0.0).sqrt();
        (1.0 + SQRT5 * r + 5.0 / 3.0 * s) * crate::simd::exp(-SQRT5 * r)
    }
    #[inline(always)]
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let r = s.max(0.0).sqrt();
        let e = crate::simd::exp(-SQRT5 * r);
        let a = 1.0 + SQRT5 * r;
        ((a + 5.0 / 3.0 * s) * e, -5.0 / 6.0 * a * e)
    }
    #[inline(always)]
    fn deriv_from_value(s: f64, g: f64) -> f64 {
        // g' = -5/6 a e and g = (a + 5/3 s) e, so g' = -5/6 a g / (a + 5/3 s) (denominator >= 1).
        let a = 1.0 + SQRT5 * s.max(0.0).sqrt();
        -5.0 / 6.0 * a * g / (a + 5.0 / 3.0 * s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::*;
    use crate::Kernel;

    #[test]
    fn values_match_closed_form() {
        let k = Matern52Ard::new(0.8, vec![1.5, 0.3]).unwrap();
        let x1 = points(3, 2, 3);
        let x2 = points(5, 2, 4);
        let m = k.matrix(x1.view(), x2.view()).unwrap();
        for i in 0..3 {
            for j in 0..5 {
                let r = (((x1[[i, 0]] - x2[[j, 0]]) / 1.5).powi(2)
                    + ((x1[[i, 1]] - x2[[j, 1]]) / 0.3).powi(2))
                .sqrt();
                let s5 = 5f64.sqrt();
                let expect = 0.8 * (1.0 + s5 * r + 5.0 / 3.0 * r * r) * (-s5 * r).exp();
                assert!((m[[i, j]] - expect).abs() < 1e-14);
            }
        }
        let same = k.matrix(x1.view(), x1.view()).unwrap();
        for i in 0..3 {
            assert!((same[[i, i]] - 0.8).abs() < 1e-15);
        }
    }

    #[test]
    fn gradients_match_finite_differences() {
        let k = Matern52Ard::new(1.1, vec![0.9, 1.4]).unwrap();
        check_contract(&k);
        check_fast_paths(&k);
    }

    #[test]
    fn input_gradient_is_zero_at_coincident_points() {
        let k = Matern52Ard::new(1.1, vec![0.9, 1.4]).unwrap();
        let x = points(1, 2, 9);
        let dk = ndarray::Array2::ones((1, 1));
        let g = k.input_vjp(x.view(), x.view(), dk.view()).unwrap();
        assert!(g.iter().all(|v| v.abs() < 1e-300 && v.is_finite()));
        let gp = k.param_vjp(x.view(), x.view(), dk.view()).unwrap();
        assert!(gp.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn symmetric_and_serde_round_trip() {
        let k = Matern52Ard::new(2.2, vec![0.5, 3.0]).unwrap();
        check_contract(&k);
        check_serialised_form(Box::new(k), "matern52_ard");
    }

    #[test]
    fn bad_values_refused() {
        check_bad_values(|v, l| Matern52Ard::new(v, l).map(|k| Box::new(k) as Box<dyn Kernel>));
    }
}
