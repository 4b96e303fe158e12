//! Statistics of the final policies: per method, the final returns, decisions and ticks
//! per episode over seeds ([`final_returns`]), and the reference method tested against every
//! other method ([`compare_to_reference`]). The Markdown page is [`crate::report`].

use crate::data::{EvalMode, EvalRow, Results, RunCounts};
use crate::options::FigureOptions;
use crate::stats::{mean_std, paired_t_test, welch_t_test, TTest};

/// Mean and std over seeds of one method's per-seed evaluation values (mean returns, mean
/// decisions or mean ticks per episode).
#[derive(Clone, Debug, PartialEq)]
pub struct ReturnStats {
    /// Number of seeds with a (finite) value.
    pub n: usize,
    /// Mean over seeds (NaN when `n == 0`).
    pub mean: f64,
    /// Sample std over seeds (0 for one seed, NaN for none).
    pub std: f64,
}

impl ReturnStats {
    fn of(values: &[f64]) -> Self {
        let (mean, std) = if values.is_empty() {
            (f64::NAN, f64::NAN)
        } else {
            mean_std(values)
        };
        ReturnStats {
            n: values.len(),
            mean,
            std,
        }
    }

    /// `mean ± std` with 3 decimals, or `n/a` without data.
    pub fn display(&self) -> String {
        self.display_with(3)
    }

    /// `mean ± std` with `decimals` decimals, or `n/a` without data.
    pub fn display_with(&self, decimals: usize) -> String {
        if self.n == 0 {
            "n/a".into()
        } else {
            format!("{:.decimals$} ± {:.decimals$}", self.mean, self.std)
        }
    }
}

/// Final returns, decisions and ticks per episode of one method, and its run counts.
#[derive(Clone, Debug, PartialEq)]
pub struct FinalReturns {
    /// The method.
    pub method: String,
    /// Greedy evaluation's mean return, over seeds.
    pub greedy: ReturnStats,
    /// Stochastic evaluation's mean return, over seeds.
    pub stochastic: ReturnStats,
    /// Greedy evaluation's mean decisions per episode, over seeds.
    pub greedy_decisions: ReturnStats,
    /// Stochastic evaluation's mean decisions per episode, over seeds.
    pub stochastic_decisions: ReturnStats,
    /// Greedy evaluation's mean ticks per episode, over seeds.
    pub greedy_ticks: ReturnStats,
    /// Stochastic evaluation's mean ticks per episode, over seeds.
    pub stochastic_ticks: ReturnStats,
    /// Successful and failed runs (from `summary.json`).
    pub runs: RunCounts,
}

impl FinalReturns {
    /// Seeds with an evaluation (greedy or stochastic).
    pub fn seeds(&self) -> usize {
        self.greedy.n.max(self.stochastic.n)
    }

    /// Whether runs of the method failed and none succeeded.
    pub fn all_failed(&self) -> bool {
        self.runs.all_failed(self.seeds())
    }

    /// Whether any evaluation has decisions or ticks.
    pub fn has_decisions(&self) -> bool {
        [
            &self.greedy_decisions,
            &self.stochastic_decisions,
            &self.greedy_ticks,
            &self.stochastic_ticks,
        ]
        .iter()
        .any(|s| s.n > 0)
    }

    /// The seeds cell: the count, with the failed runs when there are some (`8 (2 failed)`).
    pub fn seeds_cell(&self) -> String {
        if self.runs.failed > 0 {
            format!("{} ({} failed)", self.seeds(), self.runs.failed)
        } else {
            self.seeds().to_string()
        }
    }

    /// The value cells: greedy and stochastic return, then (with `decisions`) greedy and
    /// stochastic decisions and greedy ticks. A method whose runs all failed reads
    /// `failed (N runs)` in the return cells and `failed` in the others instead of numbers.
    pub fn value_cells(&self, decisions: bool) -> Vec<String> {
        if self.all_failed() {
            let runs = if self.runs.failed == 1 { "run" } else { "runs" };
            let mut cells = vec![format!("failed ({} {runs})", self.runs.failed); 2];
            if decisions {
                cells.extend(std::iter::repeat_n("failed".to_string(), 3));
            }
            return cells;
        }
        let mut cells = vec![self.greedy.display(), self.stochastic.display()];
        if decisions {
            cells.push(self.greedy_decisions.display_with(2));
            cells.push(self.stochastic_decisions.display_with(2));
            cells.push(self.greedy_ticks.display_with(1));
        }
        cells
    }
}

fn stats_of(
    results: &Results,
    method: &str,
    mode: EvalMode,
    value: impl Fn(&EvalRow) -> Option<f64>,
) -> ReturnStats {
    let v: Vec<f64> = results
        .eval_values_by_seed(method, mode, value)
        .into_values()
        .collect();
    ReturnStats::of(&v)
}

/// Final returns, decisions and ticks of every method of `results` (in method order; methods
/// without evaluation rows get `n = 0`).
pub fn final_returns(results: &Results) -> Vec<FinalReturns> {
    results
        .methods
        .iter()
        .map(|m| {
            let g: Vec<f64> = results
                .eval_by_seed(m, EvalMode::Greedy)
                .into_values()
                .collect();
            let s: Vec<f64> = results
                .eval_by_seed(m, EvalMode::Stochastic)
                .into_values()
                .collect();
            FinalReturns {
                method: m.clone(),
                greedy: ReturnStats::of(&g),
                stochastic: ReturnStats::of(&s),
                greedy_decisions: stats_of(results, m, EvalMode::Greedy, |r| r.mean_decisions),
                stochastic_decisions: stats_of(results, m, EvalMode::Stochastic, |r| {
                    r.mean_decisions
                }),
                greedy_ticks: stats_of(results, m, EvalMode::Greedy, |r| r.mean_ticks),
                stochastic_ticks: stats_of(results, m, EvalMode::Stochastic, |r| r.mean_ticks),
                runs: results.run_counts(m),
            }
        })
        .collect()
}

/// The reference method tested against one other method.
#[derive(Clone, Debug, PartialEq)]
pub struct Comparison {
    /// The other method.
    pub method: String,
    /// Seeds both methods have a value for (the pairs of the paired test).
    pub pairs: usize,
    /// Paired t-test of reference minus other over the common seeds (`None`: fewer than 2 pairs).
    pub paired: Option<TTest>,
    /// Welch's t-test of reference against other on all their seeds (`None`: fewer than 2
    /// values on a side).
    pub welch: Option<TTest>,
    /// Whether every run of the other method failed (its verdict says so).
    pub other_failed: bool,
    /// Whether every run of the reference failed (the verdict says so).
    pub reference_failed: bool,
}

impl Comparison {
    /// Mean difference reference − other: the paired one when there are pairs, else Welch's.
    pub fn mean_diff(&self) -> Option<f64> {
        self.paired
            .as_ref()
            .or(self.welch.as_ref())
            .map(|t| t.mean_diff)
    }

    /// Which method is better (higher return), worded with the paired test (else Welch's) at
    /// level `alpha`: `**ref**` / `**other**` when significant, `ref (n.s.)` when not, `tie`
    /// for a zero difference, `n/a` without a test (`n/a (... failed)` when that is because
    /// every run of a side failed).
    pub fn verdict(&self, reference: &str, alpha: f64) -> String {
        let Some(test) = self.paired.as_ref().or(self.welch.as_ref()) else {
            return match (self.reference_failed, self.other_failed) {
                (true, true) => "n/a (both failed)".into(),
                (true, false) => format!("n/a ({reference} failed)"),
                (false, true) => format!("n/a ({} failed)", self.method),
                (false, false) => "n/a".into(),
            };
        };
        if test.mean_diff == 0.0 || test.mean_diff.is_nan() {
            return "tie".into();
        }
        let winner = if test.mean_diff > 0.0 {
            reference
        } else {
            self.method.as_str()
        };
        if test.p_value < alpha {
            format!("**{winner}** (p < {alpha})")
        } else {
            format!("{winner} (n.s.)")
        }
    }
}

/// Test the reference method against every other method of `results` on the per-seed
/// evaluation mean returns of `opts.test_mode` (pairs by seed for the paired test).
pub fn compare_to_reference(results: &Results, opts: &FigureOptions) -> Vec<Comparison> {
    let reference = results.eval_by_seed(&opts.reference, opts.test_mode);
    let ref_values: Vec<f64> = reference.values().copied().collect();
    let reference_failed = results
        .run_counts(&opts.reference)
        .all_failed(ref_values.len());
    results
        .methods
        .iter()
        .filter(|m| **m != opts.reference)
        .map(|m| {
            let other = results.eval_by_seed(m, opts.test_mode);
            let (a, b): (Vec<f64>, Vec<f64>) = reference
                .iter()
                .filter_map(|(seed, r)| other.get(seed).map(|o| (*r, *o)))
                .unzip();
            let other_values: Vec<f64> = other.values().copied().collect();
            Comparison {
                method: m.clone(),
                pairs: a.len(),
                paired: paired_t_test(&a, &b),
                welch: welch_t_test(&ref_values, &other_values),
                other_failed: results.run_counts(m).all_failed(other_values.len()),
                reference_failed,
            }
        })
        .collect()
}
