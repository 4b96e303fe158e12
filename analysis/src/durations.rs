//! The reference method's learned durations at a few states, over seeds
//! ([`learned_durations`]), from `policy.csv`. The Markdown page is [`crate::report`].

use crate::data::{PolicyRow, Results};
use crate::options::FigureOptions;
use crate::stats::mean_std;
use crate::task::ResolvedTask;
use std::collections::BTreeMap;

/// The mean of `values`, NaN for none (the tables show "n/a").
fn mean_or_nan(values: &[f64]) -> f64 {
    if values.is_empty() {
        f64::NAN
    } else {
        mean_std(values).0
    }
}

/// The reference method's learned durations at a few states.
#[derive(Clone, Debug, PartialEq)]
pub struct LearnedDurations {
    /// The method.
    pub method: String,
    /// One entry per requested state.
    pub states: Vec<StateDurations>,
    /// Durations are rounded and clipped to `1..=tau_max`.
    pub tau_max: u32,
    /// Label of the action-probability row (`None`: continuous actions, no such row).
    pub action_label: Option<String>,
    /// The state asked for the per-seed durations (`None`: no state known).
    pub per_seed_state: Option<f64>,
    /// Per seed, the rounded duration at the grid state nearest to `per_seed_state`.
    pub per_seed: Vec<(u64, Option<u32>)>,
    /// The grid state used for the per-seed durations (`None` without data).
    pub per_seed_state_used: Option<f64>,
}

/// Learned durations at one state, over seeds.
#[derive(Clone, Debug, PartialEq)]
pub struct StateDurations {
    /// The state asked for.
    pub requested: f64,
    /// The grid state used (nearest to `requested`; `None` when no seed has a row near it).
    pub used: Option<f64>,
    /// Seeds contributing.
    pub n: usize,
    /// Mean over seeds of the rounded (and clipped) duration mean.
    pub rounded_mean: f64,
    /// Mean and std over seeds of the duration mean before rounding.
    pub raw: (f64, f64),
    /// Mean over seeds of the probability of action index 1 there (NaN when the policy has
    /// none).
    pub p_action1: f64,
}

/// The row nearest to `s` among `rows` (sorted by state), if it lies within half a grid step
/// (or within 0.5 for a single row).
fn nearest(rows: &[PolicyRow], s: f64) -> Option<&PolicyRow> {
    let best = rows
        .iter()
        .filter(|r| r.state.is_finite())
        .min_by(|a, b| (a.state - s).abs().total_cmp(&(b.state - s).abs()))?;
    let step = if rows.len() >= 2 {
        let (lo, hi) = (rows[0].state, rows[rows.len() - 1].state);
        (hi - lo).abs() / (rows.len() - 1) as f64
    } else {
        1.0
    };
    ((best.state - s).abs() <= 0.5 * step + 1e-9).then_some(best)
}

/// The reference method's learned durations at the report states and, per seed, at the
/// per-seed state (both from [`ResolvedTask`]: the options, else the task, else the data;
/// `None` when `policy.csv` has no duration of the reference).
pub fn learned_durations(results: &Results, opts: &FigureOptions) -> Option<LearnedDurations> {
    let task = ResolvedTask::new(results, opts);
    let by_seed: BTreeMap<u64, Vec<PolicyRow>> = results
        .policy_by_seed(&opts.reference)
        .into_iter()
        .map(|(seed, rows)| {
            let rows: Vec<_> = rows
                .into_iter()
                .filter(|r| r.duration_mean.is_some_and(f64::is_finite))
                .collect();
            (seed, rows)
        })
        .filter(|(_, rows)| !rows.is_empty())
        .collect();
    if by_seed.is_empty() {
        return None;
    }
    let states = task
        .report_states
        .iter()
        .map(|&s| {
            let hits: Vec<&PolicyRow> = by_seed
                .values()
                .filter_map(|rows| nearest(rows, s))
                .collect();
            let raw: Vec<f64> = hits.iter().filter_map(|r| r.duration_mean).collect();
            let rounded: Vec<f64> = raw
                .iter()
                .map(|&d| f64::from(task.round_duration(d)))
                .collect();
            let p: Vec<f64> = hits
                .iter()
                .filter_map(|r| r.p_action1)
                .filter(|p| p.is_finite())
                .collect();
            StateDurations {
                requested: s,
                used: hits.first().map(|r| r.state),
                n: raw.len(),
                rounded_mean: mean_or_nan(&rounded),
                raw: if raw.is_empty() {
                    (f64::NAN, f64::NAN)
                } else {
                    mean_std(&raw)
                },
                p_action1: mean_or_nan(&p),
            }
        })
        .collect();
    let mut per_seed_state_used = None;
    let per_seed = match task.duration_state {
        Some(state) => by_seed
            .iter()
            .map(|(seed, rows)| {
                let hit = nearest(rows, state);
                if per_seed_state_used.is_none() {
                    per_seed_state_used = hit.map(|r| r.state);
                }
                (
                    *seed,
                    hit.and_then(|r| r.duration_mean)
                        .map(|d| task.round_duration(d)),
                )
            })
            .collect(),
        None => Vec::new(),
    };
    Some(LearnedDurations {
        method: opts.reference.clone(),
        states,
        tau_max: task.tau_max,
        action_label: task.action_label,
        per_seed_state: task.duration_state,
        per_seed,
        per_seed_state_used,
    })
}
