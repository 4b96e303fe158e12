//! `matern32_ard`: the Matérn-3/2 kernel with one lengthscale per input dimension, from
//! its radial profile alone: gpstps's stationary building blocks give its values, its
//! gradients and its serialised form.

use gpstps::kernels::stationary::Profile;

/// Matérn-3/2 profile: `g(s) = (1 + sqrt3 r) exp(-sqrt3 r)` with `r = sqrt(s)`, and
/// `dg/ds = -3/2 exp(-sqrt3 r)` (finite at `r = 0`).
pub struct Matern32;

impl Profile for Matern32 {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let r = s.max(0.0).sqrt();
        let e = (-3f64.sqrt() * r).exp();
        ((1.0 + 3f64.sqrt() * r) * e, -1.5 * e)
    }
}

gpstps::kernels::impl_stationary_kernel! {
    /// Matérn-3/2 ARD kernel, `type = "matern32_ard"` in a config, with `variance` and
    /// `lengthscales` like every stationary kernel.
    pub struct Matern32Ard {
        name: "matern32_ard",
        profile: Matern32,
    }
}

gpstps::register!(Kernel Matern32Ard as "matern32_ard":
    "Matérn 3/2 with one lengthscale per input dimension (ARD), from the water-tank crate; settings: variance, lengthscales");
