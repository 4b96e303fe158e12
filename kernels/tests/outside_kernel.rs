//! Kernels defined outside the kernels crate through its public API only (an integration test
//! is compiled as a crate of its own): a Matérn-3/2 kernel from its profile and one macro
//! call, checked by the public kernel checker; the shipped kernels pass the same checker, and
//! the checker finds each of three seeded defects.

use gpstps_kernels::check::{check_kernel, points, KernelCheckOptions, KernelCheckReport};
use gpstps_kernels::stationary::Profile;
use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};

// The library's own dependencies are visible to this test crate; these empty modules shadow
// them, so the macro is shown to need none of them at the call site.
#[allow(dead_code)]
mod typetag {}
#[allow(dead_code)]
mod serde {}
#[allow(dead_code)]
mod ndarray {}

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Matérn-3/2: `g(s) = (1 + sqrt3 r) exp(-sqrt3 r)`, `r = sqrt(s)`.
pub struct Matern32;

impl Profile for Matern32 {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let r = s.max(0.0).sqrt();
        let e = (-SQRT3 * r).exp();
        // dg/ds = dg/dr / (2 r) = -3/2 exp(-sqrt3 r), finite at r = 0.
        ((1.0 + SQRT3 * r) * e, -1.5 * e)
    }
}

gpstps_kernels::impl_stationary_kernel! {
    /// Matérn-3/2 ARD kernel (`type = "matern32_ard"`).
    pub struct Matern32Ard {
        name: "matern32_ard",
        profile: Matern32,
    }
}

fn check(k: &dyn Kernel, seed: u64) -> KernelCheckReport {
    check_kernel(
        k,
        &KernelCheckOptions {
            seed,
            ..Default::default()
        },
    )
}

#[test]
fn matern32_from_outside_passes_the_checker() {
    for (v, ls) in [
        (1.0, vec![1.0]),
        (0.7, vec![0.5, 2.0]),
        (2.5, vec![0.3, 1.1, 4.0]),
    ] {
        let k = Matern32Ard::new(v, ls).unwrap();
        for seed in 1..=3 {
            let report = check(&k, seed);
            assert!(report.is_ok(), "{report}");
        }
    }
}

#[test]
fn matern32_values_and_config() {
    let k = Matern32Ard::new(0.8, vec![1.5, 0.3]).unwrap();
    let x1 = points(3, 2, 3, 1.5);
    let x2 = points(4, 2, 4, 1.5);
    let m = k.matrix(x1.view(), x2.view()).unwrap();
    for i in 0..3 {
        for j in 0..4 {
            let r = (((x1[[i, 0]] - x2[[j, 0]]) / 1.5).powi(2)
                + ((x1[[i, 1]] - x2[[j, 1]]) / 0.3).powi(2))
            .sqrt();
            let want = 0.8 * (1.0 + 3f64.sqrt() * r) * (-(3f64.sqrt()) * r).exp();
            assert!((m[[i, j]] - want).abs() < 1e-14, "{} vs {want}", m[[i, j]]);
        }
    }
    // A config names it like any registered kernel, and it saves as the stationary kernels do.
    let json = r#"{"type": "matern32_ard", "variance": 2.0, "lengthscales": [0.5]}"#;
    let mut k: Box<dyn Kernel> = serde_json::from_str(json).unwrap();
    k.resize(3).unwrap();
    assert_eq!(k.lengthscales(), &[0.5, 0.5, 0.5]);
    assert_eq!(
        serde_json::to_string(&k).unwrap(),
        r#"{"type":"matern32_ard","variance":2.0,"lengthscales":[0.5,0.5,0.5]}"#
    );
    let bad = r#"{"type": "matern32_ard", "variance": -1.0, "lengthscales": [0.5]}"#;
    let err = serde_json::from_str::<Box<dyn Kernel>>(bad).unwrap_err();
    assert!(err.to_string().contains("variance"), "{err}");
}

#[test]
fn shipped_kernels_pass_the_checker() {
    let kernels: Vec<Box<dyn Kernel>> = vec![
        Box::new(SquaredExponentialArd::new(1.3, vec![0.7, 1.9]).unwrap()),
        Box::new(SquaredExponentialArd::new(0.9, vec![0.4, 1.1, 2.5]).unwrap()),
        Box::new(SquaredExponentialArd::new(5.0, vec![1.0]).unwrap()),
        Box::new(Matern52Ard::new(1.1, vec![0.9, 1.4]).unwrap()),
        Box::new(Matern52Ard::new(2.2, vec![0.5, 3.0]).unwrap()),
        Box::new(Matern52Ard::new(0.3, vec![0.3, 1.0, 2.0]).unwrap()),
    ];
    for k in &kernels {
        for seed in 1..=3 {
            let report = check(k.as_ref(), seed);
            assert!(report.is_ok(), "{report}");
        }
    }
}

/// SE with a wrong `dg/ds` (-1/4 g instead of -1/2 g): the lengthscale and input gradients are
/// off by a factor of 2, the variance gradient and the values are right.
pub struct HalfSlopeSe;

impl Profile for HalfSlopeSe {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let e = (-0.5 * s).exp();
        (e, -0.25 * e)
    }
}

gpstps_kernels::impl_stationary_kernel! {
    /// Broken on purpose.
    pub struct HalfSlopeSeArd {
        name: "broken_half_slope_se",
        profile: HalfSlopeSe,
    }
}

/// `g(s) = 1 - s/4`: the right derivative, but not positive definite.
pub struct Cone;

impl Profile for Cone {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        (1.0 - 0.25 * s, -0.25)
    }
}

gpstps_kernels::impl_stationary_kernel! {
    /// Broken on purpose.
    pub struct ConeArd {
        name: "broken_cone",
        profile: Cone,
    }
}

/// `g(s) = 2 exp(-s/2)`: not normalised, so the diagonal (computed as `v`) is not `K(x, x)`'s.
pub struct Unnormalised;

impl Profile for Unnormalised {
    fn value_and_deriv(s: f64) -> (f64, f64) {
        let e = (-0.5 * s).exp();
        (2.0 * e, -e)
    }
}

gpstps_kernels::impl_stationary_kernel! {
    /// Broken on purpose.
    pub struct UnnormalisedArd {
        name: "broken_unnormalised",
        profile: Unnormalised,
    }
}

fn failed(report: &KernelCheckReport) -> Vec<&str> {
    report.failures().iter().map(|c| c.name.as_str()).collect()
}

#[test]
fn a_wrong_lengthscale_gradient_is_found() {
    let k = HalfSlopeSeArd::new(1.3, vec![0.7, 1.9]).unwrap();
    let report = check(&k, 1);
    eprintln!("{report}");
    assert!(!report.is_ok());
    assert_eq!(failed(&report), ["param_vjp", "input_vjp"], "{report}");
    let detail = &report.get("param_vjp").unwrap().detail;
    assert!(
        detail.contains("log_lengthscales[0]") && detail.contains("log_lengthscales[1]"),
        "{detail}"
    );
    assert!(!detail.contains("log_variance"), "{detail}");
    assert!(report.to_string().contains("FAIL param_vjp"), "{report}");
}

#[test]
fn a_kernel_that_is_not_positive_definite_is_found() {
    let k = ConeArd::new(1.0, vec![0.5, 0.5]).unwrap();
    let report = check(&k, 1);
    eprintln!("{report}");
    assert_eq!(failed(&report), ["positive semi-definite"], "{report}");
}

#[test]
fn an_unnormalised_profile_is_found() {
    let k = UnnormalisedArd::new(1.0, vec![0.8]).unwrap();
    let report = check(&k, 1);
    eprintln!("{report}");
    assert_eq!(failed(&report), ["diag"], "{report}");
}
