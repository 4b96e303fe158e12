//! `summary.json`: per method, the spread over seeds of the final returns, decisions and
//! ticks, the failed runs, the fit fallbacks and how the fits stopped.
//!
//! Read leniently: only the summary's `name` and each method's `method` are required, so that
//! hand-made summaries (and those of older versions, which had fewer fields) still read;
//! absent counts and spreads read as `None`, absent lists as empty.

use crate::fits::FitOutcomes;
use crate::run::RunFailure;
use crate::stats::mean_std;
use serde::{Deserialize, Serialize};

/// Mean and sample standard deviation over seeds of one quantity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    /// Mean over seeds.
    pub mean: f64,
    /// Sample standard deviation over seeds.
    pub std: f64,
}

impl Spread {
    /// The spread of `values` (`None` for none: no run succeeded).
    pub fn of(values: &[f64]) -> Option<Spread> {
        if values.is_empty() {
            return None;
        }
        let (mean, std) = mean_std(values);
        Some(Spread { mean, std })
    }
}

/// Per-method summary of the final policies and of the runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MethodSummary {
    /// The method.
    pub method: String,
    /// Successful runs (`stps` always writes it; hand-made summaries may leave it out).
    #[serde(default)]
    pub runs: Option<usize>,
    /// Failed runs (`stps` always writes it; hand-made summaries may leave it out).
    #[serde(default)]
    pub failed: Option<usize>,
    /// Greedy evaluation's mean return, over seeds.
    #[serde(default)]
    pub greedy: Option<Spread>,
    /// Stochastic evaluation's mean return, over seeds.
    #[serde(default)]
    pub stochastic: Option<Spread>,
    /// The last iteration's batch mean return, over seeds.
    #[serde(default)]
    pub final_curve: Option<Spread>,
    /// Greedy evaluation's mean decisions per episode, over seeds.
    #[serde(default)]
    pub greedy_decisions: Option<Spread>,
    /// Stochastic evaluation's mean decisions per episode, over seeds.
    #[serde(default)]
    pub stochastic_decisions: Option<Spread>,
    /// Greedy evaluation's mean ticks per episode, over seeds.
    #[serde(default)]
    pub greedy_ticks: Option<Spread>,
    /// Policy fits that fell back, all runs together.
    #[serde(default)]
    pub fit_fallbacks: usize,
    /// How the GP fits of all runs stopped, and the evaluations they took (absent in
    /// summaries written before these counts: read as none).
    #[serde(default)]
    pub fit_outcomes: FitOutcomes,
    /// Seeds whose action or duration policy never fitted.
    #[serde(default)]
    pub never_fitted: Vec<usize>,
    /// Greedy evaluation mean return per seed, in seed order.
    #[serde(default)]
    pub greedy_per_seed: Vec<f64>,
    /// Stochastic evaluation mean return per seed, in seed order.
    #[serde(default)]
    pub stochastic_per_seed: Vec<f64>,
    /// Greedy evaluation mean decisions per episode per seed, in seed order.
    #[serde(default)]
    pub greedy_decisions_per_seed: Vec<f64>,
}

/// The whole `summary.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Experiment name.
    pub name: String,
    /// One entry per method, in config order.
    #[serde(default)]
    pub methods: Vec<MethodSummary>,
    /// Runs that failed, with their errors.
    #[serde(default)]
    pub failures: Vec<RunFailure>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spreads_and_lenient_reading() {
        assert_eq!(Spread::of(&[]), None);
        assert_eq!(
            Spread::of(&[1.0, 3.0]),
            Some(Spread {
                mean: 2.0,
                std: 2f64.sqrt()
            })
        );
        let s: Summary = serde_json::from_str(
            r#"{"name":"x","methods":[{"method":"a","runs":2,"failed":1,"greedy":null}],
                "failures":[{"method":"a","seed":2,"error":"boom"}]}"#,
        )
        .unwrap();
        assert_eq!(s.methods[0].greedy, None);
        assert!(s.methods[0].greedy_per_seed.is_empty());
        assert_eq!(s.failures[0].iterations_done, 0);
        let bare: Summary =
            serde_json::from_str(r#"{"name":"x","methods":[{"method":"a"}]}"#).unwrap();
        assert_eq!((bare.methods[0].runs, bare.methods[0].failed), (None, None));
        assert!(bare.methods[0].fit_outcomes.is_empty());
        assert!(serde_json::from_str::<Summary>(r#"{"methods":[]}"#).is_err());
    }
}
