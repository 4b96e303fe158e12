//! A checker for [`Kernel`] implementations: analytic gradients against central finite
//! differences, symmetry, positive semi-definiteness, the diagonal, shapes and the serde
//! round trip, on deterministic pseudo-random inputs.
//!
//! The project's own kernels are tested with it, and so can any other: see [`check_kernel`].

use crate::{Kernel, KernelError};
use ndarray::{Array1, Array2, ShapeBuilder};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub use gpstps_core::check::{Check, CheckReport};

/// What [`check_kernel`] found: the core's report of every check made, by name, passed or
/// failed, whose subject is the kernel's serialised form.
pub type KernelCheckReport = CheckReport;

/// Settings of [`check_kernel`]. The defaults suit kernels whose lengthscales are of order 1.
#[derive(Clone, Debug, PartialEq)]
pub struct KernelCheckOptions {
    /// Seed of the pseudo-random inputs and cotangents (the check is deterministic).
    pub seed: u64,
    /// Inputs are drawn uniformly from `[-input_scale, input_scale]^D`.
    pub input_scale: f64,
    /// Step of the central finite differences, in the unconstrained parameters and inputs.
    pub step: f64,
    /// Largest relative error of an analytic gradient entry against its finite difference.
    pub tolerance: f64,
    /// Number of points of each Gram matrix tested for positive semi-definiteness.
    pub gram_points: usize,
}

impl Default for KernelCheckOptions {
    fn default() -> Self {
        KernelCheckOptions {
            seed: 1,
            input_scale: 1.5,
            step: 1e-5,
            tolerance: 1e-6,
            gram_points: 8,
        }
    }
}

/// Check `kernel` against the [`Kernel`] contract and return a report naming each check.
///
/// The checks (by name): `dimensions` (counts, names and indices agree), `set_params` (its own
/// parameters round-trip; a wrong count is refused and leaves the kernel unchanged),
/// `finite values`, `eval` (equals the matrix entry), `matrix_into layout` (a column-major
/// output, and `x2` stored by column as the sparse GP passes its data, give the same matrix
/// as row-major arrays), `symmetry` (`K(x, x)` symmetric, `K(x1, x2) = K(x2, x1)^T`),
/// `diag` (equals the diagonal of `K(x, x)`), `positive semi-definite` (Cholesky of
/// `K + 1e-10 v I` on spread and on clustered points), `param_vjp`, `diag_param_vjp`,
/// `input_vjp` (both arguments) against central finite differences (one coincident pair
/// included, to exercise `r = 0`), `fused_vjp` (equals the two separate products, row- and
/// column-major and with `x2` stored by column, and refuses mismatched values), `shape
/// errors` (wrong shapes give errors), `resize` (to its own dimension is a no-op) and `serde round trip` (through
/// `Box<dyn Kernel>` as JSON: tagged, and the same parameters and values, also after a
/// parameter step). A panic inside the kernel fails the check it happened in.
///
/// ```
/// use gpstps_kernels::check::{check_kernel, KernelCheckOptions};
/// use gpstps_kernels::SquaredExponentialArd;
///
/// let k = SquaredExponentialArd::new(1.3, vec![0.7, 1.9]).unwrap();
/// let report = check_kernel(&k, &KernelCheckOptions::default());
/// assert!(report.is_ok(), "{report}");
/// ```
pub fn check_kernel(kernel: &dyn Kernel, options: &KernelCheckOptions) -> KernelCheckReport {
    let subject = match serde_json::to_string(&dyn_clone::clone_box(kernel)) {
        Ok(json) => format!("kernel {json}"),
        Err(_) => format!("kernel {kernel:?}"),
    };
    let mut report = KernelCheckReport {
        subject,
        checks: Vec::new(),
    };
    let ctx = Ctx::new(kernel, options);
    run_checks(&ctx, &mut report);
    report
}

fn run_checks<'k>(ctx: &Ctx<'k>, report: &mut KernelCheckReport) {
    type CheckFn<'k> = fn(&Ctx<'k>) -> Outcome;
    let checks: [(&str, CheckFn<'k>); 15] = [
        ("dimensions", Ctx::dimensions),
        ("set_params", Ctx::set_params),
        ("finite values", Ctx::finite_values),
        ("eval", Ctx::eval),
        ("matrix_into layout", Ctx::layout),
        ("symmetry", Ctx::symmetry),
        ("diag", Ctx::diag),
        ("positive semi-definite", Ctx::psd),
        ("param_vjp", Ctx::param_vjp),
        ("diag_param_vjp", Ctx::diag_param_vjp),
        ("input_vjp", Ctx::input_vjp),
        ("fused_vjp", Ctx::fused_vjp),
        ("shape errors", Ctx::shape_errors),
        ("resize", Ctx::resize),
        ("serde round trip", Ctx::serde_round_trip),
    ];
    for (name, check) in checks {
        let outcome = catch_unwind(AssertUnwindSafe(|| check(ctx)))
            .unwrap_or_else(|p| Err(vec![format!("panicked: {}", panic_message(&*p))]));
        report.checks.push(match outcome {
            Ok(detail) => Check {
                name: name.into(),
                passed: true,
                detail,
            },
            Err(problems) => Check {
                name: name.into(),
                passed: false,
                detail: summarise(&problems),
            },
        });
    }
}

/// `Ok(summary)` or `Err(problems)`.
type Outcome = Result<String, Vec<String>>;

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "(no message)".into())
}

/// The first few problems, and how many more there were.
fn summarise(problems: &[String]) -> String {
    const SHOWN: usize = 4;
    let mut s = problems
        .iter()
        .take(SHOWN)
        .cloned()
        .collect::<Vec<_>>()
        .join("; ");
    if problems.len() > SHOWN {
        s.push_str(&format!("; and {} more", problems.len() - SHOWN));
    }
    s
}

fn done(problems: Vec<String>, summary: impl Into<String>) -> Outcome {
    if problems.is_empty() {
        Ok(summary.into())
    } else {
        Err(problems)
    }
}

/// Turns a kernel error into a problem message.
fn ok<T>(what: &str, r: Result<T, KernelError>) -> Result<T, Vec<String>> {
    r.map_err(|e| vec![format!("{what} failed: {e}")])
}

/// The same points in a column-major array (each coordinate contiguous).
fn by_column(x: &Array2<f64>) -> Array2<f64> {
    let mut c = Array2::zeros(x.raw_dim().f());
    c.assign(x);
    c
}

/// `n` deterministic pseudo-random points in `[-scale, scale]^d`, one a row (a 64-bit LCG,
/// top 53 bits): the inputs the checker uses, for tests of a kernel's own.
pub fn points(n: usize, d: usize, seed: u64, scale: f64) -> Array2<f64> {
    let mut state = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    Array2::from_shape_fn((n, d), |_| {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 * scale - scale
    })
}

/// Whether an analytic value agrees with a finite difference: relative to the larger of the
/// two, with an absolute floor `atol` for entries that are zero up to rounding.
fn close(analytic: f64, fd: f64, rtol: f64, atol: f64) -> bool {
    analytic.is_finite() && (analytic - fd).abs() <= rtol * analytic.abs().max(fd.abs()) + atol
}

struct Ctx<'a> {
    k: &'a dyn Kernel,
    o: &'a KernelCheckOptions,
    d: usize,
    x1: Array2<f64>,
    x2: Array2<f64>,
    dk: Array2<f64>,
}

impl<'a> Ctx<'a> {
    fn new(k: &'a dyn Kernel, o: &'a KernelCheckOptions) -> Self {
        let d = k.input_dim();
        let s = o.seed.wrapping_mul(1000);
        let x1 = points(4, d, s + 11, o.input_scale);
        let mut x2 = points(5, d, s + 12, o.input_scale);
        // One coincident pair, to exercise r = 0.
        x2.row_mut(2).assign(&x1.row(1));
        let dk = points(4, 5, s + 13, 1.0);
        Ctx {
            k,
            o,
            d,
            x1,
            x2,
            dk,
        }
    }

    fn seed(&self, k: u64) -> u64 {
        self.o.seed.wrapping_mul(1000) + k
    }

    /// `sum_ij dk_ij K(x1, x2)_ij` for kernel `k`.
    fn weighted(
        &self,
        k: &dyn Kernel,
        x1: &Array2<f64>,
        x2: &Array2<f64>,
    ) -> Result<f64, KernelError> {
        Ok((k.matrix(x1.view(), x2.view())? * &self.dk).sum())
    }

    /// The absolute floor of a gradient comparison: rounding of the finite difference.
    fn atol(&self) -> f64 {
        let scale = self.dk.iter().map(|v| v.abs()).sum::<f64>() * self.k.variance().abs().max(1.0);
        (1e-9 * scale).max(f64::EPSILON * scale / self.o.step)
    }

    fn dimensions(&self) -> Outcome {
        let k = self.k;
        let mut p = Vec::new();
        let n = k.n_params();
        if self.d == 0 {
            p.push("input_dim is 0".into());
        }
        if k.params().len() != n {
            p.push(format!(
                "params() has {} entries, n_params is {n}",
                k.params().len()
            ));
        }
        if k.param_names().len() != n {
            p.push(format!(
                "param_names() has {} entries, n_params is {n}",
                k.param_names().len()
            ));
        }
        if k.lengthscales().len() != self.d {
            p.push(format!(
                "lengthscales() has {} entries, input_dim is {}",
                k.lengthscales().len(),
                self.d
            ));
        }
        if !(k.variance().is_finite() && k.variance() > 0.0) {
            p.push(format!("variance() is {}", k.variance()));
        }
        if k.params().iter().any(|t| !t.is_finite()) {
            p.push(format!("params() {:?} are not finite", k.params()));
        }
        let mut indices = k.log_lengthscale_indices();
        if indices.len() != self.d {
            p.push(format!(
                "log_lengthscale_indices() has {} entries, input_dim is {}",
                indices.len(),
                self.d
            ));
        }
        indices.extend(k.log_variance_index());
        if indices.iter().any(|&i| i >= n) {
            p.push(format!(
                "an index in {indices:?} is not below n_params = {n}"
            ));
        }
        let mut sorted = indices.clone();
        sorted.sort_unstable();
        sorted.dedup();
        if sorted.len() != indices.len() {
            p.push(format!("indices {indices:?} repeat"));
        }
        done(p, format!("input_dim {}, {n} parameters", self.d))
    }

    fn set_params(&self) -> Outcome {
        let mut k = dyn_clone::clone_box(self.k);
        let theta = k.params();
        let mut p = Vec::new();
        if let Err(e) = k.set_params(&theta) {
            p.push(format!("set_params(params()) refused: {e}"));
        } else if k.params() != theta {
            p.push(format!(
                "set_params(params()) changed them to {:?}",
                k.params()
            ));
        }
        let mut short = theta.clone();
        short.pop();
        if k.set_params(&short).is_ok() {
            p.push(format!(
                "{} parameters accepted, n_params is {}",
                short.len(),
                theta.len()
            ));
        } else if k.params() != theta {
            p.push("a refused set_params changed the kernel".into());
        }
        done(p, "")
    }

    fn finite_values(&self) -> Outcome {
        let m = ok("matrix", self.k.matrix(self.x1.view(), self.x2.view()))?;
        let bad = m.iter().filter(|v| !v.is_finite()).count();
        if bad > 0 {
            return Err(vec![format!(
                "{bad} entries of K(x1, x2) are not finite: {m:?}"
            )]);
        }
        Ok(String::new())
    }

    fn eval(&self) -> Outcome {
        let m = ok("matrix", self.k.matrix(self.x1.view(), self.x2.view()))?;
        let mut p = Vec::new();
        for (i, a) in self.x1.rows().into_iter().enumerate() {
            for (j, b) in self.x2.rows().into_iter().enumerate() {
                let e = ok("eval", self.k.eval(&a.to_vec(), &b.to_vec()))?;
                if !close(e, m[[i, j]], 1e-12, 1e-300) {
                    p.push(format!(
                        "eval(x1[{i}], x2[{j}]) = {e}, K[{i},{j}] = {}",
                        m[[i, j]]
                    ));
                }
            }
        }
        done(p, "")
    }

    fn layout(&self) -> Outcome {
        let m = ok("matrix", self.k.matrix(self.x1.view(), self.x2.view()))?;
        let mut f = Array2::zeros(m.raw_dim().f());
        ok(
            "matrix_into (column-major)",
            self.k
                .matrix_into(self.x1.view(), self.x2.view(), f.view_mut()),
        )?;
        if f != m {
            return Err(vec![format!(
                "column-major output {f:?} differs from {m:?}"
            )]);
        }
        let x2_by_column = by_column(&self.x2);
        let mut r = Array2::zeros(m.raw_dim());
        ok(
            "matrix_into (x2 stored by column)",
            self.k
                .matrix_into(self.x1.view(), x2_by_column.view(), r.view_mut()),
        )?;
        if r != m {
            return Err(vec![format!(
                "with x2 stored by column {r:?} differs from {m:?}"
            )]);
        }
        Ok(String::new())
    }

    fn symmetry(&self) -> Outcome {
        let a = ok("matrix", self.k.matrix(self.x1.view(), self.x2.view()))?;
        let b = ok("matrix", self.k.matrix(self.x2.view(), self.x1.view()))?;
        let mut p = Vec::new();
        for ((i, j), &v) in a.indexed_iter() {
            if !close(v, b[[j, i]], 1e-12, 1e-300) {
                p.push(format!(
                    "K(x1, x2)[{i},{j}] = {v}, K(x2, x1)[{j},{i}] = {}",
                    b[[j, i]]
                ));
            }
        }
        let x = points(6, self.d, self.seed(21), self.o.input_scale);
        let kk = ok("matrix", self.k.matrix(x.view(), x.view()))?;
        for ((i, j), &v) in kk.indexed_iter() {
            if !close(v, kk[[j, i]], 1e-12, 1e-300) {
                p.push(format!(
                    "K(x, x)[{i},{j}] = {v}, [{j},{i}] = {}",
                    kk[[j, i]]
                ));
            }
        }
        done(p, "")
    }

    fn diag(&self) -> Outcome {
        let x = points(6, self.d, self.seed(22), self.o.input_scale);
        let kk = ok("matrix", self.k.matrix(x.view(), x.view()))?;
        let dg = ok("diag", self.k.diag(x.view()))?;
        if dg.len() != 6 {
            return Err(vec![format!("diag of 6 points has {} entries", dg.len())]);
        }
        let mut p = Vec::new();
        for i in 0..6 {
            if !close(dg[i], kk[[i, i]], 1e-12, 1e-300) {
                p.push(format!(
                    "diag[{i}] = {}, K(x, x)[{i},{i}] = {}",
                    dg[i],
                    kk[[i, i]]
                ));
            }
        }
        done(p, "")
    }

    fn psd(&self) -> Outcome {
        let n = self.o.gram_points.max(2);
        let spread = points(n, self.d, self.seed(31), self.o.input_scale);
        // Clustered points make the Gram matrix nearly singular: a kernel that is not positive
        // definite shows it there first.
        let clustered = points(n, self.d, self.seed(32), 0.1 * self.o.input_scale);
        let mut p = Vec::new();
        let mut smallest = f64::INFINITY;
        for (what, x) in [("spread", spread), ("clustered", clustered)] {
            let kk = ok("matrix", self.k.matrix(x.view(), x.view()))?;
            let scale = kk
                .diag()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()))
                .max(f64::MIN_POSITIVE);
            match cholesky_min_pivot(&kk, 1e-10 * scale) {
                Ok(pivot) => smallest = smallest.min(pivot / scale),
                Err((j, s)) => p.push(format!(
                    "{what} points: Cholesky of K + 1e-10 max(diag) I fails at pivot {j} ({s:e})"
                )),
            }
        }
        done(p, format!("smallest relative pivot {smallest:.2e}"))
    }

    fn param_vjp(&self) -> Outcome {
        let k = self.k;
        let g = ok(
            "param_vjp",
            k.param_vjp(self.x1.view(), self.x2.view(), self.dk.view()),
        )?;
        let theta = k.params();
        if g.len() != theta.len() {
            return Err(vec![format!(
                "param_vjp has {} entries, n_params is {}",
                g.len(),
                theta.len()
            )]);
        }
        let names = k.param_names();
        let h = self.o.step;
        let mut p = Vec::new();
        let mut worst = 0.0f64;
        for (i, &gi) in g.iter().enumerate() {
            let fd = self.param_fd(i, h, |kp| self.weighted(kp, &self.x1, &self.x2))?;
            worst = worst.max(rel(gi, fd));
            if !close(gi, fd, self.o.tolerance, self.atol()) {
                p.push(format!(
                    "{}: analytic {gi}, finite difference {fd} (relative error {:.2e})",
                    names
                        .get(i)
                        .cloned()
                        .unwrap_or_else(|| format!("parameter {i}")),
                    rel(gi, fd)
                ));
            }
        }
        done(p, format!("largest relative error {worst:.1e}"))
    }

    /// Central finite difference of `f` in unconstrained parameter `i`.
    fn param_fd(
        &self,
        i: usize,
        h: f64,
        f: impl Fn(&dyn Kernel) -> Result<f64, KernelError>,
    ) -> Result<f64, Vec<String>> {
        let mut kp = dyn_clone::clone_box(self.k);
        let mut t = self.k.params();
        t[i] += h;
        ok("set_params", kp.set_params(&t))?;
        let fp = ok("matrix", f(kp.as_ref()))?;
        t[i] -= 2.0 * h;
        ok("set_params", kp.set_params(&t))?;
        let fm = ok("matrix", f(kp.as_ref()))?;
        Ok((fp - fm) / (2.0 * h))
    }

    fn diag_param_vjp(&self) -> Outcome {
        let k = self.k;
        let x = points(5, self.d, self.seed(14), self.o.input_scale);
        let dd = Array1::from_iter(self.dk.row(0).iter().copied());
        let g = ok("diag_param_vjp", k.diag_param_vjp(x.view(), dd.view()))?;
        let theta = k.params();
        if g.len() != theta.len() {
            return Err(vec![format!(
                "diag_param_vjp has {} entries, n_params is {}",
                g.len(),
                theta.len()
            )]);
        }
        let names = k.param_names();
        let mut p = Vec::new();
        for (i, &gi) in g.iter().enumerate() {
            let fd = self.param_fd(i, self.o.step, |kp| Ok((kp.diag(x.view())? * &dd).sum()))?;
            if !close(gi, fd, self.o.tolerance, self.atol()) {
                p.push(format!(
                    "{}: analytic {gi}, finite difference {fd}",
                    names
                        .get(i)
                        .cloned()
                        .unwrap_or_else(|| format!("parameter {i}")),
                ));
            }
        }
        done(p, "")
    }

    fn input_vjp(&self) -> Outcome {
        let k = self.k;
        let h = self.o.step;
        let mut p = Vec::new();
        let mut worst = 0.0f64;
        let gx = ok(
            "input_vjp",
            k.input_vjp(self.x1.view(), self.x2.view(), self.dk.view()),
        )?;
        if gx.dim() != self.x1.dim() {
            return Err(vec![format!(
                "input_vjp is {:?}, x1 is {:?}",
                gx.dim(),
                self.x1.dim()
            )]);
        }
        for ((i, c), &a) in gx.indexed_iter() {
            let mut xp = self.x1.clone();
            xp[[i, c]] += h;
            let fp = ok("matrix", self.weighted(k, &xp, &self.x2))?;
            xp[[i, c]] -= 2.0 * h;
            let fm = ok("matrix", self.weighted(k, &xp, &self.x2))?;
            let fd = (fp - fm) / (2.0 * h);
            worst = worst.max(rel(a, fd));
            if !close(a, fd, self.o.tolerance, self.atol()) {
                p.push(format!("x1[{i},{c}]: analytic {a}, finite difference {fd}"));
            }
        }
        // The second argument, through the swapped call with dk transposed.
        let dkt = self.dk.t().to_owned();
        let gx2 = ok(
            "input_vjp",
            k.input_vjp(self.x2.view(), self.x1.view(), dkt.view()),
        )?;
        if gx2.dim() != self.x2.dim() {
            return Err(vec![format!(
                "input_vjp is {:?}, x2 is {:?}",
                gx2.dim(),
                self.x2.dim()
            )]);
        }
        for ((j, c), &a) in gx2.indexed_iter() {
            let mut xp = self.x2.clone();
            xp[[j, c]] += h;
            let fp = ok("matrix", self.weighted(k, &self.x1, &xp))?;
            xp[[j, c]] -= 2.0 * h;
            let fm = ok("matrix", self.weighted(k, &self.x1, &xp))?;
            let fd = (fp - fm) / (2.0 * h);
            worst = worst.max(rel(a, fd));
            if !close(a, fd, self.o.tolerance, self.atol()) {
                p.push(format!(
                    "x2[{j},{c}] (swapped call): analytic {a}, finite difference {fd}"
                ));
            }
        }
        done(p, format!("largest relative error {worst:.1e}"))
    }

    fn fused_vjp(&self) -> Outcome {
        let k = self.k;
        let (x1, x2, dk) = (self.x1.view(), self.x2.view(), self.dk.view());
        let g = ok("param_vjp", k.param_vjp(x1, x2, dk))?;
        let gx = ok("input_vjp", k.input_vjp(x1, x2, dk))?;
        let values = ok("matrix", k.matrix(x1, x2))?;
        let mut p = Vec::new();
        let mut compare = |what: &str, fg: &[f64], fgx: &Array2<f64>| {
            let agree = |a: f64, b: f64| (a - b).abs() <= 1e-10 * b.abs().max(1.0);
            if fg.len() != g.len() || fg.iter().zip(&g).any(|(&a, &b)| !agree(a, b)) {
                p.push(format!("{what}: parameter part {fg:?}, param_vjp {g:?}"));
            }
            if fgx.dim() != gx.dim() || fgx.iter().zip(gx.iter()).any(|(&a, &b)| !agree(a, b)) {
                p.push(format!("{what}: input part differs from input_vjp"));
            }
        };
        let (fg, fgx) = ok("fused_vjp", k.fused_vjp(x1, x2, values.view(), dk))?;
        compare("row-major", &fg, &fgx);
        // Column-major values and dk: the sparse GP's layout, which a kernel may special-case.
        let mut values_f = Array2::zeros(values.raw_dim().f());
        values_f.assign(&values);
        let mut dk_f = Array2::zeros(self.dk.raw_dim().f());
        dk_f.assign(&self.dk);
        let (cg, cgx) = ok(
            "fused_vjp (column-major)",
            k.fused_vjp(x1, x2, values_f.view(), dk_f.view()),
        )?;
        compare("column-major", &cg, &cgx);
        let x2_by_column = by_column(&self.x2);
        let (sg, sgx) = ok(
            "fused_vjp (x2 stored by column)",
            k.fused_vjp(x1, x2_by_column.view(), values.view(), dk),
        )?;
        compare("x2 stored by column", &sg, &sgx);
        if values.nrows() != values.ncols() && k.fused_vjp(x1, x2, values.t(), dk).is_ok() {
            p.push("values of the wrong shape accepted".into());
        }
        done(p, "")
    }

    fn shape_errors(&self) -> Outcome {
        let k = self.k;
        let d = self.d;
        let (x1, x2, dk) = (self.x1.view(), self.x2.view(), self.dk.view());
        let wrong = points(3, d + 1, 1, 1.0);
        let dd = Array1::zeros(x1.nrows() + 1);
        let mut p = Vec::new();
        let mut refuse = |what: &str, accepted: bool| {
            if accepted {
                p.push(format!("{what} accepted"));
            }
        };
        refuse(
            "dk of the wrong shape in param_vjp",
            k.param_vjp(x1, x2, dk.t()).is_ok(),
        );
        refuse(
            "dk of the wrong shape in input_vjp",
            k.input_vjp(x1, x2, dk.t()).is_ok(),
        );
        refuse(
            "x1 with D + 1 columns in matrix",
            k.matrix(wrong.view(), x2).is_ok(),
        );
        refuse(
            "x2 with D + 1 columns in input_vjp",
            k.input_vjp(x1, wrong.view(), dk).is_ok(),
        );
        refuse("x with D + 1 columns in diag", k.diag(wrong.view()).is_ok());
        refuse(
            "ddiag of the wrong length",
            k.diag_param_vjp(x1, dd.view()).is_ok(),
        );
        refuse(
            "points of different lengths in eval",
            k.eval(&vec![0.0; d + 1], &vec![0.0; d]).is_ok(),
        );
        let mut out = Array2::zeros((x1.nrows() + 1, x2.nrows()));
        refuse(
            "an output of the wrong shape in matrix_into",
            k.matrix_into(x1, x2, out.view_mut()).is_ok(),
        );
        done(p, "")
    }

    fn resize(&self) -> Outcome {
        let mut k = dyn_clone::clone_box(self.k);
        let before = k.params();
        if let Err(e) = k.resize(self.d) {
            return Err(vec![format!(
                "resize to its own dimension {} refused: {e}",
                self.d
            )]);
        }
        if k.params() != before {
            return Err(vec![
                "resize to its own dimension changed the parameters".into()
            ]);
        }
        Ok(String::new())
    }

    fn serde_round_trip(&self) -> Outcome {
        let mut p = Vec::new();
        let original = dyn_clone::clone_box(self.k);
        if original.params() != self.k.params() {
            p.push("a clone has other parameters".into());
        }
        let mut stepped = original.clone();
        let theta: Vec<f64> = original.params().iter().map(|t| t + 0.1).collect();
        if let Err(e) = stepped.set_params(&theta) {
            p.push(format!("set_params after a step of 0.1 refused: {e}"));
        }
        for (what, k) in [("as given", original), ("after a parameter step", stepped)] {
            let json = match serde_json::to_string(&k) {
                Ok(json) => json,
                Err(e) => {
                    p.push(format!("{what}: does not serialise: {e}"));
                    continue;
                }
            };
            if !json.contains("\"type\":") {
                p.push(format!("{what}: no `type` tag in {json}"));
            }
            let back: Box<dyn Kernel> = match serde_json::from_str(&json) {
                Ok(back) => back,
                Err(e) => {
                    p.push(format!("{what}: {json} does not deserialise: {e}"));
                    continue;
                }
            };
            if back.params() != k.params() {
                p.push(format!(
                    "{what}: parameters {:?} came back as {:?}",
                    k.params(),
                    back.params()
                ));
            }
            if back.variance() != k.variance() || back.lengthscales() != k.lengthscales() {
                p.push(format!("{what}: raw values changed in {json}"));
            }
            let (a, b) = (self.x1.view(), self.x2.view());
            match (k.matrix(a, b), back.matrix(a, b)) {
                (Ok(m1), Ok(m2)) if m1 == m2 => {}
                _ => p.push(format!(
                    "{what}: values differ after the round trip of {json}"
                )),
            }
            match serde_json::to_string(&back) {
                Ok(again) if again == json => {}
                Ok(again) => p.push(format!("{what}: {json} serialises again as {again}")),
                Err(e) => p.push(format!("{what}: does not serialise again: {e}")),
            }
        }
        done(p, "")
    }
}

fn rel(a: f64, b: f64) -> f64 {
    let d = (a - b).abs();
    if d == 0.0 {
        0.0
    } else {
        d / a.abs().max(b.abs())
    }
}

/// Cholesky of `k + jitter I`: the smallest pivot, or the index and value of the first
/// non-positive one.
fn cholesky_min_pivot(k: &Array2<f64>, jitter: f64) -> Result<f64, (usize, f64)> {
    let n = k.nrows();
    let mut l: Array2<f64> = k.clone();
    let mut smallest = f64::INFINITY;
    for i in 0..n {
        l[[i, i]] += jitter;
    }
    for j in 0..n {
        let mut s = l[[j, j]];
        for c in 0..j {
            s -= l[[j, c]] * l[[j, c]];
        }
        // Also catches NaN.
        if s.is_nan() || s <= 0.0 {
            return Err((j, s));
        }
        smallest = smallest.min(s);
        l[[j, j]] = s.sqrt();
        for i in j + 1..n {
            let mut t = l[[i, j]];
            for c in 0..j {
                t -= l[[i, c]] * l[[j, c]];
            }
            l[[i, j]] = t / l[[j, j]];
        }
    }
    Ok(smallest)
}
