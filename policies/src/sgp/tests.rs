//! Tests of the weighted sparse GP against dense O(N^3) computations written independently
//! (naive Cholesky, no faer), finite differences and the GPflow SGPR formula.

use super::bound::LN_2PI;
use super::*;
use crate::linalg::{symmetrise, Cholesky};
use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};
use ndarray::{Array1, Array2};

// ----- deterministic random numbers -----

pub(crate) struct Lcg(u64);

impl Lcg {
    pub(crate) fn new(seed: u64) -> Self {
        Self(seed.wrapping_mul(6364136223846793005).wrapping_add(1))
    }
    /// Uniform in [0, 1).
    pub(crate) fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub(crate) fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
    pub(crate) fn matrix(&mut self, n: usize, d: usize, lo: f64, hi: f64) -> Array2<f64> {
        Array2::from_shape_fn((n, d), |_| self.uniform(lo, hi))
    }
    pub(crate) fn vector(&mut self, n: usize, lo: f64, hi: f64) -> Array1<f64> {
        Array1::from_shape_fn(n, |_| self.uniform(lo, hi))
    }
}

// ----- naive dense linear algebra -----

pub(crate) fn naive_chol(a: &Array2<f64>) -> Array2<f64> {
    let n = a.nrows();
    let mut l = Array2::<f64>::zeros((n, n));
    for j in 0..n {
        let mut s = a[[j, j]];
        for k in 0..j {
            s -= l[[j, k]] * l[[j, k]];
        }
        assert!(s > 0.0, "dense reference: not positive definite");
        l[[j, j]] = s.sqrt();
        for i in j + 1..n {
            let mut t = a[[i, j]];
            for k in 0..j {
                t -= l[[i, k]] * l[[j, k]];
            }
            l[[i, j]] = t / l[[j, j]];
        }
    }
    l
}

/// Solves `A x = b` for SPD `A` (columns of `b`).
pub(crate) fn naive_solve(a: &Array2<f64>, b: &Array2<f64>) -> Array2<f64> {
    let l = naive_chol(a);
    let n = a.nrows();
    let mut x = b.clone();
    for c in 0..b.ncols() {
        for i in 0..n {
            let mut s = x[[i, c]];
            for k in 0..i {
                s -= l[[i, k]] * x[[k, c]];
            }
            x[[i, c]] = s / l[[i, i]];
        }
        for i in (0..n).rev() {
            let mut s = x[[i, c]];
            for k in i + 1..n {
                s -= l[[k, i]] * x[[k, c]];
            }
            x[[i, c]] = s / l[[i, i]];
        }
    }
    x
}

pub(crate) fn naive_logdet(a: &Array2<f64>) -> f64 {
    let l = naive_chol(a);
    2.0 * (0..a.nrows()).map(|i| l[[i, i]].ln()).sum::<f64>()
}

fn col(v: &Array1<f64>) -> Array2<f64> {
    v.clone().insert_axis(ndarray::Axis(1))
}

/// The weighted objective built densely: `Q_nn + sigma^2 W^-1` explicitly, log-det and solve by
/// a naive Cholesky, the trace term explicitly.
pub(crate) fn dense_bound(gp: &SparseGp, data: &WeightedData) -> f64 {
    let k = gp.kernel();
    let z = gp.inducing();
    let x = data.x();
    let n = data.len();
    let mut kmm = k.matrix(z, z).unwrap();
    for i in 0..kmm.nrows() {
        kmm[[i, i]] += gp.jitter();
    }
    let knm = k.matrix(x, z).unwrap();
    let knn = k.matrix(x, x).unwrap();
    let q = knm.dot(&naive_solve(&kmm, &knm.t().to_owned()));
    let s2 = gp.noise_variance();
    let mut c = q.clone();
    for i in 0..n {
        c[[i, i]] += s2 / data.w()[i];
    }
    let r = data.y().mapv(|y| y - gp.mean());
    let quad = (col(&r).t().dot(&naive_solve(&c, &col(&r))))[[0, 0]];
    let log_n =
        -0.5 * n as f64 * (2.0 * std::f64::consts::PI).ln() - 0.5 * naive_logdet(&c) - 0.5 * quad;
    let trace: f64 = (0..n)
        .map(|i| data.w()[i] * (knn[[i, i]] - q[[i, i]]))
        .sum::<f64>()
        / (2.0 * s2);
    let logw: f64 = data.w().iter().map(|w| w.ln()).sum::<f64>() / 2.0;
    log_n - trace + logw
}

/// GPflow's SGPR `elbo` (unit weights), transcribed with naive dense operations.
fn gpflow_sgpr_elbo(gp: &SparseGp, x: &Array2<f64>, y: &Array1<f64>) -> f64 {
    let k = gp.kernel();
    let z = gp.inducing();
    let n = x.nrows() as f64;
    let m = z.nrows();
    let sigma2 = gp.noise_variance();
    let sigma = sigma2.sqrt();
    let mut kuu = k.matrix(z, z).unwrap();
    for i in 0..m {
        kuu[[i, i]] += gp.jitter();
    }
    let kuf = k.matrix(z, x.view()).unwrap();
    let kdiag = k.diag(x.view()).unwrap();
    let err = y.mapv(|v| v - gp.mean());
    let l = naive_chol(&kuu);
    // A = L^-1 Kuf / sigma by forward substitution.
    let mut a = kuf.clone();
    for c in 0..a.ncols() {
        for i in 0..m {
            let mut s = a[[i, c]];
            for j in 0..i {
                s -= l[[i, j]] * a[[j, c]];
            }
            a[[i, c]] = s / l[[i, i]];
        }
    }
    a /= sigma;
    let aat = a.dot(&a.t());
    let b = &aat + &Array2::<f64>::eye(m);
    let lb = naive_chol(&b);
    let aerr = a.dot(&err);
    let mut cvec = aerr.clone();
    for i in 0..m {
        let mut s = cvec[i];
        for j in 0..i {
            s -= lb[[i, j]] * cvec[j];
        }
        cvec[i] = s / lb[[i, i]];
    }
    let cvec = cvec / sigma;
    let mut bound = -0.5 * n * (2.0 * std::f64::consts::PI).ln();
    bound -= (0..m).map(|i| lb[[i, i]].ln()).sum::<f64>();
    bound -= 0.5 * n * sigma2.ln();
    bound -= 0.5 * err.dot(&err) / sigma2;
    bound += 0.5 * cvec.dot(&cvec);
    bound -= 0.5 * kdiag.sum() / sigma2;
    bound += 0.5 * aat.diag().sum();
    bound
}

/// Exact weighted GP regression (noise sigma^2 / w_i) at `xs`: (mean, latent variance).
fn exact_weighted_gp(
    gp: &SparseGp,
    data: &WeightedData,
    xs: &Array2<f64>,
) -> (Array1<f64>, Array1<f64>) {
    let k = gp.kernel();
    let x = data.x();
    let mut c = k.matrix(x, x).unwrap();
    for i in 0..data.len() {
        c[[i, i]] += gp.noise_variance() / data.w()[i];
    }
    let ksn = k.matrix(xs.view(), x).unwrap();
    let r = data.y().mapv(|y| y - gp.mean());
    let mean = ksn.dot(&naive_solve(&c, &col(&r)).column(0)) + gp.mean();
    let sol = naive_solve(&c, &ksn.t().to_owned());
    let kss = k.diag(xs.view()).unwrap();
    let var = Array1::from_iter((0..xs.nrows()).map(|i| kss[i] - ksn.row(i).dot(&sol.column(i))));
    (mean, var)
}

// ----- fixtures -----

fn se(d: usize) -> Box<dyn Kernel> {
    Box::new(
        SquaredExponentialArd::new(1.3, (0..d).map(|i| 0.7 + 0.4 * i as f64).collect()).unwrap(),
    )
}

fn matern(d: usize) -> Box<dyn Kernel> {
    Box::new(Matern52Ard::new(0.9, (0..d).map(|i| 1.1 - 0.3 * i as f64).collect()).unwrap())
}

/// N = 7, M = 3, D = 2, random positive weights, nonzero mean.
fn small_problem(kernel: Box<dyn Kernel>, seed: u64) -> (SparseGp, WeightedData) {
    let mut rng = Lcg::new(seed);
    let x = rng.matrix(7, 2, -2.0, 2.0);
    let y = rng.vector(7, -1.0, 2.0);
    let w = rng.vector(7, 0.2, 3.0);
    let z = rng.matrix(3, 2, -1.5, 1.5);
    let gp = SparseGp::new(kernel, z, 0.35, 0.0, 0.4, 1e-8).unwrap();
    (gp, WeightedData::new(x, y, w).unwrap())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

// ----- (a) bound equals the dense weighted objective -----

#[test]
fn bound_equals_dense_weighted_objective() {
    for (name, mk) in [
        ("se", se as fn(usize) -> Box<dyn Kernel>),
        ("matern", matern),
    ] {
        for seed in 1..6 {
            let (gp, data) = small_problem(mk(2), seed);
            let sparse = gp.bound(&data).unwrap();
            let dense = dense_bound(&gp, &data);
            assert!(
                rel(sparse, dense) < 1e-8,
                "{name} seed {seed}: sparse {sparse}, dense {dense}"
            );
            // Same value from bound_and_grad and with a reused workspace.
            let mut ws = Workspace::new();
            let (v2, _) = gp.bound_and_grad_with(&data, &mut ws).unwrap();
            let v3 = gp.bound_with(&data, &mut ws).unwrap();
            assert_eq!(v2, sparse);
            assert_eq!(v3, sparse);
        }
    }
}

#[test]
fn bound_with_noise_floor_uses_total_noise() {
    let (mut gp, data) = small_problem(se(2), 9);
    gp.set_noise_floor(0.1).unwrap();
    gp.set_noise_variance(0.25).unwrap();
    assert!((gp.noise_variance() - 0.25).abs() < 1e-15);
    assert!((gp.log_noise() - 0.15f64.ln()).abs() < 1e-14);
    assert!(rel(gp.bound(&data).unwrap(), dense_bound(&gp, &data)) < 1e-8);
}

// ----- (b) gradients against central finite differences -----

fn check_gradient(gp0: &SparseGp, data: &WeightedData, label: &str) {
    let mut gp = gp0.clone();
    gp.set_optimise_mean(true);
    let (_, grad) = gp.bound_and_grad(data).unwrap();
    let g = gp.packed_gradient(&grad);
    let p0 = gp.packed_params();
    let names = gp.packed_names();
    assert_eq!(g.len(), p0.len());
    let h = 1e-5;
    let mut fd = vec![0.0; p0.len()];
    for i in 0..p0.len() {
        let mut gpp = gp.clone();
        let mut p = p0.clone();
        p[i] += h;
        gpp.set_packed_params(&p).unwrap();
        let fp = gpp.bound(data).unwrap();
        p[i] -= 2.0 * h;
        gpp.set_packed_params(&p).unwrap();
        let fm = gpp.bound(data).unwrap();
        fd[i] = (fp - fm) / (2.0 * h);
    }
    let norm = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
    for i in 0..p0.len() {
        let scale = fd[i].abs().max(1e-3 * norm);
        let err = (g[i] - fd[i]).abs() / scale;
        assert!(
            err < 1e-5,
            "{label}: d/d{} analytic {} fd {} (rel {err})",
            names[i],
            g[i],
            fd[i]
        );
    }
    // Raw noise variance derivative, and its relation to the log-noise one.
    let s2 = gp.noise_variance();
    let hs = 1e-6 * s2;
    let mut gpp = gp.clone();
    gpp.set_noise_variance(s2 + hs).unwrap();
    let fp = gpp.bound(data).unwrap();
    gpp.set_noise_variance(s2 - hs).unwrap();
    let fm = gpp.bound(data).unwrap();
    let fd_s2 = (fp - fm) / (2.0 * hs);
    assert!(
        rel(grad.noise_variance, fd_s2) < 1e-5,
        "{label}: dF/dsigma2 {} vs {fd_s2}",
        grad.noise_variance
    );
    assert!(rel(grad.log_noise, grad.noise_variance * gp.log_noise().exp()) < 1e-12);
    assert!(rel(grad.mean, fd[p0.len() - 1]) < 1e-5);
    // Without the mean flag the packed gradient drops the mean.
    let mut gq = gp.clone();
    gq.set_optimise_mean(false);
    assert_eq!(gq.packed_gradient(&grad).len(), g.len() - 1);
}

#[test]
fn gradients_match_finite_differences_se() {
    for seed in 1..4 {
        let (gp, data) = small_problem(se(2), seed);
        check_gradient(&gp, &data, &format!("se seed {seed}"));
    }
}

#[test]
fn gradients_match_finite_differences_matern() {
    for seed in 1..4 {
        let (gp, data) = small_problem(matern(2), seed);
        check_gradient(&gp, &data, &format!("matern seed {seed}"));
    }
}

#[test]
fn gradients_match_finite_differences_with_noise_floor() {
    let (mut gp, data) = small_problem(matern(2), 7);
    gp.set_noise_floor(0.05).unwrap();
    check_gradient(&gp, &data, "matern floor");
    let (mut gp, data) = small_problem(se(2), 8);
    gp.set_noise_floor(0.2).unwrap();
    check_gradient(&gp, &data, "se floor");
}

// ----- (c) M = N, Z = X: exact weighted GP regression -----

#[test]
fn sparse_equals_exact_weighted_gp_when_z_is_x() {
    for (name, mk) in [
        ("se", se as fn(usize) -> Box<dyn Kernel>),
        ("matern", matern),
    ] {
        let mut rng = Lcg::new(42);
        let x = Array2::from_shape_fn((6, 2), |(i, j)| {
            -2.0 + 0.8 * i as f64 + 0.3 * j as f64 + 0.1 * rng.next()
        });
        let y = rng.vector(6, -1.0, 1.0);
        let w = rng.vector(6, 0.3, 2.5);
        let data = WeightedData::new(x.clone(), y, w).unwrap();
        let gp = SparseGp::new(mk(2), x.clone(), 0.2, 0.0, -0.3, 1e-12).unwrap();
        let post = gp.posterior(&data).unwrap();
        let xs = rng.matrix(5, 2, -2.5, 2.5);
        let pred = post.predict(xs.view()).unwrap();
        let (mean, var) = exact_weighted_gp(&gp, &data, &xs);
        for i in 0..5 {
            assert!((pred.mean[i] - mean[i]).abs() < 1e-6, "{name} mean {i}");
            assert!((pred.var_f[i] - var[i]).abs() < 1e-6, "{name} var {i}");
            let (pm, pv) = post.predict_point(xs.row(i).as_slice().unwrap()).unwrap();
            assert!((pm - pred.mean[i]).abs() < 1e-12);
            assert!((pv - pred.var_f[i]).abs() < 1e-12);
            let pm2 = post
                .predict_mean_point(xs.row(i).as_slice().unwrap())
                .unwrap();
            assert!((pm2 - pm).abs() < 1e-12);
        }
        // The bound is then the exact weighted log marginal likelihood (+ 1/2 sum log w).
        let mut c = gp.kernel().matrix(x.view(), x.view()).unwrap();
        for i in 0..6 {
            c[[i, i]] += gp.noise_variance() / data.w()[i];
        }
        let r = data.y().mapv(|v| v + 0.3);
        let quad = r.dot(&naive_solve(&c, &col(&r)).column(0));
        let lml = -3.0 * (2.0 * std::f64::consts::PI).ln() - 0.5 * naive_logdet(&c) - 0.5 * quad
            + 0.5 * data.w().iter().map(|w| w.ln()).sum::<f64>();
        assert!((gp.bound(&data).unwrap() - lml).abs() < 1e-6, "{name} lml");
        // q(u) at Z = X is the exact posterior of f(X): mean and covariance.
        let (fmean, fvar) = exact_weighted_gp(&gp, &data, &x);
        let qm = post.q_mean();
        let qc = post.q_cov();
        for i in 0..6 {
            assert!((qm[i] - fmean[i]).abs() < 1e-6, "{name} q mean");
            assert!((qc[[i, i]] - fvar[i]).abs() < 1e-6, "{name} q var");
        }
    }
}

// ----- (d) unit weights: GPflow's SGPR ELBO -----

#[test]
fn unit_weights_equal_gpflow_sgpr_elbo() {
    for (name, mk) in [
        ("se", se as fn(usize) -> Box<dyn Kernel>),
        ("matern", matern),
    ] {
        let mut rng = Lcg::new(5);
        let x = rng.matrix(9, 2, -2.0, 2.0);
        let y = rng.vector(9, -1.0, 1.0);
        let z = rng.matrix(4, 2, -1.0, 1.0);
        let gp = SparseGp::new(mk(2), z, 0.1, 0.0, 0.25, 1e-6).unwrap();
        let data = WeightedData::unweighted(x.clone(), y.clone()).unwrap();
        let ours = gp.bound(&data).unwrap();
        let gpflow = gpflow_sgpr_elbo(&gp, &x, &y);
        assert!(rel(ours, gpflow) < 1e-10, "{name}: {ours} vs {gpflow}");
        assert!(rel(ours, dense_bound(&gp, &data)) < 1e-8);
    }
}

// ----- (e) bad inputs are typed errors -----

#[test]
fn bad_inputs_are_typed_errors() {
    let x = Array2::zeros((3, 2));
    let y = Array1::zeros(3);
    assert!(matches!(
        WeightedData::new(x.clone(), Array1::zeros(2), Array1::ones(3)),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(matches!(
        WeightedData::new(x.clone(), y.clone(), Array1::ones(4)),
        Err(GpError::ShapeMismatch { .. })
    ));
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        let w = Array1::from(vec![1.0, bad, 1.0]);
        match WeightedData::new(x.clone(), y.clone(), w) {
            Err(GpError::InvalidWeight { index: 1, .. }) => {}
            other => panic!("weight {bad}: {other:?}"),
        }
    }
    let mut xn = x.clone();
    xn[[2, 1]] = f64::NAN;
    assert!(matches!(
        WeightedData::new(xn, y.clone(), Array1::ones(3)),
        Err(GpError::NonFinite { ref field, index: 2 }) if field == "X"
    ));
    let mut yn = y.clone();
    yn[0] = f64::INFINITY;
    assert!(matches!(
        WeightedData::new(x.clone(), yn, Array1::ones(3)),
        Err(GpError::NonFinite { index: 0, .. })
    ));

    let z = Array2::from_shape_vec((2, 2), vec![0.0, 0.0, 1.0, 1.0]).unwrap();
    assert!(matches!(
        SparseGp::new(se(2), z.clone(), -1.0, 0.0, 0.0, 1e-6),
        Err(GpError::InvalidValue { .. })
    ));
    assert!(matches!(
        SparseGp::new(se(2), z.clone(), 0.1, 0.2, 0.0, 1e-6),
        Err(GpError::InvalidValue { .. })
    ));
    assert!(SparseGp::new(se(2), z.clone(), 0.1, -0.1, 0.0, 1e-6).is_err());
    assert!(SparseGp::new(se(2), z.clone(), 0.1, 0.0, f64::NAN, 1e-6).is_err());
    assert!(SparseGp::new(se(2), z.clone(), 0.1, 0.0, 0.0, -1e-6).is_err());
    assert!(matches!(
        SparseGp::new(se(2), Array2::zeros((0, 2)), 0.1, 0.0, 0.0, 1e-6),
        Err(GpError::NoInducingPoints)
    ));
    assert!(matches!(
        SparseGp::new(se(3), z.clone(), 0.1, 0.0, 0.0, 1e-6),
        Err(GpError::Kernel(_))
    ));
    let mut zn = z.clone();
    zn[[1, 0]] = f64::NAN;
    assert!(matches!(
        SparseGp::new(se(2), zn, 0.1, 0.0, 0.0, 1e-6),
        Err(GpError::NonFinite { .. })
    ));
    // A single lengthscale is broadcast to the pseudo-inputs' dimension.
    let one: Box<dyn Kernel> = Box::new(SquaredExponentialArd::new(1.0, vec![0.5]).unwrap());
    let mut gp = SparseGp::new(one, z.clone(), 0.1, 0.0, 0.0, 1e-6).unwrap();
    assert_eq!(gp.kernel().lengthscales(), &[0.5, 0.5]);

    // Data of the wrong dimension.
    let d3 = WeightedData::unweighted(Array2::zeros((3, 3)), y.clone()).unwrap();
    assert!(matches!(gp.bound(&d3), Err(GpError::ShapeMismatch { .. })));
    assert!(gp.posterior(&d3).is_err());
    // Packed vectors.
    let p = gp.packed_params();
    assert!(matches!(
        gp.set_packed_params(&p[1..]),
        Err(GpError::ShapeMismatch { .. })
    ));
    let mut pn = p.clone();
    pn[0] = f64::NAN;
    assert!(gp.set_packed_params(&pn).is_err());
    let mut pb = p.clone();
    pb[gp.packed_log_noise_index()] = 1e4;
    assert!(gp.set_packed_params(&pb).is_err());
    assert_eq!(
        gp.packed_params(),
        p,
        "failed set leaves the model unchanged"
    );
    // Prediction with a wrong-length input.
    let data = WeightedData::unweighted(x, y).unwrap();
    let post = gp.posterior(&data).unwrap();
    assert!(matches!(
        post.predict_point(&[0.0]),
        Err(GpError::ShapeMismatch { .. })
    ));
    assert!(post.predict(Array2::zeros((2, 3)).view()).is_err());
    assert!(gp.set_inducing(Array2::zeros((2, 3))).is_err());
    assert!(gp.set_mean(f64::NAN).is_err());
    assert!(gp.set_jitter(f64::NAN).is_err());
    assert!(gp.set_log_noise(f64::INFINITY).is_err());
}

// ----- (f) jitter escalation -----

#[test]
fn jitter_escalates_on_duplicated_pseudo_inputs() {
    let mut rng = Lcg::new(3);
    let x = rng.matrix(8, 2, -1.0, 1.0);
    let y = rng.vector(8, -1.0, 1.0);
    let data = WeightedData::unweighted(x, y).unwrap();
    // Rows 0 and 1 identical, unit variance: K_mm has an exactly zero pivot without jitter.
    let z = Array2::from_shape_vec((3, 2), vec![0.2, 0.3, 0.2, 0.3, -0.5, 0.4]).unwrap();
    let k: Box<dyn Kernel> = Box::new(SquaredExponentialArd::new(1.0, vec![1.0, 1.0]).unwrap());
    let gp = SparseGp::new(k, z, 0.1, 0.0, 0.0, 0.0).unwrap();
    let (v, g) = gp.bound_and_grad(&data).unwrap();
    assert!(v.is_finite());
    assert!(g.jitter_used > 0.0, "jitter {}", g.jitter_used);
    assert!(g.inducing.iter().all(|v| v.is_finite()));
    let post = gp.posterior(&data).unwrap();
    assert_eq!(post.jitter(), g.jitter_used);
    // The bound is that of the jitter actually used.
    let mut gj = gp.clone();
    gj.set_jitter(g.jitter_used).unwrap();
    assert!((gj.bound(&data).unwrap() - v).abs() < 1e-9 * v.abs());
}

#[test]
fn not_positive_definite_error_propagates() {
    // A kernel matrix that no jitter up to 10^5 times the requested one can fix is reported
    // with a typed error (here forced through the linear-algebra layer with a NaN matrix).
    let a = Array2::from_elem((2, 2), f64::NAN);
    assert!(matches!(
        Cholesky::with_jitter(a.view(), 1e-6),
        Err(GpError::NotPositiveDefinite { .. })
    ));
}

// ----- misc -----

#[test]
fn empty_data_gives_prior() {
    let z = Array2::from_shape_vec((2, 1), vec![-1.0, 1.0]).unwrap();
    let gp = SparseGp::new(se(1), z, 0.1, 0.0, 0.5, 1e-8).unwrap();
    let data = WeightedData::unweighted(Array2::zeros((0, 1)), Array1::zeros(0)).unwrap();
    let (v, g) = gp.bound_and_grad(&data).unwrap();
    assert!(v.abs() < 1e-12);
    assert!(g.kernel.iter().all(|v| v.abs() < 1e-12));
    let post = gp.posterior(&data).unwrap();
    let (m, var) = post.predict_point(&[0.3]).unwrap();
    assert!((m - 0.5).abs() < 1e-12);
    assert!((var - 1.3).abs() < 1e-6);
}

#[test]
fn serde_round_trips() {
    let (mut gp, data) = small_problem(matern(2), 4);
    gp.set_noise_floor(0.01).unwrap();
    let json = serde_json::to_string(&gp).unwrap();
    let back: SparseGp = serde_json::from_str(&json).unwrap();
    assert_eq!(back.packed_params(), gp.packed_params());
    assert_eq!(back.bound(&data).unwrap(), gp.bound(&data).unwrap());
    let post = gp.posterior(&data).unwrap();
    let pj = serde_json::to_string(&post).unwrap();
    let pback: Posterior = serde_json::from_str(&pj).unwrap();
    let xq = [0.1, -0.2];
    assert_eq!(
        pback.predict_point(&xq).unwrap(),
        post.predict_point(&xq).unwrap()
    );
    let bad = json.replacen("\"mean\"", "\"meen\"", 1);
    assert!(serde_json::from_str::<SparseGp>(&bad).is_err());
}

#[test]
fn packed_parameters_round_trip() {
    let (mut gp, _) = small_problem(se(2), 2);
    gp.set_optimise_mean(true);
    let p = gp.packed_params();
    assert_eq!(p.len(), gp.n_packed());
    assert_eq!(gp.packed_names().len(), p.len());
    assert_eq!(gp.packed_names()[gp.packed_log_noise_index()], "log_noise");
    assert_eq!(gp.packed_mean_index(), Some(p.len() - 1));
    let q: Vec<f64> = p.iter().map(|v| v + 0.01).collect();
    gp.set_packed_params(&q).unwrap();
    let back = gp.packed_params();
    assert!(back.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-14));
    assert!((gp.mean() - q[q.len() - 1]).abs() < 1e-15);
}

// ----- (g) the blocked, parallel passes against the unblocked computation -----

/// The bound and gradient computed as before the blocked passes: whole-`N` matrices
/// (`K_mn`, `A`, `dF/dK_mn`), ndarray products, separate kernel VJPs for `K_mm`.
fn unblocked_bound_and_grad(gp: &SparseGp, data: &WeightedData) -> (f64, BoundGrad) {
    use ndarray::linalg::general_mat_mul;
    use ndarray::ShapeBuilder;
    let k = gp.kernel();
    let m = gp.num_inducing();
    let n = data.len();
    let z = gp.inducing();
    let x = data.x();
    let kmm = k.matrix(z, z).unwrap();
    let lk = Cholesky::with_jitter(kmm.view(), gp.jitter()).unwrap();
    let mut kmn = Array2::zeros((m, n).f());
    k.matrix_into(z, x, kmn.view_mut()).unwrap();
    let kdiag = k.diag(x).unwrap();
    let sigma2 = gp.noise_variance();
    let p = data.w().mapv(|w| w / sigma2);
    let r = data.y().mapv(|y| y - gp.mean());
    let sp = p.mapv(f64::sqrt);
    let mut a = kmn.clone();
    for (mut col, &v) in a.columns_mut().into_iter().zip(sp.iter()) {
        col *= v;
    }
    lk.solve_lower_in_place(a.view_mut()).unwrap();
    let aat = symmetrise(a.dot(&a.t()));
    let b = &aat + &Array2::<f64>::eye(m);
    let lb = Cholesky::new(b.view(), 0.0).unwrap();
    let mut c = a.dot(&(&sp * &r));
    lb.solve_lower_vec_in_place(c.view_mut()).unwrap();
    let nf = n as f64;
    let sum_log_p: f64 = p.iter().map(|p| p.ln()).sum();
    let sum_log_w: f64 = data.w().iter().map(|w| w.ln()).sum();
    let sum_prr: f64 = p.iter().zip(&r).map(|(p, r)| p * r * r).sum();
    let sum_pk: f64 = p.iter().zip(&kdiag).map(|(p, k)| p * k).sum();
    let value = -0.5 * nf * LN_2PI + 0.5 * sum_log_p - lb.half_log_det() - 0.5 * sum_prr
        + 0.5 * c.dot(&c)
        - 0.5 * sum_pk
        + 0.5 * aat.diag().sum()
        + 0.5 * sum_log_w;

    let mut beta = c.clone();
    lb.solve_upper_vec_in_place(beta.view_mut()).unwrap();
    lk.solve_upper_vec_in_place(beta.view_mut()).unwrap();
    let linv = lk.inverse_factor();
    let kinv = symmetrise(linv.t().dot(&linv));
    let mut xl = linv.clone();
    lb.solve_lower_in_place(xl.view_mut()).unwrap();
    let phiinv = symmetrise(xl.t().dot(&xl));
    let bbt = Array2::from_shape_fn((m, m), |(i, j)| beta[i] * beta[j]);
    let t = linv.t().dot(&aat).dot(&linv);
    let dk = symmetrise(0.5 * (&kinv - &phiinv - &bbt - &t));
    let g = &kinv - &phiinv - &bbt;
    let s = kmn.t().dot(&beta);
    let mut du = Array2::zeros((m, n).f());
    general_mat_mul(1.0, &g, &kmn, 0.0, &mut du);
    for (i, mut col) in du.columns_mut().into_iter().enumerate() {
        col *= p[i];
        col.scaled_add(p[i] * r[i], &beta);
    }
    let mut gk = k.param_vjp(z, x, du.view()).unwrap();
    let mut gz = k.input_vjp(z, x, du.view()).unwrap();
    let gkk = k.param_vjp(z, z, dk.view()).unwrap();
    let gkd = k.diag_param_vjp(x, p.mapv(|p| -0.5 * p).view()).unwrap();
    for ((a, b), c) in gk.iter_mut().zip(&gkk).zip(&gkd) {
        *a += b + c;
    }
    gz += &k.input_vjp(z, z, dk.view()).unwrap();
    gz += &k.input_vjp(z, z, dk.t()).unwrap();
    let resid = &r - &s;
    let sum_p_rs2: f64 = p.iter().zip(&resid).map(|(p, e)| p * e * e).sum();
    let lbinv = lb.inverse_factor();
    let tr_binv: f64 = lbinv.iter().map(|v| v * v).sum();
    let tr_aat = aat.diag().sum();
    let d_sigma2 = -0.5 / sigma2 * (nf - (m as f64 - tr_binv) - sum_p_rs2 - sum_pk + tr_aat);
    let d_mean: f64 = p.iter().zip(&resid).map(|(p, e)| p * e).sum();
    let grad = BoundGrad {
        kernel: gk,
        noise_variance: d_sigma2,
        log_noise: d_sigma2 * gp.log_noise().exp(),
        mean: d_mean,
        inducing: gz,
        jitter_used: lk.jitter(),
    };
    (value, grad)
}

/// A problem large enough for several blocks and chunks (`N` not a multiple of the block).
fn large_problem(
    kernel: Box<dyn Kernel>,
    n: usize,
    m: usize,
    d: usize,
    seed: u64,
) -> (SparseGp, WeightedData) {
    let mut rng = Lcg::new(seed);
    let x = rng.matrix(n, d, -2.0, 2.0);
    let y = Array1::from_iter(
        x.rows()
            .into_iter()
            .map(|r| r.iter().map(|v| v.sin()).sum::<f64>() + 0.1 * rng.uniform(-1.0, 1.0)),
    );
    let w = rng.vector(n, 0.05, 3.0);
    let z = rng.matrix(m, d, -1.8, 1.8);
    let gp = SparseGp::new(kernel, z, 0.3, 0.01, 0.2, 1e-6).unwrap();
    (gp, WeightedData::new(x, y, w).unwrap())
}

fn assert_grads_close(a: &BoundGrad, b: &BoundGrad, tol: f64, label: &str) {
    let close = |x: f64, y: f64, what: &str| {
        assert!(
            (x - y).abs() <= tol * y.abs().max(1.0),
            "{label}: {what}: {x} vs {y}"
        );
    };
    for (i, (x, y)) in a.kernel.iter().zip(&b.kernel).enumerate() {
        close(*x, *y, &format!("kernel[{i}]"));
    }
    close(a.noise_variance, b.noise_variance, "noise");
    close(a.mean, b.mean, "mean");
    let scale = b.inducing.iter().fold(1.0f64, |s, v| s.max(v.abs()));
    for (x, y) in a.inducing.iter().zip(b.inducing.iter()) {
        assert!((x - y).abs() <= tol * scale, "{label}: Z {x} vs {y}");
    }
    assert_eq!(a.jitter_used, b.jitter_used);
}

fn grad_vector(g: &BoundGrad) -> Vec<f64> {
    let mut v = g.kernel.clone();
    v.push(g.noise_variance);
    v.push(g.mean);
    v.extend(g.inducing.iter().copied());
    v
}

#[test]
fn blocked_passes_equal_the_unblocked_computation() {
    for (name, mk) in [
        ("se", se as fn(usize) -> Box<dyn Kernel>),
        ("matern", matern),
    ] {
        for &(n, m, d) in &[(7, 3, 2), (600, 7, 1), (3_001, 20, 3), (9_000, 64, 2)] {
            let (mut gp, data) = large_problem(mk(d), n, m, d, 11 + n as u64);
            // Lengthscales that keep K_mm well conditioned at this density of pseudo-inputs,
            // so that rounding differences stay near machine precision.
            let ell = 1.5 / (m as f64).powf(1.0 / d as f64);
            let mut kernel = dyn_clone::clone_box(gp.kernel());
            let mut params = kernel.params();
            for t in params.iter_mut().skip(1) {
                *t = ell.ln();
            }
            kernel.set_params(&params).unwrap();
            gp.set_kernel(kernel).unwrap();
            let (v, g) = gp.bound_and_grad(&data).unwrap();
            let (rv, rg) = unblocked_bound_and_grad(&gp, &data);
            let label = format!("{name} N {n} M {m} D {d}");
            assert!(rel(v, rv) < 1e-12, "{label}: bound {v} vs {rv}");
            assert_grads_close(&g, &rg, 1e-10, &label);
            assert_eq!(gp.bound(&data).unwrap(), v, "{label}: bound alone");
        }
    }
}

/// On an ill-conditioned problem (K_mm's smallest Cholesky pivot about 2e-3) the gradient
/// moves in the 8th digit under any reordering of its sums; the blocked result must be as
/// close to the unblocked one as the unblocked one is to itself on reversed data.
#[test]
fn blocked_passes_are_within_the_reference_rounding_noise() {
    let (gp, data) = large_problem(se(2), 9_000, 64, 2, 9_011);
    let (x, y, w) = data.clone().into_parts();
    let rev: Vec<usize> = (0..data.len()).rev().collect();
    let ax = ndarray::Axis(0);
    let reversed =
        WeightedData::new(x.select(ax, &rev), y.select(ax, &rev), w.select(ax, &rev)).unwrap();
    let blocked = grad_vector(&gp.bound_and_grad(&data).unwrap().1);
    let reference = grad_vector(&unblocked_bound_and_grad(&gp, &data).1);
    let noise = grad_vector(&unblocked_bound_and_grad(&gp, &reversed).1);
    let dist = |a: &[f64], b: &[f64]| -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    let d_blocked = dist(&blocked, &reference);
    let d_noise = dist(&noise, &reference);
    let norm = dist(&reference, &vec![0.0; reference.len()]);
    assert!(
        d_noise > 0.0 && d_noise < 1e-7 * norm,
        "noise {d_noise}, norm {norm}"
    );
    assert!(
        d_blocked <= 10.0 * d_noise,
        "blocked {d_blocked} against the reference's own noise {d_noise}"
    );
}

#[test]
fn bound_and_gradient_are_bit_identical_on_one_and_two_threads() {
    let (gp, data) = large_problem(se(3), 20_000, 30, 3, 5);
    assert!(blocked::Layout::new(30, 20_000).chunks.len() > 2);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut ws = Workspace::new();
                let (v, g) = gp.bound_and_grad_with(&data, &mut ws).unwrap();
                let post = gp.posterior_with(&data, &mut ws).unwrap();
                (v, g, post.beta().to_owned(), post.v().to_owned())
            })
    };
    let (v1, g1, b1, p1) = on(1);
    let (v2, g2, b2, p2) = on(2);
    assert_eq!(v1.to_bits(), v2.to_bits());
    assert_eq!(g1, g2);
    assert_eq!(b1, b2);
    assert_eq!(p1, p2);
    let bits = |g: &BoundGrad| -> Vec<u64> {
        g.kernel
            .iter()
            .chain(g.inducing.iter())
            .chain([g.noise_variance, g.mean].iter())
            .map(|v| v.to_bits())
            .collect()
    };
    assert_eq!(bits(&g1), bits(&g2));
    // The fit on top is then identical too.
    let fit = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                let mut gp = gp.clone();
                let opts = crate::optimise::FitOptions {
                    max_iters: 5,
                    ..Default::default()
                };
                let out = crate::optimise::fit_sparse_gp(&mut gp, &data, &opts).unwrap();
                (out, gp.packed_params())
            })
    };
    assert_eq!(fit(1), fit(2));
}
