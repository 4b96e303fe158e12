//! The learned policies of a task whose observation has two inputs or more, as a slice
//! (`policy-slice.csv`): a grid over the two inputs that matter most, every other input held
//! at its median over the visited states, the observations the run's final greedy evaluation
//! decided at.
//!
//! Which two inputs ([`choose_inputs`]): those with the shortest lengthscales of the learned
//! action policy, each divided by its input's spread over the visited states (their standard
//! deviation) so that units do not decide; else the same of the duration policy; else the
//! two with the largest spread ([`SliceChoice`]). Each input's range is the task's
//! observation range where that gives a finite one, else the visited range.

use crate::env::Action;
use crate::episode::Episode;
use crate::error::PolicyError;
use crate::learner::Agent;
use crate::stats::mean_std;
use serde::{Deserialize, Serialize};

pub use gpstps_format::SliceChoice;

/// Points per axis of a slice's grid, so `SLICE_POINTS²` points per run.
pub const SLICE_POINTS: usize = 25;

/// A run's learned policies on a slice through two inputs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicySlice {
    /// The inputs varied along x and y (indices into the observation), the one that matters
    /// most first.
    pub inputs: [usize; 2],
    /// How they were chosen.
    pub chosen_by: SliceChoice,
    /// Every input's median over the visited states: the slice holds the inputs other than
    /// `inputs` at these.
    pub medians: Vec<f64>,
    /// The grid points, x outer, y inner, each ascending.
    pub points: Vec<SlicePoint>,
}

/// The learned policies at one point of a slice.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SlicePoint {
    /// The value of the slice's x input.
    pub x: f64,
    /// The value of the slice's y input.
    pub y: f64,
    /// The greedy action there.
    pub action: Action,
    /// The probability of that action (`None` for continuous policies).
    pub p_action: Option<f64>,
    /// Mean duration before rounding, at the greedy action for pi_tau(tau | s, a).
    pub duration_mean: f64,
    /// Standard deviation of the sampled duration before rounding.
    pub duration_std: f64,
}

/// The observations at the decisions of `episodes`.
pub fn visited_states(episodes: &[Episode]) -> Vec<Vec<f64>> {
    episodes
        .iter()
        .flat_map(|e| e.decisions.iter().map(|d| d.observation.clone()))
        .collect()
}

/// A slice is held at the medians of the decisions of at most this many of the final greedy
/// evaluation's episodes (the first ones), so that its memory does not grow with a long
/// evaluation.
pub const SLICE_EPISODES: usize = 1000;

/// Input `i` of every state of `states` (states too short to have one are skipped).
fn column(states: &[&[f64]], i: usize) -> Vec<f64> {
    states.iter().filter_map(|s| s.get(i).copied()).collect()
}

/// The median of `values` (the mean of the middle two for an even count); `None` for none.
fn median(values: &[f64]) -> Option<f64> {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    match n {
        0 => None,
        _ if n % 2 == 1 => Some(sorted[n / 2]),
        _ => Some(0.5 * (sorted[n / 2 - 1] + sorted[n / 2])),
    }
}

/// The two inputs with the smallest `score` (ties to the lower index), if at least two have
/// a finite one.
fn two_smallest(score: impl Fn(usize) -> f64, dim: usize) -> Option<[usize; 2]> {
    let mut ranked: Vec<(f64, usize)> = (0..dim)
        .map(|i| (score(i), i))
        .filter(|(s, _)| s.is_finite())
        .collect();
    ranked.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    match ranked.as_slice() {
        [a, b, ..] => Some([a.1, b.1]),
        _ => None,
    }
}

/// The two inputs that matter most to a policy with `lengthscales`, each relative to the
/// input's `spreads` entry; `None` when the lengthscales do not fit (another length, or fewer
/// than two inputs with a positive finite lengthscale and a positive spread).
fn by_lengthscales(lengthscales: Option<&[f64]>, spreads: &[f64]) -> Option<[usize; 2]> {
    let ls = lengthscales.filter(|ls| ls.len() == spreads.len())?;
    let relative = |i: usize| {
        let (l, s) = (ls[i], spreads[i]);
        // An input that never varied in the visited states cannot matter there.
        if l > 0.0 && s > 0.0 {
            l / s
        } else {
            f64::INFINITY
        }
    };
    two_smallest(relative, spreads.len())
}

/// Which two inputs a slice varies, from the learned policies' lengthscales (one per input,
/// when they have them) and each input's spread over the visited states (see the module
/// docs). `spreads` has one entry per input, at least two.
pub fn choose_inputs(
    action_lengthscales: Option<&[f64]>,
    duration_lengthscales: Option<&[f64]>,
    spreads: &[f64],
) -> ([usize; 2], SliceChoice) {
    if let Some(inputs) = by_lengthscales(action_lengthscales, spreads) {
        return (inputs, SliceChoice::ActionLengthscales);
    }
    if let Some(inputs) = by_lengthscales(duration_lengthscales, spreads) {
        return (inputs, SliceChoice::DurationLengthscales);
    }
    let wide = |i: usize| match spreads[i] {
        s if s.is_finite() => -s,
        _ => f64::MAX,
    };
    let inputs = two_smallest(wide, spreads.len()).unwrap_or([0, 1]);
    (inputs, SliceChoice::VisitedSpread)
}

/// The range of input `i` over the slice: the task's observation range where that is finite
/// and not empty, else the range of `values` (widened around a single value).
fn input_range(range: Option<&(Vec<f64>, Vec<f64>)>, i: usize, values: &[f64]) -> (f64, f64) {
    if let Some((lo, hi)) = range {
        if let (Some(&lo), Some(&hi)) = (lo.get(i), hi.get(i)) {
            if lo.is_finite() && hi.is_finite() && lo < hi {
                return (lo, hi);
            }
        }
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if lo < hi {
        (lo, hi)
    } else {
        let half = 0.5 * lo.abs().max(1.0);
        (lo - half, lo + half)
    }
}

/// `points` evenly spaced values from `lo` to `hi`, both ends exactly (interpolated as
/// `lo (1 - t) + hi t`: `lo + 24 step` can miss `hi` by a rounding).
fn axis(lo: f64, hi: f64, points: usize) -> Vec<f64> {
    let last = (points - 1) as f64;
    (0..points)
        .map(|k| {
            let t = k as f64 / last;
            lo * (1.0 - t) + hi * t
        })
        .collect()
}

/// The learned policies of `agent` on a slice of `points` x `points` through the two inputs
/// that matter most, the others at their medians over `visited` (the observations at the
/// decisions of the run's final greedy evaluation, see [`SLICE_EPISODES`]); `range` is the
/// task's observation range, if it gives one. `None` for observations of fewer than two
/// inputs, or when nothing was visited.
pub fn tabulate_slice(
    agent: &Agent,
    observation_dim: usize,
    visited: &[Vec<f64>],
    range: Option<&(Vec<f64>, Vec<f64>)>,
    points: usize,
) -> Result<Option<PolicySlice>, PolicyError> {
    let states: Vec<&[f64]> = visited
        .iter()
        .map(Vec::as_slice)
        .filter(|s| s.len() == observation_dim && s.iter().all(|v| v.is_finite()))
        .collect();
    if observation_dim < 2 || states.is_empty() {
        return Ok(None);
    }
    let columns: Vec<Vec<f64>> = (0..observation_dim).map(|i| column(&states, i)).collect();
    let medians: Vec<f64> = columns.iter().map(|c| median(c).unwrap_or(0.0)).collect();
    let spreads: Vec<f64> = columns.iter().map(|c| mean_std(c).1).collect();
    let action_ls = agent.action.input_lengthscales();
    let duration_ls = agent.duration.input_lengthscales(observation_dim);
    let (inputs, chosen_by) = choose_inputs(action_ls.as_deref(), duration_ls.as_deref(), &spreads);
    let [ix, iy] = inputs;
    let points = points.max(2);
    let (x_lo, x_hi) = input_range(range, ix, &columns[ix]);
    let (y_lo, y_hi) = input_range(range, iy, &columns[iy]);
    let ys = axis(y_lo, y_hi, points);
    let mut grid = Vec::with_capacity(points * points);
    for x in axis(x_lo, x_hi, points) {
        for &y in &ys {
            let mut obs = medians.clone();
            obs[ix] = x;
            obs[iy] = y;
            let action = agent.action.mode(&obs)?;
            let p_action = match (agent.action.probabilities(&obs)?, action.index()) {
                (Some(p), Some(i)) => p.get(i).copied(),
                _ => None,
            };
            grid.push(SlicePoint {
                x,
                y,
                p_action,
                duration_mean: agent.duration.mean(&obs, &action)?,
                duration_std: agent.duration.std(&obs, &action)?,
                action,
            });
        }
    }
    Ok(Some(PolicySlice {
        inputs,
        chosen_by,
        medians,
        points: grid,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_axis_ends_exactly_at_its_range() {
        // CartPole's angle limit: lo + 24 * step rounds to one ulp above hi.
        let hi = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
        let a = axis(-hi, hi, 25);
        assert_eq!((a.len(), a[0], a[24]), (25, -hi, hi));
        assert!(a.windows(2).all(|w| w[0] < w[1]), "{a:?}");
        let step = 2.0 * hi / 24.0;
        assert!(a
            .iter()
            .enumerate()
            .all(|(k, v)| (v - (-hi + step * k as f64)).abs() < 1e-15));
    }

    #[test]
    fn lengthscales_count_relative_to_the_spread() {
        // Input 1 has the longest lengthscale in its own units, but its states spread over
        // 100 of them: relative to the spread it is the shortest.
        let spreads = [1.0, 100.0, 2.0];
        let (inputs, by) = choose_inputs(Some(&[0.5, 5.0, 0.4]), None, &spreads);
        assert_eq!((inputs, by), ([1, 2], SliceChoice::ActionLengthscales));
        assert_eq!(
            choose_inputs(Some(&[0.5, 500.0, 0.4]), None, &spreads).0,
            [2, 0]
        );
    }

    #[test]
    fn the_choice_falls_back_in_order() {
        let spreads = [1.0, 3.0, 2.0];
        // No action lengthscales (or of another length): the duration policy's.
        for action in [None, Some(&[1.0, 1.0][..])] {
            assert_eq!(
                choose_inputs(action, Some(&[9.0, 1.0, 1.0]), &spreads),
                ([1, 2], SliceChoice::DurationLengthscales)
            );
        }
        // Neither: the widest inputs.
        assert_eq!(
            choose_inputs(None, None, &spreads),
            ([1, 2], SliceChoice::VisitedSpread)
        );
        // An input that never varied does not count as relevant, whatever its lengthscale.
        assert_eq!(
            choose_inputs(Some(&[0.1, 1.0, 1.0]), None, &[0.0, 1.0, 2.0]),
            ([2, 1], SliceChoice::ActionLengthscales)
        );
        // No spread anywhere: the first two inputs.
        assert_eq!(
            choose_inputs(Some(&[1.0, 2.0]), None, &[0.0, 0.0]),
            ([0, 1], SliceChoice::VisitedSpread)
        );
    }

    #[test]
    fn medians_and_ranges() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&[]), None);
        let range = (vec![-1.0, f64::NEG_INFINITY], vec![1.0, f64::INFINITY]);
        assert_eq!(input_range(Some(&range), 0, &[0.2, 0.3]), (-1.0, 1.0));
        assert_eq!(input_range(Some(&range), 1, &[0.2, -0.3]), (-0.3, 0.2));
        assert_eq!(input_range(None, 0, &[4.0, 4.0]), (2.0, 6.0));
        let a = axis(-1.0, 1.0, 5);
        assert_eq!(a, vec![-1.0, -0.5, 0.0, 0.5, 1.0]);
    }
}
