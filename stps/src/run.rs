//! One (method, seed) run of an experiment: its name, what it produced, and how it failed.
//! These are the records the experiment loop writes and the results folder is made of.

use crate::episode::Episode;
use crate::learner::{Agent, LearnReport};
use crate::stats::mean_std;
use gpstps_format::FitOutcomes;
use serde::{Deserialize, Serialize};

/// A run's name, how it failed and where it stands are defined by the results format (the
/// manifest and the summary hold them); `gpstps_core::run` names them too.
pub use gpstps_format::{RunFailure, RunId, RunStatus};

/// One row of a learning curve.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Iteration (0 = the initial policies).
    pub iteration: usize,
    /// Cumulative episodes sampled, this iteration's included.
    pub episodes: usize,
    /// Mean return of the iteration's batch.
    pub mean_return: f64,
    /// Mean number of decisions (segments) per episode of the batch.
    pub mean_decisions: f64,
    /// Mean number of ticks per episode of the batch.
    pub mean_ticks: f64,
}

impl CurvePoint {
    /// The curve point of iteration `iteration`'s `batch`, `episodes` sampled so far.
    pub fn of(iteration: usize, episodes: usize, batch: &[Episode]) -> Self {
        let n = batch.len().max(1) as f64;
        CurvePoint {
            iteration,
            episodes,
            mean_return: crate::episode::mean_return(batch),
            mean_decisions: batch.iter().map(|e| e.decisions.len() as f64).sum::<f64>() / n,
            mean_ticks: batch.iter().map(|e| e.len() as f64).sum::<f64>() / n,
        }
    }
}

/// Evaluation of final policies on fresh episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Mean return.
    pub mean_return: f64,
    /// Sample standard deviation of the returns.
    pub std_return: f64,
    /// Episodes evaluated.
    pub episodes: usize,
    /// Mean decisions (segments) per episode.
    pub mean_decisions: f64,
    /// Sample standard deviation of the decisions per episode.
    pub std_decisions: f64,
    /// Mean ticks per episode.
    pub mean_ticks: f64,
    /// Every return, in episode order (for paired tests).
    pub returns: Vec<f64>,
    /// Every episode's number of decisions, in episode order.
    pub decisions: Vec<usize>,
}

impl Evaluation {
    /// The evaluation of `episodes`.
    pub fn of(episodes: &[Episode]) -> Self {
        let returns: Vec<f64> = episodes.iter().map(|e| e.episode_return).collect();
        let decisions: Vec<usize> = episodes.iter().map(|e| e.decisions.len()).collect();
        let (_, std_return) = mean_std(&returns);
        let as_f64: Vec<f64> = decisions.iter().map(|&d| d as f64).collect();
        let (mean_decisions, std_decisions) = mean_std(&as_f64);
        let ticks: Vec<f64> = episodes.iter().map(|e| e.len() as f64).collect();
        Evaluation {
            mean_return: crate::episode::mean_return(episodes),
            std_return,
            episodes: episodes.len(),
            mean_decisions,
            std_decisions,
            mean_ticks: mean_std(&ticks).0,
            returns,
            decisions,
        }
    }
}

/// A learned policy on one grid state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PolicyRow {
    /// The state.
    pub state: f64,
    /// P(a = 1 | s), for discrete policies with at least two actions.
    pub p_action1: Option<f64>,
    /// Mean duration before rounding (at the greedy action for pi_tau(tau | s, a)).
    pub duration_mean: f64,
    /// Standard deviation of the sampled duration before rounding.
    pub duration_std: f64,
}

/// A policy fit that fell back (the policy kept its previous state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FitFallback {
    /// The iteration whose update fell back.
    pub iteration: usize,
    /// `action` or `duration`.
    pub policy: String,
    /// Why (the fit's note).
    pub note: String,
}

impl FitFallback {
    /// The fits of iteration `iteration`'s update (its learner reported `report`) that fell
    /// back: the action policy's, the duration policy's, then the value function's.
    pub fn of_report(iteration: usize, report: &LearnReport) -> Vec<FitFallback> {
        [
            ("action", Some(&report.action)),
            ("duration", Some(&report.duration)),
            ("value function", report.value.as_ref()),
        ]
        .into_iter()
        .filter_map(|(policy, fit)| {
            let fit = fit.filter(|f| f.fell_back)?;
            Some(FitFallback {
                iteration,
                policy: policy.into(),
                note: fit.note.clone(),
            })
        })
        .collect()
    }
}

/// The fit outcomes of one iteration's report: the action policy's, the duration policy's
/// and the value function's together.
pub fn report_outcomes(report: &LearnReport) -> FitOutcomes {
    let mut total = report.action.outcomes.clone();
    total.add(&report.duration.outcomes);
    if let Some(value) = &report.value {
        total.add(&value.outcomes);
    }
    total
}

/// How often each policy of a run was fitted and how often a fit fell back.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FitTally {
    /// Action-policy fits that changed the policy.
    pub action_fitted: usize,
    /// Action-policy fits that fell back.
    pub action_fell_back: usize,
    /// Duration-policy fits that changed the policy.
    pub duration_fitted: usize,
    /// Duration-policy fits that fell back.
    pub duration_fell_back: usize,
    /// Fits of a learner's value function that changed it (learners with a baseline).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub value_fitted: usize,
    /// Fits of a learner's value function that fell back (the previous one kept).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub value_fell_back: usize,
    /// How every GP fit of the run stopped (action, duration and value function together)
    /// and the evaluations they took.
    #[serde(default, skip_serializing_if = "FitOutcomes::is_empty")]
    pub outcomes: FitOutcomes,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

impl FitTally {
    /// Count one iteration's report.
    pub fn add(&mut self, report: &LearnReport) {
        let count = |fit: &crate::policy::FitReport, fitted: &mut usize, fell_back: &mut usize| {
            if fit.fell_back {
                *fell_back += 1;
            } else if fit.objective.is_some() {
                *fitted += 1;
            }
        };
        count(
            &report.action,
            &mut self.action_fitted,
            &mut self.action_fell_back,
        );
        count(
            &report.duration,
            &mut self.duration_fitted,
            &mut self.duration_fell_back,
        );
        if let Some(value) = &report.value {
            count(value, &mut self.value_fitted, &mut self.value_fell_back);
        }
        self.outcomes.add(&report_outcomes(report));
    }

    /// The policies that tried to fit and never did (`action`, `duration`).
    pub fn never_fitted(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        if self.action_fitted == 0 && self.action_fell_back > 0 {
            out.push("action");
        }
        if self.duration_fitted == 0 && self.duration_fell_back > 0 {
            out.push("duration");
        }
        out
    }

    /// Fits that fell back: both policies and a learner's value function.
    pub fn fell_back(&self) -> usize {
        self.action_fell_back + self.duration_fell_back + self.value_fell_back
    }
}

/// Everything one (method, seed) run produced.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunResult {
    /// The method.
    pub method: String,
    /// Seed index.
    pub seed: usize,
    /// The learning curve.
    pub curve: Vec<CurvePoint>,
    /// Final policies evaluated with sampled decisions.
    pub eval_stochastic: Evaluation,
    /// Final policies evaluated greedily.
    pub eval_greedy: Evaluation,
    /// The learned policies on the grid (1-D tasks).
    pub policy: Vec<PolicyRow>,
    /// The learned policies on a slice through two inputs (tasks of two inputs or more).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub policy_slice: Option<crate::slice::PolicySlice>,
    /// The learned agent.
    pub agent: Agent,
    /// The last learner report.
    pub last_report: Option<LearnReport>,
    /// Fits per policy, and how many fell back.
    pub fits: FitTally,
    /// Every fit that fell back, by iteration.
    pub fallbacks: Vec<FitFallback>,
}

impl RunResult {
    /// Its (method, seed).
    pub fn id(&self) -> RunId {
        RunId::new(&self.method, self.seed)
    }
}

/// The runs of an experiment that one call of the loop ran (or found finished).
#[derive(Debug, Default)]
pub struct ExperimentResults {
    /// Method names of the runs, in config order.
    pub methods: Vec<String>,
    /// Successful runs, ordered by method (config order) then seed.
    pub runs: Vec<RunResult>,
    /// Failed runs, in the same order.
    pub failures: Vec<RunFailure>,
    /// Runs stopped by the stop flag before they finished (resumable).
    pub interrupted: Vec<RunId>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::policy::FitReport;
    use gpstps_format::FitStop;

    fn fit(stop: FitStop, evaluations: u64) -> FitReport {
        FitReport {
            objective: Some(1.0),
            outcomes: FitOutcomes::one(stop, evaluations, stop == FitStop::MaxIters),
            ..FitReport::default()
        }
    }

    #[test]
    fn the_tally_sums_every_fits_outcome() {
        let mut tally = FitTally::default();
        tally.add(&LearnReport {
            action: fit(FitStop::MaxIters, 105),
            duration: fit(FitStop::Converged, 40),
            value: Some(fit(FitStop::LineSearch, 9)),
            ..LearnReport::default()
        });
        tally.add(&LearnReport {
            action: fit(FitStop::Converged, 20),
            duration: FitReport {
                fell_back: true,
                ..FitReport::default()
            },
            ..LearnReport::default()
        });
        assert_eq!(
            tally.outcomes,
            FitOutcomes {
                converged: 2,
                max_iters: 1,
                line_search: 1,
                evaluations: 174,
                at_bound: 1,
            }
        );
        assert_eq!((tally.action_fitted, tally.duration_fell_back), (2, 1));
    }
}
