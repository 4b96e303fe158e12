//! `rq2_ard`: the rational quadratic kernel with `alpha = 2` and one lengthscale per input
//! dimension, from its radial profile alone.

use gpstps::kernels::stationary::Profile;

/// Rational quadratic profile with `alpha = 2`: `g(s) = (1 + s/4)^-2` of the scaled squared
/// distance `s`, and `dg/ds = -(1 + s/4)^-3 / 2`.
pub struct RationalQuadratic2;

impl Profile for RationalQuadratic2 {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let base = 1.0 + s / 4.0;
        (base.powi(-2), -0.5 * base.powi(-3))
    }
}

gpstps::kernels::impl_stationary_kernel! {
    /// Rational quadratic ARD kernel with `alpha = 2`, `type = "rq2_ard"` in a config, with
    /// `variance` and `lengthscales` like every stationary kernel.
    pub struct RationalQuadratic2Ard {
        name: "rq2_ard",
        profile: RationalQuadratic2,
    }
}

gpstps::register!(Kernel RationalQuadratic2Ard as "rq2_ard":
    "rational quadratic (alpha = 2) with one lengthscale per input dimension, from the tutorial's crate; settings: variance, lengthscales");
