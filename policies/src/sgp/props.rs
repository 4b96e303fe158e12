//! Property tests of the weighted sparse GP over random problems (proptest): the bound never
//! exceeds the exact weighted log marginal likelihood, the bound and the predictions do not
//! depend on the order of the data, and the bound and its gradient stay finite (or fail with a
//! clear factorisation error) at extreme but valid hyperparameters.

use super::bound::LN_2PI;
use super::tests::{naive_logdet, naive_solve, Lcg};
use super::*;
use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};
use proptest::prelude::*;

/// A random problem: sizes, kernel family and scales, noise and a data seed.
#[derive(Debug, Clone)]
struct Problem {
    n: usize,
    m: usize,
    d: usize,
    matern: bool,
    log_variance: f64,
    log_lengthscale: f64,
    log_noise: f64,
    seed: u64,
}

fn problem(log_scale: f64, log_noise: (f64, f64)) -> impl Strategy<Value = Problem> {
    (
        2usize..24,
        1usize..7,
        1usize..4,
        any::<bool>(),
        -log_scale..log_scale,
        -log_scale..log_scale,
        log_noise.0..log_noise.1,
        any::<u64>(),
    )
        .prop_map(
            |(n, m, d, matern, log_variance, log_lengthscale, log_noise, seed)| Problem {
                n,
                m,
                d,
                matern,
                log_variance,
                log_lengthscale,
                log_noise,
                seed,
            },
        )
}

fn build(p: &Problem) -> (SparseGp, WeightedData) {
    let mut rng = Lcg::new(p.seed);
    let x = rng.matrix(p.n, p.d, -2.0, 2.0);
    let y = rng.vector(p.n, -1.5, 2.5);
    let w = rng.vector(p.n, 0.05, 4.0);
    let z = rng.matrix(p.m, p.d, -2.0, 2.0);
    let variance = p.log_variance.exp();
    let lengthscales = vec![p.log_lengthscale.exp(); p.d];
    let kernel: Box<dyn Kernel> = if p.matern {
        Box::new(Matern52Ard::new(variance, lengthscales).unwrap())
    } else {
        Box::new(SquaredExponentialArd::new(variance, lengthscales).unwrap())
    };
    let gp = SparseGp::new(kernel, z, p.log_noise.exp(), 0.0, 0.3, 1e-8).unwrap();
    (gp, WeightedData::new(x, y, w).unwrap())
}

/// `log N(y | m, K_nn + sigma^2 W^-1) + 1/2 sum log w`: what the bound approximates from below.
fn exact_weighted_log_likelihood(gp: &SparseGp, data: &WeightedData) -> f64 {
    let n = data.len();
    let mut c = gp.kernel().matrix(data.x(), data.x()).unwrap();
    for i in 0..n {
        c[[i, i]] += gp.noise_variance() / data.w()[i];
    }
    let r = data
        .y()
        .mapv(|y| y - gp.mean())
        .insert_axis(ndarray::Axis(1));
    let quad = r.t().dot(&naive_solve(&c, &r))[[0, 0]];
    let logw: f64 = data.w().iter().map(|w| w.ln()).sum();
    -0.5 * n as f64 * LN_2PI - 0.5 * naive_logdet(&c) - 0.5 * quad + 0.5 * logw
}

fn permuted(data: &WeightedData, order: &[usize]) -> WeightedData {
    let x = data.x().select(ndarray::Axis(0), order);
    let y = data.y().select(ndarray::Axis(0), order);
    let w = data.w().select(ndarray::Axis(0), order);
    WeightedData::new(x, y, w).unwrap()
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * (1.0 + a.abs().max(b.abs()))
}

proptest! {
    // A fixed seed: CI sees the same cases every run (a new seed is a code change), and no
    // failure file is written into the source tree.
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x6770_7374_7073),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Titsias' inequality, with the weights as per-point noise: the collapsed bound is a
    /// lower bound of the exact weighted marginal likelihood.
    #[test]
    fn bound_never_exceeds_exact_log_likelihood(p in problem(1.5, (-3.0, 1.0))) {
        let (gp, data) = build(&p);
        let bound = gp.bound(&data).unwrap();
        let exact = exact_weighted_log_likelihood(&gp, &data);
        prop_assert!(bound <= exact + 1e-8 * (1.0 + exact.abs()),
            "bound {bound} > exact {exact} for {p:?}");
    }

    /// The bound, its gradient and the predictions are sums over data points: reordering the
    /// data moves them by rounding only.
    #[test]
    fn bound_and_predictions_invariant_to_data_order(
        p in problem(1.5, (-3.0, 1.0)),
        keys in proptest::collection::vec(any::<u32>(), 24),
    ) {
        let (gp, data) = build(&p);
        let mut order: Vec<usize> = (0..data.len()).collect();
        order.sort_by_key(|&i| (keys[i], i));
        let shuffled = permuted(&data, &order);

        let (b0, g0) = gp.bound_and_grad(&data).unwrap();
        let (b1, g1) = gp.bound_and_grad(&shuffled).unwrap();
        prop_assert!(close(b0, b1, 1e-9), "bound {b0} vs {b1}");
        let (g0, g1) = (gp.packed_gradient(&g0), gp.packed_gradient(&g1));
        // Pseudo-inputs close together (M up to 6 on a line) make K_mm ill-conditioned,
        // which amplifies the rounding of a reordered sum in the pseudo-input gradient: the
        // tolerance is relative to the largest entry and allows for a condition number of
        // about 1e10.
        let scale = g0.iter().fold(1.0f64, |s, g| s.max(g.abs()));
        for (a, b) in g0.iter().zip(&g1) {
            prop_assert!((a - b).abs() <= 1e-5 * scale, "gradient {a} vs {b}");
        }

        let mut rng = Lcg::new(p.seed ^ 0x5eed);
        let xs = rng.matrix(5, p.d, -2.5, 2.5);
        let q0 = gp.posterior(&data).unwrap().predict(xs.view()).unwrap();
        let q1 = gp.posterior(&shuffled).unwrap().predict(xs.view()).unwrap();
        for i in 0..xs.nrows() {
            prop_assert!(close(q0.mean[i], q1.mean[i], 1e-8), "mean {} vs {}", q0.mean[i], q1.mean[i]);
            prop_assert!(close(q0.var_f[i], q1.var_f[i], 1e-8), "var {} vs {}", q0.var_f[i], q1.var_f[i]);
        }
    }

    /// Lengthscales and variances over six orders of magnitude, noise from 1e-6 to 1e3: the
    /// bound and every gradient entry are finite, or the factorisation fails with its own error
    /// (never a NaN passed on to the optimiser).
    #[test]
    fn extreme_hyperparameters_give_finite_bound_and_gradient(p in problem(7.0, (-13.8, 6.9))) {
        let (gp, data) = build(&p);
        match gp.bound_and_grad(&data) {
            Ok((bound, grad)) => {
                prop_assert!(bound.is_finite(), "bound {bound} for {p:?}");
                let g = gp.packed_gradient(&grad);
                prop_assert!(g.iter().all(|v| v.is_finite()), "gradient {g:?} for {p:?}");
            }
            Err(e) => prop_assert!(
                matches!(e, GpError::NotPositiveDefinite { .. }),
                "unexpected error {e} for {p:?}"
            ),
        }
    }
}
