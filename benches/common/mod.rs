//! Shared data and helpers of the benches.
#![allow(dead_code)]

use gpstps_kernels::{Kernel, SquaredExponentialArd};
use gpstps_policies::{SparseGp, WeightedData};
use ndarray::{Array1, Array2};

/// A small deterministic generator (the benches must not depend on a crate's stream).
pub struct Lcg(u64);

impl Lcg {
    pub fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6364136223846793005).wrapping_add(1))
    }
    /// Uniform in [0, 1).
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

/// `N` points in `[-2, 2]^D`, `y = sin(sum x) + noise`, weights in `[0.1, 3]`, `M`
/// pseudo-inputs on data points; SE-ARD kernel (variance 1, lengthscales 0.8), noise 0.1.
pub fn problem(n: usize, m: usize, d: usize, seed: u64) -> (SparseGp, WeightedData) {
    let mut rng = Lcg::new(seed);
    let x = Array2::from_shape_fn((n, d), |_| rng.uniform(-2.0, 2.0));
    let y = Array1::from_iter(
        x.rows()
            .into_iter()
            .map(|r| r.sum().sin() + 0.1 * rng.uniform(-1.0, 1.0)),
    );
    let w = Array1::from_shape_fn(n, |_| rng.uniform(0.1, 3.0));
    let z = Array2::from_shape_fn((m, d), |_| rng.uniform(-2.0, 2.0));
    let kernel: Box<dyn Kernel> = Box::new(SquaredExponentialArd::new(1.0, vec![0.8; d]).unwrap());
    let gp = SparseGp::new(kernel, z, 0.1, 0.0, 0.0, 1e-6).unwrap();
    (gp, WeightedData::new(x, y, w).unwrap())
}

/// A rayon pool of `threads` workers.
pub fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

/// Floating-point operations of one bound-plus-gradient evaluation, counting the
/// `O(N M^2)` parts only: the triangular solve for `A` (`N M^2`), `A A^T` (lower half,
/// `N M^2`) and `G K_mn` (`2 N M^2`).
pub fn bound_grad_flops(n: usize, m: usize) -> f64 {
    4.0 * n as f64 * (m * m) as f64
}
