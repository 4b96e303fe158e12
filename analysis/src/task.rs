//! The labels, duration limit and states that figures and reports use: the folder's task
//! ([`TaskFacts`], from its manifest) with [`FigureOptions`] applied on top, and neutral
//! values from the data for a folder without a manifest.

use crate::data::Results;
use crate::options::FigureOptions;
use gpstps_format::{ActionSpace, TaskFacts};

/// Duration limit used only when neither the options, the task nor the data give one.
pub const FALLBACK_TAU_MAX: u32 = 6;

/// About this many states are listed in a report's learned-durations table by default.
pub const REPORT_STATE_COUNT: usize = 7;

/// Whether the task's actions are continuous (`false` without a task).
pub fn is_continuous(task: Option<&TaskFacts>) -> bool {
    task.is_some_and(|t| matches!(t.action_space, ActionSpace::Continuous { .. }))
}

/// Name of action `i`: the task's own name, else the neutral `action i`.
pub fn action_name(task: Option<&TaskFacts>, i: usize) -> String {
    match task {
        Some(t) => t.action_name(i),
        None => format!("action {i}"),
    }
}

/// The 1-D state interval to list durations over: the policy grid's span, else the
/// observation range of a 1-D task (finite, non-empty spans only).
pub fn state_span(task: &TaskFacts) -> Option<(f64, f64)> {
    let grid = task.policy_grid.as_deref().and_then(span);
    grid.or_else(|| {
        let (lo, hi) = task.observation_range.as_ref()?;
        match (lo.as_slice(), hi.as_slice()) {
            ([lo], [hi]) if lo.is_finite() && hi.is_finite() && lo <= hi => Some((*lo, *hi)),
            _ => None,
        }
    })
}

/// The smallest and largest finite value of `values`.
fn span(values: &[f64]) -> Option<(f64, f64)> {
    let mut it = values.iter().copied().filter(|v| v.is_finite());
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), v| (lo.min(v), hi.max(v))))
}

/// About `count` evenly spaced tidy states in `[lo, hi]`: the multiples of a step of the form
/// 1, 2, 2.5, 4 or 5 times a power of ten that lie in the interval, the step chosen so that
/// their number is nearest to `count` (on a tie, the one spanning more of the interval, then
/// the finer step). `0..8` gives 0, 1, ..., 8; `0..24` gives 0, 4, ..., 24; `-1.2..0.6` gives
/// -1, -0.75, ..., 0.5. A single point gives `[lo]`, a non-finite or reversed interval nothing.
pub fn tidy_states(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    tidy_states_on(lo, hi, count, &[])
}

/// [`tidy_states`], preferring steps whose states all lie on `grid` (the states a policy is
/// tabulated at, so that none falls between two of them; `-1..1` by 0.1 gives -1, -0.5, ..., 1
/// rather than steps of 0.25). Without such a step, or with an empty `grid`, any step is used.
pub fn tidy_states_on(lo: f64, hi: f64, count: usize, grid: &[f64]) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi < lo {
        return Vec::new();
    }
    let span = hi - lo;
    let count = count.max(2);
    if span <= f64::EPSILON * lo.abs().max(1.0) {
        return vec![lo];
    }
    let raw = span / (count - 1) as f64;
    let base = raw.log10().floor() as i32;
    let mut sorted: Vec<f64> = grid.iter().copied().filter(|g| g.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let on_grid = |v: f64| {
        let tol = 1e-6 * v.abs().max(1.0);
        let i = sorted.partition_point(|&g| g < v - tol);
        sorted.get(i).is_some_and(|&g| (g - v).abs() <= tol)
    };
    // A step on the grid is preferred only if it gives at least half the states asked for
    // (or every grid point in the interval, if fewer): a grid no tidy step divides would
    // otherwise win with the single state `lo`.
    let in_range = sorted.iter().filter(|&&g| g >= lo && g <= hi).count();
    let needed = count.div_ceil(2).min(in_range).max(2);
    // Candidates: (on the grid, states); the best is picked below.
    let mut candidates: Vec<(bool, f64, Vec<f64>)> = Vec::new();
    for exp in [base - 1, base, base + 1] {
        for m in [1.0, 2.0, 2.5, 4.0, 5.0] {
            // m × 10^exp, divided rather than multiplied for negative powers so that 0.1 is
            // exactly the literal 0.1 (and the states print tidily).
            let scale = 10f64.powi(exp.abs());
            let value_of = |k: f64| {
                if exp < 0 {
                    k * m / scale
                } else {
                    k * m * scale
                }
            };
            let step = value_of(1.0);
            let first = (lo / step - 1e-9).ceil();
            let last = (hi / step + 1e-9).floor();
            if last < first || last - first > 1000.0 {
                continue;
            }
            let states: Vec<f64> = (0..=(last - first) as i64)
                .map(|k| value_of(first + k as f64))
                .collect();
            let fits = states.len() >= needed && states.iter().all(|&v| on_grid(v));
            candidates.push((fits, step, states));
        }
    }
    let any_fits = candidates.iter().any(|c| c.0);
    let key = |(_, step, states): &(bool, f64, Vec<f64>)| {
        let covered = states.last().unwrap_or(&lo) - states.first().unwrap_or(&lo);
        (states.len().abs_diff(count), -covered, *step)
    };
    candidates
        .into_iter()
        .filter(|c| c.0 || !any_fits)
        .min_by(|a, b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(ka.2.total_cmp(&kb.2))
        })
        .map(|c| c.2)
        .unwrap_or_else(|| vec![lo, hi])
}

/// The labels, duration limit and states of one results folder: the options where they are
/// set, else the folder's task, else neutral values from the data.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedTask {
    /// Label of the action-probability axis and report row, `P(<name of action 1>)`; `None`
    /// for a continuous-action task (no such figure or row).
    pub action_label: Option<String>,
    /// Durations are rounded and clipped to `1..=tau_max`.
    pub tau_max: u32,
    /// States at which the report lists the learned durations.
    pub report_states: Vec<f64>,
    /// State whose rounded duration the report lists per seed (`None`: no state known).
    pub duration_state: Option<f64>,
}

impl ResolvedTask {
    /// Resolve `opts` against `results` (see the fields of [`FigureOptions`]).
    pub fn new(results: &Results, opts: &FigureOptions) -> Self {
        let task = results.task();
        let action_label = if is_continuous(task) {
            None
        } else {
            Some(
                opts.action_label
                    .clone()
                    .unwrap_or_else(|| format!("P({})", action_name(task, 1))),
            )
        };
        let tau_max = opts
            .tau_max
            .or(task.map(|t| t.tau_max).filter(|&t| t >= 1))
            .or_else(|| data_tau_max(results))
            .unwrap_or(FALLBACK_TAU_MAX)
            .max(1);
        let report_states = opts.report_states.clone().unwrap_or_else(|| {
            let grid: Vec<f64> = match task.and_then(|t| t.policy_grid.as_ref()) {
                Some(g) => g.clone(),
                None => results
                    .policy_by_seed(&opts.reference)
                    .values()
                    .flatten()
                    .map(|r| r.state)
                    .collect(),
            };
            task.and_then(state_span)
                .or_else(|| span(&grid))
                .map(|(lo, hi)| tidy_states_on(lo, hi, REPORT_STATE_COUNT, &grid))
                .unwrap_or_default()
        });
        let duration_state = opts.duration_state.or(report_states.first().copied());
        ResolvedTask {
            action_label,
            tau_max,
            report_states,
            duration_state,
        }
    }

    /// Round a real duration and clip it to `1..=tau_max` like the policies do (a NaN or
    /// negative infinity gives 1, positive infinity `tau_max`).
    pub fn round_duration(&self, value: f64) -> u32 {
        round_duration(value, self.tau_max)
    }
}

/// Round `value` and clip it to `1..=tau_max` (NaN and negative infinity give 1, positive
/// infinity `tau_max`).
pub fn round_duration(value: f64, tau_max: u32) -> u32 {
    let tau_max = tau_max.max(1);
    if !value.is_finite() {
        return if value == f64::INFINITY { tau_max } else { 1 };
    }
    value.round().clamp(1.0, f64::from(tau_max)) as u32
}

/// The largest rounded duration mean in `policy.csv` (at least 1), for folders whose task
/// does not say.
fn data_tau_max(results: &Results) -> Option<u32> {
    results
        .policy
        .iter()
        .flatten()
        .filter_map(|r| r.duration_mean)
        .filter(|d| d.is_finite())
        .map(|d| d.round().clamp(1.0, f64::from(u32::MAX)) as u32)
        .max()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tidy() {
        let s = |lo, hi| tidy_states(lo, hi, 7);
        assert_eq!(s(0.0, 8.0), (0..=8).map(f64::from).collect::<Vec<_>>());
        assert_eq!(s(0.0, 24.0), vec![0.0, 4.0, 8.0, 12.0, 16.0, 20.0, 24.0]);
        assert_eq!(s(0.0, 1.0), vec![0.0, 0.2, 0.4, 0.6, 0.8, 1.0]);
        assert_eq!(s(-1.2, 0.6), vec![-1.0, -0.75, -0.5, -0.25, 0.0, 0.25, 0.5]);
        assert_eq!(s(0.0, 6.0), (0..=6).map(f64::from).collect::<Vec<_>>());
        assert_eq!(s(3.0, 3.0), vec![3.0]);
        assert!(s(f64::NAN, 1.0).is_empty());
        assert!(s(2.0, 1.0).is_empty());
        let wide = s(0.0, 1e6);
        assert!((5..=9).contains(&wide.len()), "{wide:?}");
        let grid: Vec<f64> = (0..21).map(|k| -1.0 + k as f64 * 0.1).collect();
        assert_eq!(
            tidy_states_on(-1.0, 1.0, 7, &grid),
            vec![-1.0, -0.5, 0.0, 0.5, 1.0]
        );
        let grid: Vec<f64> = (0..81).map(|k| k as f64 * 0.1).collect();
        assert_eq!(
            tidy_states_on(0.0, 8.0, 7, &grid),
            (0..=8).map(f64::from).collect::<Vec<_>>()
        );
        // A coarse grid: only its own points.
        assert_eq!(tidy_states_on(0.0, 1.0, 7, &[0.0, 1.0]), vec![0.0, 1.0]);
        // No step fits the grid: any step.
        assert_eq!(tidy_states_on(0.0, 1.0, 7, &[0.05, 0.95]).len(), 6);
        // A grid that no tidy step divides (steps of 1.5 over 0..120): any step, not the
        // single state 0 that lies on it.
        let grid: Vec<f64> = (0..81).map(|k| k as f64 * 1.5).collect();
        assert_eq!(
            tidy_states_on(0.0, 120.0, 7, &grid),
            (0..=6).map(|k| f64::from(k) * 20.0).collect::<Vec<_>>()
        );
    }

    #[test]
    fn rounding() {
        assert_eq!(round_duration(2.5, 6), 3);
        assert_eq!(round_duration(-3.0, 6), 1);
        assert_eq!(round_duration(9.2, 6), 6);
        assert_eq!(round_duration(f64::NAN, 6), 1);
        assert_eq!(round_duration(f64::INFINITY, 4), 4);
        assert_eq!(round_duration(3.0, 0), 1);
    }
}
