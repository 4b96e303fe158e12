//! The learned policies of a task whose observation has two inputs or more, from
//! `policy-slice.csv`: per seed of a method, a grid over the two inputs that matter most, the
//! others held at their medians over the states the run's greedy evaluation decided at
//! ([`policy_slices`]). The figures are drawn by the `heatmap` module, the report's words
//! written by [`crate::report`].

use crate::data::{PolicySliceRow, Results};
use gpstps_format::SliceChoice;
use std::collections::BTreeMap;

/// One seed's slice of a method's learned policies.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicySlice {
    /// The seed.
    pub seed: u64,
    /// The inputs varied along x and y (indices into the observation).
    pub inputs: [usize; 2],
    /// How the run chose them.
    pub chosen_by: SliceChoice,
    /// Every input's median over the visited states; the inputs other than `inputs` are held
    /// at these.
    pub medians: Vec<f64>,
    /// The distinct values of the x input, ascending.
    pub xs: Vec<f64>,
    /// The distinct values of the y input, ascending.
    pub ys: Vec<f64>,
    /// The grid points, in file order.
    pub rows: Vec<PolicySliceRow>,
}

/// The distinct values of `values`, ascending.
fn distinct(values: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    v.dedup_by(|a, b| a.total_cmp(b).is_eq());
    v
}

impl PolicySlice {
    /// The inputs held fixed, with the values they are held at.
    pub fn held(&self) -> Vec<(usize, f64)> {
        self.medians
            .iter()
            .enumerate()
            .filter(|(i, _)| !self.inputs.contains(i))
            .map(|(i, &v)| (i, v))
            .collect()
    }

    /// The smallest, mean and largest duration mean (before rounding) over the grid.
    pub fn duration_spread(&self) -> (f64, f64, f64) {
        let d: Vec<f64> = self.rows.iter().map(|r| r.duration_mean).collect();
        let lo = d.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = d.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let mean = d.iter().sum::<f64>() / d.len().max(1) as f64;
        (lo, mean, hi)
    }

    /// For discrete actions (one index per row), each greedy action's share of the grid
    /// points, by action index; empty for continuous actions.
    pub fn action_shares(&self) -> BTreeMap<usize, f64> {
        let mut counts: BTreeMap<usize, usize> = BTreeMap::new();
        for r in &self.rows {
            match r.action.as_slice() {
                [a] if r.p_action.is_some() && *a >= 0.0 && a.fract() == 0.0 => {
                    *counts.entry(*a as usize).or_default() += 1;
                }
                _ => return BTreeMap::new(),
            }
        }
        let n = self.rows.len().max(1) as f64;
        counts.into_iter().map(|(a, c)| (a, c as f64 / n)).collect()
    }
}

/// The name of observation input `i` in figures and reports. The results format records no
/// names of the observation's inputs, so they are named by index: `obs[i]`.
pub fn input_name(i: usize) -> String {
    format!("obs[{i}]")
}

/// How a slice's inputs were chosen, in words.
pub fn choice_text(choice: SliceChoice) -> &'static str {
    match choice {
        SliceChoice::ActionLengthscales => {
            "the shortest lengthscales of the action policy, relative to the inputs' spread"
        }
        SliceChoice::DurationLengthscales => {
            "the shortest lengthscales of the duration policy, relative to the inputs' spread"
        }
        SliceChoice::VisitedSpread => "the widest spread of the visited states",
    }
}

/// The slices of `method` in `policy-slice.csv`, one per seed in seed order. A seed's slice is
/// that of its first row: rows of another pair of inputs (in a hand-made file) are left out.
pub fn policy_slices(results: &Results, method: &str) -> Vec<PolicySlice> {
    let mut by_seed: BTreeMap<u64, Vec<&PolicySliceRow>> = BTreeMap::new();
    for r in results
        .policy_slice
        .iter()
        .flatten()
        .filter(|r| r.method == method)
    {
        by_seed.entry(r.seed).or_default().push(r);
    }
    by_seed
        .into_iter()
        .map(|(seed, rows)| {
            let first = rows[0];
            let rows: Vec<PolicySliceRow> = rows
                .into_iter()
                .filter(|r| (r.input_x, r.input_y) == (first.input_x, first.input_y))
                .cloned()
                .collect();
            PolicySlice {
                seed,
                inputs: [first.input_x as usize, first.input_y as usize],
                chosen_by: first.chosen_by,
                medians: first.medians.clone(),
                xs: distinct(rows.iter().map(|r| r.x)),
                ys: distinct(rows.iter().map(|r| r.y)),
                rows,
            }
        })
        .collect()
}
