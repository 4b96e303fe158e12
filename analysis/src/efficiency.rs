//! Sample efficiency: the episodes a method's runs take until their training batch's mean
//! return first reaches a threshold, read from `curves.csv` ([`episodes_to_threshold`]).
//!
//! A run's count is the `episodes` column (episodes sampled so far, that batch included) of
//! its first iteration whose batch mean return is at least the threshold; a run that never
//! gets there has none. The median over a method's seeds counts such a run as never
//! reaching it (infinitely many episodes): with an even number of seeds it is the mean of
//! the two middle counts, and none if either of them is none.

use gpstps_format::rows::CurveRow;
use std::collections::BTreeMap;

/// One method's episodes to a threshold.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodesToThreshold {
    /// The method.
    pub method: String,
    /// Per seed (in seed order): the episodes until the training batch mean first reached
    /// the threshold, `None` if it never did.
    pub per_seed: Vec<(u64, Option<u64>)>,
    /// The median over seeds (see the [module docs](self)); `None` when more than half
    /// of the seeds never reached the threshold, or when there are no seeds.
    pub median: Option<f64>,
}

impl EpisodesToThreshold {
    /// Seeds that reached the threshold.
    pub fn reached(&self) -> usize {
        self.per_seed.iter().filter(|(_, e)| e.is_some()).count()
    }
}

/// Per method of `methods` (in that order; a method without curve rows is left out), the
/// episodes until each seed's training batch mean return first reached `threshold`.
pub fn episodes_to_threshold(
    curves: &[CurveRow],
    methods: &[String],
    threshold: f64,
) -> Vec<EpisodesToThreshold> {
    methods
        .iter()
        .filter_map(|method| {
            let mut by_seed: BTreeMap<u64, Vec<&CurveRow>> = BTreeMap::new();
            for row in curves.iter().filter(|r| &r.method == method) {
                by_seed.entry(row.seed).or_default().push(row);
            }
            if by_seed.is_empty() {
                return None;
            }
            let per_seed: Vec<(u64, Option<u64>)> = by_seed
                .into_iter()
                .map(|(seed, mut rows)| {
                    rows.sort_by_key(|r| r.iteration);
                    let first = rows
                        .iter()
                        .find(|r| r.mean_return >= threshold)
                        .map(|r| r.episodes);
                    (seed, first)
                })
                .collect();
            let median = median_episodes(per_seed.iter().map(|(_, e)| *e).collect());
            Some(EpisodesToThreshold {
                method: method.clone(),
                per_seed,
                median,
            })
        })
        .collect()
}

/// The median of counts where `None` is infinitely many (see the [module docs](self)).
fn median_episodes(mut counts: Vec<Option<u64>>) -> Option<f64> {
    if counts.is_empty() {
        return None;
    }
    // `None` sorts last: the never-reached runs are the largest counts.
    counts.sort_by_key(|c| (c.is_none(), c.unwrap_or(0)));
    let n = counts.len();
    if n % 2 == 1 {
        counts[n / 2].map(|c| c as f64)
    } else {
        match (counts[n / 2 - 1], counts[n / 2]) {
            (Some(a), Some(b)) => Some(0.5 * (a as f64 + b as f64)),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(method: &str, seed: u64, iteration: u64, mean_return: f64) -> CurveRow {
        CurveRow {
            method: method.into(),
            seed,
            iteration,
            episodes: 10 * (iteration + 1),
            mean_return,
            mean_decisions: None,
            mean_ticks: None,
        }
    }

    #[test]
    fn each_seed_counts_the_episodes_of_its_first_batch_at_the_threshold() {
        // Seed 0 reaches 5 at iteration 2 (30 episodes), dips and comes back; seed 1 at
        // iteration 0 (10); seed 2 never; rows out of order are read in iteration order.
        let curves = vec![
            row("a", 0, 3, 6.0),
            row("a", 0, 0, 1.0),
            row("a", 0, 1, 4.9),
            row("a", 0, 2, 5.0),
            row("a", 1, 0, 7.0),
            row("a", 2, 0, 1.0),
            row("a", 2, 1, 2.0),
            row("b", 0, 0, 9.0),
        ];
        let methods = vec!["a".to_string(), "none".to_string(), "b".to_string()];
        let got = episodes_to_threshold(&curves, &methods, 5.0);
        assert_eq!(got.len(), 2, "a method without rows is left out");
        assert_eq!(
            got[0].per_seed,
            vec![(0, Some(30)), (1, Some(10)), (2, None)]
        );
        assert_eq!(got[0].reached(), 2);
        // Sorted 10, 30, never: the middle is 30.
        assert_eq!(got[0].median, Some(30.0));
        assert_eq!(got[1].method, "b");
        assert_eq!(got[1].median, Some(10.0));
    }

    #[test]
    fn the_median_counts_a_run_that_never_reached_it_as_the_longest() {
        assert_eq!(median_episodes(vec![Some(40), Some(10)]), Some(25.0));
        assert_eq!(median_episodes(vec![None, Some(10)]), None);
        assert_eq!(
            median_episodes(vec![Some(50), None, Some(10), Some(20)]),
            Some(35.0)
        );
        assert_eq!(median_episodes(vec![None, None, Some(10)]), None);
        assert_eq!(median_episodes(vec![]), None);
    }
}
