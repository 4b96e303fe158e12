//! Fitting a [`SparseGp`] by maximising its bound with argmin's L-BFGS.
//!
//! # Objective
//!
//! L-BFGS (More-Thuente line search) minimises, over the free entries of the packed
//! unconstrained parameter vector ([`SparseGp::packed_params`]),
//!
//! ```text
//! J(theta) = -F(theta) / max(N, 1) + penalty_strength * sum_k excess_k(theta)^2
//! ```
//!
//! where `F` is the weighted collapsed bound and `excess_k` is how far a log-lengthscale (or the
//! log-variance) lies outside `log` of its configured bounds (0 inside). Dividing by the
//! number of points makes the tolerances and the first L-BFGS step independent of the data
//! size. A failed evaluation (Cholesky failure even with jitter escalation, a parameter whose
//! transform overflows, a non-finite value) is an infinite cost with a zero gradient; it never
//! panics.
//!
//! # Positive parameters
//!
//! The kernel variance, the lengthscales and the noise are stored as logarithms. With
//! `positive_transform = "log"` (the default) L-BFGS moves those logarithms; with `"softplus"`
//! it moves `u` with `exp(theta) = softplus(u) = ln(1 + e^u)`, the parametrisation GPflow
//! uses, so `dJ/du = dJ/dtheta * sigmoid(u) / softplus(u)`. Both describe the same models and
//! the same bound; only the path of the search (its steps and its curvature) differs. The soft
//! bounds stay in log space.
//!
//! # Stopping rule
//!
//! A run stops when `|grad J|_2 < tolerance_grad`, when `|J_k - J_{k-1}| < tolerance_cost`,
//! when the best `J` fell by less than `tolerance_progress * max(|J|, 1)` over the last
//! `progress_window` iterations (off by default), after `max_iters` L-BFGS iterations in
//! total, or when the line search fails. After a
//! line-search failure that still improved on the best point, L-BFGS is restarted from the best
//! point with an empty memory, at most `max_restarts` times (iterations are shared). The best
//! finite point seen during the whole fit (lowest `J`) is always what the model is left at,
//! even if argmin reports an error; [`FitOutcome`] says what happened and [`FitStop`] how it
//! ended: converged (a tolerance held), at `max_iters`, or by the line search.

use crate::sgp::{GpError, SparseGp, WeightedData, Workspace};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, IterState, State, TerminationReason,
};
use argmin::solver::linesearch::MoreThuenteLineSearch;
use argmin::solver::quasinewton::LBFGS;
use gpstps_core::BoundHits;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;

/// How near (in log space: 1%) to one of its bounds a bounded parameter counts as at it.
pub const AT_BOUND_MARGIN: f64 = 0.01;

/// Options of [`fit_sparse_gp`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FitOptions {
    /// Maximum number of L-BFGS iterations over all restarts (default 100).
    pub max_iters: u64,
    /// Stop when the 2-norm of the gradient of the per-point objective is below this
    /// (default `1e-6`).
    pub tolerance_grad: f64,
    /// Stop when the per-point objective changes by less than this between iterations
    /// (default `1e-10`).
    pub tolerance_cost: f64,
    /// L-BFGS history length (default 7).
    pub lbfgs_memory: usize,
    /// Bounds `[lo, hi]` on every raw lengthscale, enforced softly by a quadratic penalty in
    /// log space outside `[log lo, log hi]` (default none).
    pub lengthscale_bounds: Option<[f64; 2]>,
    /// Bounds `[lo, hi]` on the raw kernel variance, enforced like `lengthscale_bounds`
    /// (default none).
    pub variance_bounds: Option<[f64; 2]>,
    /// Weight of the bound penalty per squared log-unit of excess, on the per-point objective
    /// (default 10).
    pub penalty_strength: f64,
    /// Optimise the pseudo-inputs (default true).
    pub optimise_inducing: bool,
    /// Optimise the noise (`log_noise`; default true).
    pub optimise_noise: bool,
    /// Restarts of L-BFGS after a line-search failure that still made progress (default 2).
    pub max_restarts: usize,
    /// The coordinates L-BFGS moves the positive parameters in (default `log`; left out of
    /// the written config when it is the default, so that folders written before the option
    /// existed still resume).
    #[serde(skip_serializing_if = "PositiveTransform::is_log")]
    pub positive_transform: PositiveTransform,
    /// Stop when the best per-point objective fell by less than this times `max(|J|, 1)`
    /// over the last `progress_window` iterations (default 0: off; left out of the written
    /// config when off).
    #[serde(skip_serializing_if = "is_zero")]
    pub tolerance_progress: f64,
    /// The iterations over which `tolerance_progress` is checked (default 10; left out of
    /// the written config at its default).
    #[serde(skip_serializing_if = "is_default_window")]
    pub progress_window: u64,
}

/// The default of [`FitOptions::progress_window`].
const PROGRESS_WINDOW: u64 = 10;

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_default_window(w: &u64) -> bool {
    *w == PROGRESS_WINDOW
}

/// The coordinates in which [`fit_sparse_gp`] optimises the positive parameters (kernel
/// variance, lengthscales, noise); see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositiveTransform {
    /// Their logarithms, as stored.
    #[default]
    Log,
    /// `u` with `exp(theta) = softplus(u)` (GPflow's parametrisation).
    Softplus,
}

impl PositiveTransform {
    /// Whether this is the default, [`PositiveTransform::Log`].
    pub fn is_log(&self) -> bool {
        *self == PositiveTransform::Log
    }
}

/// `ln(1 + e^u)` without overflow.
fn softplus(u: f64) -> f64 {
    u.max(0.0) + (-u.abs()).exp().ln_1p()
}

/// The `u` with `softplus(u) = y` for `y > 0`.
fn softplus_inverse(y: f64) -> f64 {
    y + (-(-y).exp_m1()).ln()
}

/// `1 / (1 + e^-u)`.
fn sigmoid(u: f64) -> f64 {
    if u >= 0.0 {
        1.0 / (1.0 + (-u).exp())
    } else {
        let e = u.exp();
        e / (1.0 + e)
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            max_iters: 100,
            tolerance_grad: 1e-6,
            tolerance_cost: 1e-10,
            lbfgs_memory: 7,
            lengthscale_bounds: None,
            variance_bounds: None,
            penalty_strength: 10.0,
            optimise_inducing: true,
            optimise_noise: true,
            max_restarts: 2,
            positive_transform: PositiveTransform::Log,
            tolerance_progress: 0.0,
            progress_window: PROGRESS_WINDOW,
        }
    }
}

impl FitOptions {
    /// Checks the options (positive finite ordered bounds, finite non-negative tolerances and
    /// penalty, memory at least 1).
    pub fn validate(&self) -> Result<(), GpError> {
        for (name, b) in [
            ("lengthscale_bounds", self.lengthscale_bounds),
            ("variance_bounds", self.variance_bounds),
        ] {
            if let Some([lo, hi]) = b {
                if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo <= hi) {
                    return Err(GpError::InvalidValue {
                        name: name.into(),
                        value: if lo.is_finite() && lo > 0.0 { hi } else { lo },
                        reason: "bounds must be positive, finite and ordered (lo <= hi)",
                    });
                }
            }
        }
        for (name, v) in [
            ("tolerance_grad", self.tolerance_grad),
            ("tolerance_cost", self.tolerance_cost),
            ("tolerance_progress", self.tolerance_progress),
            ("penalty_strength", self.penalty_strength),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(GpError::InvalidValue {
                    name: name.into(),
                    value: v,
                    reason: "must be finite and >= 0",
                });
            }
        }
        if self.progress_window == 0 {
            return Err(GpError::InvalidValue {
                name: "progress_window".into(),
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        if self.lbfgs_memory == 0 {
            return Err(GpError::InvalidValue {
                name: "lbfgs_memory".into(),
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(())
    }
}

/// How a fit's optimiser stopped (counted per fit in results).
pub use gpstps_core::FitStop;

/// What [`fit_sparse_gp`] did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitOutcome {
    /// Bound `F` at the starting point.
    pub initial_bound: f64,
    /// Bound `F` at the point the model was left at (the best one found).
    pub bound: f64,
    /// L-BFGS iterations over all runs.
    pub iterations: u64,
    /// Objective evaluations (value and gradient together).
    pub evaluations: u64,
    /// Restarts after line-search failures.
    pub restarts: usize,
    /// How the last run stopped: converged by a tolerance, at `max_iters`, or by the line
    /// search.
    pub stop: FitStop,
    /// Why the last run stopped, in words (argmin's reason, or its error message).
    pub termination: String,
    /// Whether a bounded parameter (a lengthscale, the kernel variance) ended at one of its
    /// bounds or beyond (within [`AT_BOUND_MARGIN`] in log space): the data pull it past
    /// the range the bounds allow.
    pub at_bound: bool,
    /// Which bounded parameters ended at which bound (`at_bound` per parameter).
    pub bounds: BoundHits,
    /// Whether the penalised objective improved on the starting point.
    pub improved: bool,
}

/// Best point and bookkeeping shared across argmin runs (kept outside the problem so that it
/// survives an argmin error).
struct Tracker {
    gp: SparseGp,
    ws: Workspace,
    cache: Option<(Vec<f64>, f64, Vec<f64>)>,
    best_cost: f64,
    best_full: Vec<f64>,
    best_bound: f64,
    evaluations: u64,
}

impl Tracker {
    /// Nothing evaluated yet: the best point is the start, `base`, whose bound is
    /// `initial_bound`.
    fn new(gp: &SparseGp, base: &[f64], initial_bound: f64) -> Self {
        Tracker {
            gp: gp.clone(),
            ws: Workspace::new(),
            cache: None,
            best_cost: f64::INFINITY,
            best_full: base.to_vec(),
            best_bound: initial_bound,
            evaluations: 0,
        }
    }
}

/// A soft box constraint on one packed parameter (log space).
#[derive(Debug, Clone, Copy)]
struct Penalty {
    index: usize,
    lo: f64,
    hi: f64,
    /// What the parameter is: the kernel variance, or input `d`'s lengthscale.
    parameter: Bounded,
}

/// A bounded hyperparameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bounded {
    Variance,
    Lengthscale(usize),
}

struct Objective<'a> {
    data: &'a WeightedData,
    layout: &'a Layout,
    base: &'a [f64],
    strength: f64,
    scale: f64,
    tracker: &'a RefCell<Tracker>,
}

impl Objective<'_> {
    /// The packed parameters (log space) at the optimiser's point.
    fn full(&self, free_params: &[f64]) -> Vec<f64> {
        let mut full = self.base.to_vec();
        for (&i, &v) in self.layout.free.iter().zip(free_params) {
            full[i] = v;
        }
        for &k in &self.layout.softplus {
            full[self.layout.free[k]] = softplus(free_params[k]).ln();
        }
        full
    }

    /// The optimiser's point for packed parameters `full` (the inverse of [`Self::full`]).
    fn point(&self, full: &[f64]) -> Vec<f64> {
        let mut point: Vec<f64> = self.layout.free.iter().map(|&i| full[i]).collect();
        for &k in &self.layout.softplus {
            point[k] = softplus_inverse(point[k].exp());
        }
        point
    }

    /// `(J, dJ/dtheta_free)`; `(inf, 0)` when the model cannot be evaluated.
    fn evaluate(&self, free_params: &[f64]) -> (f64, Vec<f64>) {
        let mut guard = self.tracker.borrow_mut();
        let t = &mut *guard;
        if let Some((p, c, g)) = &t.cache {
            if p.as_slice() == free_params {
                return (*c, g.clone());
            }
        }
        t.evaluations += 1;
        let full = self.full(free_params);
        let failed = (f64::INFINITY, vec![0.0; free_params.len()]);
        let result =
            t.gp.set_packed_params(&full)
                .and_then(|_| t.gp.bound_and_grad_with(self.data, &mut t.ws));
        let (cost, grad, bound) = match result {
            Ok((bound, grad)) => {
                let packed = t.gp.packed_gradient(&grad);
                let mut cost = -bound / self.scale;
                let free = &self.layout.free;
                let mut g: Vec<f64> = free.iter().map(|&i| -packed[i] / self.scale).collect();
                for pen in &self.layout.penalties {
                    let th = full[pen.index];
                    let excess = if th < pen.lo {
                        th - pen.lo
                    } else if th > pen.hi {
                        th - pen.hi
                    } else {
                        0.0
                    };
                    if excess != 0.0 {
                        cost += self.strength * excess * excess;
                        if let Some(k) = free.iter().position(|&i| i == pen.index) {
                            g[k] += 2.0 * self.strength * excess;
                        }
                    }
                }
                for &k in &self.layout.softplus {
                    let u = free_params[k];
                    g[k] *= sigmoid(u) / softplus(u);
                }
                if cost.is_finite() && g.iter().all(|v| v.is_finite()) {
                    (cost, g, bound)
                } else {
                    (failed.0, failed.1, f64::NAN)
                }
            }
            Err(_) => (failed.0, failed.1, f64::NAN),
        };
        if cost < t.best_cost {
            t.best_cost = cost;
            t.best_full = full;
            t.best_bound = bound;
        }
        t.cache = Some((free_params.to_vec(), cost, grad.clone()));
        (cost, grad)
    }
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, param: &Self::Param) -> Result<Self::Output, ArgminError> {
        Ok(self.evaluate(param).0)
    }
}

impl Gradient for Objective<'_> {
    type Param = Vec<f64>;
    type Gradient = Vec<f64>;
    fn gradient(&self, param: &Self::Param) -> Result<Self::Gradient, ArgminError> {
        Ok(self.evaluate(param).1)
    }
}

/// What L-BFGS moves: the free entries of the packed vector, which of them it moves in
/// softplus coordinates, and the soft bounds.
struct Layout {
    free: Vec<usize>,
    /// Positions in `free` of log-parameters moved in softplus coordinates.
    softplus: Vec<usize>,
    penalties: Vec<Penalty>,
}

/// The free entries of the packed vector (the kernel's, then the noise, the pseudo-inputs
/// and the mean as `opts` and the model say), the positive ones among them that
/// `opts.positive_transform` moves in softplus coordinates, and the soft bounds.
fn layout(gp: &SparseGp, opts: &FitOptions) -> Layout {
    let nk = gp.kernel().n_params();
    let mut free: Vec<usize> = (0..nk).collect();
    if opts.optimise_noise {
        free.push(gp.packed_log_noise_index());
    }
    if opts.optimise_inducing {
        free.extend(gp.packed_inducing_range());
    }
    if let Some(i) = gp.packed_mean_index() {
        free.push(i);
    }
    let mut penalties = Vec::new();
    if let Some([lo, hi]) = opts.lengthscale_bounds {
        for (input, i) in gp
            .kernel()
            .log_lengthscale_indices()
            .into_iter()
            .enumerate()
        {
            penalties.push(Penalty {
                index: i,
                lo: lo.ln(),
                hi: hi.ln(),
                parameter: Bounded::Lengthscale(input),
            });
        }
    }
    if let (Some([lo, hi]), Some(i)) = (opts.variance_bounds, gp.kernel().log_variance_index()) {
        penalties.push(Penalty {
            index: i,
            lo: lo.ln(),
            hi: hi.ln(),
            parameter: Bounded::Variance,
        });
    }
    let softplus = match opts.positive_transform {
        PositiveTransform::Log => Vec::new(),
        PositiveTransform::Softplus => {
            let mut positive = gp.kernel().log_lengthscale_indices();
            positive.extend(gp.kernel().log_variance_index());
            positive.push(gp.packed_log_noise_index());
            free.iter()
                .enumerate()
                .filter(|(_, i)| positive.contains(i))
                .map(|(k, _)| k)
                .collect()
        }
    };
    Layout {
        free,
        softplus,
        penalties,
    }
}

/// The objective [`fit_sparse_gp`] minimises, on the scale of `-F` (`N J`: minus the bound
/// plus `N` times the penalty), as a function of the free packed parameters: the same
/// problem, for another optimiser to drive (the peer harness runs SciPy's L-BFGS-B on it,
/// `scripts/peers/same_objective.py`).
pub struct FitObjective {
    data: WeightedData,
    layout: Layout,
    base: Vec<f64>,
    strength: f64,
    scale: f64,
    tracker: RefCell<Tracker>,
}

impl FitObjective {
    /// The objective of fitting `gp` to `data` with `opts`, from the model's parameters.
    ///
    /// Errors: invalid options, or a model that cannot be evaluated at its parameters.
    pub fn new(gp: &SparseGp, data: &WeightedData, opts: &FitOptions) -> Result<Self, GpError> {
        opts.validate()?;
        let initial_bound = gp.bound(data)?;
        let base = gp.packed_params();
        Ok(FitObjective {
            data: data.clone(),
            tracker: RefCell::new(Tracker::new(gp, &base, initial_bound)),
            layout: layout(gp, opts),
            base,
            strength: opts.penalty_strength,
            scale: data.len().max(1) as f64,
        })
    }

    /// The objective on the scale `fit_sparse_gp` minimises.
    fn objective(&self) -> Objective<'_> {
        Objective {
            data: &self.data,
            layout: &self.layout,
            base: &self.base,
            strength: self.strength,
            scale: self.scale,
            tracker: &self.tracker,
        }
    }

    /// The free parameters at the start (in the coordinates of `positive_transform`).
    pub fn start(&self) -> Vec<f64> {
        self.objective().point(&self.base)
    }

    /// `N J` and its gradient at `free_params` (`(inf, 0)` where the model cannot be
    /// evaluated).
    pub fn evaluate(&self, free_params: &[f64]) -> (f64, Vec<f64>) {
        let (cost, grad) = self.objective().evaluate(free_params);
        (
            cost * self.scale,
            grad.iter().map(|g| g * self.scale).collect(),
        )
    }

    /// The bound `F` at the best point evaluated so far, and the evaluations made.
    pub fn best(&self) -> (f64, u64) {
        let t = self.tracker.borrow();
        (t.best_bound, t.evaluations)
    }
}

/// Maximises the bound of `gp` on `data` (see the module docs for the objective and the
/// stopping rule), warm-starting from the model's current parameters and leaving it at the
/// best point found.
///
/// Errors: invalid options, or a model that cannot be evaluated at its starting point (e.g.
/// shape mismatch, [`GpError::NotPositiveDefinite`]). Failures during the search are not
/// errors.
pub fn fit_sparse_gp(
    gp: &mut SparseGp,
    data: &WeightedData,
    opts: &FitOptions,
) -> Result<FitOutcome, GpError> {
    opts.validate()?;
    let initial_bound = gp.bound(data)?;

    let base = gp.packed_params();
    let layout = layout(gp, opts);

    let tracker = RefCell::new(Tracker::new(gp, &base, initial_bound));
    let objective = Objective {
        data,
        layout: &layout,
        base: &base,
        strength: opts.penalty_strength,
        scale: data.len().max(1) as f64,
        tracker: &tracker,
    };
    let start = objective.point(&base);
    let initial_cost = objective.evaluate(&start).0;
    if !initial_cost.is_finite() {
        // Cannot happen after a successful `gp.bound`, unless the penalty overflows.
        return Err(GpError::NonFiniteBound(initial_cost));
    }

    let mut iterations = 0u64;
    let mut restarts = 0usize;
    let (stop, termination) = loop {
        let before = tracker.borrow().best_cost;
        let from = objective.point(&tracker.borrow().best_full);
        let remaining = opts.max_iters.saturating_sub(iterations);
        let (stop, reason) = run_lbfgs(&objective, from, remaining, opts, &mut iterations);
        let after = tracker.borrow().best_cost;
        let progressed = after < before - opts.tolerance_cost;
        if stop == FitStop::LineSearch
            && progressed
            && restarts < opts.max_restarts
            && iterations < opts.max_iters
        {
            restarts += 1;
            tracker.borrow_mut().cache = None;
            continue;
        }
        break (stop, reason);
    };

    let t = tracker.into_inner();
    gp.set_packed_params(&t.best_full)?;
    let mut bounds = BoundHits::default();
    for p in &layout.penalties {
        let v = t.best_full[p.index];
        let side = if v <= p.lo + AT_BOUND_MARGIN {
            Some(false)
        } else if v >= p.hi - AT_BOUND_MARGIN {
            Some(true)
        } else {
            None
        };
        match (side, p.parameter) {
            (Some(high), Bounded::Variance) => bounds.variance_at(high),
            (Some(high), Bounded::Lengthscale(input)) => bounds.lengthscale_at(input, high),
            (None, _) => {}
        }
    }
    let at_bound = !bounds.is_empty();
    Ok(FitOutcome {
        initial_bound,
        bound: t.best_bound,
        iterations,
        evaluations: t.evaluations,
        restarts,
        stop,
        termination,
        at_bound,
        bounds,
        improved: t.best_cost < initial_cost,
    })
}

/// One L-BFGS run of at most `max_iters` iterations (added to `iterations`); returns how it
/// stopped and why, in words. Only a run the line search ended may gain from a restart.
fn run_lbfgs(
    objective: &Objective<'_>,
    from: Vec<f64>,
    max_iters: u64,
    opts: &FitOptions,
    iterations: &mut u64,
) -> (FitStop, String) {
    if max_iters == 0 {
        return (
            FitStop::MaxIters,
            "Maximum number of iterations reached".into(),
        );
    }
    let solver = LBFGS::new(MoreThuenteLineSearch::new(), opts.lbfgs_memory)
        .with_tolerance_grad(opts.tolerance_grad)
        .and_then(|s| s.with_tolerance_cost(opts.tolerance_cost));
    let mut solver = match solver {
        Ok(s) => s,
        // `FitOptions::validate` refuses the tolerances argmin would refuse.
        Err(e) => {
            return (
                FitStop::LineSearch,
                format!("L-BFGS configuration error: {e}"),
            )
        }
    };
    // With `tolerance_progress` the run goes in chunks of `progress_window` iterations of one
    // solver: its L-BFGS memory carries over, and each chunk starts from the last one's state
    // (point, cost and the cost before, gradient, iteration count: L-BFGS trims its memory by
    // the count), so no evaluation is repeated and the path is that of one run. Without it,
    // in one chunk.
    let window = if opts.tolerance_progress > 0.0 {
        opts.progress_window.min(max_iters)
    } else {
        max_iters
    };
    let mut start = IterState::new().param(from);
    let mut done = 0u64;
    loop {
        let chunk = window.min(max_iters - done);
        let best_before = objective.tracker.borrow().best_cost;
        let problem = Objective {
            data: objective.data,
            layout: objective.layout,
            base: objective.base,
            strength: objective.strength,
            scale: objective.scale,
            tracker: objective.tracker,
        };
        let res = match Executor::new(problem, solver)
            .configure(|_| start.max_iters(done + chunk))
            .timer(false)
            .run()
        {
            Ok(res) => res,
            // A line search that cannot bracket a step ends in an argmin error.
            Err(e) => return (FitStop::LineSearch, format!("argmin error: {e}")),
        };
        let state = res.state();
        *iterations += state.get_iter() - done;
        done = state.get_iter();
        let stop = match state.get_termination_reason() {
            Some(TerminationReason::SolverConverged) => (
                FitStop::Converged,
                TerminationReason::SolverConverged.text().into(),
            ),
            Some(TerminationReason::MaxItersReached) if done < max_iters => {
                let best = objective.tracker.borrow().best_cost;
                if best_before - best < opts.tolerance_progress * best.abs().max(1.0) {
                    return (
                        FitStop::Converged,
                        format!(
                            "the objective fell by less than tolerance_progress in {chunk} \
                             iterations"
                        ),
                    );
                }
                let mut next = IterState::new();
                if let Some(p) = state.get_param() {
                    next = next.param(p.clone());
                }
                if let Some(g) = state.get_gradient() {
                    next = next.gradient(g.clone());
                }
                for _ in 0..done {
                    next.increment_iter();
                }
                // `cost` keeps the value it replaces as the previous cost.
                start = next.cost(state.get_prev_cost()).cost(state.get_cost());
                solver = res.solver;
                continue;
            }
            Some(TerminationReason::MaxItersReached) => (
                FitStop::MaxIters,
                TerminationReason::MaxItersReached.text().into(),
            ),
            // argmin's L-BFGS exits when the line search finds no better point.
            Some(TerminationReason::SolverExit(msg)) => (FitStop::LineSearch, msg.clone()),
            Some(reason) => (FitStop::LineSearch, reason.text().to_string()),
            None => (FitStop::LineSearch, "not terminated".into()),
        };
        return stop;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sgp::tests::Lcg;
    use gpstps_kernels::{Kernel, Matern52Ard, SquaredExponentialArd};
    use ndarray::{Array1, Array2};

    fn gauss(rng: &mut Lcg) -> f64 {
        let u1 = rng.next().max(1e-300);
        let u2 = rng.next();
        (-2.0 * u1.ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos()
    }

    /// y = sin(x) + N(0, 0.1^2) on [0, 10].
    fn sine_data(n: usize, seed: u64) -> WeightedData {
        let mut rng = Lcg::new(seed);
        let x = Array2::from_shape_fn((n, 1), |_| rng.uniform(0.0, 10.0));
        let y = Array1::from_iter(x.column(0).iter().map(|&v| v.sin() + 0.1 * gauss(&mut rng)));
        WeightedData::unweighted(x, y).unwrap()
    }

    fn start_gp(lengthscale: f64, m: usize) -> SparseGp {
        let k: Box<dyn Kernel> =
            Box::new(SquaredExponentialArd::new(1.0, vec![lengthscale]).unwrap());
        let z = Array2::from_shape_fn((m, 1), |(i, _)| 10.0 * (i as f64 + 0.5) / m as f64);
        SparseGp::new(k, z, 0.5, 0.0, 0.0, 1e-6).unwrap()
    }

    #[test]
    fn fit_recovers_lengthscale_and_noise_on_sine() {
        let data = sine_data(120, 1);
        for l0 in [0.3, 4.0] {
            let mut gp = start_gp(l0, 12);
            let before = gp.bound(&data).unwrap();
            let out = fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
            let l = gp.kernel().lengthscales()[0];
            let s2 = gp.noise_variance();
            assert!(out.bound >= before && out.improved, "{out:?}");
            assert!((gp.bound(&data).unwrap() - out.bound).abs() < 1e-9 * out.bound.abs());
            assert!(
                (0.6..2.5).contains(&l),
                "start {l0}: lengthscale {l}, {out:?}"
            );
            assert!(
                (0.005..0.02).contains(&s2),
                "start {l0}: noise {s2}, {out:?}"
            );
        }
    }

    #[test]
    fn bound_after_fit_is_not_below_bound_before() {
        for seed in 1..5 {
            let mut rng = Lcg::new(seed);
            let x = rng.matrix(30, 2, -2.0, 2.0);
            let y = Array1::from_iter(x.rows().into_iter().map(|r| (r[0] * r[1]).tanh()));
            let w = rng.vector(30, 0.1, 3.0);
            let data = WeightedData::new(x, y, w).unwrap();
            let k: Box<dyn Kernel> = Box::new(Matern52Ard::new(0.5, vec![1.0, 1.0]).unwrap());
            let mut gp =
                SparseGp::new(k, rng.matrix(5, 2, -1.0, 1.0), 0.3, 0.01, 0.0, 1e-6).unwrap();
            let before = gp.bound(&data).unwrap();
            let out = fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
            assert_eq!(out.initial_bound, before);
            assert!(out.bound >= before, "seed {seed}: {out:?}");
            assert!(gp.noise_variance() > 0.01);
        }
    }

    #[test]
    fn identical_inputs_do_not_panic() {
        let x = Array2::from_elem((10, 1), 0.5);
        let y = Array1::from_iter((0..10).map(|i| if i % 2 == 0 { 1.0 } else { 0.0 }));
        let data = WeightedData::unweighted(x.clone(), y).unwrap();
        for jitter in [0.0, 1e-6] {
            let k: Box<dyn Kernel> = Box::new(SquaredExponentialArd::new(1.0, vec![1.0]).unwrap());
            let mut gp =
                SparseGp::new(k, Array2::from_elem((3, 1), 0.5), 0.1, 0.0, 0.5, jitter).unwrap();
            let out = fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
            assert!(
                out.bound.is_finite() && out.bound >= out.initial_bound,
                "{out:?}"
            );
            let post = gp.posterior(&data).unwrap();
            let (m, v) = post.predict_point(&[0.5]).unwrap();
            assert!(m.is_finite() && v.is_finite());
        }
    }

    #[test]
    fn bounds_and_fixed_parameters_are_respected() {
        let data = sine_data(80, 2);
        // Lengthscale held below 0.5 (the data want about 1.3).
        let mut gp = start_gp(0.3, 10);
        let opts = FitOptions {
            lengthscale_bounds: Some([0.1, 0.5]),
            variance_bounds: Some([0.5, 2.0]),
            ..FitOptions::default()
        };
        let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
        let l = gp.kernel().lengthscales()[0];
        assert!(l < 0.55, "lengthscale {l}");
        assert!(l > 0.5 * (-AT_BOUND_MARGIN).exp(), "lengthscale {l}");
        assert!(out.at_bound, "{out:?}");
        let v = gp.kernel().variance();
        assert!(v > 0.45 && v < 2.2, "variance {v}");
        // Bounds wide enough for what the data want: nothing ends at one.
        let mut gp = start_gp(0.3, 10);
        let opts = FitOptions {
            lengthscale_bounds: Some([0.05, 20.0]),
            variance_bounds: Some([0.01, 100.0]),
            ..FitOptions::default()
        };
        let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
        assert!(!out.at_bound, "{out:?}");
        // Noise and pseudo-inputs fixed.
        let mut gp = start_gp(1.0, 6);
        let z0 = gp.inducing().to_owned();
        let opts = FitOptions {
            optimise_noise: false,
            optimise_inducing: false,
            ..FitOptions::default()
        };
        let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
        assert!(out.improved);
        assert_eq!(gp.noise_variance(), 0.5);
        assert_eq!(gp.inducing(), z0.view());
        // The mean moves only when it is optimised.
        let mut gp = start_gp(1.0, 6);
        gp.set_mean(2.0).unwrap();
        fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
        assert_eq!(gp.mean(), 2.0);
        gp.set_optimise_mean(true);
        fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
        assert!(gp.mean().abs() < 1.0, "mean {}", gp.mean());
    }

    #[test]
    fn failed_evaluations_are_infinite_costs() {
        let data = sine_data(20, 3);
        let gp = start_gp(1.0, 4);
        let base = gp.packed_params();
        let free: Vec<usize> = (0..base.len()).collect();
        let tracker = RefCell::new(Tracker {
            gp: gp.clone(),
            ws: Workspace::new(),
            cache: None,
            best_cost: f64::INFINITY,
            best_full: base.clone(),
            best_bound: f64::NAN,
            evaluations: 0,
        });
        let layout = Layout {
            free,
            softplus: Vec::new(),
            penalties: Vec::new(),
        };
        let obj = Objective {
            data: &data,
            layout: &layout,
            base: &base,
            strength: 0.0,
            scale: 20.0,
            tracker: &tracker,
        };
        let mut bad = base.clone();
        bad[1] = 1e5; // log-lengthscale overflows
        assert_eq!(obj.cost(&bad).unwrap(), f64::INFINITY);
        assert!(obj.gradient(&bad).unwrap().iter().all(|&g| g == 0.0));
        let good = obj.cost(&base).unwrap();
        assert!(good.is_finite());
        assert_eq!(tracker.borrow().best_full, base);
        // A start far from the optimum with huge gradients still fits.
        let mut gp = start_gp(0.01, 10);
        let out = fit_sparse_gp(&mut gp, &data, &FitOptions::default()).unwrap();
        assert!(out.bound >= out.initial_bound, "{out:?}");
    }

    /// The 2-norm of the gradient of the per-point objective `-F / N` (no bounds, so no
    /// penalty) with respect to every packed parameter but the mean, computed afresh from the
    /// model rather than taken from the optimiser.
    fn per_point_gradient_norm(gp: &SparseGp, data: &WeightedData) -> f64 {
        let (_, grad) = gp.bound_and_grad(data).unwrap();
        let norm = gp
            .packed_gradient(&grad)
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt();
        norm / data.len() as f64
    }

    #[test]
    fn a_fit_out_of_iterations_stops_at_max_iters() {
        let data = sine_data(60, 4);
        let mut gp = start_gp(4.0, 8);
        let opts = FitOptions {
            max_iters: 3,
            ..FitOptions::default()
        };
        let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
        assert_eq!(out.stop, FitStop::MaxIters, "{out:?}");
        assert_eq!(out.iterations, 3);
        assert!(per_point_gradient_norm(&gp, &data) > opts.tolerance_grad);
    }

    #[test]
    fn a_converged_fit_meets_the_gradient_test() {
        let data = sine_data(60, 4);
        let mut gp = start_gp(4.0, 8);
        // The gradient test alone, so that "converged" can be checked from the model.
        let opts = FitOptions {
            max_iters: 1000,
            tolerance_cost: 0.0,
            tolerance_grad: 1e-4,
            ..FitOptions::default()
        };
        let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
        assert_eq!(out.stop, FitStop::Converged, "{out:?}");
        assert!(out.iterations < 1000, "{out:?}");
        let norm = per_point_gradient_norm(&gp, &data);
        assert!(norm < 1e-4, "gradient norm {norm}, {out:?}");
    }

    #[test]
    fn the_served_objective_is_minus_the_bound_with_its_gradient() {
        let data = sine_data(40, 2);
        let gp = start_gp(2.0, 6);
        let objective = FitObjective::new(&gp, &data, &FitOptions::default()).unwrap();
        let start = objective.start();
        let (cost, grad) = objective.evaluate(&start);
        let bound = gp.bound(&data).unwrap();
        assert!(
            (cost + bound).abs() <= 1e-12 * bound.abs(),
            "{cost} {bound}"
        );
        assert_eq!(grad.len(), start.len());
        // Central differences on a kernel parameter, the log-noise and one pseudo-input.
        for i in [0, 2, 3] {
            let h = 1e-5;
            let at = |delta: f64| {
                let mut p = start.clone();
                p[i] += delta;
                objective.evaluate(&p).0
            };
            let fd = (at(h) - at(-h)) / (2.0 * h);
            assert!(
                (fd - grad[i]).abs() <= 1e-5 * (1.0 + fd.abs()),
                "entry {i}: {fd} against {}",
                grad[i]
            );
        }
        let (best, evaluations) = objective.best();
        assert_eq!(evaluations, 7);
        assert!(best >= bound, "{best} {bound}");
    }

    #[test]
    fn softplus_coordinates_round_trip_and_their_gradient_matches_finite_differences() {
        for (y, u) in [(2f64.ln(), 0.0), (1e-12, 1e-12f64.ln()), (40.0, 40.0)] {
            assert!((softplus(u) - y).abs() <= 1e-12 * y, "{u} {}", softplus(u));
            assert!((softplus_inverse(y) - u).abs() <= 1e-9 * u.abs().max(1.0));
        }
        let data = sine_data(40, 5);
        let gp = start_gp(0.7, 5);
        let opts = FitOptions {
            positive_transform: PositiveTransform::Softplus,
            lengthscale_bounds: Some([1.0, 3.0]),
            ..FitOptions::default()
        };
        let log = FitObjective::new(&gp, &data, &FitOptions::default()).unwrap();
        let soft = FitObjective::new(&gp, &data, &opts).unwrap();
        let u0 = soft.start();
        // Kernel variance, lengthscale and noise move in softplus coordinates, Z as it is.
        assert_eq!(soft.layout.softplus, vec![0, 1, 2]);
        assert_eq!(u0[3..], log.start()[3..]);
        for (k, (&u, &theta)) in u0.iter().zip(&log.start()).take(3).enumerate() {
            assert!((softplus(u).ln() - theta).abs() < 1e-12, "{k}");
        }
        let (cost, _) = soft.evaluate(&u0);
        let (log_cost, _) = log.evaluate(&log.start());
        // The same point; only the softplus objective pays the lengthscale's penalty.
        assert!(cost > log_cost);
        assert_gradient_matches_finite_differences(&soft);
    }

    fn assert_gradient_matches_finite_differences(objective: &FitObjective) {
        let u0 = objective.start();
        let (_, grad) = objective.evaluate(&u0);
        for (k, &g) in grad.iter().enumerate() {
            let h = 1e-6;
            let mut up = u0.clone();
            let mut down = u0.clone();
            up[k] += h;
            down[k] -= h;
            let fd = (objective.evaluate(&up).0 - objective.evaluate(&down).0) / (2.0 * h);
            assert!((g - fd).abs() <= 1e-5 * fd.abs().max(1.0), "{k}: {g} {fd}");
        }
    }

    #[test]
    fn softplus_and_log_fits_reach_the_same_optimum() {
        let data = sine_data(120, 1);
        let mut bounds = Vec::new();
        for positive_transform in [PositiveTransform::Log, PositiveTransform::Softplus] {
            let mut gp = start_gp(0.3, 8);
            let opts = FitOptions {
                positive_transform,
                max_iters: 500,
                ..FitOptions::default()
            };
            let out = fit_sparse_gp(&mut gp, &data, &opts).unwrap();
            assert!(out.improved && out.bound > out.initial_bound, "{out:?}");
            assert!((gp.bound(&data).unwrap() - out.bound).abs() < 1e-9 * out.bound.abs());
            bounds.push(out.bound);
        }
        for b in &bounds[1..] {
            assert!((bounds[0] - b).abs() < 1e-3 * bounds[0].abs(), "{bounds:?}");
        }
    }

    /// The progress rule runs L-BFGS in chunks of one solver: with a tolerance that never
    /// stops it, the fit is the unchunked one, bit for bit; with a loose one it stops early,
    /// as converged, once a window gains too little.
    #[test]
    fn the_progress_rule_carries_the_solver_over_and_stops_a_stalled_fit() {
        let data = sine_data(120, 1);
        let plain = FitOptions {
            max_iters: 40,
            tolerance_grad: 0.0,
            tolerance_cost: 0.0,
            ..FitOptions::default()
        };
        let fit = |opts: &FitOptions| {
            let mut gp = start_gp(0.3, 12);
            let out = fit_sparse_gp(&mut gp, &data, opts).unwrap();
            (out, gp.packed_params())
        };
        let (out, params) = fit(&plain);
        let chunked = FitOptions {
            tolerance_progress: 1e-300,
            progress_window: 7,
            ..plain.clone()
        };
        let (chunked_out, chunked_params) = fit(&chunked);
        assert_eq!(chunked_out, out);
        assert_eq!(chunked_params, params);

        let loose = FitOptions {
            tolerance_progress: 1e-2,
            progress_window: 5,
            ..plain.clone()
        };
        let (early, _) = fit(&loose);
        assert_eq!(early.stop, FitStop::Converged, "{early:?}");
        assert!(
            early.termination.contains("tolerance_progress"),
            "{early:?}"
        );
        assert!(
            early.iterations < out.iterations && early.iterations % 5 == 0,
            "{early:?}"
        );
        assert!(early.bound > early.initial_bound && early.bound <= out.bound);
    }

    #[test]
    fn options_serde_and_validation() {
        let o: FitOptions = serde_json::from_str(r#"{"max_iters": 5}"#).unwrap();
        assert_eq!(o.max_iters, 5);
        assert_eq!(o.positive_transform, PositiveTransform::Log);
        let o: FitOptions = serde_json::from_str(r#"{"positive_transform": "softplus"}"#).unwrap();
        assert_eq!(o.positive_transform, PositiveTransform::Softplus);
        let written = serde_json::to_string(&FitOptions::default()).unwrap();
        for unwritten in [
            "positive_transform",
            "tolerance_progress",
            "progress_window",
        ] {
            assert!(!written.contains(unwritten), "{written}");
        }
        assert!(serde_json::from_str::<FitOptions>(r#"{"positive_transform": "exp"}"#).is_err());
        assert_eq!(o.lbfgs_memory, FitOptions::default().lbfgs_memory);
        assert!(serde_json::from_str::<FitOptions>(r#"{"max_iter": 5}"#).is_err());
        let back: FitOptions =
            serde_json::from_str(&serde_json::to_string(&FitOptions::default()).unwrap()).unwrap();
        assert_eq!(back, FitOptions::default());
        for bad in [
            FitOptions {
                lengthscale_bounds: Some([0.0, 1.0]),
                ..FitOptions::default()
            },
            FitOptions {
                variance_bounds: Some([2.0, 1.0]),
                ..FitOptions::default()
            },
            FitOptions {
                tolerance_grad: f64::NAN,
                ..FitOptions::default()
            },
            FitOptions {
                lbfgs_memory: 0,
                ..FitOptions::default()
            },
            FitOptions {
                progress_window: 0,
                ..FitOptions::default()
            },
            FitOptions {
                tolerance_progress: -1.0,
                ..FitOptions::default()
            },
        ] {
            assert!(matches!(bad.validate(), Err(GpError::InvalidValue { .. })));
            let mut gp = start_gp(1.0, 3);
            let data = sine_data(5, 1);
            assert!(fit_sparse_gp(&mut gp, &data, &bad).is_err());
        }
        let mut gp = start_gp(1.0, 3);
        let wrong = WeightedData::unweighted(Array2::zeros((4, 2)), Array1::zeros(4)).unwrap();
        assert!(matches!(
            fit_sparse_gp(&mut gp, &wrong, &FitOptions::default()),
            Err(GpError::ShapeMismatch { .. })
        ));
        let zero_iters = FitOptions {
            max_iters: 0,
            ..FitOptions::default()
        };
        let data = sine_data(5, 1);
        let p0 = gp.packed_params();
        let out = fit_sparse_gp(&mut gp, &data, &zero_iters).unwrap();
        assert_eq!(out.iterations, 0);
        assert_eq!(gp.packed_params(), p0);
    }
}
