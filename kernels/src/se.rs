//! Squared-exponential kernel with automatic relevance determination (ARD).

use crate::stationary::Profile;

crate::impl_stationary_kernel! {
    /// Squared-exponential ARD kernel `k(x, x') = v exp(-r^2 / 2)`,
    /// `r^2 = sum_d (x_d - x'_d)^2 / l_d^2`.
    ///
    /// Serialised (tag `"se_ard"`) with raw values: `{ type = "se_ard", variance = 1.0,
    /// lengthscales = [1.0] }`. Held internally as `[log v, log l_1, ..., log l_D]`.
    pub struct SquaredExponentialArd {
        name: "se_ard",
        profile: SeProfile,
    }
}

/// Profile `g(s) = exp(-s / 2)`.
struct SeProfile;

impl Profile for SeProfile {
    #[inline(always)]
    fn value(s: f64) -> f64 {
        crate::simd::exp(-0.5 * s)
    }
    #[inline(always)]
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let e = crate::simd::exp(-0.5 * s);
        (e, -0.5 * e)
    }
    #[inline(always)]
    fn deriv_from_value(_s: f64, g: f64) -> f64 {
        -0.5 * g
    }
    const USES_S: bool = false;
    #[inline(always)]
    fn vjp_factor(_s: f64, k: f64, _v: f64) -> f64 {
        // 2 v g'(s) = 2 v (-g / 2) = -k.
        -k
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::*;
    use crate::Kernel;

    #[test]
    fn values_match_closed_form() {
        let k = SquaredExponentialArd::new(1.7, vec![0.5, 2.0]).unwrap();
        let x1 = points(3, 2, 1);
        let x2 = points(4, 2, 2);
        let m = k.matrix(x1.view(), x2.view()).unwrap();
        for i in 0..3 {
            for j in 0..4 {
                let r2 = ((x1[[i, 0]] - x2[[j, 0]]) / 0.5).powi(2)
                    + ((x1[[i, 1]] - x2[[j, 1]]) / 2.0).powi(2);
                let expect = 1.7 * (-0.5 * r2).exp();
                assert!((m[[i, j]] - expect).abs() < 1e-14);
                let e = k
                    .eval(x1.row(i).as_slice().unwrap(), x2.row(j).as_slice().unwrap())
                    .unwrap();
                assert!((e - expect).abs() < 1e-14);
            }
        }
        let d = k.diag(x1.view()).unwrap();
        assert!(d.iter().all(|&v| (v - 1.7).abs() < 1e-15));
    }

    #[test]
    fn gradients_match_finite_differences() {
        let k = SquaredExponentialArd::new(1.3, vec![0.7, 1.9]).unwrap();
        check_contract(&k);
        check_fast_paths(&k);
    }

    #[test]
    fn symmetric_and_serde_round_trip() {
        let k = SquaredExponentialArd::new(0.9, vec![0.4, 1.1, 2.5]).unwrap();
        check_contract(&k);
        check_serialised_form(Box::new(k), "se_ard");
    }

    #[test]
    fn bad_values_refused() {
        check_bad_values(|v, l| {
            SquaredExponentialArd::new(v, l).map(|k| Box::new(k) as Box<dyn Kernel>)
        });
    }

    #[test]
    fn readable_config_and_resize() {
        let json = r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5]}"#;
        let mut k: Box<dyn Kernel> = serde_json::from_str(json).unwrap();
        assert_eq!(k.input_dim(), 1);
        k.resize(3).unwrap();
        assert_eq!(k.lengthscales(), &[0.5, 0.5, 0.5]);
        assert_eq!(k.variance(), 2.0);
        assert!(k.resize(2).is_err());
        let bad = r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5],"extra":1}"#;
        assert!(serde_json::from_str::<Box<dyn Kernel>>(bad).is_err());
        let neg = r#"{"type":"se_ard","variance":-2.0,"lengthscales":[0.5]}"#;
        let err = serde_json::from_str::<Box<dyn Kernel>>(neg).unwrap_err();
        assert!(err.to_string().contains("variance"), "{err}");
        // A config carries no logs; a saved kernel's log must agree with its raw value.
        assert!(!serde_json::to_string(&k).unwrap().contains("log_"));
        let stale = r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5],"log_variance":0.1}"#;
        let err = serde_json::from_str::<Box<dyn Kernel>>(stale).unwrap_err();
        assert!(err.to_string().contains("log_variance"), "{err}");
        let ok = r#"{"type":"se_ard","variance":2.0,"lengthscales":[0.5],"log_lengthscales":[-0.6931471805599453]}"#;
        assert!(serde_json::from_str::<Box<dyn Kernel>>(ok).is_ok());
    }
}
